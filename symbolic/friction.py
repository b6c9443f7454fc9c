"""Joint friction as an extra term of the dynamics (thesis §2.1).

τ_f,i = f_v,i q̇_i + f_c,i sgn(q̇_i) per generalized coordinate — linear in the
coefficients, so each (known or unknown) coefficient is one more parameter of
the linear parametrization.  The regressors evaluate friction at the measured
velocity q̇ (not q̇_r), which keeps τ = Y a exact and Ṽ = −sᵀK_d s (eq. 3-13).
"""
from __future__ import annotations

import casadi as ca


def friction_torque(qd: ca.SX, fv: ca.SX, fc: ca.SX) -> ca.SX:
    """f_v ⊙ q̇ + f_c ⊙ sgn(q̇)."""
    return fv * qd + fc * ca.sign(qd)
