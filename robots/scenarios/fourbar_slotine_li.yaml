# Thesis §3.4.4: the adaptive controller on the sinusoids of eq. 3-23, gamma = 0.03, k_d = 3,
# lambda = 10, a_hat(0) = 0, zero initial tracking errors (note 9 of docs/thesis-notes.md); ideal plant, 200 Hz.
name: fourbar_slotine_li
robot: ../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains: {Kd: 3, Lambda: 10, Gamma: 0.03}
initial_estimates: zero
trajectory:
  type: sinusoid            # q_d = offset + amplitude (1 - cos(omega t))
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
rates: {controller_hz: 200, plant_substeps: 10}
duration: 3.0
