# The semi-direct-drive arm of the MIT Whitaker College (thesis §3.4.1, §5.1, Fig. 3-4),
# written from its physical parts.  Motor 1 turns link1 about the base; motor 2, also at the
# base, turns a crank of radius r_a which drives the outer link link2 through a coupler, so that
# base - elbow - link2's rear pin - crank pin form a parallelogram.  The coordinates are the
# absolute angles q1 (link 1) and q2 (link 2), measured from the base x-axis; the arm lies in the
# horizontal plane (no gravity).  A load is held in the hand, offset from the link-2 axis
# (the elbow offset of §5.1); together with link 2's own offset centre of mass it gives the
# cross terms a3, a4 of eq. 3-20.
# The physical values are chosen so that the base parameters are exactly those of §3.4.1:
#   a = (a1, a2, a3, a4) = (0.15, 0.04, 0.03, 0.025) kg m^2.
name: fourbar_arm
title: Semi-direct-drive four-bar arm with a load (Li 1990, Fig. 3-4)
planar: true
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi], torque_limit: 9}
  - {name: q2, type: revolute, limits: [-pi, pi], torque_limit: 9}
constants:
  l1: 0.37        # inner link length (§5.1), m
  r_a: 0.06       # crank radius, m
bodies:
  - name: link1                     # inner link + rotor of motor 1
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q1}
    mass: 0.9
    com: [0.12, 0]
    inertia: 0.0231396              # about the centre of mass, kg m^2
    unknown: true
  - name: crank                     # driving crank + rotor of motor 2 (balanced about the base)
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q2 + pi}
    mass: 0.3
    com: [0, 0]
    inertia: 0.0065184
    unknown: true
  - name: link2                     # outer link, pivoted at the elbow; absolute angle q2
    parent: link1
    joint: {type: revolute, origin: {xyz: [l1, 0, 0]}, axis: [0, 0, 1], position: q2 - q1}
    mass: 0.6
    com: [0.04, -0.056]
    inertia: 0.006
    unknown: true
  - name: coupler                   # pinned to the crank tip, parallel to link1
    parent: crank
    joint: {type: revolute, origin: {xyz: [r_a, 0, 0]}, axis: [0, 0, 1], position: q1 - q2 - pi}
    mass: 0.1
    com: [0.18, 0.002]
    inertia: 0.00114
    unknown: true
payloads:
  - name: load                      # the grasped load (its parameters are what adaptation learns)
    body: link2
    origin: {xyz: [0.3, -0.17, 0]}
    mass: 0.2
    com: [0, 0]
    inertia: 0.0005
    unknown: true
constraints:
  # the coupler's far pin is link2's rear pin: the parallelogram closes for every q
  - {type: loop, name: coupler_pin, a: {body: coupler, point: [l1, 0, 0]}, b: {body: link2, point: [-r_a, 0, 0]}}
# The thesis's own parametrization (eq. 3-20), in this description's standard parameters
# (inertias about each body-frame origin): J1 = Izz_link1, Ja = Izz_coupler (about the crank pin),
# Jb = Izz_crank, J2 = inertia of link2 + load about the elbow, m2 = m_link2 + m_load,
# h2 cos(delta), h2 sin(delta) from the first moments of link2 + load about the elbow.
# `roboadapt check` proves a = M a_base with M invertible and prints M.
reference_parameters:
  a1: Izz_link1 + Izz_coupler + l1^2*(m_link2 + m_load)
  a2: Izz_link2 + Izz_load + 2*(0.3*mx_load - 0.17*my_load) + (0.3^2 + 0.17^2)*m_load + Izz_crank + r_a^2*m_coupler
  a3: l1*(mx_link2 + mx_load + 0.3*m_load) - r_a*mx_coupler
  a4: -l1*(my_link2 + my_load - 0.17*m_load) - r_a*my_coupler
