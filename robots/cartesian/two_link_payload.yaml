# The two-link arm of thesis §2.2D (Fig. 2-1; the links of two_link_gravity.yaml, all known) carrying
# an unknown rigid payload at the tip of link 2 (the thesis's "load", §3.4.1): the task of the
# Cartesian-space study of §3.7 is the tip position x = (x, y) of the point tip = link2 (1, 0).
# The payload nominal (the controller's initial guess) is 0.2 kg at the tip; the study's plant
# carries 1.5 kg with an offset centre of mass.
name: two_link_payload
title: Two-link arm with an unknown tip payload (Li 1990, §3.7 study)
planar: true
gravity: [0, -9.81, 0]
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi]}
  - {name: q2, type: revolute, limits: [-pi, pi]}
constants:
  l1: 1.0
  l2: 1.0
  lc1: 0.5
  lc2: 0.5
bodies:
  - name: link1
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q1}
    mass: 1.0
    com: [lc1, 0]
    inertia: 0.0833333333333
  - name: link2
    parent: link1
    joint: {type: revolute, origin: {xyz: [l1, 0, 0]}, axis: [0, 0, 1], position: q2}
    mass: 1.0
    com: [lc2, 0]
    inertia: 0.0833333333333
payloads:
  - name: load
    body: link2
    origin: {xyz: [l2, 0, 0]}
    mass: 0.2
    com: [0, 0]
    inertia: 0.001
    unknown: true
