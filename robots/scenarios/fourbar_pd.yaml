# Thesis §3.4.4: the PD controller with the same PD part as the adaptive one: K_d = 3, K_p = k_d lambda = 30.
name: fourbar_pd
robot: ../fourbar_arm.yaml
law: pd
gains: {Kd: 3, Kp: 30}
trajectory: {type: sinusoid, offset: [pi/4, pi/6], amplitude: [2, 1], omega: [3, 5]}
rates: {controller_hz: 200, plant_substeps: 10}
duration: 3.0
