# §7.3.3, Fig. 7-8: composite-cg, P = 0.2 I, 30 rad/s actuators, commanded torque in the prediction error (note 11 of docs/thesis-notes.md)
name: s7_3_cg_0_2_actuator_commanded
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: composite-cg
gains: {Kd: 3, Lambda: 10, lambda_f: 30, Gamma: 0.2}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
plant: {actuator_bandwidth: 30, prediction_torque: commanded}
