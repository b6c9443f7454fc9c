# Thesis §8.4.2 (Fig. 8-3): two two-link arms (§2.2, with gravity) turn one crank in a vertical
# plane.  Both hands grip the handle; the mechanism still has 1 DOF (2 + 2 + 1 - 2 - 2).
name: two_arms_crank
title: Two two-link arms on one crank (Li 1990, §8.4.2)
gravity: [0, -9.81, 0]
parameters:
  I_c: {nominal: 0.2, lower: 0, upper: 5}
robots:
  - name: left
    description: ../two_link_gravity.yaml
    base: {xyz: [0, 0, 0]}
    q_seed: [0.2, 1.4]
    parameters: known               # both arms identified; only I_c is adapted
  - name: right
    description: ../two_link_gravity.yaml
    base: {xyz: [2.0, 0, 0]}
    q_seed: [2.9, -1.4]
    parameters: known
constraints:
  - type: crank
    name: crank
    pivot: [1.0, 1.0]
    radius: 0.3
    inertia: I_c
    first_moment: [0.05, 0]          # m x_c of the crank (a known gravity load), kg m
    grips:
      - {robot: left, body: link2, point: [1.0, 0]}
      - {robot: right, body: link2, point: [1.0, 0]}
coordinates:
  - {name: theta, of: crank, range: [-pi, pi]}
