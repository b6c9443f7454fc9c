"""Dynamics of an integrated mechanism in its generalized coordinates θ (thesis §8.1.2–8.1.3).

``build_integrated(mech)`` composes, for every robot i of a validated
:class:`~roboadapt.symbolic.mechanism.Mechanism`, the robot's own symbolic model
(:func:`roboadapt.symbolic.model.build_model`: Hᵢ, Cᵢ of eq. 2-4, gᵢ, friction Fᵢ, standard
parameters πᵢ) with the closure of its constraint and the environment's dynamics.

**Symbols.**  The joint positions qᵢ are kept as symbols *next to* θ; the closure equations
Φᵢ(qᵢ, θ) = pᵢ(qᵢ) − rₖ(θ) = 0 (the grip point on the crank handle / on the contour point r(σ))
are relations between them, never solved symbolically.  By the implicit-function theorem
(eq. 8-2)

    Zᵢ = ∂qᵢ/∂θ = −Φᵢ,q⁻¹ Φᵢ,θ = Z̃ᵢ / dᵢ,   Z̃ᵢ = −adj(Φᵢ,q) Φᵢ,θ,   dᵢ = det Φᵢ,q,

(adj: the 2 × 2 or 3 × 3 cofactors; a spatial robot on a plane has a 3 × 3 Φ_q), so Zᵢ is a
rational function of (qᵢ, θ) whose numerator Z̃ᵢ and denominator dᵢ are polynomials
in cos/sin of the joints and θ.  Time derivatives are taken *along the closure*:
ḟ = ∂f/∂qᵢ (Zᵢθ̇) + ∂f/∂θ θ̇ (the direction (Zᵢθ̇, θ̇) is tangent to every level set of Φᵢ).

**Dynamics** (eq. 8-3 to 8-5).  Projecting each robot's equation Hᵢq̈ᵢ + Cᵢq̇ᵢ + gᵢ + Fᵢ = τᵢ +
(constraint forces) onto the admissible motions q̇ᵢ = Zᵢθ̇, q̈ᵢ = Zᵢθ̈ + Żᵢθ̇ (the constraint
forces do no work along them, d'Alembert) gives M θ̈ + C_θ θ̇ + g_θ + F_θ = F with

    M    = Σ Zᵢᵀ Hᵢ Zᵢ + M_e                                   (eq. 8-3)
    C_θ  = Σ (Zᵢᵀ Hᵢ Żᵢ + Zᵢᵀ Cᵢ(qᵢ, Zᵢθ̇) Zᵢ) + C_e            (C_e = 0: the crank's M_e is constant)
    g_θ  = Σ Zᵢᵀ gᵢ + g_e,   F_θ = Σ Zᵢᵀ Fᵢ(Zᵢθ̇) + f_v θ̇ + f_c sgn θ̇
    F    = Σ Zᵢᵀ τᵢ                                            (eq. 8-4/8-5)

with the crank's M_e = I_c, g_e = ∂G_e/∂θ of its first moment in the gravity field.

*Why Ṁ − 2C_θ is skew.*  Ṁ = Σ (ŻᵢᵀHᵢZᵢ + ZᵢᵀḢᵢZᵢ + ZᵢᵀHᵢŻᵢ), hence

    Ṁ − 2C_θ = Σ [(ŻᵢᵀHᵢZᵢ − ZᵢᵀHᵢŻᵢ) + Zᵢᵀ(Ḣᵢ − 2Cᵢ)Zᵢ],

the first bracket is A − Aᵀ (A = ŻᵢᵀHᵢZᵢ, Hᵢ symmetric) and the second is skew because Ḣᵢ − 2Cᵢ
is (eq. 2-8).  For one coordinate θ, skew means C_θ = ½Ṁ, which is eq. 8-16.  C_θθ̇ is also
the Coriolis vector Ṁθ̇ − ∂T/∂θ of T = ½θ̇ᵀMθ̇ (the projection of each robot's b = Cq̇).
``roboadapt check`` proves both identities on the concrete mechanism (below).

*Linear parametrization.*  Zᵢ depends on kinematics only, so M θ̈_r + C_θ θ̇_r + g_θ + F_θ =
Σ Zᵢᵀ τᵢ^SL(qᵢ, Zᵢθ̇, Zᵢθ̇_r, Zᵢθ̈_r + Żᵢθ̇_r) + env is linear in the stacked standard parameters
π = (π₁, π₂, …, π_e) (robots' standard parameters, then the environment's: I_c, m·x_c, m·y_c,
f_v, f_c of each crank) — structurally: its CasADi graph has a zero Hessian in π and vanishes
at π = 0.  The base parameters a = K π_U of the unknown columns are those *of the constraint
manifold* (q = Q(θ)): some column dependencies of the projected regressor hold only along the
closure, so the exact elimination for free (q, θ) is adopted only when its rank equals the
numeric rank on the manifold (:func:`base_parameters_on_manifold`).

**What the exact checks assume** (``mechanism_checks``).  Each identity is multiplied by a
power of dᵢ (d⁴ for Ṁ − 2C_θ and the Coriolis vector, d for the closure derivative) and the
resulting *polynomial* in (cos, sin of qᵢ and of the angle coordinates, the plain coordinates,
θ̇, πᵢ, the exact kinematic constants) is reduced to its ring normal form
(:mod:`roboadapt.symbolic.trigpoly`); zero means the identity holds for every (qᵢ, θ, θ̇, πᵢ)
with dᵢ ≠ 0 — on the closure manifold and off it — with no sampling.  dᵢ ≠ 0 over the
declared θ range is what the validation scan establishes (sampled, dense).  The evaluated forms
(Z = Z̃/d, Ż by automatic differentiation) are compared with the proved scaled forms at random
states (sampled, to 1e-12 relative).

CasADi functions (``IntegratedModel.function(name)``; q = all robots' joints stacked, θ the
generalized coordinates in document order, π as above):

=============  ===================================  ===========================================
name           inputs                               outputs
=============  ===================================  ===========================================
``closure``    q, theta                             Φ (2 per robot; 3 in a spatial mechanism)
``closure_jac`` q, theta                            ∂Φ/∂q (n × n), ∂Φ/∂θ (n × n₁)
``Z``          q, theta                             Z = ∂q/∂θ (n × n₁)
``Zdot``       q, theta, thd                        Ż along the closure
``M``          q, theta, pi                         M(θ) (n₁ × n₁), eq. 8-3
``C``          q, theta, thd, pi                    C_θ
``g``          q, theta, pi                         g_θ (gravity)
``Ffr``        q, theta, thd, pi                    F_θ (friction)
``F``          q, theta, tau                        F = Zᵀτ, eq. 8-5
``Z_normal``   q, theta                             ∂q/∂y at fixed θ for contour robots (0 for others;
                                                    y along the unit normal into free space, §8.4.3)
``Y``          q, theta, thd, thdr, thddr           Y (n₁ × m), tau0: M θ̈_r + C_θ θ̇_r + g_θ + F_θ = Y a + tau0
``Y1``         q, theta, thd, thdd                  Y₁, tau0: F = Y₁ a + tau0 (eq. 8-6)
``Yp``         q, theta, thd                        Y_p, p0: M θ̇ = Y_p a + p0 (the momentum, for the
                                                    prediction error of composite adaptation)
``Yb``         q, theta, thd                        Y_b, b0: −C_θᵀθ̇ + g_θ + F_θ = Y_b a + b0, so that
                                                    F = d/dt(Mθ̇) − C_θᵀθ̇ + g_θ + F_θ (Ṁ = C_θ + C_θᵀ)
=============  ===================================  ===========================================
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np
import sympy as sp

from . import expressions as ex
from .description import float_value
from .kinematics import CASADI_FUNCS, SYMPY_FUNCS, ConstantTable, sympy_constants
from .mechanism import Mechanism, constraint_geometry, grip_functions, newton, plane_point
from .model import Model, build_model
from .trigpoly import NotExact, TrigRing, normal_forms


@dataclass
class EnvParameter:
    name: str
    nominal: float
    unknown: bool
    expr: str


@dataclass
class RobotTerm:
    """One robot's part of the integrated model (symbols are the robot model's own q, pi)."""
    name: str
    model: Model
    phi: ca.SX          # closure residual (2)
    Zn: ca.SX           # Z numerator (n_i × n1)
    d: ca.SX            # det Φ_q
    Z: ca.SX
    Zdot: ca.SX
    coordinate: int     # which θ its constraint drives
    Z_normal: ca.SX | None = None   # contour only: ∂q/∂y at fixed σ (y: distance along ν into free space)


@dataclass
class IntegratedModel:
    mech: Mechanism
    terms: list[RobotTerm]
    th_list: list[ca.SX]       # one symbol per coordinate
    theta: ca.SX
    thd: ca.SX
    thdd: ca.SX
    thdr: ca.SX
    thddr: ca.SX
    table: ConstantTable       # the mechanism's own constants (kappam)
    pi_env: ca.SX
    env_params: list[EnvParameter]
    M: ca.SX
    C: ca.SX
    g: ca.SX
    Ffr: ca.SX
    base: dict = field(default_factory=dict)
    env_lhs: ca.SX | None = None     # M_e θ̈_r + g_e + F_e
    _fcache: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ vectors
    @property
    def n1(self) -> int:
        return self.mech.n1

    @property
    def q(self) -> ca.SX:
        return ca.vertcat(*[t.model.q for t in self.terms])

    @property
    def pi(self) -> ca.SX:
        return ca.vertcat(*[t.model.pi for t in self.terms], self.pi_env)

    @property
    def param_names(self) -> list[str]:
        return [f"{t.name}_{p.name}" for t in self.terms for p in t.model.params] + [p.name for p in self.env_params]

    @property
    def pi_nominal(self) -> np.ndarray:
        return np.concatenate([t.model.pi_nominal for t in self.terms] + [np.array([p.nominal for p in self.env_params])])

    @property
    def unknown(self) -> list[int]:
        flags = [p.unknown and not pr.known for t, pr in zip(self.terms, self.mech.robots) for p in t.model.params]
        flags += [p.unknown for p in self.env_params]
        robots = [i for i, f in enumerate(flags) if f and i < len(flags) - len(self.env_params)]
        env = [i for i, f in enumerate(flags) if f and i >= len(flags) - len(self.env_params)]
        return env + robots     # the environment's first: its parameters are the ones §8.4 adapts

    @property
    def kappa(self) -> ca.SX:
        return ca.vertcat(*[t.model.kappa for t in self.terms], self.table.vector)

    @property
    def kappa_values(self) -> list[float]:
        return [v for t in self.terms for v in t.model.kappa_values] + self.table.values

    def numeric(self, expr):
        k = self.kappa
        return ca.substitute(expr, k, ca.DM(self.kappa_values)) if k.numel() else expr

    # ------------------------------------------------------------------ forms
    def slotine_li(self, thdr, thddr) -> ca.SX:
        """M θ̈_r + C_θ θ̇_r + g_θ + F_θ (the left side of the θ-space eq. 3-4), linear in π."""
        return ca.mtimes(self.M, thddr) + ca.mtimes(self.C, thdr) + self.g + self.Ffr

    def motion_input(self, tau: ca.SX) -> ca.SX:
        """F = Σ Zᵢᵀ τᵢ (eq. 8-5); tau stacked like q."""
        out, k = ca.SX.zeros(self.n1, 1), 0
        for t in self.terms:
            out += ca.mtimes(t.Z.T, tau[k:k + t.model.n])
            k += t.model.n
        return out

    def split(self, expr):
        """(Y_a, tau0) with expr = Y_a a + tau0 on the constraint manifold (a: base parameters)."""
        Ystd = ca.jacobian(expr, self.pi)
        U = self.unknown
        b = self.base
        known = [i for i in range(self.pi.numel()) if i not in set(U)]
        Ya = Ystd[:, [U[j] for j in b["pivots"]]] if b["pivots"] else ca.SX.zeros(self.n1, 0)
        tau0 = (ca.mtimes(Ystd[:, known], ca.DM(self.pi_nominal[known])) if known
                else ca.SX.zeros(self.n1, 1))
        return Ya, tau0

    def expressions(self) -> dict:
        q, th, pi = self.q, self.theta, self.pi
        tau = ca.SX.sym("tau", q.numel())
        Z = ca.vertcat(*[t.Z for t in self.terms])
        Zd = ca.vertcat(*[t.Zdot for t in self.terms])
        phi = ca.vertcat(*[t.phi for t in self.terms])
        Zy = ca.vertcat(*[t.Z_normal if t.Z_normal is not None else ca.SX.zeros(t.model.n, 1) for t in self.terms])
        return {
            "Z_normal": ([q, th], ["q", "theta"], [Zy], ["Z_normal"]),
            "closure": ([q, th], ["q", "theta"], [phi], ["phi"]),
            "closure_jac": ([q, th], ["q", "theta"], [ca.densify(ca.jacobian(phi, q)), ca.densify(ca.jacobian(phi, th))],
                            ["Phi_q", "Phi_theta"]),
            "Z": ([q, th], ["q", "theta"], [Z], ["Z"]),
            "Zdot": ([q, th, self.thd], ["q", "theta", "thd"], [Zd], ["Zdot"]),
            "M": ([q, th, pi], ["q", "theta", "pi"], [self.M], ["M"]),
            "C": ([q, th, self.thd, pi], ["q", "theta", "thd", "pi"], [self.C], ["C"]),
            "g": ([q, th, pi], ["q", "theta", "pi"], [self.g], ["g"]),
            "Ffr": ([q, th, self.thd, pi], ["q", "theta", "thd", "pi"], [self.Ffr], ["Ffr"]),
            "F": ([q, th, tau], ["q", "theta", "tau"], [self.motion_input(tau)], ["F"]),
            "Y": ([q, th, self.thd, self.thdr, self.thddr], ["q", "theta", "thd", "thdr", "thddr"],
                  list(self.split(self.slotine_li(self.thdr, self.thddr))), ["Y", "tau0"]),
            "Yp": ([q, th, self.thd], ["q", "theta", "thd"],
                   list(self.split(ca.mtimes(self.M, self.thd))), ["Yp", "p0"]),
            "Yb": ([q, th, self.thd], ["q", "theta", "thd"],
                   list(self.split(-ca.mtimes(self.C.T, self.thd) + self.g + self.Ffr)), ["Yb", "b0"]),
            "Y1": ([q, th, self.thd, self.thdd], ["q", "theta", "thd", "thdd"],
                   list(self.split(self.slotine_li(self.thd, self.thdd))), ["Y1", "tau0"]),
        }

    def function(self, name: str) -> ca.Function:
        """Numeric CasADi function (kinematic constants substituted); see the module table."""
        if name not in self._fcache:
            ins, in_names, outs, out_names = self.expressions()[name]
            self._fcache[name] = ca.Function(f"{self.mech.name}_{name}", ins, [self.numeric(o) for o in outs],
                                             in_names, out_names)
        return self._fcache[name]

    # ------------------------------------------------------------------ numeric closure
    def theta_of_q(self, q, theta_guess=None) -> np.ndarray:
        """θ from measured joints (the inverse of eq. 8-1, from the first robot on each constraint):
        a crank's angle is atan2 of its grip point about the pivot (unwrapped to the branch nearest
        ``theta_guess``); a contour's σ is the foot of the grip point on the curve, by Newton on
        (p − r(σ))·r'(σ) = 0 from ``theta_guess`` (default: the middle of the range)."""
        q = np.asarray(q, dtype=float)
        offs = np.cumsum([0] + [t.model.n for t in self.terms])
        out = np.zeros(self.n1)
        for j, co in enumerate(self.mech.coordinates):
            k = self.mech.constraints[co.constraint]
            g = k.grips[0] if k.kind == "crank" else k.grip
            i = g.robot
            key = ("grip", i, g.body, repr(g.point))
            if key not in self._fcache:     # the forward kinematics, built once (it is called every sample)
                self._fcache[key] = grip_functions(self.mech, g)
            p, _ = self._fcache[key](q[offs[i]:offs[i + 1]])
            guess = (0.5 * (co.range[0] + co.range[1]) if theta_guess is None
                     else float(np.atleast_1d(theta_guess)[j]))
            if k.kind == "contour" and k.shape == "plane":   # σ_i = a_i · (p − p0): the foot on the plane
                ax = k.plane["axes"][0 if j == k.coordinate else 1]
                out[j] = float(ax @ (np.asarray(p) - k.plane["point"]))
                continue
            if k.kind == "crank":
                c = np.array([float_value(x, self.mech.constant_values) for x in k.pivot[:2]])
                a = math.atan2(p[1] - c[1], p[0] - c[0])
                out[j] = a + 2 * math.pi * round((guess - a) / (2 * math.pi))
            else:
                geo = constraint_geometry(self.mech, k)
                s = guess
                for _ in range(50):
                    r, dr, ddr = (np.array(v).ravel() for v in geo(s))
                    f, df = (r - p) @ dr, dr @ dr + (r - p) @ ddr
                    step = -f / df
                    s += step
                    if abs(step) < 1e-14:
                        break
                out[j] = s
        return out

    def solve_q(self, theta, q_seed=None):
        """q = Q(θ) (eq. 8-1) by Newton on the closure, per robot, seeded by ``q_seed`` (stacked) or
        by the nearest configuration of the validation scan.  Raises RuntimeError if it fails."""
        theta = np.atleast_1d(np.asarray(theta, dtype=float))
        out, k = [], 0
        for t in self.terms:
            pr = self.mech.robots[[r.name for r in self.mech.robots].index(t.name)]
            co = self.mech.coordinates[t.coordinate]
            kconst = self.mech.constraints[co.constraint]
            plane = kconst.kind == "contour" and kconst.shape == "plane"
            if q_seed is not None:
                seed = np.asarray(q_seed, dtype=float)[k:k + t.model.n]
            elif plane:
                pts, qs = self.mech.samples[f"plane:{kconst.name}"]
                want = theta[[kconst.coordinate, kconst.coordinate2]]
                seed = qs[int(np.argmin(np.linalg.norm(pts - want, axis=1)))]
            else:
                grid = self.mech.samples[co.name]
                seed = self.mech.samples[(pr.name, co.name)][int(np.argmin(np.abs(grid - theta[t.coordinate])))]
            k += t.model.n
            g = next(g for g in (kconst.grips if kconst.kind == "crank" else [kconst.grip]) if g.robot == pr.index)
            at = grip_functions(self.mech, g)
            if plane:
                target = plane_point(kconst, theta[kconst.coordinate], theta[kconst.coordinate2])
            else:
                target = np.array(constraint_geometry(self.mech, kconst)(theta[t.coordinate])[0]).ravel()

            def res(qq, at=at, target=target):
                p, J = at(qq)
                return p - target, J
            qi, ok, nr = newton(res, seed)
            if not ok:
                raise RuntimeError(f"closure of robot {t.name!r} not solved at theta = {theta} (|Φ| = {nr:.2e})")
            out.append(qi)
        return np.concatenate(out)


# ----------------------------------------------------------------------------- construction


def _adjugate(P: ca.SX):
    """(adj P, det P) of a square 2 × 2 or 3 × 3 closure Jacobian, as polynomials in its entries
    (cofactors), so that Z = −adj(Φ_q) Φ_θ / det Φ_q stays a ratio of polynomials."""
    n = P.shape[0]
    if n == 2:
        return (ca.vertcat(ca.horzcat(P[1, 1], -P[0, 1]), ca.horzcat(-P[1, 0], P[0, 0])),
                P[0, 0] * P[1, 1] - P[0, 1] * P[1, 0])
    if n != 3:
        raise ValueError(f"closure Jacobian of size {n}: only 2 × 2 (planar) and 3 × 3 (point in space)")
    adj = ca.SX.zeros(3, 3)
    for i in range(3):
        for j in range(3):
            r = [a for a in range(3) if a != j]
            cl = [b for b in range(3) if b != i]
            minor = P[r[0], cl[0]] * P[r[1], cl[1]] - P[r[0], cl[1]] * P[r[1], cl[0]]
            adj[i, j] = minor if (i + j) % 2 == 0 else -minor      # adj = cofactor matrixᵀ
    det = P[0, 0] * adj[0, 0] + P[0, 1] * adj[1, 0] + P[0, 2] * adj[2, 0]
    return adj, det


def _rpy_matrix(table: ConstantTable, rpy) -> ca.SX:
    """R = Rz(yaw) Ry(pitch) Rx(roll) with exact cos/sin where they are rational (the base pose of a
    spatial robot in a mechanism; the same convention as ``mechanism.rot_rpy``)."""
    (cr, sr), (cp, sp_), (cy, sy) = (_cos_sin_const(table, a) for a in rpy)
    return ca.vertcat(ca.horzcat(cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr),
                      ca.horzcat(sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr),
                      ca.horzcat(-sp_, cp * sr, cp * cr))


def _cos_sin_const(table: ConstantTable, value: sp.Expr):
    c, s = sp.cos(value), sp.sin(value)
    if c.is_Rational and s.is_Rational:
        return table.of_sympy(c), table.of_sympy(s)
    return table.circle(float(value))


def _env_parameter(mech: Mechanism, name: str, node) -> EnvParameter:
    env = {**mech.constant_values, **{k: p.nominal for k, p in mech.parameters.items()}}
    unknown = bool(ex.symbols_of(node) & set(mech.parameters))
    return EnvParameter(name, float_value(node, env), unknown, ex.to_text(node))


def build_integrated(mech: Mechanism) -> IntegratedModel:
    """The integrated model of a validated mechanism (see the module docstring; eq. 8-1 to 8-6)."""
    table = ConstantTable()
    sym_env = {"pi": sp.pi}
    for k, node in mech.constants.items():
        sym_env[k] = ex.evaluate(node, sym_env, SYMPY_FUNCS, sp.Rational)

    def const(node):
        return table.of_sympy(ex.evaluate(node, sym_env, SYMPY_FUNCS, sp.Rational))

    th_list = [ca.SX.sym(co.name) for co in mech.coordinates]
    theta = ca.vertcat(*th_list)
    n1 = mech.n1
    thd, thdd, thdr, thddr = (ca.SX.sym(nm, n1) for nm in ("thd", "thdd", "thdr", "thddr"))

    # target point r_k(θ) of every constraint
    targets = {}
    for ci, co in enumerate(mech.coordinates):
        k = mech.constraints[co.constraint]
        th = th_list[ci]
        if k.kind == "contour" and k.shape == "plane":
            if ci == k.coordinate:      # r(σ1, σ2) = p0 + σ1 a1 + σ2 a2 (both coordinates at once)
                pl = k.plane
                p0, a1, a2 = ([table.get(float(v)) for v in vec] for vec in (pl["point"], *pl["axes"]))
                s1, s2 = th_list[k.coordinate], th_list[k.coordinate2]
                targets[co.constraint] = ca.vertcat(*[p0[i] + s1 * a1[i] + s2 * a2[i] for i in range(3)])
            continue
        if k.kind == "crank":
            cx, cy = const(k.pivot[0]), const(k.pivot[1])
            r = const(k.radius)
            targets[co.constraint] = ca.vertcat(cx + r * ca.cos(th), cy + r * ca.sin(th))
        elif k.shape == "line":
            p0 = [const(x) for x in k.line_point]
            exact = [ex.evaluate(x, sym_env, SYMPY_FUNCS, sp.Rational) for x in k.line_direction]
            norm = sp.sqrt(exact[0] ** 2 + exact[1] ** 2)
            ux, uy = (table.of_sympy(sp.nsimplify(e / norm)) if (e / norm).is_Rational else table.get(float(e / norm))
                      for e in exact)
            targets[co.constraint] = ca.vertcat(p0[0] + ux * th, p0[1] + uy * th)
        else:
            env = {**{k2: table.of_sympy(v) for k2, v in sym_env.items() if k2 != "pi"},
                   "pi": table.get(math.pi), co.name: th}
            targets[co.constraint] = ca.vertcat(*[ex.evaluate(n, env, CASADI_FUNCS, lambda v: table.get(v))
                                                  for n in (k.curve_x, k.curve_y)])

    terms: list[RobotTerm] = []
    for pr in mech.robots:
        model = build_model(pr.robot)
        k = mech.constraints[pr.constraint]
        g = next(g for g in (k.grips if k.kind == "crank" else [k.grip]) if g.robot == pr.index)
        r_env = sympy_constants(pr.robot)
        local = ca.vertcat(*[table.of_sympy(ex.evaluate(x, r_env, SYMPY_FUNCS, sp.Rational)) for x in g.point])
        if mech.planar:
            p_robot = (model.kin.p[g.body] + ca.mtimes(model.kin.R[g.body], local))[:2]
            yaw = ex.evaluate(pr.yaw, sym_env, SYMPY_FUNCS, sp.Rational)
            cy, sy = _cos_sin_const(table, yaw)
            t = [const(x) for x in pr.xyz[:2]]
            p_world = ca.vertcat(cy * p_robot[0] - sy * p_robot[1] + t[0], sy * p_robot[0] + cy * p_robot[1] + t[1])
        else:       # a spatial robot: p = R(rpy) p_robot + xyz (3 closure equations)
            p_robot = model.kin.p[g.body] + ca.mtimes(model.kin.R[g.body], local)
            R = _rpy_matrix(table, [ex.evaluate(x, sym_env, SYMPY_FUNCS, sp.Rational) for x in pr.rpy])
            p_world = ca.mtimes(R, p_robot) + ca.vertcat(*[const(x) for x in pr.xyz])
        phi = p_world - targets[pr.constraint]
        Pq = ca.jacobian(phi, model.q)
        Pt = ca.jacobian(phi, theta)
        adj, d = _adjugate(Pq)
        Zn = -ca.mtimes(adj, Pt)
        Z = Zn / d
        Zdot = ca.jtimes(Z, model.q, ca.mtimes(Z, thd)) + ca.jtimes(Z, theta, thd)
        Z_normal = None
        if k.kind == "contour" and k.shape == "plane":
            # the plane's normal coordinate y: the grip point at r(σ1, σ2) + y ν, ∂q/∂y = Φ_q⁻¹ ν
            nu = ca.vertcat(*[table.get(float(v)) for v in k.plane["normal"]])
            Z_normal = ca.mtimes(adj, nu) / d
        elif k.kind == "contour":
            # §8.4.3's normal coordinate y: the grip point at r(σ) + y ν(σ), ν the unit normal into
            # free space; at y = 0, ∂q/∂y = Φ_q⁻¹ ν (for the force resolution of §8.3.2/§8.4.3)
            tang = ca.jacobian(targets[pr.constraint], theta[k.coordinate])
            nu = k.free_side * ca.vertcat(-tang[1], tang[0]) / ca.norm_2(tang)
            Z_normal = ca.mtimes(adj, nu) / d
        terms.append(RobotTerm(pr.name, model, phi, Zn, d, Z, Zdot, k.coordinate, Z_normal))

    # environment: cranks
    env_params: list[EnvParameter] = []
    env_syms: list[ca.SX] = []
    M_e = ca.SX.zeros(n1, n1)
    g_e = ca.SX.zeros(n1, 1)
    F_e = ca.SX.zeros(n1, 1)
    gw = [table.get(float(x)) for x in mech.gravity[:2]]
    for k in mech.constraints:
        if k.kind != "crank":
            continue
        j = k.coordinate
        syms = {}
        for kind, node in (("I", k.inertia), ("mx", k.first_moment[0]), ("my", k.first_moment[1]),
                           ("fv", k.viscous), ("fc", k.coulomb)):
            p = _env_parameter(mech, f"{kind}_{k.name}", node)
            if not p.unknown and p.nominal == 0:
                syms[kind] = ca.SX(0)
                continue
            env_params.append(p)
            s = ca.SX.sym(p.name)
            env_syms.append(s)
            syms[kind] = s
        th = th_list[j]
        M_e[j, j] += syms["I"]
        c, s_ = ca.cos(th), ca.sin(th)
        G_e = -(gw[0] * (syms["mx"] * c - syms["my"] * s_) + gw[1] * (syms["mx"] * s_ + syms["my"] * c))
        g_e[j] += ca.jacobian(G_e, th)
        F_e[j] += syms["fv"] * thd[j] + syms["fc"] * ca.sign(thd[j])
    pi_env = ca.vertcat(*env_syms) if env_syms else ca.SX(0, 1)

    M, C, gv, Ffr = M_e, ca.SX.zeros(n1, n1), g_e, F_e
    for t in terms:
        m = t.model
        qd_i = ca.mtimes(t.Z, thd)
        H = m.H
        Ci = ca.substitute(m.C, m.qd, qd_i)
        M = M + ca.mtimes([t.Z.T, H, t.Z])
        C = C + ca.mtimes([t.Z.T, H, t.Zdot]) + ca.mtimes([t.Z.T, Ci, t.Z])
        gv = gv + ca.mtimes(t.Z.T, m.g)
        Ffr = Ffr + ca.mtimes(t.Z.T, ca.substitute(m.F, m.qd, qd_i))
    im = IntegratedModel(mech, terms, th_list, theta, thd, thdd, thdr, thddr, table, pi_env, env_params,
                         M, C, gv, Ffr)
    im.env_lhs = ca.mtimes(M_e, thddr) + g_e + F_e
    im.base = base_parameters_on_manifold(im)
    return im


# ----------------------------------------------------------------------------- base parameters


def manifold_samples(im: IntegratedModel, count: int, seed: int = 0):
    """``count`` random points (q, θ) on the closure manifold (θ uniform in its range)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        th = np.array([rng.uniform(*co.range) for co in im.mech.coordinates])
        out.append((im.solve_q(th), th))
    return out


def base_parameters_on_manifold(im: IntegratedModel, samples: int = 40, seed: int = 0) -> dict:
    """Base parameters a = K π_U of the unknown columns of the θ-space regressor, on the manifold.

    The regressor Y_U(q, θ, θ̇, θ̇_r, θ̈_r) is stacked at ``samples`` random manifold points and
    random velocities; columns are taken in order (the environment's parameters, then each
    robot's in its own order) and kept when they raise the numeric rank (SVD, relative 1e-9); the
    others are expressed by least squares, K with a residual check ("sampled").

    Exact where possible: the column relations that hold for *free* (q, θ) are found by exact
    elimination over ℚ (:func:`exact_reduction`, per group: the environment, and each robot with
    its columns scaled by dᵢ⁴); they hold on the manifold too.  If their rank equals the rank on
    the manifold, there is no further relation there, so that exact reduction *is* the base
    parameter set (method "exact"; the rank comparison itself is numeric, at the samples).
    Otherwise (e.g. two robots whose columns combine along the one crank angle) the numeric
    reduction is used."""
    U = im.unknown
    names = im.param_names
    if not U:
        return {"pivots": [], "K": np.zeros((0, 0)), "names": [], "expressions": [], "nominal": np.zeros(0),
                "rank": 0, "residual": 0.0}
    lhs = im.slotine_li(im.thdr, im.thddr)
    YU = ca.jacobian(lhs, im.pi)[:, U]
    f = ca.Function("YU", [im.q, im.theta, im.thd, im.thdr, im.thddr], [im.numeric(YU)])
    rng = np.random.default_rng(seed + 1)
    rows = []
    for q, th in manifold_samples(im, samples, seed):
        for _ in range(2):
            rows.append(np.array(f(q, th, *(rng.normal(size=im.n1) for _ in range(3)))))
    A = np.vstack(rows)
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1
    An = A / scale
    pivots: list[int] = []
    for j in range(An.shape[1]):
        trial = An[:, pivots + [j]]
        s = np.linalg.svd(trial, compute_uv=False)
        if s[-1] > 1e-9 * max(s[0], 1e-300) and s[0] > 1e-12:
            pivots.append(j)
    B = A[:, pivots]
    K = np.linalg.lstsq(B, A, rcond=None)[0] if pivots else np.zeros((0, len(U)))
    K[np.abs(K) < 1e-12] = 0
    resid = float(np.abs(B @ K - A).max() / max(np.abs(A).max(), 1e-300)) if pivots else 0.0
    nom = im.pi_nominal[U]
    exprs = []
    for r in range(len(pivots)):
        terms = [f"{float(K[r, j]):.10g}*{names[U[j]]}" if abs(K[r, j] - 1) > 1e-12 else names[U[j]]
                 for j in range(len(U)) if K[r, j] != 0]
        exprs.append(" + ".join(terms).replace("+ -", "- "))
    numeric_rank = int(np.linalg.matrix_rank(An, tol=1e-9 * np.linalg.svd(An, compute_uv=False)[0]))
    method, why = "sampled", ""
    try:
        ex_piv, ex_K = exact_reduction(im)
        if len(ex_piv) == numeric_rank:
            Kf = np.array([[float(x) for x in row] for row in ex_K]).reshape(len(ex_piv), len(U))
            r_ex = float(np.abs(A[:, ex_piv] @ Kf - A).max() / max(np.abs(A).max(), 1e-300)) if ex_piv else 0.0
            if r_ex < 1e-9:
                method, pivots, K, resid, K_exact = "exact", ex_piv, Kf, r_ex, ex_K
        else:
            why = (f"the exact elimination off the manifold leaves {len(ex_piv)} independent columns, "
                   f"{numeric_rank} on the manifold: relations hold only along the closure")
    except NotExact as err:
        why = f"exact elimination not possible ({err})"
    exprs = []
    for r in range(len(pivots)):
        if method == "exact":
            terms = [(names[U[j]] if K_exact[r][j] == 1 else f"{K_exact[r][j]}*{names[U[j]]}")
                     for j in range(len(U)) if K_exact[r][j] != 0]
        else:
            terms = [f"{float(K[r, j]):.10g}*{names[U[j]]}" if abs(K[r, j] - 1) > 1e-12 else names[U[j]]
                     for j in range(len(U)) if K[r, j] != 0]
        exprs.append(" + ".join(terms).replace("+ -", "- "))
    return {"pivots": pivots, "K": K, "names": [f"a{r + 1}" for r in range(len(pivots))], "expressions": exprs,
            "nominal": K @ nom, "rank": len(pivots), "residual": resid, "numeric_rank": numeric_rank,
            "method": method, "why_sampled": why}


def _rref_columns(fn: ca.Function, tr, ncols: int, rows: int):
    """Exact coefficient matrix of the columns' normal forms (keys: (row, monomial)) and its rref."""
    from sympy import QQ
    from sympy.polys.matrices import DomainMatrix

    (polys,) = normal_forms(fn, tr, time.monotonic() + BASE_EXACT_BUDGET)
    keys, entries = {}, {}
    for idx, p in enumerate(polys):        # dense column-major: element idx = row + rows*col
        r, c = idx % rows, idx // rows
        for monom, coeff in p.terms():
            k = keys.setdefault((r, monom), len(keys))
            entries[(k, c)] = coeff
    if not keys:
        return [], []
    mat = [[QQ(0)] * ncols for _ in range(len(keys))]
    for (k, c), v in entries.items():
        mat[k][c] = v
    R, piv = DomainMatrix(mat, (len(keys), ncols), QQ).rref()
    R = R.to_Matrix()
    K = [[Fraction(int(sp.fraction(R[i, j])[0]), int(sp.fraction(R[i, j])[1])) for j in range(ncols)]
         for i in range(len(piv))]
    return list(piv), K


#: seconds for the exact elimination's normal forms, per group
BASE_EXACT_BUDGET = 20.0


def exact_reduction(im: IntegratedModel):
    """(pivots, K) of the unknown columns by exact elimination per group, valid for free (q, θ).

    Groups: the environment's columns (polynomial in cos/sin θ, θ̇_r, θ̈_r, sgn θ̇), and each
    robot's columns multiplied by dᵢ⁴, which makes them polynomials (as in the skew check):
    d⁴Zᵀ(H(Zθ̈_r + Żθ̇_r) + C(q, Zθ̇)Zθ̇_r + g + F_v Zθ̇) = d²Z̃ᵀHZ̃θ̈_r + Z̃ᵀH(d D̃Z̃ − Z̃ D̃d)θ̇_r +
    d Z̃ᵀC(q, Z̃θ̇)Z̃θ̇_r + d³Z̃ᵀg + d²Z̃ᵀF_v(Z̃θ̇).  An unknown Coulomb coefficient of a robot joint
    (sgn of Z̃θ̇/d) leaves the fragment: NotExact."""
    U = im.unknown
    ang = [co.angle for co in im.mech.coordinates]
    tha = ca.vertcat(*[s for s, a in zip(im.th_list, ang) if a]) if any(ang) else ca.SX(0, 1)
    thp = ca.vertcat(*[s for s, a in zip(im.th_list, ang) if not a]) if not all(ang) else ca.SX(0, 1)
    base_in = [tha, thp, im.thd, im.thdr, im.thddr, im.table.vector]
    base_names = ["tha", "thp", "thd", "thdr", "thddr", "kappam"]
    n_rob = sum(t.model.pi.numel() for t in im.terms)
    pivots: list[int] = []
    K_rows: list[list[Fraction]] = []
    # positions in U of each group, in U's order (environment first)
    pos_env = [k for k, i in enumerate(U) if i >= n_rob]
    groups = [("env", None, pos_env)]
    off = 0
    for t in im.terms:
        groups.append((t.name, t, [k for k, i in enumerate(U) if off <= i < off + t.model.pi.numel()]))
        off += t.model.pi.numel()
    for name, t, pos in groups:
        if not pos:
            continue
        if t is None:
            cols = [U[k] - n_rob for k in pos]
            # the environment's part only: M_e θ̈_r + g_e + F_e (C_e = 0)
            lhs = ca.jacobian(_env_part(im), im.pi_env)[:, cols]
            ins, nms = base_in, base_names
            circles = {"kappam": im.table.circles}
            consts = {"kappam": im.table.exact}
            angles = {"tha": True}
        else:
            m = t.model
            local = [U[k] - (sum(tt.model.pi.numel() for tt in im.terms[:im.terms.index(t)])) for k in pos]
            if any(m.params[j].kind == "fc" for j in local):
                raise NotExact(f"an unknown Coulomb coefficient of robot {name!r} (sgn of Z̃θ̇/d)")
            q, th, Zn, d = m.q, im.theta, t.Zn, t.d

            def Dt(f, w):
                return ca.jtimes(f, q, ca.mtimes(Zn, w)) + d * ca.jtimes(f, th, w)
            Dd = Dt(d, im.thd)
            qd_n = ca.mtimes(Zn, im.thd)
            scaled = (d ** 2 * ca.mtimes([Zn.T, m.H, Zn, im.thddr])
                      + ca.mtimes([Zn.T, m.H, d * Dt(Zn, im.thd) - Zn * Dd, im.thdr])
                      + d * ca.mtimes([Zn.T, ca.substitute(m.C, m.qd, qd_n), Zn, im.thdr])
                      + d ** 3 * ca.mtimes(Zn.T, m.g)
                      + d ** 2 * ca.mtimes(Zn.T, ca.substitute(m.F, m.qd, qd_n)))
            lhs = ca.jacobian(scaled, m.pi)[:, local]
            ins, nms = [m.q] + base_in + [m.kappa], ["q"] + base_names + ["kappa"]
            circles = {"kappam": im.table.circles, "kappa": m.kin.constants.circles}
            consts = {"kappam": im.table.exact, "kappa": m.kin.constants.exact}
            angles = {"q": True, "tha": True}
        fn = ca.Function(f"cols_{name}", ins, [ca.vec(ca.densify(lhs))], nms, ["Y"])
        tr = TrigRing(fn, angles, consts, sign_inputs=("thd",), circle_inputs=circles)
        piv, K = _rref_columns(fn, tr, len(pos), im.n1)
        for r, j in enumerate(piv):
            row = [Fraction(0)] * len(U)
            for jj, v in enumerate(K[r]):
                row[pos[jj]] = v
            pivots.append(pos[j])
            K_rows.append(row)
    return pivots, K_rows


def _env_part(im: IntegratedModel) -> ca.SX:
    """M_e θ̈_r + g_e + F_e: the environment's own terms of the θ-space torque form."""
    return im.env_lhs
