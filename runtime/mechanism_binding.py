"""ctypes binding of the generated θ-space controllers (:mod:`roboadapt.codegen.mechanism_c`).

:class:`MechanismControllerC` is a drop-in replacement for
:class:`roboadapt.runtime.mechanism_control.MechanismController`: the same
``step(q, qd, th_d, thd_d, thdd_d) -> τ`` and the same read-outs (``theta``, ``thd``, ``F``,
``Z``, ``c``, ``law.a``), computed by the generated C.  The C sources are generated from the
mechanism's integrated model into a private temporary folder and compiled through the build
cache (:func:`roboadapt.runtime.build.build_shared`, strict flags), once per process and
(mechanism, law).

A rejected sample (``status < 0``, codes in ``mechanism_c.STEP_CODES``) returns the held torque
(the last good one) like the C; ``strict=True`` raises :class:`MechanismStepError` instead.
"""
from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

from roboadapt.codegen import mechanism_c as mc
from roboadapt.runtime.binding import fill_struct

_DP = ctypes.POINTER(ctypes.c_double)
_LIBS: dict = {}

#: run_mechanism's law names -> (generated law, adaptation)
LAW_NAMES = {"adaptive": ("theta-adaptive", "gradient"), "computed-torque": ("theta-computed-torque", "none")}


class MechanismStepError(RuntimeError):
    """A generated step returned an error status (``strict=True``)."""

    def __init__(self, code: int, message: str):
        super().__init__(f"step status {code}: {message}")
        self.code, self.message = code, message

    def __reduce__(self):
        return (MechanismStepError, (self.code, self.message))


def step_message(code: int) -> str:
    for name, value, meaning in mc.STEP_CODES:
        if value == code:
            return f"{name}: {meaning}"
    return "unknown code"


def init_message(code: int) -> str:
    for _, value, field, reason in mc.INIT_CODES:
        if value == code:
            return f"{field}: {reason}" if field else reason
    return "unknown code"


def library(im, law: str, adaptation: str):
    """(ctypes library, C prefix) of one generated law of the integrated model ``im``."""
    from roboadapt.codegen.generate import CFLAGS
    from roboadapt.runtime.build import build_shared, load

    key = (id(im), law, adaptation)
    if key not in _LIBS:
        files = mc.mechanism_sources(im, [(law, adaptation)], CFLAGS)
        with tempfile.TemporaryDirectory(prefix="roboadapt-mech-") as tmp:
            for name, text in files.items():
                Path(tmp, name).write_text(text)
            lib = load(build_shared(Path(tmp), im.mech.name))
        _LIBS[key] = (lib, mc.c_prefix(im.mech.name, law, adaptation), im)   # keep im alive: id() stays unique
    return _LIBS[key][:2]


def config_struct(sz: dict):
    fields = []
    for ctype, name, length, _ in mc.CONFIG_FIELDS:
        base = ctypes.c_double if ctype == "double" else ctypes.c_int
        fields.append((name, base if length is None else base * mc.length_of(length, sz)))
    return type("MechanismConfig", (ctypes.Structure,), {"_fields_": fields})


def _gain(value, n: int, path: str) -> np.ndarray:
    from roboadapt.runtime.mechanism_control import _gain as g
    return g(value, n, path)


class _Law:
    """``ctl.law``: the estimates â as ``.a`` (like the Python laws)."""

    def __init__(self, owner, name):
        self._o, self.name = owner, name

    @property
    def a(self) -> np.ndarray:
        return self._o.estimates

    @property
    def s(self) -> np.ndarray:
        return self._o._read("s", self._o.n1)

    @property
    def e(self) -> np.ndarray:
        return self._o.prediction_error


def _estimates(v, m: int, M: int, name: str) -> np.ndarray:
    """A per-parameter vector: a scalar (every adapted parameter) or exactly ``m`` values, padded
    with zeros to the C array's ``M`` (M > m only when nothing is adapted)."""
    a = np.atleast_1d(np.asarray(v, float))
    if a.size == 1:
        a = np.full(m, float(a[0]))
    if a.shape != (m,):
        raise ValueError(f"{name}: expected {m} values (one per adapted base parameter), got {a.size}")
    return np.concatenate([a, np.zeros(M - m)])


class MechanismControllerC:
    """The generated controller of ``law`` ("adaptive" | "computed-torque") for the integrated
    model ``im``, configured like :func:`roboadapt.runtime.mechanism_sim.run_mechanism`'s gains.

    gains — adaptive: Lambda, Kd, Gamma (scalars, diagonals or matrices), optional a0, a_min,
    a_max (use_bounds is set when either is given; a missing side is ∓∞), deadzone, and
    lambda_f (given: composite-cg adaptation with that filter bandwidth, else gradient);
    computed-torque: K1, K2 and ``pi`` (the model's standard parameters; default the document's
    nominal ones).  ``c``: torque weights (default the robots' torque limits).  ``project``,
    ``newton_max_iter``, ``newton_tol``, ``singular_tol``: as in the C config
    (docs/mechanism-c.md)."""

    def __init__(self, im, law: str, gains: dict, dt: float, c=None, pi=None, project: bool = False,
                 newton_max_iter: int = mc.DEFAULTS["newton_max_iter"], newton_tol: float = mc.DEFAULTS["newton_tol"],
                 singular_tol: float = mc.DEFAULTS["singular_tol"], strict: bool = False, config: dict | None = None):
        from roboadapt.runtime.mechanism_control import torque_weights

        if law not in LAW_NAMES:
            raise ValueError(f"law: {law!r} is not one of {', '.join(map(repr, LAW_NAMES))}")
        glaw, adaptation = LAW_NAMES[law]
        if law == "adaptive" and gains.get("lambda_f") is not None:
            adaptation = "composite-cg"           # the prediction-error filter bandwidth turns composite on
        self.im, self.dt, self.strict = im, float(dt), strict
        self.lib, self.p = library(im, glaw, adaptation)
        self.sz = mc.sizes(im)
        self.n, self.n1, self.m = self.sz["N"], self.sz["N1"], self.sz["m"]
        fn = self._fn
        fn("config_size").restype = ctypes.c_ulong
        fn("state_size").restype = ctypes.c_ulong
        self.Config = config_struct(self.sz)
        if ctypes.sizeof(self.Config) != fn("config_size")():
            raise RuntimeError("config struct layout mismatch between Python and C")
        self.c = torque_weights(im) if c is None else np.asarray(c, float)
        cfg = {"dt": self.dt, "c": self.c, "project": int(bool(project)), "newton_max_iter": int(newton_max_iter),
               "newton_tol": float(newton_tol), "singular_tol": float(singular_tol)}
        a0 = None
        n1, M = self.n1, self.sz["M"]
        if law == "adaptive":
            cfg.update(Lambda=_gain(gains["Lambda"], n1, "Lambda"), Kd=_gain(gains["Kd"], n1, "Kd"),
                       Gamma=_gain(gains["Gamma"], self.m, "Gamma"))
            if adaptation == "composite-cg":
                cfg["lambda_f"] = float(gains["lambda_f"])
            if gains.get("deadzone") is not None:
                cfg["deadzone"] = np.broadcast_to(np.asarray(gains["deadzone"], float), (n1,))
            if gains.get("a_min") is not None or gains.get("a_max") is not None:
                cfg["use_bounds"] = 1
                cfg["a_min"] = (np.full(M, -np.inf) if gains.get("a_min") is None
                                else _estimates(gains["a_min"], self.m, M, "a_min"))
                cfg["a_max"] = (np.full(M, np.inf) if gains.get("a_max") is None
                                else _estimates(gains["a_max"], self.m, M, "a_max"))
            if gains.get("a0") is not None:
                a0 = _estimates(gains["a0"], self.m, M, "a0")
        else:
            cfg.update(K1=_gain(gains["K1"], n1, "K1"), K2=_gain(gains["K2"], n1, "K2"),
                       pi=np.asarray(im.pi_nominal if pi is None else pi, float))
        cfg.update(config or {})
        self.cfg = fill_struct(self.Config(), cfg)
        self.state = ctypes.create_string_buffer(fn("state_size")())
        self._step = fn("step")
        self._step.argtypes = [ctypes.c_void_p] + [_DP] * 6
        self._step.restype = ctypes.c_int
        for name in ("estimates", "theta", "theta_dot", "motion_input", "Z", "s", "q_model", "prediction_error"):
            fn(name).restype = _DP
            fn(name).argtypes = [ctypes.c_void_p]
        fn("newton_iterations").restype = ctypes.c_int
        fn("newton_iterations").argtypes = [ctypes.c_void_p]
        fn("init").argtypes = [ctypes.c_void_p, ctypes.c_void_p, _DP]
        fn("init").restype = ctypes.c_int
        self._a0 = None if a0 is None else np.ascontiguousarray(a0, float)
        rc = fn("init")(self.state, ctypes.byref(self.cfg), None if a0 is None else self._a0.ctypes.data_as(_DP))
        if rc != 0:
            raise ValueError(f"controller init rejected the configuration (code {rc}: {init_message(rc)})")
        self.law = _Law(self, law)
        self.tau = np.zeros(self.n)
        self.status = 0
        self.steps = 0

    def _fn(self, name):
        return getattr(self.lib, f"{self.p}_{name}")

    def _read(self, name, k):
        return np.ctypeslib.as_array(self._fn(name)(self.state), shape=(k,)).copy()

    def step(self, q, qd, th_d, thd_d, thdd_d) -> np.ndarray:
        """One sample (see the module docstring); returns τ (n)."""
        def vec(x, k, what):
            a = np.ascontiguousarray(np.atleast_1d(np.asarray(x, dtype=float)))
            if a.ndim != 1 or a.size != k:
                raise ValueError(f"{what}: expected {k} values, got shape {a.shape}")
            return a
        args = [vec(q, self.n, "q"), vec(qd, self.n, "qd"), vec(th_d, self.n1, "th_d"),
                vec(thd_d, self.n1, "thd_d"), vec(thdd_d, self.n1, "thdd_d")]
        self.status = self._step(self.state, *(a.ctypes.data_as(_DP) for a in args), self.tau.ctypes.data_as(_DP))
        if self.status >= 0:
            self.steps += 1
        elif self.strict:
            raise MechanismStepError(self.status, step_message(self.status))
        return self.tau.copy()

    def reset(self, a0=None) -> int:
        f = self._fn("reset")
        f.argtypes = [ctypes.c_void_p, _DP]
        f.restype = ctypes.c_int
        a = None if a0 is None else np.ascontiguousarray(_estimates(a0, self.m, self.sz["M"], "a0"))
        self.steps = 0
        return f(self.state, None if a is None else a.ctypes.data_as(_DP))

    # read-outs of the last accepted sample (None before the first, as in the Python controller)
    @property
    def theta(self):
        return self._read("theta", self.n1) if self.steps else None

    @property
    def thd(self):
        return self._read("theta_dot", self.n1) if self.steps else None

    @property
    def F(self):
        return self._read("motion_input", self.n1) if self.steps else None

    @property
    def Z(self):
        return self._read("Z", self.n * self.n1).reshape(self.n, self.n1) if self.steps else None

    @property
    def q_model(self):
        return self._read("q_model", self.n) if self.steps else None

    @property
    def newton_iterations(self) -> int:
        return int(self._fn("newton_iterations")(self.state))

    @property
    def prediction_error(self):
        """e = Wâ − y of the last accepted sample (composite-cg; zeros otherwise)."""
        return self._read("prediction_error", self.n1)

    @property
    def estimates(self) -> np.ndarray:
        return self._read("estimates", self.sz["M"])[:self.m]
