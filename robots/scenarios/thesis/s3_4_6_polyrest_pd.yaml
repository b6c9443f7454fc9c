# §3.4.6B, Fig. 3-16: PD on the polynomial + rest trajectory
name: s3_4_6_polyrest_pd
robot: ../../fourbar_arm.yaml
law: pd
adaptation: none
gains: {Kd: 3, Kp: 30}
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
