"""ctypes drop-in for :class:`roboadapt.runtime.contour_plane.PlaneContourController`: the generated C of
:mod:`roboadapt.codegen.contour_plane_c`, compiled once per (model, law) and process.

:class:`PlaneContourControllerC` validates its configuration with the Python controller (the same
``path: reason`` errors; the §8.4.3C guarantee over the σ box when D_x/D_y are given, unless
``range_check=False``), then runs every sample in C.  It has the interface ``run_plane_contour
(controller=...)`` uses: ``step``, ``sense``, ``last``, ``pi``, ``delta_hat``; ``rejected`` counts
refused samples (status < 0: the last good torque is held), ``warnings`` the samples with status
WARN_GUARANTEE (the per-sample guarantee check with D_x/D_y stated)."""
from __future__ import annotations

import ctypes
import tempfile
from pathlib import Path

import numpy as np

from roboadapt.codegen import contour_plane_c as pc

_LIBS: dict = {}


def step_message(code: int) -> str:
    return next((m for _, v, m in pc.STEP_CODES if v == code), f"unknown status {code}")


def init_message(code: int) -> str:
    return next((f"{f + ': ' if f else ''}{m}" for _, v, f, m in pc.INIT_CODES if v == code), f"unknown code {code}")


def library(cm, law: str):
    """(ctypes library, C prefix) of one generated plane-contact law of the PlaneContourModel ``cm``."""
    from roboadapt.codegen.generate import CFLAGS
    from roboadapt.runtime.build import build_shared, load

    key = (id(cm.im), law)
    if key not in _LIBS:
        files = pc.plane_sources(cm, [law], CFLAGS)
        with tempfile.TemporaryDirectory(prefix="roboadapt-plane-") as tmp:
            for name, text in files.items():
                Path(tmp, name).write_text(text)
            lib = load(build_shared(Path(tmp), cm.im.mech.name + "_contour"))
        _LIBS[key] = (lib, pc.c_prefix(cm.im.mech.name, law), cm.im)
    return _LIBS[key][:2]


def config_struct():
    fields = [(n, ctypes.c_double if t == "double" else ctypes.c_int) for t, n, _ in pc.CONFIG_FIELDS]
    return type("PlaneContourConfig", (ctypes.Structure,), {"_fields_": fields})


class PlaneContourControllerC:
    """The generated plane-contact controller behind the PlaneContourController interface."""

    def __init__(self, cm, law: str, gains: dict, force: dict, dt: float, pi=None, singular_tol=None,
                 range_check: bool = True):
        from roboadapt.runtime.contour_control import _positive
        from roboadapt.runtime.contour_plane import PlaneContourController

        ref_force = force if range_check else {k: v for k, v in force.items() if k not in ("D_x", "D_y")}
        ref = PlaneContourController(cm, law, gains, ref_force, dt, pi)        # the same validation and errors
        self.cm, self.law, self.dt = cm, law, float(dt)
        self.lib, self.P = library(cm, "contour-" + law)
        cfg = config_struct()()
        cfg.dt = dt
        if law == "computed-torque":
            cfg.g1, cfg.g2, cfg.Gamma = ref.K1, ref.K2, 0.0
        else:
            cfg.g1, cfg.g2, cfg.Gamma = ref.lam, ref.Kd, ref.Gamma
        cfg.eps_value, cfg.eps_is_eps0 = ref.eps_value, int(ref.eps_key == "epsilon0")
        cfg.k0, cfg.v_eps, cfg.mu = ref.k0, ref.v_eps, cm.mu
        cfg.sensor_period = ref.sensor["period"] if ref.sensor else 0
        cfg.sensor_alpha = ref.sensor["alpha"] if ref.sensor else 1.0
        cfg.singular_tol = pc.DEFAULTS["singular_tol"] if singular_tol is None else singular_tol
        stated = "D_x" in force or "D_y" in force
        cfg.check_guarantee = int(stated)
        cfg.D_x = _positive(force, "D_x", "contour", 0.0, allow_zero=True) if stated else 0.0
        cfg.D_y = _positive(force, "D_y", "contour", 0.0, allow_zero=True) if stated else 0.0
        self.guarantee = ref.guarantee
        size = self._fn("state_size", ctypes.c_ulong)()
        self._state = ctypes.create_string_buffer(int(size))
        self._cfg = cfg
        self._npi = cm.model.pi.numel()
        pi0 = np.ascontiguousarray(ref.pi, float)
        dp = ctypes.POINTER(ctypes.c_double)
        code = self._fn("init")(self._state, ctypes.byref(cfg), pi0.ctypes.data_as(dp))
        if code != 0:
            raise ValueError(f"plane contact controller init: {init_message(code)}")
        f = self._fn("step")
        f.argtypes = [ctypes.c_void_p] + [dp] * 6
        self._step = f
        g = self._fn("sense")
        g.argtypes = [ctypes.c_void_p, ctypes.c_double]
        self._sense = g
        self.rejected = 0
        self.warnings = 0
        self.last_status = 0
        self.last: dict = {}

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

    def step_status(self, q, qd, x_d, xd_d, xdd_d):
        """(status, τ) of one C sample (x_d, xd_d, xdd_d: 2-vectors)."""
        dp = ctypes.POINTER(ctypes.c_double)
        arrs = [np.ascontiguousarray(v, float) for v in (q, qd, x_d, xd_d, xdd_d)]
        tau = np.zeros(3)
        code = self._step(self._state, *[a.ctypes.data_as(dp) for a in arrs], tau.ctypes.data_as(dp))
        return int(code), tau

    def step(self, q, qd, x_d, xd_d, xdd_d) -> np.ndarray:
        code, tau = self.step_status(q, qd, x_d, xd_d, xdd_d)
        self.last_status = code
        if code < 0:
            self.rejected += 1
            if not self.last:
                raise RuntimeError(f"plane contact step: status {code}: {step_message(code)}")
            return tau
        self.warnings += int(code == 1)
        o = self._vec("outputs", 3 + len(pc.OUT))
        v = dict(zip(pc.OUT, o[3:]))
        J = np.array([[v[f"J{i}{j}"] for j in range(3)] for i in range(3)])
        self.last = {"sig": np.array([v["sig1"], v["sig2"]]), "y": v["y"], "sigd": np.array([v["sigd1"], v["sigd2"]]),
                     "yd": v["yd"], "e": np.array([v["e1"], v["e2"]]), "s": np.array([v["s1"], v["s2"]]),
                     "eps": v["eps"], "eps_cmd": v["eps_cmd"], "k3": v["k3"], "m_y": v["m_y"],
                     "ratio": np.array([v["w1"], v["w2"]]), "r_f": np.array([v["rf1"], v["rf2"]]),
                     "Fx": np.array([v["Fx1"], v["Fx2"]]), "Fy": v["Fy"], "J": J, "tau": o[:3].copy()}
        if self._cfg.check_guarantee:
            self.last["margin"] = self._scalar("margin")
        return tau

    def sense(self, rn_measured: float):
        self._sense(self._state, float(rn_measured))
