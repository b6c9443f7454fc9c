# §7.3.1, Fig. 7-4: BGF composite on the polynomial + rest trajectory
name: s7_3_bgf_0_03_polyrest
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: composite-bgf
gains: {Kd: 3, Lambda: 10, lambda_f: 30, Gamma: 0.03, k0: 0.03, lambda0: 4}
trajectory:
  type: point-to-point
  waypoints_deg:
  - [20, 70]
  - [100, 140]
  move_time: 1.0
  rest_time: 1.0
  repeat: 1
duration: 4.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
