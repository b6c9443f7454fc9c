# Thesis §8.4.3 in space: the spatial elbow arm presses its wrist point down on a tilted table
# (a plane whose normal, into free space, leans 37° from the vertical towards -y) under gravity.
# The contact has three coordinates: s1, s2 along the table's in-plane axes and y along the
# normal; the grip holds position only (the arm's three joints follow from (s1, s2) on the table).
name: elbow_plane
title: Spatial elbow arm pressing on a tilted table (Li 1990, §8.4.3, a plane in space)
planar: false
gravity: [0, 0, -9.81]
robots:
  - name: arm
    description: ../spatial_elbow.yaml
    base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}
    q_seed: [0.0, 0.6, -1.8]
constraints:
  - type: contour
    name: table
    grip: {robot: arm, body: forearm, point: [0, 0, 0]}
    plane:
      point: [0.45, 0.0, 0.05]
      normal: [0, -0.6, 0.8]
      axes: [[1, 0, 0], [0, 0.8, 0.6]]
coordinates:
  - {name: s1, of: table, range: [-0.12, 0.12]}
  - {name: s2, of: table, range: [-0.12, 0.12]}
