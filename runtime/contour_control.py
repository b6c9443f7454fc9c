"""Contour following with force specification: the Python truth model of thesis §8.3.2 and §8.4.3.

A mechanism document with one ``contour`` constraint (one planar robot whose grip point must stay
on a rigid, *unilateral* curve) has one degree of freedom on the surface, the curve parameter σ.
§8.4.3 adds the normal coordinate y and controls both.  Every quantity below is built by CasADi
from the robot's own model (H, C q̇ + g + F) and kinematics (the grip point p(q)) and from the
contour's geometry r(σ); nothing is re-derived by hand.

**Coordinates** (§8.4.3A; our reading, written out).  The grip point is written
p = r(σ) + y n(σ), with n the unit normal pointing *into the wall* (n = −ν, ν the normal into
free space of ``symbolic/integrated.py``).  So y = 0 on the surface, y < 0 in free space, y > 0
would be penetration, and a positive normal force r_n is the robot pushing on the wall: this is
the sign the thesis needs for eq. 8-28 to read "a unit mass falling onto a floor under gravity
ε₀".  The tangential coordinate is the curve parameter σ as written (the document's coordinate):
it is the thesis's arc length x on a line, and x = R φ on the bundled circle; r_f and M₁₁ are
conjugate to σ (a physical friction force f becomes |r′(σ)| f).  With ξ = (σ, y):

* ṗ = A ξ̇ with A = [r′ + y n′, n]; the thesis's Jacobian is J = A⁻¹ J_p (ξ̇ = J q̇), and the
  "J̇q̇" term of ξ̈ = J q̈ + J̇q̇ is A⁻¹(J̇_p q̇ − Ȧξ̇), Ȧξ̇ = (r″ + y n″)σ̇² + 2n′σ̇ẏ;
* M = J⁻ᵀ H J⁻¹ (entries M₁₁, M₁₂ = M₂₁, M₂₂) and b = J⁻ᵀ(C q̇ + g + F_fr) − M J̇q̇ (eq. 8-19);
* the contact's generalized force on the surface r = Aᵀ f (f: the force the robot exerts on the
  wall, world frame): r₂ = r_n (N), r₁ = r_f (friction, conjugate to σ).

On the surface, M₁₁ = ZᵀHZ equals the integrated model's M(σ) (eq. 8-3; Z = J⁻¹e₁), and
b₁ = C_θσ̇ + g_θ + F_θ; the tests check both against ``symbolic/integrated.py``.

**Motion law along the contour** (eq. 8-20, 8-22): z₁ᵀτ = F_x with

* computed torque: F_x = M₁₁u + b₁ + r_f, u = σ̈_d − k₁σ̃̇ − k₂σ̃ (eq. 8-22, so σ̈ = u, eq. 8-23);
* adaptive (the "adaptive form" §8.4.3B points to, eq. 8-8–8-10 on this 1-DOF mechanism):
  s = σ̃̇ + λσ̃, σ̇_r = σ̇_d − λσ̃, F_x = Y π̂ − k_d s + r_f with
  Y π = M₁₁σ̈_r + ½Ṁ₁₁σ̇_r + (b₁ − ½Ṁ₁₁σ̇), and π̂̇_U = −Γ Y_Uᵀ s on the unknown standard
  parameters U.  On the surface b₁ − ½Ṁ₁₁σ̇ = g_θ + F_θ (C_θ = ½Ṁ for one coordinate, eq. 8-16),
  so Y π is exactly M θ̈_r + C θ̇_r + g of eq. 8-9; it is linear in the standard parameters, which
  we adapt directly (a non-minimal set: V of eq. 8-11 works with any linear parametrization; only
  the identifiable combinations can converge).  Forward Euler at the controller period.

**Force specification** (eq. 8-13, 8-14, 8-25): the normal row z₂ᵀτ = F_y is chosen so that the
model's static equilibrium r_n = z₂ᵀτ − b₂ − M₂₁M₁₁⁻¹(z₁ᵀτ − b₁ − r_f) (eq. 8-13 of §8.4.3) gives
r_n = ε:  F_y = ε − k₃ẏ + b₂ + M₂₁M₁₁⁻¹(F_x − b₁ − r_f).  For computed torque this is eq. 8-25
(F_x − b₁ − r_f = M₁₁u), for the adaptive law it uses the estimated model.  Our readings:

* the damping term: the thesis says "(−k₃ẏ) added to the left side of (8-25)", but only −k₃ẏ on
  the *right* side of z₂ᵀτ = … gives eq. 8-26b/8-27 (and eq. 8-26b prints −M₂₁u where the
  substitution needs +M₂₁u); we use the sign that yields eq. 8-27;
* ``epsilon0``/``k0``: k₃ = m_y k₀ and ε = m_y ε₀ with m_y = M₂₂ − M₁₂²/M₁₁ (eq. 8-28), so off the
  surface ÿ + k₀ẏ = ε₀; a constant ``epsilon`` (N) may be given instead (k₃ still m_y k₀);
* Coulomb friction: the controller's model is r_f = μ|r′(σ)| ε sgn(σ̇) (the friction the nominal
  normal force would cause), with sgn smoothed linearly over |σ̇| < ``v_eps``;
* τ = Jᵀ(F_x, F_y) ("τ from F through the Jacobian": J⁻ᵀτ = (z₁ᵀτ, z₂ᵀτ)).

**Contact guarantee** (§8.4.3C): with |d_x| < D_x, |d_y| < D_y the contact force is
r_n = ε + d_y − M₁₁⁻¹M₂₁d_x (eq. 8-32) and stays positive when ε ≥ D_y + |M₁₁⁻¹M₂₁| D_x (the thesis
prints M₁₁⁻¹M₂₁D_x; d_x may have either sign, so the bound needs its absolute value).  When the user
states D_x, D_y, :func:`check_contact_guarantee` checks it over the coordinate's declared range (at
201 points of the surface, y = 0, the controller's nominal model) and refuses a config that
violates it with ``contour.epsilon: …`` (or ``contour.epsilon0``).

**Force-sensor option** (§8.3.2 "uncertainty cancellation"): with ``sensor: {period, alpha}`` the
controller receives the measured normal force each sample; every ``period`` samples it averages
r_n,meas − ε_cmd over the window (the part of the contact force its model does not explain:
d_y − M₁₁⁻¹M₂₁d_x in eq. 8-32), low-passes it into δ̂ ← (1 − α)δ̂ + α·mean, and commands
ε_cmd = ε − δ̂ so that the real contact force becomes ε.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from roboadapt.codegen.contour_c import DEFAULTS as _C_DEFAULTS
from roboadapt.symbolic.description import float_value
from roboadapt.symbolic.integrated import IntegratedModel
from roboadapt.symbolic.mechanism import constraint_geometry, newton, robot_point_function



#: the generated step's default relative threshold of det J (``codegen.contour_c.DEFAULTS``)
SINGULAR_TOL = _C_DEFAULTS["singular_tol"]


def singular_jacobian(J, tol: float) -> bool:
    """The generated step's ``ERR_SINGULAR`` test, for the Python controllers: |det J| below
    ``tol``·max|J_ij|ⁿ (n = J's size), or J not finite.  Where it holds, a controller returns the last
    good torque and leaves its state untouched (``status = "singular"``), as the C does."""
    J = np.asarray(J, float)
    if not np.all(np.isfinite(J)):
        return True
    jmax = float(np.max(np.abs(J)))
    return not (jmax > 0 and abs(float(np.linalg.det(J))) >= tol * jmax ** J.shape[0])

class ContourConfigError(ValueError):
    """A contour controller configuration that cannot be used: ``path: reason``."""

    def __init__(self, path: str, reason: str):
        super().__init__(f"{path}: {reason}")
        self.path, self.reason = path, reason

    def __reduce__(self):
        return (ContourConfigError, (self.path, self.reason))


def _contour(im: IntegratedModel):
    mech = im.mech
    ks = [k for k in mech.constraints if k.kind == "contour"]
    if len(ks) != 1 or len(mech.constraints) != 1 or len(mech.robots) != 1:
        raise ContourConfigError("constraints", "the contour controller needs exactly one contour constraint held "
                                                "by one robot (and nothing else)")
    return ks[0]


class ContourModel:
    """The §8.4.3 coordinates and dynamics of a one-robot contour mechanism, evaluated numerically.

    ``quantities(q, qd, σ, y, σ̇, ẏ, π)`` returns M (2 × 2), b (2), J (2 × 2), Y (1 × n_π: the
    adaptive regressor row of the module docstring at σ̇_r, σ̈_r given separately), M₁₁̇."""

    def __init__(self, im: IntegratedModel):
        self.im = im
        k = self.k = _contour(im)
        mech = im.mech
        pr = self.pr = mech.robots[k.grip.robot]
        model = self.model = im.terms[0].model
        n = self.n = model.n
        self.mu = float_value(k.friction, mech.constant_values) if k.friction is not None else 0.0
        q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
        sig, y, sigd, yd = (ca.SX.sym(s) for s in ("sig", "y", "sigd", "yd"))
        sdr, sddr = ca.SX.sym("sdr"), ca.SX.sym("sddr")
        pi = ca.SX.sym("pi", model.pi.numel())
        pr_, _ = robot_point_function(pr.robot, k.grip.body, k.grip.point)(q)
        t = [float_value(x, mech.constant_values) for x in pr.xyz[:2]]
        yaw = float_value(pr.yaw, mech.constant_values)
        c, s = math.cos(yaw), math.sin(yaw)
        p = ca.vertcat(c * pr_[0] - s * pr_[1] + t[0], s * pr_[0] + c * pr_[1] + t[1])
        geo = self.geo = constraint_geometry(mech, k)
        r, dr, ddr = geo(sig)
        tang = dr / ca.norm_2(dr)
        nrm = -k.free_side * ca.vertcat(-tang[1], tang[0])       # into the wall
        n1 = ca.jacobian(nrm, sig)
        n2 = ca.jacobian(n1, sig)
        A = ca.horzcat(dr + y * n1, nrm)
        Jp = ca.jacobian(p, q)
        Jpdqd = ca.jtimes(ca.mtimes(Jp, qd), q, qd)
        Adxi = (ddr + y * n2) * sigd ** 2 + 2 * n1 * sigd * yd
        Ainv = ca.inv(A)
        J = ca.mtimes(Ainv, Jp)
        Jinv = ca.inv(J)
        H = model.function("H")(q, pi)
        bias = model.function("plant_bias")(q, qd, pi)           # C q̇ + g + F_fr
        Jdqd = ca.mtimes(Ainv, Jpdqd - Adxi)
        M = ca.mtimes([Jinv.T, H, Jinv])
        b = ca.mtimes(Jinv.T, bias) - ca.mtimes(M, Jdqd)
        M11dot = ca.jtimes(M[0, 0], ca.vertcat(q, sig, y), ca.vertcat(qd, sigd, yd))
        ypi = M[0, 0] * sddr + 0.5 * M11dot * sdr + (b[0] - 0.5 * M11dot * sigd)
        Y = ca.jacobian(ypi, pi)
        self.f_quant = ca.Function("contour_quantities", [q, qd, sig, y, sigd, yd, pi],
                                   [M, b, J, M11dot], ["q", "qd", "sig", "y", "sigd", "yd", "pi"],
                                   ["M", "b", "J", "M11dot"])
        self.f_Y = ca.Function("contour_Y", [q, qd, sig, y, sigd, yd, sdr, sddr], [Y])
        self.f_meas = ca.Function("contour_measure", [q, sig], [ca.dot(p - r, nrm), p, Jp, nrm, dr],
                                  ["q", "sig"], ["y", "p", "Jp", "n", "dr"])
        self.f_xid = ca.Function("contour_rates", [q, qd, sig, y], [ca.mtimes(Ainv, ca.mtimes(Jp, qd))])
        self.pi_nominal = model.pi_nominal.copy()
        self.unknown = [i for i, prm in enumerate(model.params) if prm.unknown and not pr.known]
        co = mech.coordinates[k.coordinate]
        self.range = tuple(co.range)
        self.coordinate = co.name

    # ------------------------------------------------------------------ evaluation
    def measure(self, q, qd, sig_prev=None):
        """(σ, y, σ̇, ẏ) from the joints: σ the foot point of p on the curve (Newton, from the previous
        σ, or at the first sample from the nearest of 129 points of the range: on a circle Newton from an
        arbitrary seed may find the farthest point), y = (p − r(σ))·n, (σ̇, ẏ) = A⁻¹J_p q̇."""
        if sig_prev is None:        # no previous sample: seed Newton from the nearest point of a coarse grid
            p = np.array(self.f_meas(q, 0.5 * (self.range[0] + self.range[1]))[1]).ravel()
            grid = np.linspace(self.range[0], self.range[1], 129)
            sig_prev = float(grid[int(np.argmin([np.linalg.norm(np.array(self.geo(g)[0]).ravel() - p)
                                                 for g in grid]))])
        sig = float(self.im.theta_of_q(q, [sig_prev])[0])
        y = float(self.f_meas(q, sig)[0])
        xid = np.array(self.f_xid(q, qd, sig, y)).ravel()
        return sig, float(y), float(xid[0]), float(xid[1])

    def quantities(self, q, qd, sig, y, sigd, yd, pi):
        """(M, b, J, Ṁ₁₁) of eq. 8-19 in ξ = (σ, y) at the parameters π."""
        M, b, J, md = self.f_quant(q, qd, sig, y, sigd, yd, pi)
        return np.array(M), np.array(b).ravel(), np.array(J), float(md)

    def regressor(self, q, qd, sig, y, sigd, yd, sdr, sddr):
        """Y (n_π) with Y π = M₁₁σ̈_r + ½Ṁ₁₁σ̇_r + b₁ − ½Ṁ₁₁σ̇ (the adaptive law's row, module docstring)."""
        return np.array(self.f_Y(q, qd, sig, y, sigd, yd, sdr, sddr)).ravel()

    def point_q(self, sig, y, q_seed):
        """Joints that put the grip point at r(σ) + y n(σ) (Newton from ``q_seed``)."""
        r = np.array(self.geo(sig)[0]).ravel()
        nrm = self.f_meas(q_seed, sig)[3]
        target = r + y * np.array(nrm).ravel()

        def res(qq):
            _, p, Jp, _, _ = self.f_meas(qq, sig)
            return np.array(p).ravel() - target, np.array(Jp)
        qq, ok, nr = newton(res, np.asarray(q_seed, float))
        if not ok:
            raise RuntimeError(f"contour: no joint solution for the point at {self.coordinate} = {sig}, y = {y} "
                               f"(|residual| = {nr:.2e})")
        return qq

    def shaping_mass(self, q, sig, pi=None):
        """m_y = M₂₂ − M₁₂²/M₁₁ (eq. 8-27) and M₂₁/M₁₁ at rest on the surface (y = 0)."""
        M, *_ = self.quantities(q, np.zeros(self.n), sig, 0.0, 0.0, 0.0, self.pi_nominal if pi is None else pi)
        return float(M[1, 1] - M[0, 1] ** 2 / M[0, 0]), float(M[1, 0] / M[0, 0])


def _positive(cfg, key, path, default=None, allow_zero=False):
    v = cfg.get(key, default)
    if v is None:
        return None
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise ContourConfigError(f"{path}.{key}", f"expected a number, got {v!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ContourConfigError(f"{path}.{key}", f"must be {'non-negative' if allow_zero else 'positive'}, got {v}")
    return v


def check_contact_guarantee(cm: ContourModel, force: dict, samples: int = 201, path: str = "contour") -> dict:
    """The contact guarantee of §8.4.3C, ε ≥ D_y + |M₁₁⁻¹M₂₁| D_x, over the declared range of the
    contour coordinate (``samples`` points on the surface, the controller's nominal model).

    ``force``: ``epsilon`` (N) or ``epsilon0`` (ε = m_y ε₀), and ``D_x``, ``D_y`` (bounds of the
    unmodelled generalized forces along σ and along the normal).  Returns the worst margin and where;
    raises :class:`ContourConfigError` (``contour.epsilon: …``) when the margin is negative somewhere."""
    Dx = _positive(force, "D_x", path, 0.0, allow_zero=True)
    Dy = _positive(force, "D_y", path, 0.0, allow_zero=True)
    key = "epsilon0" if "epsilon0" in force else "epsilon"
    grid = np.linspace(cm.range[0], cm.range[1], samples)
    worst = (math.inf, None, None, None)
    q_prev = None
    for sg in grid:
        q = cm.im.solve_q([sg], q_prev)
        q_prev = q
        my, ratio = cm.shaping_mass(q, sg)
        eps = my * float(force[key]) if key == "epsilon0" else float(force[key])
        need = Dy + abs(ratio) * Dx
        if eps - need < worst[0]:
            worst = (eps - need, sg, eps, need)
    if worst[0] < 0:
        raise ContourConfigError(f"{path}.{key}", f"below the contact guarantee of §8.4.3C: at {cm.coordinate} = "
                                 f"{worst[1]:.4g} the nominal force is {worst[2]:.4g} N but D_y + |M21/M11| D_x = "
                                 f"{worst[3]:.4g} N (contact may be lost)")
    return {"margin": worst[0], "at": worst[1], "epsilon": worst[2], "needed": worst[3]}


def _configure_law(ctrl, law: str, gains: dict, force: dict):
    """Validate and set on ``ctrl`` the configuration the planar and the plane-contact controllers share:
    the law's gains (computed torque: ``K1``, ``K2``; adaptive: ``Lambda``, ``Kd``, ``Gamma``), exactly one
    of ``epsilon``/``epsilon0``, ``k0``, ``v_eps``; any other key of ``force`` but ``D_x``, ``D_y``,
    ``sensor`` is refused (``path: reason``).  The guarantee and the sensor are the caller's next steps,
    in that order (so that the first error a bad configuration reports stays the same)."""
    if law == "computed-torque":
        ctrl.K1 = _positive(gains, "K1", "gains")
        ctrl.K2 = _positive(gains, "K2", "gains")
    elif law == "adaptive":
        ctrl.lam = _positive(gains, "Lambda", "gains")
        ctrl.Kd = _positive(gains, "Kd", "gains")
        ctrl.Gamma = _positive(gains, "Gamma", "gains", allow_zero=True)
    else:
        raise ContourConfigError("law", f"unknown law {law!r} (computed-torque | adaptive)")
    if ("epsilon" in force) == ("epsilon0" in force):
        raise ContourConfigError("contour", "give exactly one of epsilon (N) and epsilon0 (N/kg, ε = m_y ε₀)")
    ctrl.eps_key = "epsilon0" if "epsilon0" in force else "epsilon"
    ctrl.eps_value = _positive(force, ctrl.eps_key, "contour", allow_zero=True)
    ctrl.k0 = _positive(force, "k0", "contour", 0.0, allow_zero=True)
    ctrl.v_eps = _positive(force, "v_eps", "contour", 1e-3)
    unknown = set(force) - {"epsilon", "epsilon0", "k0", "D_x", "D_y", "v_eps", "sensor"}
    if unknown:
        raise ContourConfigError(f"contour.{sorted(unknown)[0]}", "unknown key")


def _parse_sensor(force: dict):
    """The §8.3.2 force sensor ``force.sensor`` as ``{period (samples, default 10), alpha (in (0, 1],
    default 0.5)}``, or None when not given."""
    sensor = force.get("sensor")
    if sensor is None:
        return None
    period = sensor.get("period", 10)
    if not isinstance(period, int) or period < 1:
        raise ContourConfigError("contour.sensor.period", f"a positive number of samples, got {period!r}")
    alpha = _positive(sensor, "alpha", "contour.sensor", 0.5)
    if alpha > 1:
        raise ContourConfigError("contour.sensor.alpha", f"must be in (0, 1], got {alpha}")
    return {"period": period, "alpha": alpha}


class _ForceSensing:
    """The §8.3.2 force-sensor estimate δ̂ the planar and the plane-contact controllers share: every
    ``sensor.period`` samples δ̂ ← (1 − α) δ̂ + α · mean(r_n measured − ε_cmd) over the window."""

    def sense(self, rn_measured: float):
        """§8.3.2 uncertainty cancellation: feed the measured normal force of the last sample."""
        if self.sensor is None or "eps_cmd" not in self.last:
            return
        self._window.append(float(rn_measured) - self.last["eps_cmd"])
        if len(self._window) >= self.sensor["period"]:
            a = self.sensor["alpha"]
            self.delta_hat = (1 - a) * self.delta_hat + a * float(np.mean(self._window))
            self._window = []


class ContourController(_ForceSensing):
    """One sample of the §8.4.3 controller: measure ξ, motion input F_x (computed torque or adaptive),
    force specification F_y, τ = Jᵀ(F_x, F_y) (module docstring).

    ``law``: "computed-torque" (gains ``K1``, ``K2``; model parameters ``pi``, default nominal) or
    "adaptive" (``Lambda``, ``Kd``, ``Gamma``; initial π̂ = ``pi``).  ``force``: ``epsilon0`` or
    ``epsilon``, ``k0``, optional ``D_x``/``D_y`` (then the contact guarantee is checked),
    ``v_eps`` (the friction sign's smoothing, default 1e-3), ``sensor: {period, alpha}``."""

    def __init__(self, cm: ContourModel, law: str, gains: dict, force: dict, dt: float, pi=None):
        self.cm, self.law, self.dt = cm, law, float(dt)
        self.pi = np.array(cm.pi_nominal if pi is None else pi, float)
        _configure_law(self, law, gains, force)
        self.guarantee = (check_contact_guarantee(cm, force) if ("D_x" in force or "D_y" in force) else None)
        self.sensor = _parse_sensor(force)
        self.delta_hat = 0.0
        self._window: list[float] = []
        self.sig = None
        self.last: dict = {}
        self.status, self.singular_samples = "ok", 0
        self.tau_last = np.zeros(cm.n)

    def step(self, q, qd, x_d, xd_d, xdd_d):
        """τ for the measured (q, q̇) and the desired σ_d(t) and its two derivatives."""
        cm = self.cm
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        sig, y, sigd, yd = cm.measure(q, qd, self.sig)
        self.sig = sig
        M, b, J, md = cm.quantities(q, qd, sig, y, sigd, yd, self.pi)
        if singular_jacobian(J, SINGULAR_TOL) or not (np.all(np.isfinite(M)) and np.all(np.isfinite(b))):
            self.status, self.singular_samples = "singular", self.singular_samples + 1
            return self.tau_last.copy()
        my = M[1, 1] - M[0, 1] ** 2 / M[0, 0]
        k3 = my * self.k0
        eps = my * self.eps_value if self.eps_key == "epsilon0" else self.eps_value
        speed = float(np.linalg.norm(np.array(cm.geo(sig)[1]).ravel()))
        sg = float(np.clip(sigd / self.v_eps, -1.0, 1.0))
        r_f = cm.mu * speed * eps * sg
        e, ed = sig - x_d, sigd - xd_d
        if self.law == "computed-torque":
            u = xdd_d - self.K1 * ed - self.K2 * e
            Fx = M[0, 0] * u + b[0] + r_f
            s = ed
        else:
            s = ed + self.lam * e
            sdr, sddr = xd_d - self.lam * e, xdd_d - self.lam * ed
            Y = cm.regressor(q, qd, sig, y, sigd, yd, sdr, sddr)
            Fx = float(Y @ self.pi) - self.Kd * s + r_f
            if self.Gamma and cm.unknown:
                U = cm.unknown
                self.pi[U] = self.pi[U] - self.dt * self.Gamma * Y[U] * s
        eps_cmd = eps - self.delta_hat
        Fy = eps_cmd - k3 * yd + b[1] + M[1, 0] / M[0, 0] * (Fx - b[0] - r_f)
        tau = J.T @ np.array([Fx, Fy])
        self.last = {"sig": sig, "y": y, "sigd": sigd, "yd": yd, "e": e, "s": s, "eps": eps, "eps_cmd": eps_cmd,
                     "k3": k3, "m_y": my, "ratio": M[1, 0] / M[0, 0], "r_f": r_f, "Fx": Fx, "Fy": Fy, "J": J,
                     "M": M, "b": b}
        self.status, self.tau_last = "ok", np.array(tau, float)
        return tau
