# a YAML Python tag: an unsafe loader would run `touch pwned` in the working directory
name: !!python/object/apply:os.system ["touch pwned"]
planar: true
coordinates:
  - {name: q, type: revolute}
bodies:
  - name: link
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q}
    mass: 1.0
    inertia: 0.02
