# The two-link manipulator of thesis §2.2D, Fig. 2-1 (eq. 2-10): two revolute joints in a
# vertical plane, q1 measured from the horizontal, q2 relative to link 1, gravity along -y.
# Physical values of our choosing: l1 = 1 m, lc1 = lc2 = 0.5 m, m1 = m2 = 1 kg, I1 = I2 = 1/12 kg m^2.
name: two_link_gravity
title: Two-link arm with gravity (Li 1990, §2.2, Fig. 2-1)
planar: true
gravity: [0, -9.81, 0]
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi]}
  - {name: q2, type: revolute, limits: [-pi, pi]}
constants:
  l1: 1.0
  lc1: 0.5
  lc2: 0.5
parameters:
  m1: {nominal: 1.0, lower: 0.1, upper: 10}
  m2: {nominal: 1.0, lower: 0.1, upper: 10}
  I1: {nominal: 0.0833333333333, lower: 0.001, upper: 1}
  I2: {nominal: 0.0833333333333, lower: 0.001, upper: 1}
bodies:
  - name: link1
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q1}
    mass: m1
    com: [lc1, 0]
    inertia: I1
  - name: link2
    parent: link1
    joint: {type: revolute, origin: {xyz: [l1, 0, 0]}, axis: [0, 0, 1], position: q2}
    mass: m2
    com: [lc2, 0]
    inertia: I2
# Thesis §2.2D lists a1 = m2, a2 = m2 lc2, a3 = I1 + m1 lc1^2, a4 = I2 + m2 lc2^2 for H.  With
# gravity, g1 also needs m1 lc1, and a1, a3 enter H only as a3 + l1^2 a1, so the minimal set for
# the whole dynamics is the equivalent four below; `roboadapt check` proves the map to the base set.
reference_parameters:
  a3_plus_l1sq_a1: I1 + m1*lc1^2 + l1^2*m2
  a2: m2*lc2
  a4: I2 + m2*lc2^2
  g_moment: m1*lc1 + m2*l1
