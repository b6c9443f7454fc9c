# Universal Robots UR5 (6 DOF) from the URDF of example-robot-data (a copy ships in urdf/ur5/), with an unknown
# ten-parameter payload on the tool flange (thesis §3.5).
name: ur5
title: UR5 with an unknown payload
urdf:
  file: urdf/ur5/ur5_robot.urdf   # shipped copy of example-robot-data's file (licence: urdf/ur5/)
payloads:
  - name: load
    body: wrist_3_link
    origin: {xyz: [0, 0.1, 0]}
    mass: 2.0
    com: [0.0, 0.03, 0.0]
    inertia: {ixx: 0.005, iyy: 0.004, izz: 0.005}
    unknown: true
