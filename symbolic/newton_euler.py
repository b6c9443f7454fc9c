"""H(q)q̈_r + C(q, q̇)q̇_r + g(q) in one recursive Newton–Euler pass (thesis §3.5, "Recursive computation").

The Lagrangian construction (:mod:`roboadapt.symbolic.lagrangian`, :mod:`roboadapt.symbolic.christoffel`)
is the *definition* of H, the Christoffel C of eq. 2-4 and g; it forms H and
∂H/∂q, whose size grows like n³.  This module computes the Slotine–Li torque
without ever forming them, at the cost of one Newton–Euler pass (after
Niemeyer & Slotine 1988): with body-frame spatial velocities v_i = J_i q̇,
v_r,i = J_i q̇_r, reference accelerations a_r,i = J_i q̈_r + J̇_i q̇_r (gravity
entering as the base acceleration −g) and spatial inertias I_i,

    f_i = I_i a_r,i + B_i(v_i) v_r,i,
    B(v) u = ½ [ v ×* (I u) − I (v × u) + u ×* (I v) ],
    τ = Σ_i J_iᵀ f_i       (accumulated from the leaves to the base),

where × / ×* are the spatial motion / force cross products.  B(v) is the
body-level factorization that sums, through the J_i, to exactly the
Christoffel-symbol C of eq. 2-4 (Σ_i J_iᵀ(I_i J̇_i + B_i(v_i) J_i) = C): with
u = v, B(v)v = v ×* I v recovers the ordinary Newton–Euler bias force, and
``roboadapt check`` / the tests prove τ equal to the Lagrangian
H q̈_r + C q̇_r + g exactly on the small robots (normal forms) and to 1e-12 at
random states on the large ones.

The pass is linear in the standard parameters π, so Yᵀs = ∇_π(sᵀτ) is one
reverse-mode derivative of it (cost ≈ one more pass) and the dense n×m
regressor is never needed by the control law.

Joint motions must be affine in the coordinates, θ = Σ n_k q_k + θ₀ (so
θ̇ = Σ n_k q̇_k exactly); other kinematic relations use the Lagrangian path only.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from . import expressions as ex
from .description import Robot
from .kinematics import SYMPY_FUNCS, ConstantTable, _Builder, rotation, unit_axis


class NotAffine(ValueError):
    """A joint relation that is not affine in the coordinates."""


def _cross(a, b):
    return ca.vertcat(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def crm(v, m):
    """Spatial motion cross product v × m, vectors (ω, v) at the frame origin."""
    return ca.vertcat(_cross(v[:3], m[:3]), _cross(v[:3], m[3:]) + _cross(v[3:], m[:3]))


def crf(v, f):
    """Spatial force cross product v ×* f, f = (moment, force)."""
    return ca.vertcat(_cross(v[:3], f[:3]) + _cross(v[3:], f[3:]), _cross(v[:3], f[3:]))


def inertia_times(par: dict, m):
    """Spatial inertia (standard parameters m, m·c, I_o about the origin) times a motion vector."""
    z = ca.SX(0)
    g = lambda k: par.get(k, z)  # noqa: E731
    mc = ca.vertcat(g("mx"), g("my"), g("mz"))
    Io = ca.vertcat(ca.horzcat(g("Ixx"), g("Ixy"), g("Ixz")), ca.horzcat(g("Ixy"), g("Iyy"), g("Iyz")),
                    ca.horzcat(g("Ixz"), g("Iyz"), g("Izz")))
    w, v = m[:3], m[3:]
    return ca.vertcat(ca.mtimes(Io, w) + _cross(mc, v), g("m") * v - _cross(mc, w))


class _Step:
    """One elementary transform: R (new axes in old), p (new origin in old), optional motion."""

    def __init__(self, R, p, S=None, grad=None):
        self.R, self.p, self.S, self.grad = R, p, S, grad  # grad: dθ/dq (n-vector of floats)

    def motion(self, m):   # old-frame motion vector -> new frame
        w, v = m[:3], m[3:]
        return ca.vertcat(ca.mtimes(self.R.T, w), ca.mtimes(self.R.T, v - _cross(self.p, w)))

    def force_back(self, f):   # new-frame force -> old frame
        n, fl = ca.mtimes(self.R, f[:3]), ca.mtimes(self.R, f[3:])
        return ca.vertcat(n + _cross(self.p, fl), fl)


def _affine_gradient(b: _Builder, node) -> np.ndarray:
    theta = sp.expand(ex.evaluate(node, b.sym_env, SYMPY_FUNCS, sp.Rational))
    grad = [theta.diff(s) for s in b.qsym]
    if not all(g.is_number for g in grad):
        raise NotAffine(f"joint relation {ex.to_text(node)} is not affine in the coordinates")
    return np.array([float(g) for g in grad])


def body_steps(robot: Robot, q: ca.SX, table: ConstantTable) -> dict:
    """Per body, the list of elementary steps from its parent's frame to its own."""
    b = _Builder(robot, q, table)
    I3, z3 = ca.SX.eye(3), ca.SX.zeros(3, 1)
    steps = {}
    for body in robot.bodies:
        out = []
        for t in body.transforms:
            if t.kind == "xyz":
                out.append(_Step(I3, ca.vertcat(*[b.const(v) for v in t.values])))
            elif t.kind == "rpy":
                (cr, sr), (cp, spp), (cy, sy) = (b.cos_sin(v) for v in t.values)
                R = ca.mtimes(ca.mtimes(rotation((0, 0, 1), cy, sy), rotation((0, 1, 0), cp, spp)),
                              rotation((1, 0, 0), cr, sr))
                out.append(_Step(R, z3))
            elif t.kind == "rot":
                axis, node = t.values
                grad = _affine_gradient(b, node)
                c, s = b.cos_sin(node)
                S = ca.vertcat(unit_axis(axis, table), ca.SX.zeros(3))
                out.append(_Step(rotation(axis, c, s, table), z3, S, grad))
            elif t.kind == "trans":
                axis, node = t.values
                grad = _affine_gradient(b, node)
                a = ca.DM(np.array(axis, dtype=float))
                S = ca.vertcat(ca.DM.zeros(3), a)
                out.append(_Step(I3, a * b.value(node), S, grad))
        steps[body.name] = out
    return steps


KINDS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")


def transformed_parameters(par: dict, R, p) -> dict:
    """Standard parameters of a body expressed in another frame (child origin at p, axes R there):
    m' = m, (mc)' = R(mc) + m p, I_o' = R I_o Rᵀ + m(pᵀp E − ppᵀ) + 2(pᵀh)E − p hᵀ − h pᵀ, h = R(mc)."""
    z = ca.SX(0)
    g = lambda k: par.get(k, z)  # noqa: E731
    m = g("m")
    h = ca.mtimes(R, ca.vertcat(g("mx"), g("my"), g("mz")))
    Io = ca.vertcat(ca.horzcat(g("Ixx"), g("Ixy"), g("Ixz")), ca.horzcat(g("Ixy"), g("Iyy"), g("Iyz")),
                    ca.horzcat(g("Ixz"), g("Iyz"), g("Izz")))
    E = ca.SX.eye(3)
    I2 = (ca.mtimes(ca.mtimes(R, Io), R.T) + m * (ca.dot(p, p) * E - ca.mtimes(p, p.T))
          + 2 * ca.dot(p, h) * E - ca.mtimes(p, h.T) - ca.mtimes(h, p.T))
    mc = h + m * p
    return {"m": m, "mx": mc[0], "my": mc[1], "mz": mc[2], "Ixx": I2[0, 0], "Ixy": I2[0, 1], "Ixz": I2[0, 2],
            "Iyy": I2[1, 1], "Iyz": I2[1, 2], "Izz": I2[2, 2]}


def merged_parameters(robot: Robot, steps: dict, pi_by_body: dict) -> dict:
    """Move the inertia of every body rigidly fixed to a moving parent onto that parent.

    A body without motion steps (a payload, a fixed link) moves with its parent, so its
    spatial inertia can be added to the parent's, expressed in the parent frame — exactly,
    since the body-level factorization B is linear in the inertia and frame-covariant.  This
    removes a body from the recursion (its frames stay, for children that move)."""
    eff = {name: dict(par) for name, par in pi_by_body.items()}
    for body in reversed(robot.bodies):
        st = steps[body.name]
        if body.parent == "base" or any(x.S is not None for x in st):
            continue
        R, p = ca.SX.eye(3), ca.SX.zeros(3, 1)
        for x in st:                       # compose the fixed steps: frame = parent · (R, p)
            p = p + ca.mtimes(R, x.p)
            R = ca.mtimes(R, x.R)
        moved = transformed_parameters(eff[body.name], R, p)
        parent = eff[body.parent]
        for k in KINDS:
            parent[k] = parent.get(k, ca.SX(0)) + moved[k]
        eff[body.name] = {}
    return eff


def slotine_li_torque(robot: Robot, steps: dict, qd, qdr, qddr, pi_by_body: dict, gravity: ca.SX) -> ca.SX:
    """H q̈_r + C q̇_r + g (Christoffel C of eq. 2-4) by one recursive pass; see the module docstring."""
    n = robot.n
    pi_by_body = merged_parameters(robot, steps, pi_by_body)
    zero6 = ca.SX.zeros(6, 1)
    V, VR, AR = {"base": zero6}, {"base": zero6}, {"base": ca.vertcat(ca.SX.zeros(3, 1), -gravity)}
    frames = {}   # body -> list of (step, v, vr, ar) after the step
    for body in robot.bodies:
        v, vr, ar = V[body.parent], VR[body.parent], AR[body.parent]
        seq = []
        for st in steps[body.name]:
            v, vr, ar = st.motion(v), st.motion(vr), st.motion(ar)
            if st.S is not None:
                g = ca.DM(st.grad)
                th_d, th_dr, th_ddr = ca.dot(g, qd), ca.dot(g, qdr), ca.dot(g, qddr)
                v = v + st.S * th_d
                ar = ar + st.S * th_ddr + crm(v, st.S * th_dr)
                vr = vr + st.S * th_dr
            seq.append(st)
        V[body.name], VR[body.name], AR[body.name] = v, vr, ar
        frames[body.name] = seq
    F = {}
    for body in robot.bodies:
        par = pi_by_body[body.name]
        if not par:        # merged into its parent
            F[body.name] = zero6
            continue
        v, u = V[body.name], VR[body.name]
        Bu = 0.5 * (crf(v, inertia_times(par, u)) - inertia_times(par, crm(v, u)) + crf(u, inertia_times(par, v)))
        F[body.name] = inertia_times(par, AR[body.name]) + Bu
    tau = ca.SX.zeros(n, 1)
    for body in reversed(robot.bodies):
        f = F[body.name]
        for st in reversed(frames[body.name]):
            if st.S is not None:
                tau = tau + ca.DM(st.grad) * ca.dot(st.S, f)
            f = st.force_back(f)
        if body.parent != "base":
            F[body.parent] = F[body.parent] + f
    return tau
