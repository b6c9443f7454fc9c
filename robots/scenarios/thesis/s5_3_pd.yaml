# §5.3, Fig. 5-4: PD, K_d = diag(2, 1.5), K_p = diag(40, 30), under the §5.1 hardware conditions
name: s5_3_pd
robot: ../../fourbar_arm.yaml
law: pd
adaptation: none
gains:
  Kd: [2, 1.5]
  Kp: [40, 30]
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
