# a YAML Python name tag
name: one_link
planar: true
coordinates:
  - {name: q, type: revolute}
bodies:
  - name: link
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q}
    mass: !!python/name:os.system
    inertia: 0.02
