# a -> b -> a: a cycle in the body tree
name: cyclic
planar: true
coordinates:
  - {name: q1, type: revolute}
  - {name: q2, type: revolute}
bodies:
  - name: a
    parent: b
    joint: {type: revolute, axis: [0, 0, 1], position: q1}
    mass: 1.0
    inertia: 0.02
  - name: b
    parent: a
    joint: {type: revolute, axis: [0, 0, 1], position: q2}
    mass: 1.0
    inertia: 0.02
