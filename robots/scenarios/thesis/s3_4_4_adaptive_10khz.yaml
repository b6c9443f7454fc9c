# §3.4.4 at a 10 kHz controller rate (close to the continuous-time law)
name: s3_4_4_adaptive_10khz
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
rates: {controller_hz: 10000, plant_substeps: 1}
