"""The Christoffel-form Coriolis/centripetal matrix C(q, q̇) of thesis eq. 2-4."""
from __future__ import annotations

import casadi as ca


def inertia_derivatives(H: ca.SX, q: ca.SX) -> list[ca.SX]:
    """∂H/∂q_k for k = 1..n, each n×n."""
    n = H.shape[0]
    J = ca.jacobian(ca.reshape(H, n * n, 1), q)
    return [ca.reshape(J[:, k], n, n) for k in range(n)]


def coriolis_matrix(H: ca.SX, q: ca.SX, qd: ca.SX) -> ca.SX:
    """Eq. 2-4: C_ij = ½ Σ_k (∂H_ij/∂q_k + ∂H_ik/∂q_j − ∂H_jk/∂q_i) q̇_k.

    With this choice Ḣ − 2C is skew-symmetric (eq. 2-8), which
    ``roboadapt check`` proves exactly.
    """
    return coriolis_from_derivatives(inertia_derivatives(H, q), qd)


def coriolis_from_derivatives(dH: list, qd: ca.SX) -> ca.SX:
    """Eq. 2-4 from the arrays dH[k] = ∂H/∂q_k (the one place the formula is written)."""
    n = dH[0].shape[0]
    C = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(n):
            acc = ca.SX(0)
            for k in range(n):
                gamma = dH[k][i, j] + dH[j][i, k] - dH[i][j, k]
                acc += gamma * qd[k]
            C[i, j] = 0.5 * acc
    return C


def inertia_rate(H: ca.SX, q: ca.SX, qd: ca.SX) -> ca.SX:
    """Ḣ = Σ_k ∂H/∂q_k q̇_k."""
    n = H.shape[0]
    return ca.reshape(ca.jtimes(ca.reshape(H, n * n, 1), q, qd), n, n)
