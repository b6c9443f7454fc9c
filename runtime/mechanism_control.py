"""Python reference controllers of an integrated mechanism in its coordinates θ (thesis §8.2, §8.3.1).

Every quantity is evaluated from the CasADi functions of
:mod:`roboadapt.symbolic.integrated` (M, C_θ, g_θ, F_θ, Z, Y); nothing here re-derives the
dynamics.  A controller step is:

1. **Measurement → θ** (§8.2: θ and θ̇ follow from the joint encoders by inverting eq. 8-1 and
   8-2): θ = ``theta_of_q(q)`` (the crank angle of the first robot's grip point about the pivot,
   unwrapped towards the previous sample), Z = Z(q, θ) by the implicit-function theorem, and
   θ̇ = Z⁺q̇, the least-squares solution of Zθ̇ = q̇ (exact when q̇ is consistent; with the
   soft constraint of a real or simulated plant, the joints' small disagreement is averaged).
2. **Motion input F** by one of the laws below.
3. **Input resolution** τ = Q⁻¹Z[ZᵀQ⁻¹Z]⁻¹F (eq. 8-12), Q = diag(1/cᵢ²) from the actuators'
   torque limits cᵢ.

Discretization (as for the free-motion laws): the torque of sample k uses the estimate â_k;
then â_{k+1} = â_k + T·â̇_k (forward Euler at the controller period T); with bounds, a component
at a bound whose derivative points outward is frozen, and the result is clipped to the bounds.
"""
from __future__ import annotations

import math

import numpy as np

from roboadapt.symbolic.integrated import IntegratedModel
from .reference import filtered_prediction


def torque_weights(im: IntegratedModel) -> np.ndarray:
    """The actuators' torque limits cᵢ of every robot, stacked like q (eq. 8-12's weights).
    Raises ValueError naming the first joint without a ``torque_limit``."""
    out = []
    for pr in im.mech.robots:
        for j, c in enumerate(pr.robot.coordinates):
            if c.torque_limit is None:
                raise ValueError(f"robots[{pr.index}] ({pr.name}) coordinates[{j}].torque_limit: needed for the "
                                 "torque-minimizing resolution (eq. 8-12); give it, or pass the weights c")
            out.append(float(c.torque_limit))
    return np.array(out)


def resolve_torque(Z, F, c) -> np.ndarray:
    """Weighted minimum-norm joint torques (eq. 8-12): τ = Q⁻¹Z[ZᵀQ⁻¹Z]⁻¹F, Q = diag(1/cᵢ²).

    τ minimizes Σ(τᵢ/cᵢ)² = τᵀQτ subject to Zᵀτ = F (eq. 8-5).  Z is n × n₁ (for two robots on
    one crank, both robots' Z stacked), F has n₁ entries, c the n torque limits."""
    Z = np.asarray(Z, float).reshape(len(c), -1)
    F = np.atleast_1d(np.asarray(F, float))
    W = np.asarray(c, float) ** 2                       # Q⁻¹ = diag(cᵢ²)
    WZ = W[:, None] * Z
    return WZ @ np.linalg.solve(Z.T @ WZ, F)


def min_norm_certificate(Z, F, tau, c, trials: int = 64, rng=None) -> dict:
    """Evidence that τ is the weighted minimum-norm solution of Zᵀτ = F (eq. 8-12).

    * ``residual``: ‖Zᵀτ − F‖∞ (τ solves eq. 8-5);
    * ``kkt``: ‖NᵀQτ‖∞ / ‖τ‖ with N an orthonormal basis of the null space of Zᵀ.  Every other
      solution is τ + Nw and its cost is τᵀQτ + 2wᵀNᵀQτ + wᵀNᵀQNw; with NᵀQτ = 0 the increase
      wᵀNᵀQNw is positive for every w ≠ 0 (Q ≻ 0), which *proves* optimality up to rounding;
    * ``min_increase``: the smallest relative cost increase over ``trials`` random null-space
      perturbations τ + Nw (the sampled illustration of the same fact, must be > 0)."""
    Z = np.asarray(Z, float).reshape(len(c), -1)
    tau = np.asarray(tau, float)
    Q = 1.0 / np.asarray(c, float) ** 2
    U, S, Vt = np.linalg.svd(Z)
    N = U[:, len(S):] if Z.shape[1] else U
    cost = float(tau @ (Q * tau))
    rng = np.random.default_rng(0) if rng is None else rng
    inc = np.inf
    scale = max(np.linalg.norm(tau), 1e-9)
    for _ in range(trials if N.shape[1] else 0):
        w = rng.normal(size=N.shape[1]) * scale * 10 ** rng.uniform(-3, 0)
        t2 = tau + N @ w
        inc = min(inc, (float(t2 @ (Q * t2)) - cost) / max(cost, 1e-300))
    return {"residual": float(np.abs(Z.T @ tau - np.atleast_1d(F)).max()),
            "kkt": float(np.abs(N.T @ (Q * tau)).max() / scale) if N.shape[1] else 0.0,
            "min_increase": float(inc), "null_dim": int(N.shape[1])}


def _gain(value, n: int, path: str) -> np.ndarray:
    """A gain as an n × n matrix: a scalar (times I), a vector (its diagonal) or a full matrix."""
    v = np.asarray(value, float)
    if v.ndim == 0:
        return float(v) * np.eye(n)
    if v.shape == (n,):
        return np.diag(v)
    if v.shape == (n, n):
        return v
    raise ValueError(f"gains.{path}: expected a scalar, {n} values or a {n}×{n} matrix, got shape {v.shape}")


class ThetaModel:
    """The controller's view of a mechanism: the CasADi functions of the integrated model, evaluated."""

    def __init__(self, im: IntegratedModel):
        self.im = im
        self.n = sum(t.model.n for t in im.terms)
        self.n1 = im.n1
        self.f = {k: im.function(k) for k in ("M", "C", "g", "Ffr", "Z", "Zdot", "Y", "Yp", "Yb")}

    def Z(self, q, th):
        return np.array(self.f["Z"](q, th)).reshape(self.n, self.n1)

    def measure(self, q, qd, theta_prev=None):
        """(θ, θ̇, Z) from the joint measurements (inverse of eq. 8-1 and 8-2): θ = theta_of_q(q),
        θ̇ = Z⁺q̇ (least squares)."""
        th = self.im.theta_of_q(q, theta_prev)
        Z = self.Z(q, th)
        thd = np.linalg.lstsq(Z, np.asarray(qd, float), rcond=None)[0]
        return th, thd, Z

    def project(self, q_seed, th, max_iter: int = 20, tol: float = 1e-10):
        """Newton on the closure Φ(q, θ) = 0 in q at fixed θ (eq. 8-1 solved at run time):
        q ← q − Φ_q⁻¹Φ from ``q_seed``, at most ``max_iter`` steps, converged when ‖Φ‖∞ ≤ ``tol``.
        Returns (q, converged, iterations)."""
        q = np.array(q_seed, float)
        f, fj = self.im.function("closure"), self.im.function("closure_jac")
        for k in range(max_iter):
            phi = np.array(f(q, th)).ravel()
            if not np.all(np.isfinite(phi)):
                return q, False, k
            if np.abs(phi).max() <= tol:
                return q, True, k
            Pq = np.array(fj(q, th)[0]).reshape(self.n, self.n)
            try:
                q = q - np.linalg.solve(Pq, phi)
            except np.linalg.LinAlgError:
                return q, False, k
        phi = np.array(f(q, th)).ravel()
        return q, bool(np.all(np.isfinite(phi)) and np.abs(phi).max() <= tol), max_iter

    def dynamics(self, q, th, thd, pi):
        """(M, C_θ, g_θ, F_θ) at (q, θ, θ̇) for the parameters π (eq. 8-3, 8-4)."""
        n1 = self.n1
        M = np.array(self.f["M"](q, th, pi)).reshape(n1, n1)
        C = np.array(self.f["C"](q, th, thd, pi)).reshape(n1, n1)
        g = np.array(self.f["g"](q, th, pi)).ravel()
        Ff = np.array(self.f["Ffr"](q, th, thd, pi)).ravel()
        return M, C, g, Ff

    def regressor(self, q, th, thd, thdr, thddr):
        """(Y, τ₀) with M θ̈_r + C_θ θ̇_r + g_θ + F_θ = Y a + τ₀ (a: the base parameters)."""
        Y, t0 = self.f["Y"](q, th, thd, thdr, thddr)
        return np.array(Y).reshape(self.n1, -1), np.array(t0).ravel()

    def accel(self, q, th, thd, tau, pi):
        """θ̈ = M⁻¹(Zᵀτ − C_θθ̇ − g_θ − F_θ) of the reduced model (eq. 8-4)."""
        M, C, g, Ff = self.dynamics(q, th, thd, pi)
        return np.linalg.solve(M, self.Z(q, th).T @ np.asarray(tau, float) - C @ thd - g - Ff)


class ComputedTorqueTheta:
    """Computed torque in θ (eq. 8-7; for one crank coordinate eq. 8-17, where C_θ = ½Ṁ):
    F = M u + C_θθ̇ + g_θ + F_θ,  u = θ̈_d − K₁θ̃̇ − K₂θ̃, with the model parameters ``pi``
    (stacked standard parameters in ``im.param_names`` order)."""

    name = "computed-torque"

    def __init__(self, tm: ThetaModel, K1, K2, pi):
        self.tm, self.pi = tm, np.asarray(pi, float)
        self.K1, self.K2 = _gain(K1, tm.n1, "K1"), _gain(K2, tm.n1, "K2")
        self.a = np.zeros(0)

    def motion_input(self, q, th, thd, thd_d, thdd_d, th_d, dt):
        """F of eq. 8-7."""
        M, C, g, Ff = self.tm.dynamics(q, th, thd, self.pi)
        u = thdd_d - self.K1 @ (thd - thd_d) - self.K2 @ (th - th_d)
        return M @ u + C @ thd + g + Ff


class AdaptiveTheta:
    """Adaptive control in θ (eq. 8-8 to 8-10):

        s = θ̃̇ + Λθ̃ (eq. 8-8),  θ̇_r = θ̇_d − Λθ̃,  θ̈_r = θ̈_d − Λθ̃̇,
        F = Y(θ, θ̇, θ̇_r, θ̈_r) â + τ₀ − K_d s (eq. 8-9),   â̇ = −Γ Yᵀ s (eq. 8-10),

    â the base parameters of the integrated model (``im.base``: for a crank with a known arm,
    a = (I_c)); τ₀ the known parameters' part of Y a.  Forward Euler at the controller period
    (module docstring); optional bounds ``a_min``/``a_max``; optional dead zone ``deadzone``
    (per coordinate: components of s with |s_i| < deadzone_i are zeroed in the adaptation only, §5.3).

    ``lambda_f`` (> 0) turns on **composite adaptation** (eq. 7-1 with the constant gain of 7-3,
    R = I, carried over to θ): â̇ = −Γ(Yᵀs_Δ + Wᵀe), e = Wâ − y, with the filtered prediction
    y = W a of the motion input.  In θ the filtered identity is the free-motion one (eq. 7-2)
    with H q̇ → M θ̇ and the skew property Ṁ = C_θ + C_θᵀ:
    F = d/dt(Mθ̇) − C_θᵀθ̇ + g_θ + F_θ, so with F_f = λ_f/(p + λ_f)
    F_f[F] = λ_f(Mθ̇ − F_f[Mθ̇]) + F_f[−C_θᵀθ̇ + g_θ + F_θ] = W a + (known part), W = λ_f(Y_p −
    F_f[Y_p]) + F_f[Y_b].  F is the motion input this controller commanded (Zᵀτ = F exactly).
    Discretization as the free-motion composite laws: F_f of the held F exact for the hold,
    F_f[Y_p], F_f[Y_b], F_f[p0], F_f[b0] exact for a first-order hold, F_f[Y_p] and F_f[p0]
    starting at their first samples (W(0) = 0, y(0) = 0), and the stiff −ΓWᵀWã term taken
    implicitly: Δâ = −T(Γ⁻¹ + TWᵀW)⁻¹(Yᵀs_Δ + Wᵀe)."""

    name = "adaptive"

    def __init__(self, tm: ThetaModel, Lambda, Kd, Gamma, a0=None, a_min=None, a_max=None, deadzone=None,
                 lambda_f=None):
        self.tm = tm
        n1 = tm.n1
        m = tm.im.base["rank"]
        self.Lam, self.Kd = _gain(Lambda, n1, "Lambda"), _gain(Kd, n1, "Kd")
        self.Gamma = _gain(Gamma, m, "Gamma")
        self.a = np.array(tm.im.base["nominal"] if a0 is None else a0, float).reshape(m)
        self.a_min = None if a_min is None else np.asarray(a_min, float)
        self.a_max = None if a_max is None else np.asarray(a_max, float)
        self.s = np.zeros(n1)
        self.deadzone = np.zeros(n1) if deadzone is None else np.broadcast_to(np.asarray(deadzone, float), (n1,))
        self.lf = None if lambda_f is None else float(lambda_f)
        if self.lf is not None and not self.lf > 0:
            raise ValueError("gains.lambda_f: the prediction-error filter bandwidth must be positive")
        self.k = 0
        self.e = np.zeros(n1)
        self.fF = np.zeros(n1)

    def _prediction(self, q, th, thd, dt):
        """(W, y) of the composite law at this sample; advances the regressor filters."""
        f = self.tm.f
        Yp, p0 = (np.array(v) for v in f["Yp"](q, th, thd))
        Yb, b0 = (np.array(v) for v in f["Yb"](q, th, thd))
        n1 = self.tm.n1
        Yp, Yb, p0, b0 = Yp.reshape(n1, -1), Yb.reshape(n1, -1), p0.ravel(), b0.ravel()
        al = math.exp(-self.lf * dt)
        b_now, b_prev = 1 - (1 - al) / (self.lf * dt), (1 - al) / (self.lf * dt) - al
        W, y = filtered_prediction(self, Yp, p0, Yb, b0, al, b_now, b_prev, self.fF)
        return W, y, al

    def motion_input(self, q, th, thd, thd_d, thdd_d, th_d, dt):
        """F of eq. 8-9 with â_k, then â_{k+1} = â_k − T Γ Yᵀ s (eq. 8-10, forward Euler)."""
        tt, ttd = th - th_d, thd - thd_d
        thdr = thd_d - self.Lam @ tt
        thddr = thdd_d - self.Lam @ ttd
        s = ttd + self.Lam @ tt
        self.s = s
        Y, t0 = self.tm.regressor(q, th, thd, thdr, thddr)
        F = Y @ self.a + t0 - self.Kd @ s
        s_dz = np.where(np.abs(s) < self.deadzone, 0.0, s)     # dead zone on s (§5.3)
        if self.lf is None:
            adot = -self.Gamma @ (Y.T @ s_dz)
        else:
            W, y, al = self._prediction(q, th, thd, dt)
            self.e = W @ self.a - y
            A = np.linalg.inv(self.Gamma) + dt * (W.T @ W)
            adot = -np.linalg.solve(A, Y.T @ s_dz + W.T @ self.e)
            self.fF = al * self.fF + (1 - al) * F
            self.k += 1
        if self.a_min is not None or self.a_max is not None:
            lo = -np.inf if self.a_min is None else self.a_min
            hi = np.inf if self.a_max is None else self.a_max
            adot = np.where(((self.a >= hi) & (adot > 0)) | ((self.a <= lo) & (adot < 0)), 0.0, adot)
            self.a = np.clip(self.a + dt * adot, lo, hi)
        else:
            self.a = self.a + dt * adot
        return F


class MechanismController:
    """One sample of the θ-space controller: measure (θ, θ̇, Z), motion input F, resolution τ (eq. 8-12).

    ``c``: the torque-limit weights (default: the robots' ``torque_limit`` values).

    ``project=True``: the measured q is replaced by the solution of the closure Φ(q, θ) = 0 at the
    measured θ, by Newton (:meth:`ThetaModel.project`) seeded by the previous sample's solution
    (the measured q on the first sample); RuntimeError if it does not converge.  The generated C
    (:mod:`roboadapt.codegen.mechanism_c`) does exactly this with ``cfg.project = 1``."""

    def __init__(self, tm: ThetaModel, law, dt: float, c=None, project: bool = False,
                 newton_max_iter: int = 20, newton_tol: float = 1e-10):
        self.tm, self.law, self.dt = tm, law, float(dt)
        self.c = torque_weights(tm.im) if c is None else np.asarray(c, float)
        self.project, self.newton_max_iter, self.newton_tol = bool(project), int(newton_max_iter), float(newton_tol)
        self.theta = None
        self.q_model = None
        self.F = self.Z = self.thd = None

    def step(self, q, qd, th_d, thd_d, thdd_d):
        q = np.asarray(q, float)
        if self.project:
            th = self.tm.im.theta_of_q(q, self.theta)
            seed = q if self.q_model is None else self.q_model
            qm, ok, iters = self.tm.project(seed, th, self.newton_max_iter, self.newton_tol)
            if not ok:
                raise RuntimeError(f"closure not solved at theta = {th} within {self.newton_max_iter} Newton iterations")
            Z = self.tm.Z(qm, th)
            thd = np.linalg.lstsq(Z, np.asarray(qd, float), rcond=None)[0]
            q = qm
        else:
            th, thd, Z = self.tm.measure(q, qd, self.theta)
        self.theta, self.thd, self.Z, self.q_model = th, thd, Z, q
        F = self.law.motion_input(q, th, thd, np.atleast_1d(thd_d), np.atleast_1d(thdd_d),
                                  np.atleast_1d(th_d), self.dt)
        self.F = F
        return resolve_torque(Z, F, self.c)
