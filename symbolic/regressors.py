"""Regressors of the adaptive laws, as CasADi expressions in the standard parameters.

Because H, C, g and the friction term are linear in the standard parameters π
(:mod:`roboadapt.symbolic.lagrangian`, :mod:`roboadapt.symbolic.friction`), each regressor is the
exact Jacobian of the corresponding torque expression with respect to π; the
columns are later restricted to the unknown base parameters a
(:mod:`roboadapt.symbolic.base_parameters`).

Derivation of the acceleration-free pieces of the filtered regressor (eq. 6-4 to
6-6, 7-2).  With τ = H q̈ + C q̇ + g + F(q̇) = Y₁(q, q̇, q̈) a (eq. 6-4), the
skew-symmetry of Ḣ − 2C gives Ḣ = C + Cᵀ, hence

    H q̈ + C q̇ = d/dt(H q̇) − Ḣ q̇ + C q̇ = d/dt(H q̇) − Cᵀ q̇.

Define Y_p and Y_b by H q̇ = Y_p(q, q̇) a and −Cᵀq̇ + g + F = Y_b(q, q̇) a.  Then
Y₁ = Ẏ_p + Y_b, and for the first-order filter F = λ_f/(p + λ_f),

    W = F[Y₁] = λ_f p/(p+λ_f)[Y_p] + F[Y_b] = λ_f (Y_p − F[Y_p]) + F[Y_b]

(up to exponentially decaying initial-condition terms, note 8 of docs/thesis-notes.md), computed from
q and q̇ alone; the filtered torque y = F[τ] satisfies y = W a (eq. 7-2).
"""
from __future__ import annotations

import casadi as ca


def slotine_li_torque(H, C, g, F, qdr, qddr):
    """H q̈_r + C q̇_r + g + F: the left side of eq. 3-4 (with friction, §2.1)."""
    return ca.mtimes(H, qddr) + ca.mtimes(C, qdr) + g + F


def regressor(expr: ca.SX, pi: ca.SX) -> ca.SX:
    """Y with expr = Y π (exact: expr is linear in π)."""
    return ca.jacobian(expr, pi)


def momentum_torque(H, qd):
    """H q̇ = Y_p a (eq. 6-5)."""
    return ca.mtimes(H, qd)


def transposed_coriolis_torque(C, g, F, qd):
    """−Cᵀ q̇ + g + F = Y_b a (eq. 6-5/6-6)."""
    return -ca.mtimes(C.T, qd) + g + F
