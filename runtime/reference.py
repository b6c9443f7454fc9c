"""Python evaluation of the generated control laws (the reference the C is tested against).

:class:`ReferenceController` performs, in numpy with the model's CasADi
functions evaluated from Python, exactly the sampled algorithm that
:mod:`roboadapt.codegen.controller_c` emits (same equations, same discretization, same
order of operations as documented in the generated header).  Tests require
the compiled C to agree with it to ~1e-12; the benchmark times it against the C.

It mirrors the C's validation and status codes too (:func:`init_code`, ``step``'s
``status`` attribute): a rejected configuration raises ``ValueError`` naming the code; a
rejected sample (non-finite input, non-finite output, failed Cholesky factorization) returns
the last good torque and leaves the state exactly as before.
"""
from __future__ import annotations

import copy

import numpy as np

from roboadapt.codegen.controller_c import CONFIG_FIELDS, INIT_CODES, STEP_CODES, SYM_RTOL, init_message
from roboadapt.codegen.laws import ADAPTATIONS
from roboadapt.symbolic.model import Model

STATUS = {name: value for name, value, _ in STEP_CODES}
INIT = {name: value for name, value, _, _ in INIT_CODES}


def _mat(cfg, name, k):
    return np.asarray(cfg.get(name, np.zeros(k * k)), dtype=float).reshape(k, k)


def _spd(A) -> bool:
    """Symmetric to SYM_RTOL·max|A| and positive definite (Cholesky of the symmetrized matrix)."""
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return True
    amax = np.abs(A).max()
    if np.any(np.abs(A - A.T) > SYM_RTOL * amax):
        return False
    try:
        np.linalg.cholesky(0.5 * (A + A.T))
    except np.linalg.LinAlgError:
        return False
    return True


def init_code(law: str, adaptation: str, config: dict, a0, n: int, m: int) -> int:
    """The code the generated ``_init`` returns for this configuration (0: accepted); the
    checks and their order are those of ``validate()`` in the C (controller_c._init_checks)."""
    a = ADAPTATIONS[adaptation]
    c = dict(config)
    mm = max(m, 1)
    dt = float(c.get("dt", 0.0))
    if not (dt > 0 and np.isfinite(dt)):
        return INIT["EINIT_DT"]
    for ctype, name, _, _ in CONFIG_FIELDS:
        if ctype != "double" or name not in c:
            continue
        v = np.asarray(c[name], dtype=float)
        bad = np.isnan(v) if name in ("a_min", "a_max") else ~np.isfinite(v)
        if np.any(bad):
            return INIT["EINIT_NONFINITE"]
    if a0 is not None and not np.all(np.isfinite(np.asarray(a0, dtype=float)[:m])):
        return INIT["EINIT_NONFINITE"]
    get = lambda k: float(c.get(k, 0.0))  # noqa: E731
    if law in ("pd", "computed-torque") and not _spd(_mat(c, "Kp", n)):
        return INIT["EINIT_KP"]
    if law in ("pd", "computed-torque", "slotine-li", "slotine-li-integral") and not _spd(_mat(c, "Kd", n)):
        return INIT["EINIT_KD"]
    if law in ("slotine-li", "slotine-li-integral", "slotine-li-lambda-h") and not _spd(_mat(c, "Lambda", n)):
        return INIT["EINIT_LAMBDA"]
    if law == "slotine-li-integral" and not _spd(_mat(c, "Lambda2", n)):
        return INIT["EINIT_LAMBDA2"]
    if law == "slotine-li-lambda-h" and not get("lambda_h") > 0:
        return INIT["EINIT_LAMBDA_H"]
    if np.any(np.asarray(c.get("stiction", np.zeros(n)), dtype=float) < 0):
        return INIT["EINIT_NEGATIVE"]
    if a.tracking and np.any(np.asarray(c.get("deadzone", np.zeros(n)), dtype=float) < 0):
        return INIT["EINIT_NEGATIVE"]
    if adaptation != "none":
        if not _spd(_mat(c, "Gamma", mm)[:m, :m]):
            return INIT["EINIT_GAMMA"]
        lo = np.asarray(c.get("a_min", np.zeros(mm)), dtype=float)[:m]
        hi = np.asarray(c.get("a_max", np.zeros(mm)), dtype=float)[:m]
        if c.get("use_bounds", 0) and not np.all(lo <= hi):
            return INIT["EINIT_BOUNDS"]
    if a.pi_type and not _spd(_mat(c, "Gamma1", mm)[:m, :m]):
        return INIT["EINIT_GAMMA1"]
    if a.prediction and not get("lambda_f") > 0:
        return INIT["EINIT_LAMBDA_F"]
    if a.gain in ("efls", "bgf", "cf") and get("lambda0") < 0:
        return INIT["EINIT_LAMBDA0"]
    if a.gain == "bgf":
        if not get("k0") > 0:
            return INIT["EINIT_K0_BOUND"]
        G = _mat(c, "Gamma", mm)[:m, :m]
        if m and np.linalg.eigvalsh(0.5 * (G + G.T))[-1] > get("k0") * (1 + 1e-12):
            return INIT["EINIT_P0_ABOVE_K0"]
        if not get("lambda0") * dt < 1:
            return INIT["EINIT_LAMBDA0_DT"]
    if a.gain == "cf":
        if not _spd(_mat(c, "K0", mm)[:m, :m]):
            return INIT["EINIT_K0_MATRIX"]
        if not get("k_end") > 0:
            return INIT["EINIT_K_END"]
        if get("k_end") != 1.0 and not get("k_tau") > 0:
            return INIT["EINIT_K_TAU"]
    return INIT["INIT_OK"]



def filtered_prediction(st, Yp, p0, Yb, b0, al: float, b_now: float, b_prev: float, f_input):
    """The filtered prediction-error regressor of the composite laws (eq. 6-3–6-5, 7-1): advance
    the first-order-hold filters of Y_p, Y_b, p₀, b₀ held on ``st`` (its attributes fYp, fYb,
    fp0, fb0 and the previous sample's pYp, pYb, pp0, pb0; ``st.k == 0`` starts them) with
    e^{−λ_f Δ} = ``al`` and the hold weights ``b_now``, ``b_prev``, and return (W, y) with
    W = λ_f(Y_p − f[Y_p]) + f[Y_b] and y = ``f_input`` − (λ_f(p₀ − f[p₀]) + f[b₀]); λ_f is ``st.lf``.
    Shared by the joint-space truth model and the θ-space composite law."""
    if st.k == 0:
        st.fYp, st.fp0 = Yp.copy(), p0.copy()
        st.fYb, st.fb0 = np.zeros_like(Yb), np.zeros_like(b0)
    else:
        st.fYp = al * st.fYp + b_now * Yp + b_prev * st.pYp
        st.fYb = al * st.fYb + b_now * Yb + b_prev * st.pYb
        st.fp0 = al * st.fp0 + b_now * p0 + b_prev * st.pp0
        st.fb0 = al * st.fb0 + b_now * b0 + b_prev * st.pb0
    st.pYp, st.pYb, st.pp0, st.pb0 = Yp, Yb, p0, b0
    W = st.lf * (Yp - st.fYp) + st.fYb
    y = f_input - (st.lf * (p0 - st.fp0) + st.fb0)
    return W, y

def bounded_euler_step(target, adot, dt: float, use_bounds: bool, a_min, a_max) -> bool:
    """â ← â + Δ·(−adot) in place (forward Euler of â̇ = −adot), with the parameter bounds of §5.4
    when ``use_bounds``: a rate pointing out of [a_min_j, a_max_j] from its edge is zeroed, and the
    result is clamped to the box.  Returns whether any component was held at a bound (AT_BOUND).
    The C of every emitter with bounds is ``controller_c._UPDATE``; shared by the joint-space truth
    model and the Cartesian one."""
    bound = False
    for j in range(len(target)):
        r = -adot[j]
        if use_bounds and ((target[j] >= a_max[j] and r > 0) or (target[j] <= a_min[j] and r < 0)):
            r = 0.0
            bound = True
        target[j] += dt * r
        if use_bounds and not a_min[j] <= target[j] <= a_max[j]:
            target[j] = min(max(target[j], a_min[j]), a_max[j])
            bound = True
    return bound


class ReferenceController:
    def __init__(self, model: Model, law: str, adaptation: str, config: dict, a0=None, validate: bool = True):
        """``validate=False`` skips the checks of the generated ``_init`` (init_code): only for
        negative controls that need a configuration the C refuses (e.g. Γ = −Γ)."""
        self.model, self.law, self.ad = model, law, ADAPTATIONS[adaptation]
        n, m = model.n, model.m
        self.n, self.m = n, m
        code = init_code(law, adaptation, config, a0, n, m) if validate else 0
        if code != 0:
            raise ValueError(f"controller init rejected the configuration (code {code}: {init_message(code)})")
        c = dict(config)
        self.dt = float(c["dt"])
        self.Kp, self.Kd = _mat(c, "Kp", n), _mat(c, "Kd", n)
        self.Lam, self.Lam2 = _mat(c, "Lambda", n), _mat(c, "Lambda2", n)
        self.lam_h = float(c.get("lambda_h", 0.0))
        mm = max(m, 1)
        self.Gamma, self.Gamma1 = _mat(c, "Gamma", mm)[:m, :m], _mat(c, "Gamma1", mm)[:m, :m]
        self.K0 = _mat(c, "K0", mm)[:m, :m]
        self.lf, self.l0, self.k0 = float(c.get("lambda_f", 0)), float(c.get("lambda0", 0)), float(c.get("k0", 0))
        self.k_end, self.k_tau = float(c.get("k_end", 0)), float(c.get("k_tau", 0))
        self.dead = np.asarray(c.get("deadzone", np.zeros(n)), dtype=float)
        self.stiction = np.asarray(c.get("stiction", np.zeros(n)), dtype=float)
        self.use_bounds = bool(c.get("use_bounds", 0))
        self.a_min = np.asarray(c.get("a_min", np.zeros(mm)), dtype=float)[:m]
        self.a_max = np.asarray(c.get("a_max", np.zeros(mm)), dtype=float)[:m]
        self.a = np.zeros(m) if a0 is None else np.array(a0, dtype=float)[:m]
        self.a0 = self.a.copy()
        self.P = self.Gamma.copy()
        self.Q = np.linalg.inv(self.Gamma) if self.ad.gain in ("sls", "efls", "bgf", "cf") and m else None
        self.K0inv = np.linalg.inv(self.K0) if self.ad.gain == "cf" and m else None
        self.Ginv = np.linalg.inv(self.Gamma) if self.ad.prediction and self.ad.gain == "constant" and m else None
        self.pnorm = self._power()
        self.lam = 0.0
        self.z = np.zeros(n)
        self.fYp, self.fYb = np.zeros((n, m)), np.zeros((n, m))
        self.fp0, self.fb0, self.ftau = np.zeros(n), np.zeros(n), np.zeros(n)
        self.s, self.e = np.zeros(n), np.zeros(n)
        self.k = 0
        self.tau_meas = None
        self.tau_prev = np.zeros(n)
        self.status = 0
        self.f = {k: model.function(k) for k in ("tau_hat", "Yts", "tau_hat_m", "Ymts", "Yp", "Yb")}

    def set_measured_torque(self, tau) -> int:
        self.tau_meas = np.array(tau, dtype=float)
        return STATUS["OK"] if np.all(np.isfinite(self.tau_meas)) else STATUS["ERR_INPUT"]

    #: what a step may change before it knows whether the sample is good (the C's bak struct)
    _ROLLBACK = ("s", "e", "z", "a", "a0", "P", "Q", "pnorm", "lam", "fYp", "fYb", "fp0", "fb0", "ftau",
                 "pYp", "pYb", "pp0", "pb0")

    def step(self, t, q, qd, q_d, qd_d, qdd_d):
        """One sample (the C's ``_step``): returns τ and sets ``self.status`` to the C's status code."""
        ins = [np.asarray(x, dtype=float) for x in (q, qd, q_d, qd_d, qdd_d)]
        finite = np.isfinite(t) and all(np.all(np.isfinite(x)) for x in ins) and (
            self.tau_meas is None or np.all(np.isfinite(self.tau_meas)))
        if not finite:
            self.status = STATUS["ERR_INPUT"]
            return self.tau_prev.copy()
        saved = {k: copy.deepcopy(getattr(self, k)) for k in self._ROLLBACK if hasattr(self, k)}
        self._bound = False
        with np.errstate(all="ignore"):
            try:
                tau = self._step(t, *ins)
                status = STATUS["OK"]
            except np.linalg.LinAlgError:
                tau, status = None, STATUS["ERR_GAIN"]
            if status == 0 and not (np.all(np.isfinite(tau)) and np.all(np.isfinite(self.a))
                                    and np.all(np.isfinite(self.a0))
                                    and (self.Q is None or (np.all(np.isfinite(self.P)) and np.all(np.isfinite(self.Q))))):
                status = STATUS["ERR_OUTPUT"]
        if status != 0:
            for k, v in saved.items():
                setattr(self, k, v)
            self.status = status
            return self.tau_prev.copy()
        self.tau_prev = np.array(tau, dtype=float)
        self.k += 1
        self.status = STATUS["AT_BOUND"] if self._bound else STATUS["OK"]
        return tau

    def _power(self):
        """‖P‖₂ = λ_max(P) (the C uses Jacobi rotations; both are exact to rounding)."""
        return float(np.linalg.eigvalsh(self.P)[-1]) if self.m else 0.0

    def _call(self, name, *args):
        Y, t0 = self.f[name](*args)
        return np.array(Y).reshape(self.n, self.m), np.array(t0).ravel()

    def _step(self, t, q, qd, q_d, qd_d, qdd_d):
        dt = self.dt
        qt, qtd = q - q_d, qd - qd_d
        qdr = qd_d - self.Lam @ qt
        qddr = qdd_d - self.Lam @ qtd
        if self.law == "slotine-li-integral":
            qdr = qdr - self.Lam2 @ self.z
            qddr = qddr - self.Lam2 @ qt
            self.z = self.z + dt * qt
        self.s = qd - qdr
        lam_h = self.law == "slotine-li-lambda-h"

        def yts(sv):
            if lam_h:
                return np.array(self.f["Ymts"](q, qd, qdr, qddr, self.lam_h, sv)).ravel()
            return np.array(self.f["Yts"](q, qd, qdr, qddr, sv)).ravel()

        if self.law == "pd":
            tau = -(self.Kp @ qt) - (self.Kd @ qtd)
        elif self.law == "computed-torque":
            v = qdd_d - self.Kd @ qtd - self.Kp @ qt
            tau = np.array(self.f["tau_hat"](q, qd, qd, v, self.a)).ravel()
        else:
            if self.ad.pi_type:
                self.a = self.a0 - self.Gamma1 @ yts(self.s)
            if lam_h:
                tau = np.array(self.f["tau_hat_m"](q, qd, qdr, qddr, self.lam_h, self.a)).ravel()
            else:
                tau = np.array(self.f["tau_hat"](q, qd, qdr, qddr, self.a)).ravel() - self.Kd @ self.s
        tau = tau - self.stiction * np.sign(self.s)
        drive = np.zeros(self.m)
        if self.ad.tracking:
            s_dead = np.where(np.abs(self.s) < self.dead, 0.0, self.s)
            drive += yts(s_dead)
        W = None
        if self.ad.prediction:
            al = np.exp(-self.lf * dt)
            b_now, b_prev = 1 - (1 - al) / (self.lf * dt), (1 - al) / (self.lf * dt) - al
            Yp, p0 = self._call("Yp", q, qd)
            Yb, b0 = self._call("Yb", q, qd)
            W, y = filtered_prediction(self, Yp, p0, Yb, b0, al, b_now, b_prev, self.ftau)
            self.e = W @ self.a - y
            drive += W.T @ self.e
            self.ftau = al * self.ftau + (1 - al) * (tau if self.tau_meas is None else self.tau_meas)
        if self.ad.prediction:
            Pinv = self.Q if self.ad.gain != "constant" else self.Ginv
            A = Pinv + dt * (W.T @ W)
            np.linalg.cholesky(A)      # the C solves by Cholesky: not positive definite -> ERR_GAIN
            adot = np.linalg.solve(A, drive)   # backward Euler in the −PWᵀWã term
        elif self.ad.tracking:
            adot = (self.Gamma if self.ad.pi_type else self.P) @ drive
        if self.ad.tracking or self.ad.prediction:
            target = self.a0 if self.ad.pi_type else self.a
            if bounded_euler_step(target, adot, dt, self.use_bounds, self.a_min, self.a_max):
                self._bound = True
        if self.ad.prediction and self.ad.gain != "constant":
            WW = W.T @ W
            if self.ad.gain == "cf":
                self.lam = self.l0
                k_now = k_next = 1.0
                if self.k_end != 1.0:
                    k_now = self.k_end + (1 - self.k_end) * np.exp(-t / self.k_tau)
                    k_next = self.k_end + (1 - self.k_end) * np.exp(-(t + dt) / self.k_tau)
                f = np.exp(-self.lam * dt)
                self.Q = self.K0inv / k_next + f * (self.Q - self.K0inv / k_now) + dt * WW
            else:
                self.lam = {"sls": 0.0, "efls": self.l0,
                            "bgf": max(self.l0 * (1 - self.pnorm / self.k0), 0.0) if self.k0 else 0.0}[self.ad.gain]
                self.Q = np.exp(-self.lam * dt) * self.Q + dt * WW
            np.linalg.cholesky(self.Q)   # the C inverts by Cholesky: not positive definite -> ERR_GAIN
            Pn = np.linalg.inv(self.Q)
            self.P = 0.5 * (Pn + Pn.T)
            if np.all(np.isfinite(self.P)):
                self.pnorm = self._power()   # (the C computes it after BGF updates and on demand)
        return tau
