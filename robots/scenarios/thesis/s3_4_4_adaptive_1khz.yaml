# §3.4.4 at a 1 kHz controller rate, sampled (zero-order hold): the §3.4.4-rates study; s3_4_4_adaptive
# is the same run in continuous time
name: s3_4_4_adaptive_1khz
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
rates: {controller_hz: 1000, plant_substeps: 4}
