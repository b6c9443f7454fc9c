# (ours) §7.3.3 TEB, P = 0.3 I, 30 rad/s actuators, sampled at 1 kHz (zero-order hold): where the crash comes from
name: s7_3_teb_0_3_actuator_1khz
robot: ../../fourbar_arm.yaml
law: slotine-li
adaptation: gradient
gains: {Kd: 3, Lambda: 10, Gamma: 0.3}
trajectory:
  type: sinusoid
  offset: [pi/4, pi/6]
  amplitude: [2, 1]
  omega: [3, 5]
duration: 3.0
rates: {controller_hz: 1000, plant_substeps: 4}   # the thesis simulations are continuous-time
plant: {actuator_bandwidth: 30}
