# Thesis §8.4.3: the two-link arm follows the circle phi_d = 0.5 sin t while pressing on the wall.
# The tip starts 1 cm off the wall at rest: the approach follows ÿ + k0 ẏ = ε0 (eq. 8-28), the
# impact is absorbed, then r_n = ε = m_y ε0.  The plant's link 2 is heavier than the controller's
# nominal model (an unknown payload) and constant unmodelled forces act: eq. 8-32 predicts the
# contact force r_n = ε + d_y − M21/M11 d_x, which the run prints next to ε.
name: two_link_circle_force
mechanism: ../../mechanisms/two_link_circle.yaml
law: computed-torque
gains: {K1: 20, K2: 100}
model: exact
contour: {epsilon0: 10, k0: 20, D_x: 0.5, D_y: 1.0}
trajectory: {type: sinusoid, center: 0, amplitude: 0.5, omega: 1}
plant: {disturbance: [0.5, -1.0]}
initial_gap: 0.01
rate: 500
duration: 2
