# Thesis §8.4.3 (Fig. 8-1b): the two-link arm keeps its tip on a straight wall x = 1.2 m.
# The line is written by a point and a direction, so its coordinate s is the arc length x of
# §8.4.3; free space is on the robot's side of the wall (to the left of +y, i.e. towards -x).
name: two_link_line
title: Two-link arm following a straight wall (Li 1990, §8.4.3)
gravity: [0, -9.81, 0]
robots:
  - name: arm
    description: ../two_link_gravity.yaml
    q_seed: [-0.6, 1.0]
constraints:
  - type: contour
    name: wall
    grip: {robot: arm, body: link2, point: [1.0, 0]}
    line: {point: [1.2, 0], direction: [0, 1]}
    free_side: left
    friction: 0.1
coordinates:
  - {name: s, of: wall, range: [-0.5, 0.5]}
