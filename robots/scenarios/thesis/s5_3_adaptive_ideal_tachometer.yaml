# (ours, diagnostic) §5.3 adaptive with an ideal velocity measurement: no four-pole tachometer filter (noise, encoder kept)
name: s5_3_adaptive_ideal_tachometer
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains:
  Kd: [2, 1.5]
  Lambda: [20, 15]
  Gamma: 0.02
  deadzone: [0.02, 0.02]
  stiction: [0.15, 0.1]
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
sensors: {encoder_bits_per_pi: 12, velocity_noise: 0.02, velocity_noise_hz: 2000, tachometer_poles: 0, tachometer_cutoff_hz: 50}
seed: 1
