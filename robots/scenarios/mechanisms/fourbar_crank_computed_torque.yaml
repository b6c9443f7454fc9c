# Thesis §8.4.1, eq. 8-17: computed torque in θ on the four-bar crank with the exact model
# (model: exact, the plant's I_c = 0.08); point-to-point θ_d, a half turn and back.
name: fourbar_crank_computed_torque
mechanism: ../../mechanisms/fourbar_crank.yaml
law: computed-torque
gains: {K1: 20, K2: 100}            # double pole at -10 rad/s
model: exact
trajectory: {type: point-to-point, waypoints: [0, pi/2], move_time: 1.0, rest_time: 0.5, repeat: 1}
plant: {inertia: 0.08}
rate: 500
duration: 3
initial_offset: 0.05
