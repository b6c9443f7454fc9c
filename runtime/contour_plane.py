"""Force specification on a plane in space: the Python truth model of thesis §8.3.2 / §8.4.3 for a
spatial robot whose grip point slides on a rigid, unilateral plane.

A mechanism document with ``planar: false`` and one ``contour`` whose shape is ``plane:`` (see
``docs/mechanisms.md``) has two degrees of freedom on the surface, the in-plane coordinates
σ = (σ₁, σ₂); with the normal coordinate y the contact has three, as many as the robot's joints.
Everything is built by CasADi from the robot's own model (H, C, C q̇ + g + F) and kinematics
(the grip point p(q)); nothing is re-derived by hand.  This generalizes the partitions of
:mod:`roboadapt.runtime.contour_control` (a planar curve, x ∈ R) to x = σ ∈ R², y ∈ R.

**Coordinates.**  p = p₀ + σ₁a₁ + σ₂a₂ + y n, with (a₁, a₂) the plane's orthonormal in-plane axes
and n = −ν the unit normal pointing *into the wall* (ν, the document's normal, points into free
space): y = 0 on the surface, y < 0 in free space, and r_n > 0 is the robot pushing on the wall
(the sign convention of the planar contour).  With A = [a₁ a₂ n] (constant, orthogonal):
ξ = (σ₁, σ₂, y) = Aᵀ(p − p₀), J = Aᵀ J_p, J̇ = Aᵀ J̇_p (no curvature terms: a plane is flat).

**Dynamics in ξ** (eq. 8-19): M = J⁻ᵀ H J⁻¹, C_ξ = J⁻ᵀ(C − H J⁻¹J̇)J⁻¹ (the Cartesian
factorization of §3.7, so Ṁ − 2C_ξ is skew when Ḣ − 2C is), b = J⁻ᵀ(C q̇ + g + F) − M J̇ q̇
(= C_ξ ξ̇ + J⁻ᵀ(g + F)).  Partitions: M₁₁ = M[0:2, 0:2] (2 × 2), M₁₂ = M[0:2, 2], M₂₁ = M₁₂ᵀ
(1 × 2), M₂₂ = M[2, 2]; b₁ = b[0:2], b₂ = b[2].  On the surface M₁₁ = ZᵀHZ is the integrated
model's M(σ) (eq. 8-3; Z = J⁻¹[e₁ e₂]); the tests check it.

**Motion law along the plane** (eq. 8-20, 8-22 with x ∈ R²): z₁ᵀτ = F_x (2 rows),

* computed torque: F_x = M₁₁u + b₁ + r_f, u = σ̈_d − K₁σ̃̇ − K₂σ̃ (scalar gains), so σ̈ = u;
* adaptive (eq. 8-8–8-10 on the two in-plane coordinates): s = σ̃̇ + λσ̃, σ̇_r = σ̇_d − λσ̃,
  F_x = Y π̂ − K_d s + r_f with Y π = M₁₁σ̈_r + C₁₁σ̇_r + (b₁ − C₁₁σ̇), C₁₁ = C_ξ[0:2, 0:2];
  on the surface (ẏ = 0) this is M σ̈_r + C_θ σ̇_r + g_θ + F_θ with Ṁ₁₁ − 2C₁₁ skew (a principal
  block of a skew matrix), linear in the robot's standard parameters; π̂̇_U = −Γ Y_Uᵀ s, forward
  Euler at the controller period.

**Force specification** (eq. 8-13, 8-25–8-28 with the matrix partitions): the normal row

    F_y = ε − k₃ẏ + b₂ + M₂₁M₁₁⁻¹(F_x − b₁ − r_f),   τ = Jᵀ(F_x, F_y),

so that the model's contact force r_n = F_y − b₂ − M₂₁M₁₁⁻¹(F_x − b₁ − r_f) + k₃ẏ equals ε on
the surface, and off it ÿ + k₀ẏ = ε₀ (without friction; the friction compensation r_f, which the
controller applies also in flight since it cannot tell contact, adds −wᵀr_f/m_y) with k₃ = m_y k₀, ε = m_y ε₀,
m_y = M₂₂ − M₂₁M₁₁⁻¹M₁₂ (the Schur complement; the scalar M₂₂ − M₁₂²/M₁₁ of the planar case).

**Friction on the plane.**  Coulomb friction of coefficient μ opposes the sliding *velocity
direction* in the plane: the controller's model is r_f = μ ε σ̇ / max(|σ̇|, v_eps) (a vector of
magnitude μ ε once |σ̇| ≥ v_eps, linear below: the smoothing of the planar contour's sgn).  The
axes are orthonormal, so σ̇ is the physical sliding velocity and r_f the physical force.

**Contact guarantee** (§8.4.3C with norms): with ‖d_x‖₂ ≤ D_x and |d_y| ≤ D_y the contact force
r_n = ε + d_y − M₂₁M₁₁⁻¹d_x (eq. 8-32) stays positive when ε ≥ D_y + ‖M₁₁⁻¹M₁₂‖₂ D_x (Cauchy–
Schwarz; the bound is attained by d_x along M₁₁⁻¹M₁₂).  :func:`check_plane_guarantee` checks it on
a 21 × 21 grid of the declared σ box (surface, rest, the nominal model).

The §8.3.2 force-sensor option is the planar contour's (``sensor: {period, alpha}``).
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from roboadapt.symbolic.description import float_value
from roboadapt.symbolic.integrated import IntegratedModel
from roboadapt.symbolic.mechanism import base_rotation, newton, robot_point_function

from .contour_control import (SINGULAR_TOL, ContourConfigError, _configure_law, _ForceSensing, _parse_sensor,
                              _positive, singular_jacobian)

#: points per in-plane coordinate of the contact-guarantee grid
GUARANTEE_GRID = 21


def is_plane_mechanism(mech) -> bool:
    """True for a spatial mechanism whose one constraint is a plane contour."""
    return any(k.kind == "contour" and k.shape == "plane" for k in mech.constraints)


def _plane_contour(im: IntegratedModel):
    mech = im.mech
    ks = [k for k in mech.constraints if k.kind == "contour" and k.shape == "plane"]
    if len(ks) != 1 or len(mech.constraints) != 1 or len(mech.robots) != 1:
        raise ContourConfigError("constraints", "the plane contact controller needs exactly one plane contour held "
                                                "by one robot (and nothing else)")
    return ks[0]


class PlaneContourModel:
    """The ξ = (σ₁, σ₂, y) coordinates and dynamics of a one-robot plane contact (module docstring)."""

    def __init__(self, im: IntegratedModel):
        self.im = im
        k = self.k = _plane_contour(im)
        mech = im.mech
        pr = self.pr = mech.robots[k.grip.robot]
        model = self.model = im.terms[0].model
        n = self.n = model.n
        self.mu = float_value(k.friction, mech.constant_values) if k.friction is not None else 0.0
        pl = k.plane
        self.p0 = np.array(pl["point"], float)
        self.nu = np.array(pl["normal"], float)
        self.A = np.column_stack([pl["axes"][0], pl["axes"][1], -self.nu])      # [a1 a2 n], n into the wall
        q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
        sdr, sddr = ca.SX.sym("sdr", 2), ca.SX.sym("sddr", 2)
        pi = ca.SX.sym("pi", model.pi.numel())
        p_r, _ = robot_point_function(pr.robot, k.grip.body, k.grip.point, dims=3)(q)
        R = ca.DM(base_rotation(mech, pr))
        t = ca.DM([float_value(x, mech.constant_values) for x in pr.xyz])
        p = ca.mtimes(R, p_r) + t
        At = ca.DM(self.A.T)
        Jp = ca.jacobian(p, q)
        J = ca.mtimes(At, Jp)
        Jdot = ca.horzcat(*[ca.jtimes(J[:, j], q, qd) for j in range(n)])
        xi = ca.mtimes(At, p - ca.DM(self.p0))
        Jinv = ca.inv(J)
        H = model.function("H")(q, pi)
        Cq = model.function("C")(q, qd, pi)
        bias = model.function("plant_bias")(q, qd, pi)         # C q̇ + g + F_fr
        M = ca.mtimes([Jinv.T, H, Jinv])
        Cx = ca.mtimes([Jinv.T, Cq - ca.mtimes([H, Jinv, Jdot]), Jinv])
        b = ca.mtimes(Jinv.T, bias) - ca.mtimes([M, Jdot, qd])
        xid = ca.mtimes(J, qd)
        C11 = Cx[0:2, 0:2]
        ypi = ca.mtimes(M[0:2, 0:2], sddr) + ca.mtimes(C11, sdr) + (b[0:2] - ca.mtimes(C11, xid[0:2]))
        self.f_quant = ca.Function("plane_quantities", [q, qd, pi], [M, b, J, Cx, xi, xid],
                                   ["q", "qd", "pi"], ["M", "b", "J", "Cx", "xi", "xid"])
        self.f_Y = ca.Function("plane_Y", [q, qd, sdr, sddr], [ca.jacobian(ypi, pi)], ["q", "qd", "sdr", "sddr"],
                               ["Y"])
        self.f_grip = ca.Function("plane_grip", [q], [p, Jp], ["q"], ["p", "Jp"])
        self.pi_nominal = model.pi_nominal.copy()
        self.unknown = [i for i, prm in enumerate(model.params) if prm.unknown and not pr.known]
        c1, c2 = mech.coordinates[k.coordinate], mech.coordinates[k.coordinate2]
        self.ranges = (tuple(c1.range), tuple(c2.range))
        self.coordinate_names = (c1.name, c2.name)

    # ------------------------------------------------------------------ evaluation
    def measure(self, q, qd):
        """(σ (2), y, σ̇ (2), ẏ) from the joints: ξ = Aᵀ(p − p₀), ξ̇ = J q̇ (no Newton: the plane is flat)."""
        *_, xi, xid = self.evaluate(q, qd, self.pi_nominal)
        return xi[:2], float(xi[2]), xid[:2], float(xid[2])

    def evaluate(self, q, qd, pi):
        """(M, b, J, C_ξ, ξ, ξ̇) at the parameters π, as numpy arrays (the controller's one path)."""
        M, b, J, Cx, xi, xid = self.f_quant(q, qd, pi)
        return (np.array(M), np.array(b).ravel(), np.array(J), np.array(Cx), np.array(xi).ravel(),
                np.array(xid).ravel())

    def quantities(self, q, qd, pi):
        """(M (3 × 3), b (3), J (3 × 3), C_ξ (3 × 3)) of the module docstring at the parameters π."""
        return self.evaluate(q, qd, pi)[:4]

    def regressor(self, q, qd, sdr, sddr):
        """Y (2 × n_π) with Y π = M₁₁σ̈_r + C₁₁σ̇_r + b₁ − C₁₁σ̇ (the adaptive law's rows)."""
        return np.array(self.f_Y(q, qd, sdr, sddr))

    def point_q(self, sigma, y, q_seed):
        """Joints that put the grip point at p₀ + σ₁a₁ + σ₂a₂ + y n (Newton from ``q_seed``)."""
        target = self.p0 + self.A @ np.array([sigma[0], sigma[1], y], float)

        def res(qq):
            p, Jp = self.f_grip(qq)
            return np.array(p).ravel() - target, np.array(Jp)
        qq, ok, nr = newton(res, np.asarray(q_seed, float))
        if not ok:
            raise RuntimeError(f"plane contact: no joint solution for σ = {list(sigma)}, y = {y} "
                               f"(|residual| = {nr:.2e})")
        return qq

    def shaping(self, q, pi=None):
        """(m_y, M₁₁⁻¹M₁₂ (2)) at rest at ``q``: m_y = M₂₂ − M₂₁M₁₁⁻¹M₁₂ (eq. 8-27 with partitions)."""
        M, *_ = self.quantities(q, np.zeros(self.n), self.pi_nominal if pi is None else pi)
        w = np.linalg.solve(M[:2, :2], M[:2, 2])
        return float(M[2, 2] - M[2, :2] @ w), w


def check_plane_guarantee(cm: PlaneContourModel, force: dict, path: str = "contour") -> dict:
    """§8.4.3C on a plane: ε ≥ D_y + ‖M₁₁⁻¹M₁₂‖₂ D_x (‖d_x‖₂ ≤ D_x) over a GUARANTEE_GRID² grid of the
    declared σ box (surface, rest, nominal model).  Returns the worst margin and where; raises
    :class:`ContourConfigError` (``contour.epsilon: …``) when the margin is negative somewhere."""
    Dx = _positive(force, "D_x", path, 0.0, allow_zero=True)
    Dy = _positive(force, "D_y", path, 0.0, allow_zero=True)
    key = "epsilon0" if "epsilon0" in force else "epsilon"
    worst = (math.inf, None, None, None)
    q_prev = None
    g1, g2 = (np.linspace(*r, GUARANTEE_GRID) for r in cm.ranges)
    for i, a in enumerate(g1):
        for bb in (g2 if i % 2 == 0 else g2[::-1]):
            q = cm.im.solve_q([a, bb], q_prev)
            q_prev = q
            my, w = cm.shaping(q)
            eps = my * float(force[key]) if key == "epsilon0" else float(force[key])
            need = Dy + float(np.linalg.norm(w)) * Dx
            if eps - need < worst[0]:
                worst = (eps - need, (float(a), float(bb)), eps, need)
    if worst[0] < 0:
        n1, n2 = cm.coordinate_names
        raise ContourConfigError(f"{path}.{key}", f"below the contact guarantee of §8.4.3C: at ({n1}, {n2}) = "
                                 f"({worst[1][0]:.4g}, {worst[1][1]:.4g}) the nominal force is {worst[2]:.4g} N but "
                                 f"D_y + |M11^-1 M12| D_x = {worst[3]:.4g} N (contact may be lost)")
    return {"margin": worst[0], "at": worst[1], "epsilon": worst[2], "needed": worst[3]}


class PlaneContourController(_ForceSensing):
    """One sample of the plane-contact controller (module docstring): measure ξ, F_x (2: computed torque
    or adaptive), F_y (force specification), τ = Jᵀ(F_x, F_y).  Same configuration keys as
    :class:`~roboadapt.runtime.contour_control.ContourController`; the desired σ_d, σ̇_d, σ̈_d are 2-vectors."""

    def __init__(self, cm: PlaneContourModel, law: str, gains: dict, force: dict, dt: float, pi=None):
        self.cm, self.law, self.dt = cm, law, float(dt)
        self.pi = np.array(cm.pi_nominal if pi is None else pi, float)
        _configure_law(self, law, gains, force)
        self.guarantee = check_plane_guarantee(cm, force) if ("D_x" in force or "D_y" in force) else None
        #: (D_x, D_y) when stated: every sample then also records the guarantee's margin at its state,
        #: ε − (D_y + ‖M₁₁⁻¹M₁₂‖D_x) (``last["margin"]``; the generated C returns a status when it is < 0)
        self.bounds = ((_positive(force, "D_x", "contour", 0.0, allow_zero=True),
                        _positive(force, "D_y", "contour", 0.0, allow_zero=True))
                       if ("D_x" in force or "D_y" in force) else None)
        self.sensor = _parse_sensor(force)
        self.delta_hat = 0.0
        self._window: list[float] = []
        self.last: dict = {}
        self.status, self.singular_samples = "ok", 0
        self.tau_last = np.zeros(cm.n)

    def step(self, q, qd, x_d, xd_d, xdd_d):
        """τ (n) for the measured (q, q̇) and the desired σ_d(t), σ̇_d, σ̈_d (2-vectors)."""
        cm = self.cm
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        x_d, xd_d, xdd_d = (np.asarray(v, float).reshape(2) for v in (x_d, xd_d, xdd_d))
        M, b, J, Cx, xi, xid = cm.evaluate(q, qd, self.pi)
        if singular_jacobian(J, SINGULAR_TOL) or not (np.all(np.isfinite(M)) and np.all(np.isfinite(b))):
            self.status, self.singular_samples = "singular", self.singular_samples + 1
            return self.tau_last.copy()
        sig, y, sigd, yd = xi[:2], float(xi[2]), xid[:2], float(xid[2])
        M11 = M[:2, :2]
        w = np.linalg.solve(M11, M[:2, 2])            # M₁₁⁻¹M₁₂ (M₂₁M₁₁⁻¹ = wᵀ: M symmetric)
        my = float(M[2, 2] - M[2, :2] @ w)
        k3 = my * self.k0
        eps = my * self.eps_value if self.eps_key == "epsilon0" else self.eps_value
        r_f = cm.mu * eps * sigd / max(float(np.linalg.norm(sigd)), self.v_eps)
        e, ed = sig - x_d, sigd - xd_d
        if self.law == "computed-torque":
            u = xdd_d - self.K1 * ed - self.K2 * e
            Fx = M11 @ u + b[:2] + r_f
            s = ed
        else:
            s = ed + self.lam * e
            sdr, sddr = xd_d - self.lam * e, xdd_d - self.lam * ed
            Y = cm.regressor(q, qd, sdr, sddr)
            Fx = Y @ self.pi - self.Kd * s + r_f
            if self.Gamma and cm.unknown:
                U = cm.unknown
                self.pi[U] = self.pi[U] - self.dt * self.Gamma * (Y[:, U].T @ s)
        eps_cmd = eps - self.delta_hat
        Fy = eps_cmd - k3 * yd + b[2] + float(w @ (Fx - b[:2] - r_f))
        tau = J.T @ np.array([Fx[0], Fx[1], Fy])
        self.last = {"sig": sig, "y": y, "sigd": sigd, "yd": yd, "e": e, "s": s, "eps": eps, "eps_cmd": eps_cmd,
                     "k3": k3, "m_y": my, "ratio": w, "r_f": r_f, "Fx": Fx, "Fy": Fy, "J": J, "M": M, "b": b}
        if self.bounds is not None:
            self.last["margin"] = eps - (self.bounds[1] + float(np.linalg.norm(w)) * self.bounds[0])
        self.status, self.tau_last = "ok", np.array(tau, float)
        return tau
