# §3.4.7A, Fig. 3-19: unmodeled Coulomb friction 0.3 N m, sinusoid
name: s3_4_7_coulomb_sin
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains: {Kd: 3, Lambda: 10, Gamma: 0.03}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
plant:
  coulomb: [0.3, 0.3]
