"""Cartesian-space adaptive control (thesis §3.7): task maps, H_c, C_c, g_c, exact proofs, laws.

**Task.**  A task is a point of one body, given in that body's frame (:class:`Task`,
``--task BODY:x,y[,z]``).  Its world position is the task coordinate x: x ∈ R² (the x, y of the
plane) for a planar robot, x ∈ R³ for a spatial one.  ẋ = J(q) q̇ (eq. 3-38) with J = ∂x/∂q.
With ``:pose`` (spatial robots) the orientation R of the body's frame joins the
task: the velocity is (ẋ, ω) = J q̇ with the geometric J = [∂x/∂q; J_ω], the error
x̃ = (x − x_d, e_o) with e_o of :func:`orientation_error`.

**Variant B in twist form (pose tasks, beyond the thesis).**  An orientation has no coordinates
whose derivative is ω, but eq. 3-42 never needs them: with the twist v = (ẋ, ω) = Jq̇ and a square,
invertible geometric J, q̇ = J⁻¹v and q̈ = J⁻¹(v̇ − J̇q̇), so H q̈ + C q̇ + g = τ becomes
H_c v̇ + C_c v + g_c = J⁻ᵀτ with the same H_c = J⁻ᵀHJ⁻¹, C_c = J⁻ᵀ(C − HJ⁻¹J̇)J⁻¹, g_c = J⁻ᵀg.
Ḣ_c − 2C_c is skew for *every* invertible J (:func:`prove_any_n`: the identity uses only
d/dt J⁻¹ = −J⁻¹J̇J⁻¹, not that J is the Jacobian of some x), and H_c, C_c, g_c are linear in the
parameters, so the §3.7B Lyapunov argument goes through unchanged with s = v − v_r,
v_r = v_d − Λx̃ (x̃ = (x − x_d, e_o)) and v̇_r = d/dt v_r **exactly** (forward-mode differentiation
through q, x_d = (p_d, R_d) and v_d; the rate of e_o is not ω − ω_d).  s → 0 then gives
ẋ − ẋ_d = −Λ_p(x − x_d) and, with ω_e = ω − R_eω_d the angular velocity of R_e = RR_dᵀ,
d/dt|ε|² = η εᵀ(ω − R_eω_d) = −η εᵀΛ_oε (R_eᵀε = ε makes the ω_d terms cancel), for Λ
block-diagonal (Λ_p, Λ_o): the same convergence as variant A's pose task.

**Variant A** (eq. 3-37–3-41): q̇_r = J⁻¹[ẋ_d − Λx̃] with x̃ = x − x_d (eq. 3-37 prints
"x − x_r": the error is x − x_d, as eq. 3-39 shows), q̈_r = d/dt q̇_r, and the joint-space
Slotine–Li law τ = Y(q, q̇, q̇_r, q̈_r)â − K_d s, ȧ = −ΓYᵀs with s = q̇ − q̇_r, unchanged.
**Variant B** (eq. 3-42–3-48): x are the generalized coordinates; H_c = J⁻ᵀHJ⁻¹ and

    C_c = J⁻ᵀ (C − H J⁻¹ J̇) J⁻¹,   g_c = J⁻ᵀ g,   f_c = J⁻ᵀ F(q̇)  (joint friction, §2.1)

so that H_c ẍ + C_c ẋ + g_c + f_c = J⁻ᵀτ (eq. 3-42).  This C_c *is* eq. 2-4 written in x: the
Christoffel symbols of the first kind transform as Γ'_ijk = Σ J⁻¹_ai J⁻¹_bj J⁻¹_ck Γ_abc +
Σ H_ab J⁻¹_ai ∂²q_b/∂x_j∂x_k, and contracting with ẋ_k gives J⁻ᵀCJ⁻¹ + J⁻ᵀH d/dt(J⁻¹) with
d/dt(J⁻¹) = −J⁻¹J̇J⁻¹ (the tests also check C_c ẋ against Ḣ_c ẋ − ∂T/∂x numerically).
With ẋ_r = ẋ_d − Λx̃ (eq. 3-45), s = ẋ − ẋ_r (eq. 3-46):

    F = Ĥ_c ẍ_r + Ĉ_c ẋ_r + ĝ_c + f̂_c − K_d s  (eq. 3-44),   ȧ = −Γ Y_cᵀ s  (eq. 3-47),   τ = JᵀF (eq. 3-48).

The implementation does not form H_c: Ĥ_c ẍ_r + Ĉ_c ẋ_r + ĝ_c + f̂_c = J⁻ᵀ τ̂(q, q̇, q̇_r, q̈_r)
with q̇_r = J⁻¹ẋ_r, q̈_r = J⁻¹(ẍ_r − J̇ q̇_r) (the joint-space Newton–Euler torque at the
estimates), hence τ = τ̂(q, q̇, q̇_r, q̈_r) − JᵀK_d s and Y_cᵀs = Yᵀ(J⁻¹s).  That this equals the
thesis form is proved exactly (:func:`prove`, ``cartesian_law_form_equals_Hc_Cc_gc``) for the
formula written out in the ring (undamped, J⁻¹ = adj J / det J); that the CasADi law the C is
generated from (:meth:`CartesianModel.law_expressions`, with its damped pseudo-inverse) evaluates
that formula where the damping is off is a numerical check of the tests, not part of the proof.

**Exact proofs** (:func:`prove`).  J⁻¹ = adj(J)/d with d = det J, so H_c = P/d², C_c = Q/d³ with
the polynomials P = adjᵀ H adj, Q = d adjᵀ C adj − adjᵀ H adj J̇ adj.  Then
d³(Ḣ_c − 2C_c) = d Ṗ − 2ḋP − 2Q, and the skew property is the identity
(dṖ − 2ḋP − 2Q) + (…)ᵀ ≡ 0, decided in the ring of trigonometric polynomials as ``roboadapt check``
decides Ḣ − 2C (:mod:`roboadapt.symbolic.trigpoly`; no sampling).  The coordinate ring of the
torus is an integral domain and d ≢ 0 (proved too), so the identity times d⁻³ holds wherever J
is invertible.

**Singularities and redundancy (beyond the thesis).**  J⁻¹ is replaced by the weighted, damped
pseudo-inverse J^# = W⁻¹Jᵀ(JW⁻¹Jᵀ + μ²I)⁻¹ (W = diag(w), W⁻¹ given as ``winv``), which is J⁻¹
for a square J when μ = 0.  With the manipulability w_J = √det(JW⁻¹Jᵀ) and a threshold w_min,
μ² = μ₀²(1 − w_J²/w_min²)² when w_J < w_min, else 0 (continuously differentiable in q; no
square root, so defined at the singularity itself).  ‖J^#‖ ≤ 1/(2μ) bounds q̇_r there.  Inside
the damped region the tracking guarantee of eq. 3-40 does not hold (J^# is not J⁻¹): the
generated code reports it by a status code.  For a redundant arm (n > k) variant A adds the
null-space posture term q̇_r += (I − J^#J)(−k_n(q − q_n)); since the joint-space law only needs
q̈_r = d/dt q̇_r (§3.6), q̈_r is the exact time derivative of this q̇_r (forward-mode
differentiation through q, x_d, ẋ_d), so s → 0 still holds.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .model import Model

VARIANTS = ("a", "b")


class TaskError(ValueError):
    """A task specification that cannot be used; the message names the field and the reason."""


@dataclass(frozen=True)
class Task:
    body: str
    point: tuple[float, float, float]
    orientation: bool = False      # position plus orientation of BODY's frame (spatial robots)

    @property
    def spec(self) -> str:
        return f"{self.body}:" + ",".join(repr(float(v)) for v in self.point) + (":pose" if self.orientation else "")


def parse_task(robot, spec: str) -> Task:
    """``BODY:x,y[,z]`` (a point in BODY's frame, metres; z = 0 implied for a planar robot) or
    ``BODY`` (its frame origin); a suffix ``:pose`` (spatial robots) adds the orientation of BODY's
    frame to the task (x ∈ R³ × SO(3), velocity (ẋ, ω) ∈ R⁶)."""
    if not isinstance(spec, str) or not spec.strip():
        raise TaskError("--task: empty (expected BODY:x,y[,z], e.g. link2:1,0)")
    text = spec.strip()
    orientation = False
    if text.endswith(":pose"):
        orientation, text = True, text[:-len(":pose")]
        if robot.planar:
            raise TaskError("--task: ':pose' needs a spatial robot (a planar task is the position x, y)")
    body, _, pt = text.partition(":")
    names = [b.name for b in robot.bodies]
    if body not in names:
        raise TaskError(f"--task: unknown body {body!r} (bodies of {robot.name}: {', '.join(names)})")
    vals = []
    if pt.strip():
        for i, tok in enumerate(pt.split(",")):
            try:
                v = float(tok)
            except ValueError:
                raise TaskError(f"--task: point component {i + 1} {tok.strip()!r} is not a number") from None
            if not np.isfinite(v) or abs(v) > 1e4:
                raise TaskError(f"--task: point component {i + 1} {tok.strip()!r} is not a finite length ≤ 1e4 m")
            vals.append(v)
    else:
        vals = [0.0, 0.0, 0.0]
    if len(vals) == 2 and robot.planar:
        vals.append(0.0)
    if len(vals) != 3:
        need = "2 or 3" if robot.planar else "3"
        raise TaskError(f"--task: the point has {len(vals)} component(s), expected {need}")
    if robot.planar and vals[2] != 0.0:
        raise TaskError("--task: a planar robot's task point has z = 0")
    return Task(body, tuple(vals), orientation)


def orientation_error(Re: ca.SX) -> ca.SX:
    """e_o = sin(θ/2)·u, the vector part ε of the unit quaternion (η, ε) of R_e = R R_dᵀ taken with
    η ≥ 0 (θ ∈ [0, π] the angle, u the axis of R_e).

    Why this formula (§3.7 comment 2): ε is zero only at R = R_d (and at θ = π, the unstable
    equilibrium where ±u are equally valid), its magnitude sin(θ/2) grows monotonically up to the
    largest rotation — unlike ½vex(R_e − R_eᵀ) = sin θ·u, whose gain vanishes at 180° — and with
    ω − ω_d = −λε the error obeys d/dt|ε|² = −λη|ε|² ≤ 0, so every attitude with θ < π converges.
    Computed by Shepperd's method (the quaternion from the largest of 1 + tr R_e and
    1 + 2R_ii − tr R_e, so no division by a small number, even at 180°), the sign then chosen to make
    η ≥ 0."""
    t = Re[0, 0] + Re[1, 1] + Re[2, 2]
    d = [Re[0, 0], Re[1, 1], Re[2, 2]]
    w = [Re[2, 1] - Re[1, 2], Re[0, 2] - Re[2, 0], Re[1, 0] - Re[0, 1]]     # 2 sinθ u
    cands = []
    r0 = ca.sqrt(1 + t)                                                     # 2η
    cands.append((r0 / 2, [w[i] / (2 * r0) for i in range(3)]))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        ri = ca.sqrt(ca.fmax(1 + 2 * d[i] - t, 0))                          # 2|ε_i|
        eps = [None] * 3
        eps[i] = ri / 2
        eps[j] = (Re[i, j] + Re[j, i]) / (2 * ri)
        eps[k] = (Re[i, k] + Re[k, i]) / (2 * ri)
        cands.append((w[i] / (2 * ri), eps))
    keys = [t] + d
    # pick the candidate with the largest key (ties: the first)
    eta, eps = cands[3]
    best = keys[3]
    for c in (2, 1, 0):
        take = keys[c] >= best
        eta = ca.if_else(take, cands[c][0], eta)
        eps = [ca.if_else(take, cands[c][1][i], eps[i]) for i in range(3)]
        best = ca.fmax(best, keys[c])
    sgn = ca.if_else(eta < 0, -1, 1)
    return sgn * ca.vertcat(*eps)


# ------------------------------------------------------------------------------ helpers


def adjugate(A: ca.SX) -> ca.SX:
    """adj(A) (cofactor transpose), polynomial in A's entries, k ≤ 4."""
    k = A.shape[0]
    if k == 1:
        return ca.SX.ones(1, 1)
    out = ca.SX.zeros(k, k)
    for i in range(k):
        for j in range(k):
            rows = [r for r in range(k) if r != i]
            cols = [c for c in range(k) if c != j]
            out[j, i] = (-1) ** (i + j) * ca.det(A[rows, cols])
    return out


def _mat_rate(M: ca.SX, q: ca.SX, qd: ca.SX) -> ca.SX:
    """Ṁ = Σ ∂M/∂q_k q̇_k."""
    r, c = M.shape
    return ca.reshape(ca.jtimes(ca.reshape(M, r * c, 1), q, qd), r, c)


def _inverse(A: ca.SX) -> ca.SX:
    k = A.shape[0]
    if k <= 3:
        return adjugate(A) / ca.det(A)
    return ca.solve(A, ca.SX.eye(k))


# ------------------------------------------------------------------------------ the model


class CartesianModel:
    """Task map x(q), J, and the Cartesian dynamics of a :class:`Model` for one :class:`Task`."""

    def __init__(self, model: Model, task: Task):
        robot = model.robot
        if task.body not in model.kin.p:
            raise TaskError(f"--task: unknown body {task.body!r}")
        self.model, self.task = model, task
        kin = model.kin
        pos = kin.p[task.body] + ca.mtimes(kin.R[task.body], ca.DM(list(task.point)))
        self.x = pos[:2] if robot.planar else pos
        self.orientation = task.orientation
        self.J = ca.jacobian(self.x, model.q)
        if task.orientation:
            # angular-velocity Jacobian: [ω×] = Ṙ Rᵀ, column i = vex(∂R/∂q_i Rᵀ)
            Rb = kin.R[task.body]
            dR = ca.jacobian(ca.reshape(Rb, 9, 1), model.q)
            cols = []
            for i in range(model.n):
                S = ca.mtimes(ca.reshape(dR[:, i], 3, 3), Rb.T)
                cols.append(ca.vertcat(S[2, 1], S[0, 2], S[1, 0]))
            self.R = Rb
            self.J = ca.vertcat(self.J, ca.horzcat(*cols))
        self.k = int(self.J.shape[0])
        if self.k > model.n:      # J Jᵀ would be singular everywhere: the law would be damped at every sample
            raise TaskError(f"--task: a {self.k}-dimensional task needs at least {self.k} joints; "
                            f"{robot.name} has {model.n} (choose a task of dimension ≤ {model.n})")
        self.xdim = 12 if task.orientation else self.k      # x_d: position, then R_d row-major
        self.Jdot = _mat_rate(self.J, model.q, model.qd)
        self.n = model.n
        self._f: dict = {}

    @property
    def square(self) -> bool:
        return self.k == self.n

    def numeric(self, e):
        return self.model.numeric(e)

    def _fn(self, name, ins, names, outs, onames):
        if name not in self._f:
            self._f[name] = ca.Function(f"{self.model.robot.name}_cart_{name}", ins, [self.numeric(o) for o in outs],
                                        names, onames)
        return self._f[name]

    def kinematics(self) -> ca.Function:
        """(q, qd) -> x (xdim: the position, then for a pose task R row-major), J (k×n), J̇q̇ (k)."""
        m = self.model
        x = ca.vertcat(self.x, ca.reshape(self.R.T, 9, 1)) if self.orientation else self.x
        return self._fn("kinematics", [m.q, m.qd], ["q", "qd"],
                        [x, self.J, ca.mtimes(self.Jdot, m.qd)], ["x", "J", "Jdot_qd"])

    # -- variant B's dynamics (square J only) -------------------------------------------
    def _need_square(self, what: str, twist: bool = False):
        """Refuse a redundant task; refuse a pose task unless ``twist`` (variant B's law in twist form
        needs only a square geometric J, not coordinates: see the module docstring)."""
        if self.orientation and not twist:
            raise TaskError(f"{what}: needs Cartesian coordinates x, and an orientation has none (ω is not the "
                            "derivative of any x), so the ring proofs of a position task do not apply; a pose "
                            "task's variant B is proved for any n by prove_any_n")
        if not self.square:
            raise TaskError(f"{what}: needs a non-redundant task (task dimension = number of coordinates); "
                            f"this task has dimension {self.k}, {self.model.robot.name} has n = {self.n} "
                            "coordinates (use cartesian-a, which handles redundancy)")

    def polynomial_forms(self, C_override: ca.SX | None = None) -> dict:
        """d = det J, adj = adj J, P = adjᵀHadj (H_c = P/d²), Q (C_c = Q/d³), G = adjᵀg (g_c = G/d),
        Fc = adjᵀF (f_c = Fc/d): polynomials in (cos, sin, q̇, π, κ) for the exact proofs.
        ``C_override`` replaces C_c's numerator (to show that a wrong C_c is caught)."""
        self._need_square("H_c = J⁻ᵀHJ⁻¹")
        m = self.model
        d = ca.det(self.J)
        adj = adjugate(self.J)
        P = ca.mtimes([adj.T, m.H, adj])
        Q = d * ca.mtimes([adj.T, m.C, adj]) - ca.mtimes([adj.T, m.H, adj, self.Jdot, adj])
        if C_override is not None:
            Q = C_override
        return {"d": d, "adj": adj, "P": P, "Q": Q, "G": ca.mtimes(adj.T, m.g), "Fc": ca.mtimes(adj.T, m.F)}

    def dynamics(self) -> ca.Function:
        """(q, qd, pi) -> H_c (k×k), C_c (k×k), g_c (k), f_c (k): eq. 3-42 (rational forms of
        :meth:`polynomial_forms`, the expressions the proofs decide)."""
        if "dynamics" not in self._f:
            m = self.model
            p = self.polynomial_forms()
            d = p["d"]
            self._fn("dynamics", [m.q, m.qd, m.pi], ["q", "qd", "pi"],
                     [p["P"] / d ** 2, p["Q"] / d ** 3, p["G"] / d, p["Fc"] / d], ["Hc", "Cc", "gc", "fc"])
        return self._f["dynamics"]

    # -- the laws -----------------------------------------------------------------------
    def law_expressions(self, variant: str, null_space: bool | None = None, deadzone: bool = False) -> dict:
        """Symbolic law of variant ``a`` or ``b`` (see the module docstring).

        Inputs: q, qd (n), xd, vd, ad (k: x_d, ẋ_d, ẍ_d), a (m), Lambda (k×k), Kd (n×n for A,
        k×k for B), mu0, wmin (damping), winv (n, the diagonal of W⁻¹), kn, qn (null-space
        posture gain and posture; only for a redundant arm in variant A).
        Outputs: tau (n), Yts (m: the adaptation direction Yᵀs_q, ȧ = −Γ·Yts), s (n for A, k for B),
        xt (x̃, k), w2 (w_J² = det(JW⁻¹Jᵀ)), mu2 (μ²), and for variant A also qdr, qddr (q̇_r, q̈_r:
        what the joint-space controller of the other adaptation laws is fed, eq. 3-41).

        ``deadzone``: one more input ``dz`` (the size of s, ≥ 0): the adaptation direction is formed
        with s_Δ, each component of s whose magnitude is below dz_i set to zero (the dead zone of
        §5.3, as the joint-space laws apply it to s; for B on the task-space s, Y_cᵀs_Δ = Yᵀ(J^#s_Δ))."""
        if variant not in VARIANTS:
            raise TaskError(f"variant: {variant!r} is not one of {', '.join(VARIANTS)}")
        m, n, k = self.model, self.n, self.k
        if variant == "b":
            self._need_square("variant B (Cartesian coordinates as generalized coordinates, §3.7B)", twist=True)
        if null_space is None:
            null_space = variant == "a" and n > k
        q, qd = m.q, m.qd
        xd, vd, ad = ca.SX.sym("xd", self.xdim), ca.SX.sym("vd", k), ca.SX.sym("ad", k)
        a = ca.SX.sym("a", m.m)
        Lam, Kd = ca.SX.sym("Lambda", k, k), ca.SX.sym("Kd", (n, n) if variant == "a" else (k, k))
        mu0, wmin, winv = ca.SX.sym("mu0"), ca.SX.sym("wmin"), ca.SX.sym("winv", n)
        kn, qn = ca.SX.sym("kn"), ca.SX.sym("qn", n)
        dz = ca.SX.sym("dz", n if variant == "a" else k)

        def dead(sv):
            if not deadzone:
                return sv
            return ca.vertcat(*[ca.if_else(ca.fabs(sv[i]) < dz[i], 0, sv[i]) for i in range(sv.shape[0])])
        J, x = self.J, self.x
        JW = J * ca.repmat(winv.T, k, 1)                    # J W⁻¹
        A0 = ca.mtimes(JW, J.T)
        w2 = ca.det(A0)
        u = 1 - w2 / (wmin * wmin)
        mu2 = ca.if_else(w2 < wmin * wmin, mu0 * mu0 * u * u, 0)
        Jp = ca.mtimes(JW.T, _inverse(A0 + mu2 * ca.SX.eye(k)))   # J^# (n×k)
        if self.orientation:
            Rd = ca.reshape(xd[3:12], 3, 3).T                  # row-major R_d
            xt = ca.vertcat(x - xd[:3], orientation_error(ca.mtimes(self.R, Rd.T)))
            wd = vd[3:6]
            Wx = ca.vertcat(ca.horzcat(0, -wd[2], wd[1]), ca.horzcat(wd[2], 0, -wd[0]), ca.horzcat(-wd[1], wd[0], 0))
            xd_rate = ca.vertcat(vd[:3], ca.reshape(ca.mtimes(Wx, Rd).T, 9, 1))   # d/dt x_d: Ṙ_d = [ω_d×]R_d
        else:
            xt = x - xd
            xd_rate = vd
        xdr = vd - ca.mtimes(Lam, xt)                        # eq. 3-45 (and 3-37's bracket)
        tau_hat, Yts = m.function("tau_hat"), m.function("Yts")
        if variant == "a":
            qdr = ca.mtimes(Jp, xdr)                          # eq. 3-37
            if null_space:
                qdr = qdr + ca.mtimes(ca.SX.eye(n) - ca.mtimes(Jp, J), -kn * (q - qn))
            # q̈_r = d/dt q̇_r exactly (q̇_r depends on q, x_d, ẋ_d)
            qddr = ca.jtimes(qdr, q, qd) + ca.jtimes(qdr, xd, xd_rate) + ca.jtimes(qdr, vd, ad)
            s = qd - qdr                                      # eq. 3-39
            tau = tau_hat(q, qd, qdr, qddr, a) - ca.mtimes(Kd, s)
            yts = Yts(q, qd, qdr, qddr, dead(s))
            s_out = s
        else:
            xdot = ca.mtimes(J, qd)
            sx = xdot - xdr                                   # eq. 3-46
            if self.orientation:
                # twist form: v̇_r = d/dt v_r exactly (e_o's rate is not ω − ω_d)
                xddr = ca.jtimes(xdr, q, qd) + ca.jtimes(xdr, xd, xd_rate) + ca.jtimes(xdr, vd, ad)
            else:
                xddr = ad - ca.mtimes(Lam, xdot - vd)
            qdr = ca.mtimes(Jp, xdr)
            qddr = ca.mtimes(Jp, xddr - ca.mtimes(self.Jdot, qdr))
            # F = Ĥ_c ẍ_r + Ĉ_c ẋ_r + ĝ_c + f̂_c − K_d s (3-44) and τ = JᵀF (3-48)
            tau = tau_hat(q, qd, qdr, qddr, a) - ca.mtimes(J.T, ca.mtimes(Kd, sx))
            yts = Yts(q, qd, qdr, qddr, ca.mtimes(Jp, dead(sx)))    # Y_cᵀs = Yᵀ J⁻¹ s (3-47)
            s_out = sx
        ins = [q, qd, xd, vd, ad, a, Lam, Kd, mu0, wmin, winv]
        names = ["q", "qd", "xd", "vd", "ad", "a", "Lambda", "Kd", "mu0", "wmin", "winv"]
        if null_space:
            ins += [kn, qn]
            names += ["kn", "qn"]
        outs, onames = [tau, yts, s_out, xt, w2, mu2], ["tau", "Yts", "s", "xt", "w2", "mu2"]
        if variant == "a":
            outs, onames = outs + [qdr, qddr], onames + ["qdr", "qddr"]
        return {"ins": ins, "in_names": names, "outs": outs, "out_names": onames,
                "null_space": null_space, "dz": dz if deadzone else None}

    def law(self, variant: str, null_space: bool | None = None) -> ca.Function:
        key = f"law_{variant}_{null_space}"
        if key not in self._f:
            e = self.law_expressions(variant, null_space)
            self._fn(key, e["ins"], e["in_names"], e["outs"], e["out_names"])
        return self._f[key]


# ------------------------------------------------------------------------------ proofs


def prove(cm: CartesianModel, C_override: ca.SX | None = None, budgets=None) -> list:
    """Exact checks of variant B's dynamics (list of :class:`roboadapt.symbolic.checks.CheckResult`):

    * ``cartesian_det_J_not_identically_zero`` — d ≢ 0 in the ring (so the cleared identities
      below imply the rational ones wherever J is invertible);
    * ``cartesian_Hc_symmetric`` — P − Pᵀ ≡ 0;
    * ``cartesian_Hcdot_minus_2Cc_skew_symmetric`` — d³(Ḣ_c − 2C_c) + (…)ᵀ ≡ 0 (§3.7B);
    * ``cartesian_dynamics_equal_joint_dynamics`` — d³[H_c ẍ + C_c ẋ + g_c + f_c − J⁻ᵀ(Hq̈ + Cq̇ + g + F)]
      ≡ 0 with ẍ = Jq̈ + J̇q̇ (eq. 3-42);
    * ``cartesian_law_form_equals_Hc_Cc_gc`` — the formula the generated law evaluates,
      J⁻ᵀ τ̂(q, q̇, J⁻¹ẋ_r, J⁻¹(ẍ_r − J̇J⁻¹ẋ_r)) (Newton–Euler form when the model has one), written
      out here undamped, equals H_c ẍ_r + C_c ẋ_r + g_c + f_c, cleared by d³.  It proves the formula,
      not the emitted expression graph (which has the damped pseudo-inverse): the tests check that
      graph against this formula numerically.

    Needs a model with the Lagrangian H, C (n ≤ 4); past the budgets a check is sampled and says so."""
    from .checks import _Checker
    m = cm.model
    if not m.lagrangian:
        raise TaskError(f"exact Cartesian proofs need the Lagrangian model (n ≤ 4); {m.robot.name} has n = {m.n}")
    p = cm.polynomial_forms(C_override)
    d, adj, P, Q, G, Fc = p["d"], p["adj"], p["P"], p["Q"], p["G"], p["Fc"]
    q, qd, qdd, pi = m.q, m.qd, m.qdd, m.pi
    ck = _Checker(m, budgets=budgets)
    out = []
    k = cm.k
    ddot = ca.jtimes(d, q, qd)
    Pdot = _mat_rate(P, q, qd)
    N3 = d * Pdot - 2 * ddot * P - 2 * Q
    # d ≢ 0: its normal form is not the zero polynomial
    r = ck.exact_or_sampled("cartesian_det_J", [q], ["q"], [d])
    holds = (not r.holds) if r.method == "exact" else None
    from .checks import CheckResult
    out.append(CheckResult("cartesian_det_J_not_identically_zero", holds, r.method,
                           "det J has a nonzero normal form" if holds else r.detail))
    out.append(ck.exact_or_sampled("cartesian_Hc_symmetric", [q, pi], ["q", "pi"], [P - P.T]))
    out.append(ck.exact_or_sampled("cartesian_Hcdot_minus_2Cc_skew_symmetric", [q, qd, pi], ["q", "qd", "pi"],
                                   [N3 + N3.T]))
    xdd = ca.mtimes(cm.J, qdd) + ca.mtimes(cm.Jdot, qd)
    xdot = ca.mtimes(cm.J, qd)
    lhs = d * ca.mtimes(P, xdd) + ca.mtimes(Q, xdot) + d * d * (G + Fc)
    rhs = d * d * ca.mtimes(adj.T, ca.mtimes(m.H, qdd) + ca.mtimes(m.C, qd) + m.g + m.F)
    out.append(ck.exact_or_sampled("cartesian_dynamics_equal_joint_dynamics", [q, qd, qdd, pi],
                                   ["q", "qd", "qdd", "pi"], [lhs - rhs]))
    # the implemented form: τ̂ is affine in (q̇_r, q̈_r); with r0 = τ̂(q, q̇, 0, 0) and
    # L(u, v) = τ̂(q, q̇, u, v) − r0, d²L(J⁻¹ẋ_r, J⁻¹(ẍ_r − J̇J⁻¹ẋ_r)) = L(d·adj ẋ_r, adj(dẍ_r − J̇ adj ẋ_r))
    xr1, xr2 = ca.SX.sym("xdr", k), ca.SX.sym("xddr", k)
    torque = m.rnea if m.rnea is not None else (ca.mtimes(m.H, m.qddr) + ca.mtimes(m.C, m.qdr) + m.g + m.F)
    zero = ca.SX.zeros(m.n, 1)
    r0 = ca.substitute(torque, ca.vertcat(m.qdr, m.qddr), ca.vertcat(zero, zero))
    u = d * ca.mtimes(adj, xr1)
    v = ca.mtimes(adj, d * xr2 - ca.mtimes(cm.Jdot, ca.mtimes(adj, xr1)))
    L = ca.substitute(torque, ca.vertcat(m.qdr, m.qddr), ca.vertcat(u, v)) - r0
    impl = ca.mtimes(adj.T, L + d * d * r0)                    # d³ J⁻ᵀ τ̂
    thesis = d * ca.mtimes(P, xr2) + ca.mtimes(Q, xr1) + d * d * (G + Fc)
    out.append(ck.exact_or_sampled("cartesian_law_form_equals_Hc_Cc_gc", [q, qd, xr1, xr2, pi],
                                   ["q", "qd", "xdr", "xddr", "pi"], [impl - thesis]))
    return out


# ------------------------------------------------------------------------------ any-n proof


def _cartesian_alphabet():
    """Letters of the any-n proof: K = J⁻¹ (Kt = Kᵀ), Jd = J̇, H (symmetric) and Hd = Ḣ, C, N (skew),
    G (g), X1, X2 (ẋ_r, ẍ_r).  Derivatives: D(K) = −K J̇ K (from d/dt(KJ) = 0), D(H) = Ḣ."""
    from .noncommutative import Alphabet, NC
    tr = {"K": ("Kt", 1), "Kt": ("K", 1), "Jd": ("Jdt", 1), "Jdt": ("Jd", 1), "H": ("H", 1), "Hd": ("Hd", 1),
          "C": ("Ct", 1), "Ct": ("C", 1), "N": ("N", -1), "G": ("Gt", 1), "Gt": ("G", 1),
          "X1": ("X1t", 1), "X1t": ("X1", 1), "X2": ("X2t", 1), "X2t": ("X2", 1)}
    al = Alphabet(tr)
    L = al.letter
    al.derivative.update({"K": -(L("K") * L("Jd") * L("K")), "Kt": -(L("Kt") * L("Jdt") * L("Kt")),
                          "H": L("Hd")})
    return al, L, NC


def law_form_nc():
    """The force the generated variant-B law evaluates, as an element of the free algebra:
    F = J⁻ᵀ τ̂(q, q̇, q̇_r, q̈_r) with τ̂ = H q̈_r + C q̇_r + g (the joint-space Slotine–Li torque,
    eq. 3-11) at q̇_r = J⁻¹ẋ_r, q̈_r = J⁻¹(ẍ_r − J̇J⁻¹ẋ_r) (written with letters, so for every n)."""
    al, L, NC = _cartesian_alphabet()
    K, Kt, H, C, Jd, G, X1, X2 = (L(x) for x in ("K", "Kt", "H", "C", "Jd", "G", "X1", "X2"))
    qdr = K * X1
    qddr = K * (X2 - Jd * K * X1)
    return Kt * (H * qddr + C * qdr + G)


def prove_any_n(cm: "CartesianModel | None" = None, Cc_override=None, budgets=None, law_override=None) -> list:
    """Exact proofs of the Cartesian skew property for every n (thesis §3.7B), in the free algebra of
    :mod:`roboadapt.symbolic.noncommutative` (letters = matrices of any size, no commutation used):

    * ``cartesian_law_Hc_Cc_any_n`` — the law form (:func:`law_form_nc`) is H_c ẍ_r + C_c ẋ_r + g_c
      with H_c = J⁻ᵀHJ⁻¹, C_c = J⁻ᵀ(C − HJ⁻¹J̇)J⁻¹ (eq. 3-42/3-44), read off as the coefficients of
      ẍ_r and ẋ_r, and nothing else is left (F − H_cẍ_r − C_cẋ_r − g_c reduces to 0); the law form is a
      transcription of what the generated law evaluates (``law_override`` replaces it, for tests;
      ``Cc_override``, an element of the algebra, replaces C_c from here on);
    * ``cartesian_skew_identity_any_n`` — Ḣ_c − 2C_c = J⁻ᵀ(Ḣ − 2C)J⁻¹ + (A − Aᵀ), A = J⁻ᵀHJ⁻¹J̇J⁻¹,
      for every invertible J and symmetric H (Ḣ_c by Leibniz' rule with d/dt J⁻¹ = −J⁻¹J̇J⁻¹);
    * ``cartesian_Hcdot_minus_2Cc_skew_any_n`` — for every C with Ḣ − 2C = N skew (C = ½(Ḣ − N)):
      (Ḣ_c − 2C_c) + (Ḣ_c − 2C_c)ᵀ ≡ 0;
    * ``Hdot_minus_2C_skew_symmetric`` (given ``cm``) — the joint-space premise, Ḣ − 2C skew for
      C = eq. 2-4 of every symmetric n×n H, proved as ``roboadapt check`` proves it for large robots
      (:func:`roboadapt.symbolic.checks._lemma_proof`, ∂H_ij/∂q_k as free symbols).

    Together: the Cartesian H_c, C_c of this robot have Ḣ_c − 2C_c skew wherever J is invertible,
    without expanding J⁻¹.  What is *not* proved here: that the emitted CasADi graph (damped J^#,
    Newton–Euler τ̂) evaluates this formula; that is checked numerically by the tests, and the
    link between the Newton–Euler C and eq. 2-4 is ``roboadapt check``'s
    ``newton_euler_equals_lagrangian``."""
    import time
    from fractions import Fraction

    from .checks import CheckBudgets, CheckResult, _lemma_proof
    al, L, NC = _cartesian_alphabet()
    K, Kt, H, Hd, C, N, Jd, Jdt = (L(x) for x in ("K", "Kt", "H", "Hd", "C", "N", "Jd", "Jdt"))
    out = []
    t0 = time.perf_counter()
    F = law_form_nc() if law_override is None else law_override
    Hc_law, Cc_law = F.right_coefficient("X2"), F.without(["X2"]).right_coefficient("X1")
    gc_law = F.without(["X1", "X2"])
    Hc = Kt * H * K
    Cc_thesis = Kt * C * K - Kt * H * K * Jd * K
    Cc = Cc_law if Cc_override is None else Cc_override
    rest = F - (Hc_law * L("X2") + Cc_law * L("X1") + gc_law)     # terms the three coefficients missed
    r1 = (Hc_law - Hc, Cc - Cc_thesis, gc_law - Kt * L("G"), rest)
    ok1 = all(r.is_zero() for r in r1)
    out.append(CheckResult("cartesian_law_Hc_Cc_any_n", ok1, "exact",
                           "free algebra: J⁻ᵀτ̂(q, q̇, J⁻¹ẋ_r, J⁻¹(ẍ_r − J̇J⁻¹ẋ_r)) = J⁻ᵀHJ⁻¹ ẍ_r + "
                           "J⁻ᵀ(C − HJ⁻¹J̇)J⁻¹ ẋ_r + J⁻ᵀg" + ("" if ok1 else
                           f" does not hold: residual terms {sum(len(r) for r in r1)}"), time.perf_counter() - t0))
    t0 = time.perf_counter()
    X = Hc.rate() - 2 * Cc
    A = Kt * H * K * Jd * K
    r2 = X - (Kt * (Hd - 2 * C) * K + A - A.T)
    out.append(CheckResult("cartesian_skew_identity_any_n", r2.is_zero(), "exact",
                           "free algebra: Ḣ_c − 2C_c − [J⁻ᵀ(Ḣ − 2C)J⁻¹ + A − Aᵀ] reduces to 0 "
                           f"({len(X)} terms in Ḣ_c − 2C_c)" if r2.is_zero() else
                           f"free algebra: Ḣ_c − 2C_c − [J⁻ᵀ(Ḣ − 2C)J⁻¹ + A − Aᵀ] leaves {len(r2)} term(s): {r2!r}",
                           time.perf_counter() - t0))
    t0 = time.perf_counter()
    half = Fraction(1, 2) * (Hd - N)
    Xs = X.substitute({"C": half, "Ct": half.T})
    r3 = Xs + Xs.T
    out.append(CheckResult("cartesian_Hcdot_minus_2Cc_skew_any_n", r3.is_zero(), "exact",
                           "free algebra, for every C with Ḣ − 2C skew: (Ḣ_c − 2C_c) + (…)ᵀ reduces to 0"
                           if r3.is_zero() else
                           f"free algebra: (Ḣ_c − 2C_c) + (…)ᵀ leaves {len(r3)} term(s): {r3!r}",
                           time.perf_counter() - t0))
    if cm is not None:
        t0 = time.perf_counter()
        budgets = budgets or CheckBudgets.from_env()
        ok, detail = _lemma_proof(cm.n, "skew", budgets, budgets.ring(time.monotonic() + budgets.per_check))
        out.append(CheckResult("Hdot_minus_2C_skew_symmetric", ok, "exact (by construction)" if ok is not None
                               else "not decided",
                               f"joint space, n = {cm.n}: (Ḣ−2C) + (Ḣ−2C)ᵀ ≡ 0 for C = eq. 2-4 of every symmetric H "
                               f"({detail})", time.perf_counter() - t0))
    return out
