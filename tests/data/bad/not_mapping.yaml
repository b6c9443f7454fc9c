# the top level is a list, not a mapping
- name: one_link
- planar: true
