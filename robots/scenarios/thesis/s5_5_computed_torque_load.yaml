# §5.5, Fig. 5-9: computed torque with the load
name: s5_5_computed_torque_load
robot: ../../fourbar_arm.yaml
law: computed-torque
adaptation: none
gains:
  Kp: [400, 900]
  Kd: [40, 60]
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
initial_estimates: [0.11, 0.0285, 0.033, 0.0]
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
