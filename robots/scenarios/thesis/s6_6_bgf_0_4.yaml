# §6.6, Fig. 6-3: BGF k0 = 0.4, lambda0 = 4 (note 10 of docs/thesis-notes.md: 'GBF' = BGF)
name: s6_6_bgf_0_4
robot: ../../fourbar_arm.yaml
law: pd
adaptation: estimator-bgf
gains: {Kd: 3, Kp: 30, lambda_f: 30, Gamma: 0.4, k0: 0.4, lambda0: 4}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
