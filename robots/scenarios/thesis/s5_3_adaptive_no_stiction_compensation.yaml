# (ours) §5.3: the adaptive run of Fig. 5-5 without the stiction compensation (the thesis: steady-state errors of about -0.3 deg)
name: s5_3_adaptive_no_stiction_compensation
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains:
  Kd: [2, 1.5]
  Lambda: [20, 15]
  Gamma: 0.02
  deadzone: [0.02, 0.02]
trajectory:
  type: point-to-point
  waypoints_deg:
  - [20, 70]
  - [100, 140]
  move_time: 0.5
  rest_time: 0.5
  closed: false
duration: 1.0
rates: {controller_hz: 200, plant_substeps: 40}
plant:
  saturation: [9, 9]
  delay_samples: 0
  coulomb: [0.17, 0.17]
sensors: {encoder_bits_per_pi: 12, velocity_noise: 0.02, velocity_noise_hz: 2000, tachometer_poles: 4, tachometer_cutoff_hz: 50}
seed: 1
