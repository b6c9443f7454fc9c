# §3.4.5B, Fig. 3-10: K_d = 6, Lambda = 5 (same proportional part)
name: s3_4_5_kd6_lambda5
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains: {Kd: 6, Lambda: 5, Gamma: 0.03}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
