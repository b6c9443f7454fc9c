"""Forward dynamics of a serial or tree arm by the articulated-body algorithm, O(n).

Featherstone's articulated-body algorithm (R. Featherstone, *Rigid Body Dynamics
Algorithms*, Springer 2008, §7.3 and Table 7.1; the method is not in the thesis, which
has no forward dynamics of its own) as one CasADi SX expression, built from the same
kinematic steps as the recursive Newton–Euler pass (:func:`roboadapt.symbolic.newton_euler.body_steps`)
and the same standard parameters π (:func:`roboadapt.symbolic.newton_euler.merged_parameters`:
bodies rigidly fixed to a moving parent are merged into it).  It gives

    q̈ = H(q, π)⁻¹ (τ − C(q, q̇, π) q̇ − g(q, π) − F(q̇, π))

without forming H, in three passes over the moving bodies, all quantities in each body's
*joint frame* (the frame right after its motion step, where the motion subspace S is
constant: (axis, 0) for a revolute joint, (0, axis) for a prismatic one):

1. outward: v_i = X_i v_λ + S_i q̇_i, c_i = v_i × S_i q̇_i, I^A_i = I_i, p^A_i = v_i ×* I_i v_i;
2. inward: U_i = I^A_i S_i, D_i = S_iᵀ U_i, u_i = τ_i − S_iᵀ p^A_i, and the parent λ receives
   X_iᵀ (I^A_i − U_i U_iᵀ / D_i) X_i and X_iᵀ (p^A_i + I^a_i c_i + U_i u_i / D_i);
3. outward: a'_i = X_i a_λ + c_i, q̈_i = (u_i − U_iᵀ a'_i) / D_i, a_i = a'_i + S_i q̈_i,

with a_base = (0, −g) (gravity as a base acceleration) and X_i the Plücker transform from
the parent's joint frame to body i's (the fixed steps of the parent after its joint, the
fixed steps of i before its joint, then the joint's own motion).  The D_i are the pivots of
the leaf-to-root elimination of H, which is what the algorithm performs: H is positive
definite iff every D_i > 0 (the plant's test, as with the Cholesky pivots).

Applicable when every joint motion is one coordinate with unit coefficient (θ = q_j + θ₀),
each coordinate moving exactly one joint (:func:`applicable`); coupled relations such as the
four-bar's absolute angles (θ₂ = q₂ − q₁) are not.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .description import Robot
from .kinematics import ConstantTable
from .newton_euler import NotAffine, body_steps, crf, crm, merged_parameters, transformed_parameters


def _plucker(step) -> ca.SX:
    """6×6 matrix of ``step.motion`` (old-frame motion vector (ω, v) → new frame)."""
    E = step.R.T
    px = ca.vertcat(ca.horzcat(0, -step.p[2], step.p[1]), ca.horzcat(step.p[2], 0, -step.p[0]),
                    ca.horzcat(-step.p[1], step.p[0], 0))
    return ca.vertcat(ca.horzcat(E, ca.SX.zeros(3, 3)), ca.horzcat(-ca.mtimes(E, px), E))


def _spatial_inertia(par: dict) -> ca.SX:
    """6×6 spatial inertia about the frame origin from the standard parameters (m, m·c, I_o):
    [[I_o, (mc)×], [(mc)×ᵀ, m·1]] (the matrix of newton_euler.inertia_times)."""
    z = ca.SX(0)
    g = lambda k: par.get(k, z)  # noqa: E731
    hx = ca.vertcat(ca.horzcat(0, -g("mz"), g("my")), ca.horzcat(g("mz"), 0, -g("mx")),
                    ca.horzcat(-g("my"), g("mx"), 0))
    Io = ca.vertcat(ca.horzcat(g("Ixx"), g("Ixy"), g("Ixz")), ca.horzcat(g("Ixy"), g("Iyy"), g("Iyz")),
                    ca.horzcat(g("Ixz"), g("Iyz"), g("Izz")))
    return ca.vertcat(ca.horzcat(Io, hx), ca.horzcat(hx.T, g("m") * ca.SX.eye(3)))


def _symmetric(M: ca.SX) -> ca.SX:
    """The symmetric matrix with M's upper triangle (the lower one is then never computed)."""
    k = M.shape[0]
    return ca.vertcat(*[ca.horzcat(*[M[min(i, j), max(i, j)] for j in range(k)]) for i in range(k)])


def _structure(robot: Robot, steps: dict) -> dict[str, tuple[int, int]] | None:
    """Per moving body, (index of its motion step, its coordinate); None if the algorithm does
    not apply (a body with several motion steps, a relation that is not θ = q_j + θ₀, a
    coordinate moving several joints or none)."""
    out, used = {}, []
    for body in robot.bodies:
        motion = [k for k, st in enumerate(steps[body.name])       # a step whose θ is constant is fixed
                  if st.S is not None and np.any(np.asarray(st.grad, dtype=float) != 0.0)]
        if not motion:
            continue
        if len(motion) > 1:
            return None
        grad = np.asarray(steps[body.name][motion[0]].grad, dtype=float)
        nz = np.flatnonzero(grad)
        if len(nz) != 1 or grad[nz[0]] != 1.0:
            return None
        out[body.name] = (motion[0], int(nz[0]))
        used.append(int(nz[0]))
    if sorted(used) != list(range(robot.n)):
        return None
    return out


def applicable(robot: Robot) -> bool:
    """Whether :func:`forward_dynamics` can be built for ``robot`` (see the module docstring)."""
    table = ConstantTable()
    try:
        steps = body_steps(robot, ca.SX.sym("q", robot.n), table)
    except NotAffine:
        return False
    return _structure(robot, steps) is not None


def forward_dynamics(robot: Robot, pi_by_body: dict, q: ca.SX, qd: ca.SX, tau: ca.SX,
                     table: ConstantTable) -> tuple[ca.SX, ca.SX]:
    """(q̈, D): the articulated-body algorithm (Featherstone 2008, Table 7.1) for the torques
    ``tau`` (friction already subtracted), with the parameters ``pi_by_body`` (body name →
    {kind: SX}, as :func:`roboadapt.symbolic.model._pi_by_body` gives them) and the constants
    of ``table`` (kept symbolic, as everywhere in the model).  D (n, coordinate order) are the
    articulated inertias S_iᵀ I^A_i S_i: H is positive definite iff all are > 0.  Raises
    ValueError if the algorithm does not apply (:func:`applicable`)."""
    n = robot.n
    steps = body_steps(robot, q, table)
    structure = _structure(robot, steps)
    if structure is None:
        raise ValueError(f"{robot.name}: the articulated-body algorithm needs one joint per coordinate, "
                         "θ = q_j + θ₀")
    merged = merged_parameters(robot, steps, pi_by_body)
    gravity = ca.vertcat(*[table.get(float(x)) for x in robot.gravity])
    # per body: anchor = the moving body whose joint frame its frame is rigidly fixed to (or
    # "base"), tail = the Plücker transforms of the steps from the anchor's joint frame to the
    # body's frame.  Transforms are applied step by step (each is sparse: a translation, a
    # constant rotation, one joint rotation), never multiplied into one dense 6×6.
    anchor, tail = {}, {}
    X, S, coord, par, lam = {}, {}, {}, {}, {}
    order = []
    for body in robot.bodies:
        base_side = body.parent == "base"
        chain = [] if base_side else list(tail[body.parent])
        st = steps[body.name]
        if body.name not in structure:
            anchor[body.name] = "base" if base_side else anchor[body.parent]
            tail[body.name] = chain + [_plucker(s) for s in st]
            continue
        k, j = structure[body.name]
        X[body.name] = chain + [_plucker(s) for s in st[:k + 1]]
        S[body.name], coord[body.name] = st[k].S, j
        lam[body.name] = "base" if base_side else anchor[body.parent]
        # the body's parameters (with those merged into it) moved from its frame to its joint
        # frame, through the fixed steps after the joint
        R, p = ca.SX.eye(3), ca.SX.zeros(3, 1)
        for s in st[k + 1:]:
            p = p + ca.mtimes(R, s.p)
            R = ca.mtimes(R, s.R)
        par[body.name] = transformed_parameters(merged[body.name], R, p) if merged[body.name] else {}
        anchor[body.name], tail[body.name] = body.name, [_plucker(s) for s in st[k + 1:]]
        order.append(body.name)

    def motion(Xs, m):            # parent-frame motion vector -> child frame
        for M in Xs:
            m = ca.mtimes(M, m)
        return m

    def force_back(Xs, f):        # child-frame force -> parent frame
        for M in reversed(Xs):
            f = ca.mtimes(M.T, f)
        return f

    def inertia_back(Xs, I):      # child-frame (symmetric) inertia -> parent frame: Xᵀ I X
        for M in reversed(Xs):
            I = _symmetric(ca.mtimes(M.T, ca.mtimes(I, M)))
        return I

    # pass 1: velocities, velocity-product accelerations, rigid-body inertias and bias forces
    v, c, IA, pA = {"base": ca.SX.zeros(6, 1)}, {}, {}, {}
    for b in order:
        vJ = S[b] * qd[coord[b]]
        v[b] = motion(X[b], v[lam[b]]) + vJ
        c[b] = crm(v[b], vJ)
        Ib = _spatial_inertia(par[b]) if par[b] else ca.SX.zeros(6, 6)
        IA[b] = Ib
        pA[b] = crf(v[b], ca.mtimes(Ib, v[b]))
    # pass 2: articulated-body inertias and bias forces, from the leaves
    U, D, u = {}, {}, {}
    for b in reversed(order):
        U[b] = ca.mtimes(IA[b], S[b])
        D[b] = ca.dot(S[b], U[b])
        u[b] = tau[coord[b]] - ca.dot(S[b], pA[b])
        if lam[b] != "base":
            w = U[b] / D[b]
            Ia = _symmetric(IA[b] - ca.mtimes(w, U[b].T))
            pa = pA[b] + ca.mtimes(Ia, c[b]) + w * u[b]
            IA[lam[b]] = IA[lam[b]] + inertia_back(X[b], Ia)
            pA[lam[b]] = pA[lam[b]] + force_back(X[b], pa)
    # pass 3: accelerations, from the base (gravity as the base's acceleration)
    a = {"base": ca.vertcat(ca.SX.zeros(3, 1), -gravity)}
    qdd, piv = [None] * n, [None] * n
    for b in order:
        ap = motion(X[b], a[lam[b]]) + c[b]
        qdd[coord[b]] = (u[b] - ca.dot(U[b], ap)) / D[b]
        piv[coord[b]] = D[b]
        a[b] = ap + S[b] * qdd[coord[b]]
    return ca.vertcat(*qdd), ca.vertcat(*piv)
