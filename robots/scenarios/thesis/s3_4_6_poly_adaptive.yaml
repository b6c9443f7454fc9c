# §3.4.6C, Fig. 3-18: polynomial trajectory without rests (2 s cycle), 4 s
name: s3_4_6_poly_adaptive
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains: {Kd: 3, Lambda: 10, Gamma: 0.03}
trajectory:
  type: point-to-point
  waypoints_deg:
  - [20, 70]
  - [100, 140]
  move_time: 1.0
  rest_time: 0.0
  repeat: 2
duration: 4.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
