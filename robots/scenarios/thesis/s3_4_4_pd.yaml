# §3.4.4, Fig. 3-7: PD with the adaptive controller's PD part (K_d = 3, K_p = k_d lambda = 30; note 3 of docs/thesis-notes.md)
name: s3_4_4_pd
robot: ../../fourbar_arm.yaml
law: pd
adaptation: none
gains: {Kd: 3, Kp: 30}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
