# Thesis §8.4.3: the two-link arm keeps its tip on a circular contour of radius 0.3 m (the
# inside of a ring, free space towards its centre).  The coordinate phi is the polar angle
# around the centre: the arc length is x = 0.3 phi.
name: two_link_circle
title: Two-link arm following a circle (Li 1990, §8.4.3)
gravity: [0, -9.81, 0]
constants: {R: 0.3}
robots:
  - name: arm
    description: ../two_link_gravity.yaml
    q_seed: [0.2, 1.3]
constraints:
  - type: contour
    name: ring
    grip: {robot: arm, body: link2, point: [1.0, 0]}
    curve: {x: 1.0 + R*cos(phi), y: 0.5 + R*sin(phi)}
    free_side: left
coordinates:
  - {name: phi, of: ring, range: [-pi, pi]}
