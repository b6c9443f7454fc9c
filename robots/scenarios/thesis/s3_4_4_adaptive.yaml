# §3.4.4, Fig. 3-6: adaptive controller on eq. 3-23, gamma 0.03, k_d 3, lambda 10, a(0) = 0
name: s3_4_4_adaptive
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains: {Kd: 3, Lambda: 10, Gamma: 0.03}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
