# Thesis §8.4.2: two two-link arms turn one crank (I_c unknown: 0.2 nominal, 0.4 true), equal
# torque limits; adaptive law in θ and torque minimization (eq. 8-12) over both arms' joints.
# Two periods of θ_d (2π s), so the internal force of the second period can be compared with the first.
name: two_arms_crank_adaptive
mechanism: ../../mechanisms/two_arms_crank.yaml
law: adaptive
gains: {Lambda: 10, Kd: 5, Gamma: 5}
trajectory: {type: sinusoid, center: 0.5, amplitude: 1, omega: 2}
plant: {inertia: 0.4}
torque_limits: [50, 50, 50, 50]     # left q1, q2, right q1, q2 (N m)
rate: 500
duration: 6.2832
initial_offset: 0.1
