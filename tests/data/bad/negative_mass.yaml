# one_link.yaml with a negative mass
name: one_link
planar: true
coordinates:
  - {name: q, type: revolute, limits: [-pi, pi], torque_limit: 5}
bodies:
  - name: link
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q}
    mass: -1.0
    com: [0.25, 0]
    inertia: 0.02
