# The Panda with the unknown 4 kg payload under computed torque with the nominal (1.5 kg) payload guess.
name: panda_payload_computed_torque
robot: ../panda.yaml
law: computed-torque
adaptation: none
gains: {omega: 10}
initial_estimates: nominal          # the guess: 1.5 kg, 1 cm / 5 cm offset
trajectory:
  type: sinusoid
  offset: [0, -0.5, 0, -2.0, 0, 1.6, 0.8]
  amplitude: [0.4, 0.4, 0.4, 0.4, 0.4, 0.4, 0.4]
  omega: [1.1, 1.5, 1.9, 1.3, 2.3, 2.9, 1.7]
plant:
  parameters: {m_load: 4.0, mx_load: 0.16, my_load: 0.08, mz_load: 0.24, Ixx_load: 0.036, Ixy_load: -0.0032,
               Ixz_load: -0.0096, Iyy_load: 0.0408, Iyz_load: -0.0048, Izz_load: 0.018}
rates: {controller_hz: 1000, plant_substeps: 4}
duration: 10.0
