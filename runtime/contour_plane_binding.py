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

import numpy as np

from roboadapt.codegen import contour_plane_c as pc
from roboadapt.runtime.contour_binding import ContourCBase, _config_struct, _init_message, _library, _step_message

_LIBS: dict = {}


def step_message(code: int) -> str:
    return _step_message(pc.STEP_CODES, code)


def init_message(code: int) -> str:
    return _init_message(pc.INIT_CODES, code)


def library(cm, law: str):
    """(ctypes library, C prefix) of one generated plane-contact law of the PlaneContourModel ``cm``."""
    return _library(_LIBS, cm, law, pc.plane_sources, pc.c_prefix, "roboadapt-plane-")


def config_struct():
    return _config_struct(pc.CONFIG_FIELDS, "PlaneContourConfig")


class PlaneContourControllerC(ContourCBase):
    """The generated plane-contact controller behind the PlaneContourController interface."""

    _codegen = pc
    _what = "plane contact controller"

    def __init__(self, cm, law: str, gains: dict, force: dict, dt: float, pi=None, singular_tol=None,
                 range_check: bool = True):
        from roboadapt.runtime.contour_control import _positive
        from roboadapt.runtime.contour_plane import PlaneContourController

        ref_force = force if range_check else {k: v for k, v in force.items() if k not in ("D_x", "D_y")}
        ref = PlaneContourController(cm, law, gains, ref_force, dt, pi)        # the same validation and errors
        self.cm, self.law, self.dt = cm, law, float(dt)
        self.lib, self.P = library(cm, "contour-" + law)
        cfg = self._common_config(ref, config_struct(), dt, singular_tol)
        stated = "D_x" in force or "D_y" in force
        cfg.check_guarantee = int(stated)
        cfg.D_x = _positive(force, "D_x", "contour", 0.0, allow_zero=True) if stated else 0.0
        cfg.D_y = _positive(force, "D_y", "contour", 0.0, allow_zero=True) if stated else 0.0
        self.guarantee = ref.guarantee
        f = self._fn("step")
        f.argtypes = [ctypes.c_void_p] + [ctypes.POINTER(ctypes.c_double)] * 6
        self._step = f
        self._init_state(cfg, ref)
        self.warnings = 0

    def _step_error(self, code: int) -> Exception:
        return RuntimeError(f"plane contact step: status {code}: {step_message(code)}")

    def step_status(self, q, qd, x_d, xd_d, xdd_d):
        """(status, τ) of one C sample (x_d, xd_d, xdd_d: 2-vectors)."""
        dp = ctypes.POINTER(ctypes.c_double)
        arrs = [np.ascontiguousarray(v, float) for v in (q, qd, x_d, xd_d, xdd_d)]
        tau = np.zeros(3)
        code = self._step(self._state, *[a.ctypes.data_as(dp) for a in arrs], tau.ctypes.data_as(dp))
        return int(code), tau

    def step(self, q, qd, x_d, xd_d, xdd_d) -> np.ndarray:
        code, tau = self.step_status(q, qd, x_d, xd_d, xdd_d)
        if self._refused(code, tau):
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
