# §3.4.7B, Fig. 3-22: first-order actuators 30/(p+30), polynomial + rest
name: s3_4_7_actuator_polyrest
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
  repeat: 1
duration: 4.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
plant: {actuator_bandwidth: 30}
