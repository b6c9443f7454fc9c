# §7.3.2, Fig. 7-5: CG composite, P0 = 0.4 I
name: s7_3_cg_0_4
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: composite-cg
gains: {Kd: 3, Lambda: 10, lambda_f: 30, Gamma: 0.4}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
