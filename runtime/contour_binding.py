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


def step_message(code: int) -> str:
    return next((m for _, v, m in cc.STEP_CODES if v == code), f"unknown status {code}")


def init_message(code: int) -> str:
    return next((f"{f + ': ' if f else ''}{m}" for _, v, f, m in cc.INIT_CODES if v == code), f"unknown code {code}")


def library(cm, law: str):
    """(ctypes library, C prefix) of one generated contour law of the ContourModel ``cm``."""
    from roboadapt.codegen.generate import CFLAGS
    from roboadapt.runtime.build import build_shared, load

    key = (id(cm.im), law)
    if key not in _LIBS:
        files = cc.contour_sources(cm, [law], CFLAGS)
        with tempfile.TemporaryDirectory(prefix="roboadapt-contour-") as tmp:
            for name, text in files.items():
                Path(tmp, name).write_text(text)
            lib = load(build_shared(Path(tmp), cm.im.mech.name + "_contour"))
        _LIBS[key] = (lib, cc.c_prefix(cm.im.mech.name, law), cm.im)
    return _LIBS[key][:2]


def config_struct():
    fields = [(n, ctypes.c_double if t == "double" else ctypes.c_int) for t, n, _ in cc.CONFIG_FIELDS]
    return type("ContourConfig", (ctypes.Structure,), {"_fields_": fields})


class ContourControllerC:
    """The generated contour controller behind the ContourController interface (module docstring)."""

    def __init__(self, cm, law: str, gains: dict, force: dict, dt: float, pi=None, singular_tol=None):
        from roboadapt.runtime.contour_control import ContourController

        ref = ContourController(cm, law, gains, force, dt, pi)        # the same validation and errors
        self.cm, self.law, self.dt = cm, law, float(dt)
        self.lib, self.P = library(cm, "contour-" + law)
        Cfg = config_struct()
        cfg = Cfg()
        cfg.dt = dt
        if law == "computed-torque":
            cfg.g1, cfg.g2, cfg.Gamma = ref.K1, ref.K2, 0.0
        else:
            cfg.g1, cfg.g2, cfg.Gamma = ref.lam, ref.Kd, ref.Gamma
        cfg.eps_value, cfg.eps_is_eps0 = ref.eps_value, int(ref.eps_key == "epsilon0")
        cfg.k0, cfg.v_eps, cfg.mu = ref.k0, ref.v_eps, cm.mu
        cfg.sensor_period = ref.sensor["period"] if ref.sensor else 0
        cfg.sensor_alpha = ref.sensor["alpha"] if ref.sensor else 1.0
        cfg.singular_tol = cc.DEFAULTS["singular_tol"] if singular_tol is None else singular_tol
        self.guarantee = ref.guarantee
        size = self._fn("state_size", ctypes.c_ulong)()
        self._state = ctypes.create_string_buffer(int(size))
        self._cfg = cfg
        npi = cm.model.pi.numel()
        self._npi = npi
        pi0 = np.ascontiguousarray(ref.pi, float)
        code = self._fn("init")(self._state, ctypes.byref(cfg), pi0.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
        if code != 0:
            raise ValueError(f"contour controller init: {init_message(code)}")
        f = self._fn("step")
        f.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_double),
                      ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.POINTER(ctypes.c_double)]
        self._step = f
        g = self._fn("sense")
        g.argtypes = [ctypes.c_void_p, ctypes.c_double]
        self._sense = g
        self.rejected = 0
        self.last_status = 0
        self.last: dict = {}

    def _fn(self, name, restype=ctypes.c_int):
        f = getattr(self.lib, f"{self.P}_{name}")
        f.restype = restype
        return f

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
        f = self._fn("delta_hat", ctypes.c_double)
        f.argtypes = [ctypes.c_void_p]
        return float(f(self._state))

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
        self.last_status = code
        if code < 0:
            self.rejected += 1
            if not self.last:
                raise ContourStepError(code, step_message(code))
            return tau
        o = self._vec("outputs", 2 + len(cc.OUT))
        v = dict(zip(cc.OUT, o[2:]))
        J = np.array([[v["J00"], v["J01"]], [v["J10"], v["J11"]]])
        self.last = {**{k: float(v[k]) for k in cc.OUT if not k.startswith("J")}, "J": J, "tau": o[:2].copy()}
        self.last["sig"] = float(self._fn_sigma())
        return tau

    def _fn_sigma(self):
        f = self._fn("sigma", ctypes.c_double)
        f.argtypes = [ctypes.c_void_p]
        return f(self._state)

    def sense(self, rn_measured: float):
        self._sense(self._state, float(rn_measured))
