# Thesis §8.4.1: the four-bar arm turns a crank whose inertia I_c is unknown to the controller
# (nominal 0.05 kg m^2 in the mechanism document, 0.08 in the plant).  Adaptive law in θ
# (eq. 8-8–8-10), torque minimization (eq. 8-12).  θ_d = sin 2t excites I_c (θ̈_d ≠ 0).
# The torque limits are unequal on purpose (joint 2 is the weak one): eq. 8-12 then puts the
# load on joint 1, where an unweighted resolution would overload joint 2 (studies_ch8.py).
name: fourbar_crank_adaptive
mechanism: ../../mechanisms/fourbar_crank.yaml
law: adaptive
gains: {Lambda: 10, Kd: 1, Gamma: 1}
adaptation: {initial: nominal, lower: [0.0], upper: [1.0]}
trajectory: {type: sinusoid, center: 0, amplitude: 1, omega: 2}
plant: {inertia: 0.08, viscous: 0.01}
torque_limits: [9, 1.2]             # N m: joint 1 strong, joint 2 weak
rate: 500
duration: 6
initial_offset: 0.1                 # rad
