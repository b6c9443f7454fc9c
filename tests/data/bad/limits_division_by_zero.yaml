# a joint limit that cannot be evaluated (1/0): must be rejected with exit code 2, not a traceback
name: one_link
planar: true
coordinates:
  - {name: q, type: revolute, limits: [0, 1/0]}
bodies:
  - name: link
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q}
    mass: 1.0
    inertia: 0.02
