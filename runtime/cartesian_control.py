"""Cartesian-space adaptive control at run time (thesis §3.7): the Python reference of the generated
controller, its ctypes binding, a circle in task space, and a closed loop on the joint-space plant.

* :class:`ReferenceCartesian` performs, in numpy with the same CasADi law
  (:func:`roboadapt.codegen.cartesian_c.kernel_function`), exactly the sampled algorithm of the
  generated ``<robot>_cartesian_<a|b>.c``: validation, status codes, τ, then â ← â − Δ·Γ·Yᵀs.
  The tests require the compiled C to agree with it to ~1e-12.
* :class:`CompiledCartesian` steps the compiled C through ctypes (same interface).
* :func:`closed_loop` runs either against the robot's *joint-space* dynamics H(q, π)q̈ +
  C q̇ + g + F = τ with the plant's true parameters π (the model's ``plant_H``/``plant_bias``
  functions, the same expressions as the generated C plant), integrated by RK4 with
  ``substeps`` substeps per controller sample (zero-order hold on τ).  The controller only ever
  sees q, q̇ and the task-space reference.
"""
from __future__ import annotations

import ctypes
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from roboadapt.codegen.cartesian_c import (INIT_CODES, STEP_CODES, cartesian_sources, kernel_function,
                                           prefix, variant_of)
from roboadapt.symbolic.cartesian import CartesianModel

from .reference import _spd, bounded_euler_step  # the joint-space truth model's SPD check and bounded update

STATUS = {n: v for n, v, _ in STEP_CODES}
INIT = {n: v for n, v, _, _ in INIT_CODES}


def default_config(cm: CartesianModel, law: str, dt=1e-3, lam=10.0, kd=20.0, gamma=1.0, mu0=0.05, w_min=0.05,
                   k_null=0.0, q_null=None) -> dict:
    """A configuration dict (the fields of ``<P>_config``; matrices as 2-D arrays)."""
    n, k, m = cm.n, cm.k, cm.model.m
    kdim = n if variant_of(law) == "a" else k
    g = np.asarray(gamma, dtype=float)
    return {"dt": dt, "Lambda": lam * np.eye(k), "Kd": kd * np.eye(kdim),
            "Gamma": np.diag(g * np.ones(max(m, 1))) if g.ndim <= 1 else g,
            "mu0": mu0, "w_min": w_min, "winv": np.ones(n), "k_null": k_null,
            "q_null": np.zeros(n) if q_null is None else np.asarray(q_null, dtype=float),
            "deadzone": np.zeros(kdim), "use_bounds": 0,
            "a_min": np.full(max(m, 1), -np.inf), "a_max": np.full(max(m, 1), np.inf)}


def init_code(cm: CartesianModel, law: str, cfg: dict, a0=None) -> int:
    """The code ``<P>_init`` returns (the same checks in the same order)."""
    m = cm.model.m
    dt = float(cfg["dt"])
    if not (np.isfinite(dt) and dt > 0):
        return INIT["EINIT_DT"]
    vals = [cfg["Lambda"], cfg["Kd"], cfg["Gamma"], cfg["mu0"], cfg["w_min"], cfg["winv"], cfg["k_null"],
            cfg["q_null"], cfg["deadzone"]] + ([a0] if a0 is not None else [])
    if not all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in vals) or any(
            np.any(np.isnan(np.asarray(cfg[b], dtype=float))) for b in ("a_min", "a_max")):
        return INIT["EINIT_NONFINITE"]
    if not _spd(cfg["Lambda"]):
        return INIT["EINIT_LAMBDA"]
    if not _spd(cfg["Kd"]):
        return INIT["EINIT_KD"]
    if m > 0 and not _spd(np.asarray(cfg["Gamma"], dtype=float)[:m, :m]):
        return INIT["EINIT_GAMMA"]
    if not (cfg["mu0"] > 0 and cfg["w_min"] > 0):
        return INIT["EINIT_DAMPING"]
    if not np.all(np.asarray(cfg["winv"], dtype=float) > 0):
        return INIT["EINIT_WINV"]
    if cfg["k_null"] < 0:
        return INIT["EINIT_NULL"]
    if np.any(np.asarray(cfg["deadzone"], dtype=float) < 0):
        return INIT["EINIT_NEGATIVE"]
    if cfg["use_bounds"] and not np.all(np.asarray(cfg["a_min"], dtype=float)[:m] <= np.asarray(cfg["a_max"],
                                                                                              dtype=float)[:m]):
        return INIT["EINIT_BOUNDS"]
    return INIT["INIT_OK"]


class ReferenceCartesian:
    """The generated algorithm in Python (see the module docstring)."""

    def __init__(self, cm: CartesianModel, law: str, cfg: dict, a0=None):
        code = init_code(cm, law, cfg, a0)
        if code != 0:
            name = next(nm for nm, v, _, _ in INIT_CODES if v == code)
            raise ValueError(f"config refused: {name} ({code})")
        self.cm, self.law, self.cfg = cm, law, dict(cfg)
        self.fn = kernel_function(cm, law)
        self.n, self.k, self.m = cm.n, cm.k, cm.model.m
        self.a = np.zeros(self.m) if a0 is None else np.array(a0, dtype=float)
        self.tau_last = np.zeros(self.n)
        self.status = 0
        self.s = self.xt = None
        self.w2 = self.mu2 = 0.0

    def step(self, q, qd, xd, vd, ad) -> np.ndarray:
        c = self.cfg
        if not all(np.all(np.isfinite(v)) for v in (q, qd, xd, vd, ad)):
            self.status = STATUS["ERR_INPUT"]
            return self.tau_last.copy()
        out = self.fn(q, qd, xd, vd, ad, self.a, c["Lambda"], c["Kd"], c["mu0"], c["w_min"], c["winv"],
                      c["k_null"], c["q_null"], c["deadzone"])
        tau, yts, s, xt, w2, mu2 = (np.array(o, dtype=float).ravel() for o in out[:6])
        G = np.asarray(c["Gamma"], dtype=float)[:self.m, :self.m]
        anew = self.a.copy()
        with np.errstate(all="ignore"):
            bound = bounded_euler_step(anew, G @ yts, c["dt"], bool(c["use_bounds"]),
                                       np.asarray(c["a_min"], dtype=float), np.asarray(c["a_max"], dtype=float))
        if not all(np.all(np.isfinite(v)) for v in (tau, yts, anew, s, xt, w2, mu2)):
            self.status = STATUS["ERR_OUTPUT"]
            return self.tau_last.copy()
        self.a, self.tau_last, self.s, self.xt = anew, tau, s, xt
        self.w2, self.mu2 = float(w2[0]), float(mu2[0])
        self.status = (STATUS["DAMPED"] if self.w2 < c["w_min"] ** 2 else STATUS["OK"]) | (
            STATUS["AT_BOUND"] if bound else 0)
        return tau.copy()

    @property
    def manipulability(self) -> float:
        return float(np.sqrt(max(self.w2, 0.0)))


_DP = ctypes.POINTER(ctypes.c_double)


def _state_getters(f, scalars) -> dict:
    """The compiled state accessors ``estimates``, ``s``, ``task_error`` (double *) and the scalar ones
    ``scalars`` (double), bound by name through ``f(name)`` (the prefixed C symbol)."""
    getters = {}
    for nm in ("estimates", "s", "task_error"):
        g = f(nm)
        g.argtypes = [ctypes.c_void_p]
        g.restype = _DP
        getters[nm] = g
    for nm in scalars:
        g = f(nm)
        g.argtypes = [ctypes.c_void_p]
        g.restype = ctypes.c_double
        getters[nm] = g
    return getters


class _CompiledState:
    """The state read-outs both compiled Cartesian controllers share: â (``m``), s (``sdim``), x̃ (``k``)
    and the manipulability, from ``self._getters`` on the caller-owned ``self.state``."""

    @property
    def a(self) -> np.ndarray:
        return np.ctypeslib.as_array(self._getters["estimates"](self.state), (max(self.m, 1),))[:self.m].copy()

    @property
    def s(self) -> np.ndarray:
        return np.ctypeslib.as_array(self._getters["s"](self.state), (self.sdim,)).copy()

    @property
    def xt(self) -> np.ndarray:
        return np.ctypeslib.as_array(self._getters["task_error"](self.state), (self.k,)).copy()

    @property
    def manipulability(self) -> float:
        return float(self._getters["manipulability"](self.state))


def build_library(cm: CartesianModel, laws=("cartesian-a", "cartesian-b")):
    """Write the controllers' C into a temporary folder, compile with the strict flags, load."""
    from .build import build_shared, load
    with tempfile.TemporaryDirectory() as tmp:
        for law in laws:
            for name, text in cartesian_sources(cm, law).items():
                Path(tmp, name).write_text(text)
        lib = build_shared(Path(tmp), f"{cm.model.robot.name}_cartesian")
    return load(lib)


class CompiledCartesian(_CompiledState):
    """The compiled ``<P>_step`` with the interface of :class:`ReferenceCartesian`."""

    def __init__(self, lib, cm: CartesianModel, law: str, cfg: dict, a0=None):
        P = prefix(cm.model.robot.name, law)
        f = lambda nm: getattr(lib, f"{P}_{nm}")  # noqa: E731
        for nm in ("n", "k", "m", "sdim"):
            f(nm).restype = ctypes.c_int
        self.n, self.k, self.m, self.sdim = f("n")(), f("k")(), f("m")(), f("sdim")()
        mm = max(self.m, 1)
        kd = self.n if variant_of(law) == "a" else self.k
        fields = [("dt", ctypes.c_double), ("Lambda", ctypes.c_double * (self.k * self.k)),
                  ("Kd", ctypes.c_double * (kd * kd)), ("Gamma", ctypes.c_double * (mm * mm)),
                  ("mu0", ctypes.c_double), ("w_min", ctypes.c_double), ("winv", ctypes.c_double * self.n),
                  ("k_null", ctypes.c_double), ("q_null", ctypes.c_double * self.n),
                  ("deadzone", ctypes.c_double * self.sdim), ("use_bounds", ctypes.c_int),
                  ("a_min", ctypes.c_double * mm), ("a_max", ctypes.c_double * mm)]
        Config = type(f"CartConfig_{P}", (ctypes.Structure,), {"_fields_": fields})
        f("config_size").restype = ctypes.c_ulong
        f("state_size").restype = ctypes.c_ulong
        if ctypes.sizeof(Config) != f("config_size")():
            raise RuntimeError("config struct layout mismatch between Python and C")
        self.cfgs = Config()
        for name, _ in fields:
            v = np.asarray(cfg[name], dtype=float).ravel()
            if name == "use_bounds":
                self.cfgs.use_bounds = int(v[0])
            elif v.size == 1 and name in ("dt", "mu0", "w_min", "k_null"):
                setattr(self.cfgs, name, float(v[0]))
            else:
                tgt = getattr(self.cfgs, name)
                if name == "Gamma":
                    G = np.zeros((mm, mm))
                    G[:self.m, :self.m] = np.asarray(cfg["Gamma"], dtype=float)[:self.m, :self.m]
                    v = G.ravel()
                for i, x in enumerate(v):
                    tgt[i] = x
        self.state = ctypes.create_string_buffer(f("state_size")())
        self._step = f("step")
        self._step.argtypes = [ctypes.c_void_p] + [_DP] * 6
        self._step.restype = ctypes.c_int
        f("init").argtypes = [ctypes.c_void_p, ctypes.c_void_p, _DP]
        f("init").restype = ctypes.c_int
        self._a0 = None if a0 is None else np.ascontiguousarray(a0, dtype=float)
        code = f("init")(self.state, ctypes.byref(self.cfgs),
                         self._a0.ctypes.data_as(_DP) if self._a0 is not None else None)
        self.init_code = code
        if code != 0:
            name = next(nm for nm, v, _, _ in INIT_CODES if v == code)
            raise ValueError(f"config refused: {name} ({code})")
        self._getters = _state_getters(f, ("manipulability", "damping"))
        self.tau = np.zeros(self.n)
        self.status = 0

    def step(self, q, qd, xd, vd, ad) -> np.ndarray:
        args = [np.ascontiguousarray(v, dtype=float) for v in (q, qd, xd, vd, ad)]
        self.status = self._step(self.state, *[a.ctypes.data_as(_DP) for a in args],
                                 self.tau.ctypes.data_as(_DP))
        return self.tau.copy()



# ------------------------------------------------------------------------------ task trajectories


@dataclass
class Circle:
    """x_d(t) = c + r(cos φ(t) e₁ + sin φ(t) e₂), φ = φ₀ + ωt (e₁, e₂: the first two task axes
    unless ``plane`` gives two orthonormal vectors).  Constant speed rω from t = 0."""
    center: np.ndarray
    radius: float
    omega: float
    phase: float = 0.0
    plane: np.ndarray | None = None

    def __call__(self, t: float):
        c = np.asarray(self.center, dtype=float)
        k = c.size
        E = np.eye(k)[:, :2] if self.plane is None else np.asarray(self.plane, dtype=float).T
        ph = self.phase + self.omega * t
        r, w = self.radius, self.omega
        u = np.array([np.cos(ph), np.sin(ph)])
        du = np.array([-np.sin(ph), np.cos(ph)])
        return c + r * E @ u, r * w * E @ du, -r * w * w * E @ u


def inverse_kinematics(cm: CartesianModel, x_target, q_seed, iters: int = 200, tol: float = 1e-12):
    """q with x(q) = x_target by damped Newton from q_seed (for the initial state only)."""
    kin = cm.kinematics()
    q = np.array(q_seed, dtype=float)
    for _ in range(iters):
        x, J, _ = (np.array(v, dtype=float) for v in kin(q, np.zeros(cm.n)))
        e = x.ravel() - np.asarray(x_target, dtype=float)
        if np.linalg.norm(e) < tol:
            return q
        q = q - J.T @ np.linalg.solve(J @ J.T + 1e-12 * np.eye(cm.k), e)
    raise RuntimeError(f"inverse kinematics did not converge (|x − x_target| = {np.linalg.norm(e):.3g})")


# ------------------------------------------------------------------------------ closed loop


@dataclass
class LoopLog:
    t: np.ndarray
    q: np.ndarray
    x_err: np.ndarray
    tau: np.ndarray
    a_hat: np.ndarray
    status: np.ndarray
    manip: np.ndarray
    a_true: np.ndarray
    extra: dict = field(default_factory=dict)


def true_base(cm: CartesianModel, pi_true) -> np.ndarray:
    """a = K π_U of the plant's standard parameters (the values â should reach)."""
    m = cm.model
    return m.base.K_array() @ np.asarray(pi_true, dtype=float)[m.base.unknown] if m.m else np.zeros(0)


_PLANTS: dict = {}


def plant_step(model, dt: float, substeps: int):
    """(q, q̇, τ, π) -> (q, q̇) one sample later: RK4 with ``substeps`` substeps, τ held, q̈ =
    H⁻¹(τ − C q̇ − g − F) from the model's ``plant_H``/``plant_bias`` (one CasADi MX call per sample)."""
    import casadi as ca
    key = (id(model), dt, substeps)
    if key not in _PLANTS:
        n, npi = model.n, len(model.params)
        H, bias = model.function("plant_H"), model.function("plant_bias")
        q, qd, tau, pi = (ca.MX.sym(nm, k) for nm, k in (("q", n), ("qd", n), ("tau", n), ("pi", npi)))

        def acc(q_, v_):
            return ca.solve(H(q_, pi), tau - bias(q_, v_, pi))
        h = dt / substeps
        qq, vv = q, qd
        for _ in range(substeps):
            k1q, k1v = vv, acc(qq, vv)
            k2q, k2v = vv + 0.5 * h * k1v, acc(qq + 0.5 * h * k1q, vv + 0.5 * h * k1v)
            k3q, k3v = vv + 0.5 * h * k2v, acc(qq + 0.5 * h * k2q, vv + 0.5 * h * k2v)
            k4q, k4v = vv + h * k3v, acc(qq + h * k3q, vv + h * k3v)
            qq = qq + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            vv = vv + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        _PLANTS[key] = (model, ca.Function("cartesian_plant_step", [q, qd, tau, pi], [qq, vv]))
    return _PLANTS[key][1]


def closed_loop(cm: CartesianModel, controller, trajectory, pi_true, duration: float, dt: float,
                q0=None, substeps: int = 4, every: int = 10, engine: str = "builtin") -> LoopLog:
    """The controller against the joint-space plant (see the module docstring).  Initial state:
    zero task error, q(0) from inverse kinematics seeded by ``q0``, q̇(0) = J^+ ẋ_d(0).

    ``engine="mujoco"``: the plant is MuJoCo instead (:class:`roboadapt.runtime.mujoco_plant.MujocoPlant`,
    the MJCF built from the description's physical data and ``pi_true``; its RK4 with ``substeps``
    steps per sample, τ held): dynamics nobody here wrote."""
    kin = cm.kinematics()
    pi_true = np.asarray(pi_true, dtype=float)
    xd0, vd0, _ = trajectory(0.0)
    q = (np.array(q0, dtype=float) if cm.orientation   # a pose task starts where q0 puts it
         else inverse_kinematics(cm, xd0, q0 if q0 is not None else np.zeros(cm.n)))
    _, J, _ = (np.array(v, dtype=float) for v in kin(q, np.zeros(cm.n)))
    qd = np.linalg.pinv(J) @ vd0
    if engine == "mujoco":
        from .mujoco_plant import MujocoPlant
        mj = MujocoPlant(cm.model.robot, pi_true, [p.name for p in cm.model.params], q0=q, qd0=qd,
                         timestep=dt / substeps)

        def plant(q_, qd_, tau_, pi_):
            mj.advance(tau_, dt, substeps)
            return mj.q, mj.qd
    elif engine == "builtin":
        plant = plant_step(cm.model, dt, substeps)
    else:
        raise ValueError(f"engine: {engine!r} is not builtin or mujoco")
    steps = int(round(duration / dt))
    rows = {k: [] for k in ("t", "q", "x_err", "tau", "a_hat", "status", "manip")}
    for i in range(steps + 1):
        t = i * dt
        xd, vd, ad = trajectory(t)
        tau = controller.step(q, qd, xd, vd, ad)
        if i % every == 0 or controller.status != 0:
            x = np.array(kin(q, qd)[0]).ravel()
            rows["t"].append(t)
            rows["q"].append(q.copy())
            # the task error: x − x_d; with orientation, the controller's (x − x_d, e_o)
            rows["x_err"].append(np.array(controller.xt, dtype=float) if cm.orientation else x - xd)
            rows["tau"].append(tau)
            rows["a_hat"].append(np.array(controller.a, dtype=float))
            rows["status"].append(controller.status)
            rows["manip"].append(controller.manipulability)
        if i == steps:
            break
        q, qd = (np.array(v, dtype=float).ravel() for v in plant(q, qd, tau, pi_true))
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise FloatingPointError(f"the plant diverged at t = {t:.3f} s")
    arr = {k: np.array(v) for k, v in rows.items()}
    return LoopLog(arr["t"], arr["q"], arr["x_err"], arr["tau"], arr["a_hat"], arr["status"], arr["manip"],
                   true_base(cm, pi_true))


# ------------------------------------------------------------------------------ variant A, joint-space adaptations


def joint_config(cm: CartesianModel, adaptation: str, dt=1e-3, lam=10.0, mu0=0.05, w_min=0.05, k_null=0.0,
                 q_null=None, joint=None) -> dict:
    """A configuration of ``<robot>_cartesian_a_<adaptation>``: the Cartesian fields and ``joint``
    (the joint-space controller's config dict: Kd, Gamma, lambda_f, …; its dt and Lambda are set
    by the init)."""
    n, k = cm.n, cm.k
    return {"dt": dt, "Lambda": lam * np.eye(k), "mu0": mu0, "w_min": w_min, "winv": np.ones(n),
            "k_null": k_null, "q_null": np.zeros(n) if q_null is None else np.asarray(q_null, dtype=float),
            "joint": dict(joint or {})}


def _joint_cfg_of(cm: CartesianModel, cfg: dict) -> dict:
    """cfg.joint with dt = cfg.dt and Λ = I (what the C init passes on)."""
    return {**cfg["joint"], "dt": float(cfg["dt"]), "Lambda": np.eye(cm.n)}


def joint_init_code(cm: CartesianModel, adaptation: str, cfg: dict, a0=None) -> int:
    """The code ``<robot>_cartesian_a_<adaptation>_init`` returns (same checks, same order)."""
    from roboadapt.codegen.cartesian_c import JOINT_OFFSET

    from .reference import init_code as joint_code
    dt = float(cfg["dt"])
    if not (np.isfinite(dt) and dt > 0):
        return INIT["EINIT_DT"]
    vals = [cfg["Lambda"], cfg["mu0"], cfg["w_min"], cfg["winv"], cfg["k_null"], cfg["q_null"]]
    if not all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in vals):
        return INIT["EINIT_NONFINITE"]
    if not _spd(cfg["Lambda"]):
        return INIT["EINIT_LAMBDA"]
    if not (cfg["mu0"] > 0 and cfg["w_min"] > 0):
        return INIT["EINIT_DAMPING"]
    if not np.all(np.asarray(cfg["winv"], dtype=float) > 0):
        return INIT["EINIT_WINV"]
    if cfg["k_null"] < 0:
        return INIT["EINIT_NULL"]
    c = joint_code("slotine-li", adaptation, _joint_cfg_of(cm, cfg), a0, cm.n, cm.model.m)
    return 0 if c == 0 else JOINT_OFFSET + c


class ReferenceCartesianJoint:
    """Variant A with a joint-space adaptation, in Python: the Cartesian kernel's q̇_r, q̈_r fed to
    the joint-space truth model (:class:`roboadapt.runtime.reference.ReferenceController`) exactly
    as the generated wrapper feeds the generated joint-space controller."""

    def __init__(self, cm: CartesianModel, adaptation: str, cfg: dict, a0=None):
        from .reference import ReferenceController
        code = joint_init_code(cm, adaptation, cfg, a0)
        if code != 0:
            raise ValueError(f"config refused: code {code}")
        self.cm, self.adaptation, self.cfg = cm, adaptation, dict(cfg)
        self.fn = kernel_function(cm, "cartesian-a")
        self.n, self.k, self.m = cm.n, cm.k, cm.model.m
        self.joint = ReferenceController(cm.model, "slotine-li", adaptation, _joint_cfg_of(cm, cfg), a0)
        self.status = 0
        self.s = self.xt = None
        self.w2 = self.mu2 = 0.0

    def set_measured_torque(self, tau) -> int:
        return self.joint.set_measured_torque(tau)

    def step(self, t, q, qd, xd, vd, ad) -> np.ndarray:
        c, n = self.cfg, self.n
        if not (np.isfinite(t) and all(np.all(np.isfinite(v)) for v in (q, qd, xd, vd, ad))):
            self.status = STATUS["ERR_INPUT"]
            return self.joint.tau_prev.copy()
        z = np.zeros(max(n * n, self.m, 1))
        out = self.fn(q, qd, xd, vd, ad, z[:self.m], c["Lambda"], z[:n * n].reshape(n, n), c["mu0"], c["w_min"],
                      c["winv"], c["k_null"], c["q_null"], z[:n])
        _, _, s, xt, w2, mu2, qdr, qddr = (np.array(o, dtype=float).ravel() for o in out)
        if not all(np.all(np.isfinite(v)) for v in (qdr, qddr, s, xt, w2, mu2)):
            self.status = STATUS["ERR_OUTPUT"]
            return self.joint.tau_prev.copy()
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        tau = self.joint.step(t, q, qd, q, qdr, qddr + (qd - qdr))
        code = self.joint.status
        if code < 0:
            self.status = code
            return np.array(tau, dtype=float).copy()
        self.s, self.xt, self.w2, self.mu2 = s, xt, float(w2[0]), float(mu2[0])
        self.status = (STATUS["DAMPED"] if self.w2 < c["w_min"] ** 2 else 0) | (STATUS["AT_BOUND"] if code == 1 else 0)
        return np.array(tau, dtype=float).copy()

    @property
    def a(self) -> np.ndarray:
        return self.joint.a.copy()

    @property
    def manipulability(self) -> float:
        return float(np.sqrt(max(self.w2, 0.0)))


def build_joint_library(cm: CartesianModel, adaptations):
    """Generate the whole folder (kernels, the joint-space controllers ``slotine-li`` + each
    adaptation, the Cartesian wrappers) into a temporary folder, compile with the strict flags, load."""
    from roboadapt.codegen.cartesian_c import cartesian_joint_sources
    from roboadapt.codegen.generate import write_sources

    from .build import build_shared, load
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp, "gen")

        def extra():
            files = {}
            for ad in adaptations:
                files.update(cartesian_joint_sources(cm, ad))
            return files, []
        write_sources(cm.model, [("slotine-li", ad) for ad in adaptations], out, extra=extra)
        lib = build_shared(out, f"{cm.model.robot.name}_cartesian_joint")
    return load(lib)


class CompiledCartesianJoint(_CompiledState):
    """The compiled ``<robot>_cartesian_a_<adaptation>`` with the interface of
    :class:`ReferenceCartesianJoint`."""

    def __init__(self, lib, cm: CartesianModel, adaptation: str, cfg: dict, a0=None):
        from roboadapt.codegen.cartesian_c import joint_prefix

        from .binding import config_struct, fill_struct
        P = joint_prefix(cm.model.robot.name, adaptation)
        f = lambda nm: getattr(lib, f"{P}_{nm}")  # noqa: E731
        for nm in ("n", "k", "m"):
            f(nm).restype = ctypes.c_int
        self.n, self.k, self.m = f("n")(), f("k")(), f("m")()
        mm = max(self.m, 1)
        Joint = config_struct(self.n, mm)
        fields = [("dt", ctypes.c_double), ("Lambda", ctypes.c_double * (self.k * self.k)),
                  ("mu0", ctypes.c_double), ("w_min", ctypes.c_double), ("winv", ctypes.c_double * self.n),
                  ("k_null", ctypes.c_double), ("q_null", ctypes.c_double * self.n), ("joint", Joint)]
        Config = type(f"CartJointConfig_{P}", (ctypes.Structure,), {"_fields_": fields})
        f("config_size").restype = ctypes.c_ulong
        f("state_size").restype = ctypes.c_ulong
        if ctypes.sizeof(Config) != f("config_size")():
            raise RuntimeError("config struct layout mismatch between Python and C")
        self.cfgs = Config()
        fill_struct(self.cfgs, {k: v for k, v in cfg.items() if k != "joint"})
        fill_struct(self.cfgs.joint, cfg["joint"])
        self.state = ctypes.create_string_buffer(f("state_size")())
        self._step = f("step")
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_double] + [_DP] * 6
        self._step.restype = ctypes.c_int
        f("init").argtypes = [ctypes.c_void_p, ctypes.c_void_p, _DP]
        f("init").restype = ctypes.c_int
        self._a0 = None if a0 is None else np.ascontiguousarray(np.resize(np.asarray(a0, dtype=float), mm))
        self.init_code = f("init")(self.state, ctypes.byref(self.cfgs),
                                   self._a0.ctypes.data_as(_DP) if self._a0 is not None else None)
        if self.init_code != 0:
            raise ValueError(f"config refused: code {self.init_code}")
        self._getters = _state_getters(f, ("manipulability",))
        self.sdim = self.n             # the joint-adaptation law's s has one entry a joint
        self._meas = f("set_measured_torque")
        self._meas.argtypes = [ctypes.c_void_p, _DP]
        self._meas.restype = ctypes.c_int
        self.tau = np.zeros(self.n)
        self.status = 0

    def set_measured_torque(self, tau) -> int:
        t = np.ascontiguousarray(tau, dtype=float)
        return self._meas(self.state, t.ctypes.data_as(_DP))

    def step(self, t, q, qd, xd, vd, ad) -> np.ndarray:
        args = [np.ascontiguousarray(v, dtype=float) for v in (q, qd, xd, vd, ad)]
        self.status = self._step(self.state, float(t), *[a.ctypes.data_as(_DP) for a in args],
                                 self.tau.ctypes.data_as(_DP))
        return self.tau.copy()



class TimedController:
    """Adapts a controller whose step takes t first (the joint-adaptation wrappers) to
    :func:`closed_loop`'s step(q, q̇, x_d, ẋ_d, ẍ_d), counting samples of ``dt``."""

    def __init__(self, ctl, dt: float):
        self.ctl, self.dt, self.k = ctl, dt, 0

    def step(self, q, qd, xd, vd, ad):
        tau = self.ctl.step(self.k * self.dt, q, qd, xd, vd, ad)
        self.k += 1
        return tau

    def __getattr__(self, name):
        return getattr(self.ctl, name)
