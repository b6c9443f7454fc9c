# §3.4.5B, the converse: K_d = 1.5, Lambda = 20 (the same proportional part K_d·Λ = 30 as Fig. 3-6, half its derivative part)
name: s3_4_5_kd1_5_lambda20
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains: {Kd: 1.5, Lambda: 20, Gamma: 0.03}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
