# the key `mass` appears twice in one mapping
name: one_link
planar: true
coordinates:
  - {name: q, type: revolute}
bodies:
  - name: link
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q}
    mass: 1.0
    mass: 2.0
    inertia: 0.02
