# §3.4.6B, Fig. 3-15: the polynomial + rest cycle ten times (40 s)
name: s3_4_6_polyrest_adaptive_x10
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
  rest_time: 1.0
  repeat: 10
duration: 40.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
