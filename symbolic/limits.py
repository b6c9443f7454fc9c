"""Physical range limits for the numbers in a robot description (SI units).

Far outside these ranges no real robot exists, and the numerical parts of the pipeline (the
rank decisions of the base-parameter search, the positive-definiteness checks, double
precision in the generated C) lose every significant digit or overflow.  A value outside its
range is rejected by validation with ``path: reason``.  The ranges are deliberately wide (a
watch mechanism to a harbour crane):

=========================  ==================================================
quantity                   accepted
=========================  ==================================================
any evaluated number       0 or 1e-30 <= \\|value\\| (below any physical resolution)
any constant / parameter   \\|value\\| <= 1e9 (nominal and bounds)
length (origins, com,      \\|value\\| <= 1e4 m
DH a and d, loop points)
mass                       1e-9 kg <= mass <= 1e6 kg
inertia (each element)     \\|value\\| <= 1e9 kg·m²
friction coefficient       <= 1e9 (N·m·s/rad, N·s/m, N·m, N)
joint limits               \\|value\\| <= 1e6 (rad or m)
torque limit               <= 1e9 (N·m or N)
gravity (each component)   \\|value\\| <= 1e3 m/s²
=========================  ==================================================
"""
from __future__ import annotations

MAX_MAGNITUDE = 1e9
MIN_MAGNITUDE = 1e-30
MAX_LENGTH = 1e4
MIN_MASS = 1e-9
MAX_MASS = 1e6
MAX_INERTIA = 1e9
MAX_FRICTION = 1e9
MAX_JOINT_LIMIT = 1e6
MAX_TORQUE_LIMIT = 1e9
MAX_GRAVITY = 1e3
