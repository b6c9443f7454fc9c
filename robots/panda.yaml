# Franka Emika Panda (7 DOF) from the URDF of the example-robot-data package (a copy ships in urdf/panda/), fingers
# locked at 0 and the hand merged into link 7.  The arm's link parameters are known; the
# object it carries is an unknown rigid load whose ten standard parameters are adapted
# (thesis §3.5: "only the ten parameters of the load").  Nominal guess: 1.5 kg, 8 cm out.
name: panda
title: Franka Emika Panda with an unknown payload
urdf:
  file: urdf/panda/panda.urdf     # shipped copy of example-robot-data's file (licence: urdf/panda/)
  lock: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}
payloads:
  - name: load
    body: panda_hand
    origin: {xyz: [0, 0, 0.1]}
    mass: 1.5
    com: [0.01, 0.0, 0.05]
    inertia: {ixx: 0.004, iyy: 0.004, izz: 0.002}
    unknown: true
