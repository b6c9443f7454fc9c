# Thesis §8.4.2 with the right arm's torque limits cut tenfold: eq. 8-12 predicts that its share
# of the motion input drops by a factor about 100 (the weights enter squared) and the left arm
# takes the load.  Same run as two_arms_crank_adaptive otherwise.
name: two_arms_crank_weak_right
mechanism: ../../mechanisms/two_arms_crank.yaml
law: adaptive
gains: {Lambda: 10, Kd: 5, Gamma: 5}
trajectory: {type: sinusoid, center: 0.5, amplitude: 1, omega: 2}
plant: {inertia: 0.4}
torque_limits: [50, 50, 5, 5]
rate: 500
duration: 6.2832
initial_offset: 0.1
