# A spatial 3-DOF elbow (anthropomorphic) arm with gravity along -z, written with standard
# Denavit-Hartenberg rows: T = Rz(theta) Tz(d) Tx(a) Rx(alpha).  Each link's frame is at its
# distal joint (standard DH), so the centres of mass lie at negative x.
name: spatial_elbow
title: Spatial three-DOF elbow arm with gravity
gravity: [0, 0, -9.81]
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi], torque_limit: 80, friction: {viscous: 0.1}}
  - {name: q2, type: revolute, limits: [-pi, pi], torque_limit: 80, friction: {viscous: 0.1}}
  - {name: q3, type: revolute, limits: [-pi, pi], torque_limit: 40, friction: {viscous: 0.05}}
constants: {d1: 0.3, a2: 0.4, a3: 0.35}
bodies:
  - name: base_link
    parent: base
    dh: {convention: standard, theta: q1, d: d1, a: 0, alpha: pi/2}
    mass: 3.0
    com: [0, -0.1, 0]
    inertia: {ixx: 0.02, iyy: 0.015, izz: 0.02}
    unknown: true
  - name: upper_arm
    parent: base_link
    dh: {convention: standard, theta: q2, d: 0, a: a2, alpha: 0}
    mass: 2.0
    com: [-0.2, 0, 0.01]
    inertia: {ixx: 0.004, iyy: 0.03, izz: 0.03, ixy: 0.001}
    unknown: true
  - name: forearm
    parent: upper_arm
    dh: {convention: standard, theta: q3, d: 0, a: a3, alpha: 0}
    mass: 1.2
    com: [-0.17, 0, 0]
    inertia: {ixx: 0.002, iyy: 0.014, izz: 0.014}
    unknown: true
payloads:
  - name: tool
    body: forearm
    origin: {xyz: [0.0, 0, 0]}
    mass: 0.5
    com: [0.03, 0, 0]
    inertia: {ixx: 0.0005, iyy: 0.0005, izz: 0.0005}
    unknown: true
