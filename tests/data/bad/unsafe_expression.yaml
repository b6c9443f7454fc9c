# an expression that eval() would execute (creating the file `pwned` in the working directory)
name: one_link
planar: true
coordinates:
  - {name: q, type: revolute}
bodies:
  - name: link
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: "__import__('os').system('touch pwned')"}
    mass: 1.0
    inertia: 0.02
