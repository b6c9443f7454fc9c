# Thesis §8.4.1 (Fig. 8-1a): the semi-direct-drive four-bar arm turns a crank whose moment of
# inertia I_c is unknown.  The hand (the load point of link 2) grips the crank handle through a
# revolute joint; the crank angle theta is the generalized coordinate (1 DOF: 2 + 1 - 2).
name: fourbar_crank
title: Four-bar arm turning a crank with unknown inertia (Li 1990, §8.4.1)
constants:
  r_c: 0.1                          # crank radius, m
parameters:
  I_c: {nominal: 0.05, lower: 0, upper: 1}     # crank inertia about its pivot, kg m^2
robots:
  - name: arm
    description: ../fourbar_arm.yaml
    base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
    q_seed: [0.3, 1.6]              # joint guess at the start of the theta range (elbow branch)
    parameters: known               # the arm is identified; only the crank (I_c) is adapted (§8.4.1)
constraints:
  - type: crank
    name: crank
    pivot: [0.45, 0.2]
    radius: r_c
    inertia: I_c
    friction: {viscous: 0.01}      # known viscous friction at the pivot, N m s
    grips:
      - {robot: arm, body: link2, point: [0.3, -0.17]}
coordinates:
  - {name: theta, of: crank, range: [-pi, pi]}
