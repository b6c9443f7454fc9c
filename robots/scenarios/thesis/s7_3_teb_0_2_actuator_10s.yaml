# (ours) §7.3.3, Fig. 7-7 run for 10 s instead of 3 s: TEB, P = 0.2 I, 30 rad/s actuators
name: s7_3_teb_0_2_actuator_10s
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains: {Kd: 3, Lambda: 10, Gamma: 0.2}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 10.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
plant: {actuator_bandwidth: 30}
