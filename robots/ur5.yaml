# Universal Robots UR5 (6 DOF) from the URDF shipped by example-robot-data, with an unknown
# ten-parameter payload on the tool flange (thesis §3.5).
name: ur5
title: UR5 with an unknown payload
urdf:
  package: example-robot-data
  path: robots/ur_description/urdf/ur5_robot.urdf
payloads:
  - name: load
    body: wrist_3_link
    origin: {xyz: [0, 0.1, 0]}
    mass: 2.0
    com: [0.0, 0.03, 0.0]
    inertia: {ixx: 0.005, iyy: 0.004, izz: 0.005}
    unknown: true
