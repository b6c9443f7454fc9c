# The one-DOF robot of thesis §2.4 (eq. 2-11, m q'' = tau): a single link turning about a
# vertical axis in the horizontal plane.  Its only dynamic parameter is the inertia about the
# joint, m = Izz_c + m_link * c^2, which the adaptive controller of §2.4.2 estimates.
name: one_link
title: One-link robot (Li 1990, §2.4, Fig. 2-5)
planar: true
coordinates:
  - {name: q, type: revolute, limits: [-pi, pi], torque_limit: 5}
bodies:
  - name: link
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q}
    mass: 1.0
    com: [0.25, 0]
    inertia: 0.0208333333333      # uniform 0.5 m rod about its centre, kg m^2
    unknown: true
