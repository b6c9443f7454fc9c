# §3.4.4 at the 200 Hz controller rate of the experiments (§5.1)
name: s3_4_4_adaptive_200hz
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
rates: {controller_hz: 200, plant_substeps: 10}
