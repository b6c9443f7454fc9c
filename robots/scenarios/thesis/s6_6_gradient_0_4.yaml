# §6.6, Fig. 6-1: gradient estimator P = 0.4 I on the PD run
name: s6_6_gradient_0_4
robot: ../../fourbar_arm.yaml
law: pd
adaptation: estimator-gradient
gains: {Kd: 3, Kp: 30, lambda_f: 30, Gamma: 0.4}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
