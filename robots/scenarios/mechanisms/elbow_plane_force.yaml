# Thesis §8.4.3 on a plane in space: the spatial elbow arm's wrist point starts 1 cm above a tilted
# table at rest, approaches it under the force specification (off the table ÿ + k0 ẏ = ε0,
# eq. 8-28), absorbs the impact, then slides on a circle of radius 5 cm in the table's plane while
# pressing with r_n = ε = m_y ε0 (m_y = M22 − M21 M11⁻¹ M12).  The plant's forearm is heavier than
# the controller's nominal model, which computed torque is given exactly (model: exact); constant
# unmodelled forces (d_x1, d_x2, d_y) act: eq. 8-32 predicts r_n = ε + d_y − M21 M11⁻¹ d_x.
name: elbow_plane_force
mechanism: ../../mechanisms/elbow_plane.yaml
law: computed-torque
gains: {K1: 20, K2: 100}
model: exact
contour: {epsilon0: 10, k0: 20, D_x: 0.5, D_y: 1.0}
trajectory: {type: circle, center: [-0.05, 0], radius: 0.05, omega: 2, ramp: 0.5}
plant: {parameters: {m_forearm: 1.5}, disturbance: [0.3, -0.2, -1.0]}
initial_gap: 0.01
rate: 500
duration: 3
