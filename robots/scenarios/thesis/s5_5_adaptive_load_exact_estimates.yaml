# (ours, diagnostic) §5.5 adaptive with the load, starting from the true a of the loaded arm (the best a second run could start from)
name: s5_5_adaptive_load_exact_estimates
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains:
  Kd: [2, 1.5]
  Lambda: [20, 15]
  Gamma: 0.04
  deadzone: [0.02, 0.02]
  stiction: [0.15, 0.1]
  lower: [0.05, 0.01, 0.0, -0.05]    # known bounds on the equivalent parameters (§5.4)
  upper: [0.3, 0.12, 0.1, 0.05]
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
initial_estimates: [0.19107, 0.07607, 0.0633, 0.04387]    # K pi of the plant with the 0.3 kg load
plant:
  saturation: [9, 9]
  delay_samples: 0
  coulomb: [0.17, 0.17]
  payload:
    body: link2
    xyz: [0.3, -0.17, 0]
    mass: 0.3
    com: [0, 0]
    inertia: 0.0004
sensors: {encoder_bits_per_pi: 12, velocity_noise: 0.02, velocity_noise_hz: 2000, tachometer_poles: 4, tachometer_cutoff_hz: 50}
seed: 1
