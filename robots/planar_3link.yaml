# A planar three-link arm in a vertical plane (gravity along -y), written with modified
# (Craig) Denavit-Hartenberg rows: T = Rx(alpha) Tx(a) Rz(theta) Tz(d).
name: planar_3link
title: Planar three-link arm with gravity
planar: true
gravity: [0, -9.81, 0]
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi], torque_limit: 60}
  - {name: q2, type: revolute, limits: [-pi, pi], torque_limit: 40}
  - name: q3                 # viscous friction known, Coulomb friction unknown
    type: revolute
    limits: [-pi, pi]
    torque_limit: 20
    friction: {viscous: 0.05, coulomb: fc3}
constants: {l1: 0.5, l2: 0.4}
parameters:
  fc3: {nominal: 0.3, lower: 0, upper: 2}
bodies:
  - name: link1
    parent: base
    dh: {convention: modified, a: 0, alpha: 0, d: 0, theta: q1}
    mass: 2.0
    com: [0.25, 0]
    inertia: 0.045
    unknown: true
  - name: link2
    parent: link1
    dh: {convention: modified, a: l1, alpha: 0, d: 0, theta: q2}
    mass: 1.5
    com: [0.2, 0.01]
    inertia: 0.022
    unknown: true
  - name: link3
    parent: link2
    dh: {convention: modified, a: l2, alpha: 0, d: 0, theta: q3}
    mass: 0.8
    com: [0.15, 0]
    inertia: 0.006
    unknown: true
