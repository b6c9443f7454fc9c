"""ctypes drop-in for :class:`roboadapt.runtime.contour_control.ContourController`: the generated C of
:mod:`roboadapt.codegen.contour_c`, compiled once per (model, law) and process.

:class:`ContourControllerC` validates its configuration with the Python controller (the same
``path: reason`` errors, and the §8.4.3C contact guarantee when D_x/D_y are given), then runs every
sample in C.  It has the interface ``run_contour(controller=...)`` uses: ``step``, ``sense``,
``last`` (the sample's quantities), ``pi``, ``delta_hat``; ``rejected`` counts the samples the C step
refused (status < 0: the last good torque is held, as the C code returns it)."""
from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

from roboadapt.codegen import contour_c as cc

_LIBS: dict = {}


class ContourStepError(RuntimeError):
    def __init__(self, code: int, message: str):
        super().__init__(f"contour step: status {code}: {message}")
        self.code, self.message = code, message

    def __reduce__(self):
        return (ContourStepError, (self.code, self.message))


def _step_message(codes, code: int) -> str:
    """The message of C step status ``code`` in a codegen module's STEP_CODES table."""
    return next((m for _, v, m in codes if v == code), f"unknown status {code}")


def _init_message(codes, code: int) -> str:
    """The ``field: reason`` message of C init code ``code`` in a codegen module's INIT_CODES table."""
    return next((f"{f + ': ' if f else ''}{m}" for _, v, f, m in codes if v == code), f"unknown code {code}")


def step_message(code: int) -> str:
    return _step_message(cc.STEP_CODES, code)


def init_message(code: int) -> str:
    return _init_message(cc.INIT_CODES, code)


def _library(cache: dict, cm, law: str, sources, c_prefix, tmp_prefix: str):
    """(ctypes library, C prefix) of one generated law of ``cm``, built once per (model, law) into ``cache``.

    ``sources(cm, [law], CFLAGS)`` gives the C files, ``c_prefix(name, law)`` their symbol prefix; the
    model's ``im`` is kept in the cache so that its id() stays unique while the entry lives."""
    from roboadapt.codegen.generate import CFLAGS
    from roboadapt.runtime.build import build_shared, load

    key = (id(cm.im), law)
    if key not in cache:
        files = sources(cm, [law], CFLAGS)
        with tempfile.TemporaryDirectory(prefix=tmp_prefix) as tmp:
            for name, text in files.items():
                Path(tmp, name).write_text(text)
            lib = load(build_shared(Path(tmp), cm.im.mech.name + "_contour"))
        cache[key] = (lib, c_prefix(cm.im.mech.name, law), cm.im)
    return cache[key][:2]


def library(cm, law: str):
    """(ctypes library, C prefix) of one generated contour law of the ContourModel ``cm``."""
    return _library(_LIBS, cm, law, cc.contour_sources, cc.c_prefix, "roboadapt-contour-")


def _config_struct(config_fields, name: str):
    fields = [(n, ctypes.c_double if t == "double" else ctypes.c_int) for t, n, _ in config_fields]
    return type(name, (ctypes.Structure,), {"_fields_": fields})


def config_struct():
    return _config_struct(cc.CONFIG_FIELDS, "ContourConfig")


class ContourCBase:
    """What the planar-contour and plane-contact C controllers share: the configuration common to both
    generated laws (gains, ε, k0, v_ε, μ, the force sensor, the singularity tolerance), the caller-owned
    state buffer, init, the ``sense`` entry point and the state accessors (``pi``, ``delta_hat``).

    A subclass sets ``_codegen`` (its codegen module, for DEFAULTS and INIT_CODES), ``_what`` (the name in
    the init error), ``_step_error(code)`` (the exception of a refusal with no torque to hold) and
    binds its own ``step`` (the two laws' step signatures and outputs differ)."""

    _codegen = cc
    _what = "contour controller"

    def _common_config(self, ref, cfg_type, dt: float, singular_tol):
        """A configuration struct filled from the validated Python reference controller ``ref``."""
        cfg = cfg_type()
        cfg.dt = dt
        if self.law == "computed-torque":
            cfg.g1, cfg.g2, cfg.Gamma = ref.K1, ref.K2, 0.0
        else:
            cfg.g1, cfg.g2, cfg.Gamma = ref.lam, ref.Kd, ref.Gamma
        cfg.eps_value, cfg.eps_is_eps0 = ref.eps_value, int(ref.eps_key == "epsilon0")
        cfg.k0, cfg.v_eps, cfg.mu = ref.k0, ref.v_eps, self.cm.mu
        cfg.sensor_period = ref.sensor["period"] if ref.sensor else 0
        cfg.sensor_alpha = ref.sensor["alpha"] if ref.sensor else 1.0
        cfg.singular_tol = self._codegen.DEFAULTS["singular_tol"] if singular_tol is None else singular_tol
        return cfg

    def _init_state(self, cfg, ref):
        """Allocate the state buffer, run the C init with ``cfg`` and ``ref.pi``, bind ``sense``."""
        size = self._fn("state_size", ctypes.c_ulong)()
        self._state = ctypes.create_string_buffer(int(size))
        self._cfg = cfg
        self._npi = self.cm.model.pi.numel()
        pi0 = np.ascontiguousarray(ref.pi, float)
        code = self._fn("init")(self._state, ctypes.byref(cfg), pi0.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        if code != 0:
            raise ValueError(f"{self._what} init: {_init_message(self._codegen.INIT_CODES, code)}")
        g = self._fn("sense")
        g.argtypes = [ctypes.c_void_p, ctypes.c_double]
        self._sense = g
        self.rejected = 0
        self.last_status = 0
        self.last: dict = {}

    def _refused(self, code: int, tau) -> bool:
        """Record one C step's status; True when the C code refused the sample (status < 0, ``tau`` is
        the held last good torque).  A refusal before any good sample raises ``self._step_error(code)``:
        there is no torque to hold."""
        self.last_status = code
        if code < 0:
            self.rejected += 1
            if not self.last:
                raise self._step_error(code)
            return True
        return False

    def _fn(self, name, restype=ctypes.c_int):
        f = getattr(self.lib, f"{self.P}_{name}")
        f.restype = restype
        return f

    def _scalar(self, name) -> float:
        f = self._fn(name, ctypes.c_double)
        f.argtypes = [ctypes.c_void_p]
        return float(f(self._state))

    def _vec(self, name, k):
        f = self._fn(name, ctypes.POINTER(ctypes.c_double))
        f.argtypes = [ctypes.c_void_p]
        p = f(self._state)
        return np.array([p[i] for i in range(k)])

    @property
    def pi(self) -> np.ndarray:
        return self._vec("estimates", self._npi)

    @property
    def delta_hat(self) -> float:
        return self._scalar("delta_hat")

    def sense(self, rn_measured: float):
        self._sense(self._state, float(rn_measured))


class ContourControllerC(ContourCBase):
    """The generated contour controller behind the ContourController interface (module docstring)."""

    def __init__(self, cm, law: str, gains: dict, force: dict, dt: float, pi=None, singular_tol=None):
        from roboadapt.runtime.contour_control import ContourController

        ref = ContourController(cm, law, gains, force, dt, pi)        # the same validation and errors
        self.cm, self.law, self.dt = cm, law, float(dt)
        self.lib, self.P = library(cm, "contour-" + law)
        cfg = self._common_config(ref, config_struct(), dt, singular_tol)
        self.guarantee = ref.guarantee
        f = self._fn("step")
        f.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double),
                      ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.POINTER(ctypes.c_double)]
        self._step = f
        self._init_state(cfg, ref)

    def _step_error(self, code: int) -> Exception:
        return ContourStepError(code, step_message(code))

    def step_status(self, q, qd, x_d, xd_d, xdd_d):
        """(status, τ) of one C sample."""
        q = np.ascontiguousarray(q, float)
        qd = np.ascontiguousarray(qd, float)
        tau = np.zeros(2)
        dp = ctypes.POINTER(ctypes.c_double)
        code = self._step(self._state, q.ctypes.data_as(dp), qd.ctypes.data_as(dp), float(x_d), float(xd_d),
                          float(xdd_d), tau.ctypes.data_as(dp))
        return int(code), tau

    def step(self, q, qd, x_d, xd_d, xdd_d) -> np.ndarray:
        code, tau = self.step_status(q, qd, x_d, xd_d, xdd_d)
        if self._refused(code, tau):
            return tau
        o = self._vec("outputs", 2 + len(cc.OUT))
        v = dict(zip(cc.OUT, o[2:]))
        J = np.array([[v["J00"], v["J01"]], [v["J10"], v["J11"]]])
        self.last = {**{k: float(v[k]) for k in cc.OUT if not k.startswith("J")}, "J": J, "tau": o[:2].copy()}
        self.last["sig"] = self._scalar("sigma")
        return tau
