# Thesis §8.4.3 (Fig. 8-1b): the two-link arm slides its tip along the straight wall x = 1.2 m
# (s_d = 0.2 sin t) and presses on it with ε = m_y ε0.  Adaptive law along the wall (eq. 8-8–8-10
# on the one coordinate s), the force row from the controller's estimated model (eq. 8-25) and the
# §8.3.2 force sensor, which removes the part of r_n the estimated model does not explain.
# The plant's link 2 carries an unknown payload.  The wall has the document's Coulomb friction
# μ = 0.1, set to 0 here: MuJoCo's sliding frictional contact chatters on this arm (an open
# finding, docs/contour-control.md); `friction: 0.1` reproduces it.
name: two_link_line_force
mechanism: ../../mechanisms/two_link_line.yaml
law: adaptive
gains: {Lambda: 10, Kd: 2, Gamma: 20}
contour: {epsilon0: 10, k0: 20, sensor: {period: 10, alpha: 0.5}}
trajectory: {type: sinusoid, center: 0, amplitude: 0.2, omega: 1}
plant: {parameters: {m_link2: 2.0, mx_link2: 1.5, Izz_link2: 1.2}}
friction: 0             # the document has 0.1; see the comment above
initial_gap: 0.0
rate: 500
duration: 2
