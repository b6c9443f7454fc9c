# three independent problems: zero mass, negative torque limit, parameter nominal above its upper bound
name: three_errors
planar: true
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi]}
  - {name: q2, type: revolute, limits: [-pi, pi], torque_limit: -1}
parameters:
  m2: {nominal: 100, lower: 0.1, upper: 10}
bodies:
  - name: link1
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q1}
    mass: 0
    com: [0.5, 0]
    inertia: 0.08
  - name: link2
    parent: link1
    joint: {type: revolute, origin: {xyz: [1, 0, 0]}, axis: [0, 0, 1], position: q2}
    mass: m2
    com: [0.5, 0]
    inertia: 0.08
