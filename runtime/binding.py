"""ctypes bindings of a generated controller and plant.

The ``<P>_config`` struct is mirrored from :data:`roboadapt.codegen.controller_c.CONFIG_FIELDS`
(the list the C emitter writes the struct from) and checked against the C
``sizeof``; the state structs are opaque byte buffers owned by Python.
"""
from __future__ import annotations

import ctypes
from typing import Mapping

import numpy as np

from roboadapt.codegen.controller_c import CONFIG_FIELDS, init_message

_DP = ctypes.POINTER(ctypes.c_double)


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DP)


def _vec(value, size: int, what: str) -> np.ndarray:
    """A contiguous float64 vector of exactly ``size`` finite-or-not values; the C functions read
    ``size`` doubles, so a shorter (or longer, or 2-D) argument is an error here, never an
    out-of-bounds read there."""
    a = np.ascontiguousarray(value, dtype=float)
    if a.ndim != 1 or a.size != size:
        raise ValueError(f"{what}: expected {size} values, got shape {a.shape}")
    return a


def config_struct(n: int, m: int):
    fields = []
    for ctype, name, length, _ in CONFIG_FIELDS:
        base = ctypes.c_double if ctype == "double" else ctypes.c_int
        if length is None:
            fields.append((name, base))
        else:
            size = eval_length(length, n, m)
            fields.append((name, base * size))
    return type(f"Config_{n}_{m}", (ctypes.Structure,), {"_fields_": fields})


def fill_struct(struct, values: Mapping):
    """Set the fields of a ctypes config ``struct`` from ``values`` (scalars as they are, arrays
    flattened row-major; an array of the wrong size is a ValueError naming the field); returns it."""
    for name, value in values.items():
        target = getattr(struct, name)
        if isinstance(target, (int, float)):
            setattr(struct, name, value)
        else:
            arr = np.asarray(value, dtype=float).ravel()
            if arr.size != len(target):
                raise ValueError(f"config.{name}: expected {len(target)} values, got {arr.size}")
            for i, v in enumerate(arr):
                target[i] = v
    return struct


def eval_length(expr: str, n: int, m: int) -> int:
    """'N*N', 'M*M', 'N', 'M' -> the number (the only forms CONFIG_FIELDS uses)."""
    table = {"N*N": n * n, "M*M": m * m, "N": n, "M": m}
    return table[expr]


class Controller:
    """One generated controller: ``step`` returns τ and updates the C state."""

    def __init__(self, lib: ctypes.CDLL, prefix: str, config: Mapping[str, object], a0=None):
        self.lib, self.p = lib, prefix
        f = lambda name: getattr(lib, f"{prefix}_{name}")  # noqa: E731
        f("n").restype = ctypes.c_int
        f("m").restype = ctypes.c_int
        self.n, self.m = f("n")(), f("m")()
        mm = max(self.m, 1)
        self.Config = config_struct(self.n, mm)
        f("config_size").restype = ctypes.c_ulong
        f("state_size").restype = ctypes.c_ulong
        if ctypes.sizeof(self.Config) != f("config_size")():
            raise RuntimeError("config struct layout mismatch between Python and C")
        self.cfg = fill_struct(self.Config(), config)
        self.state = ctypes.create_string_buffer(f("state_size")())
        self._step = f("step")
        self._step.argtypes = [ctypes.c_void_p, ctypes.c_double] + [_DP] * 6
        self._step.restype = ctypes.c_int
        for name in ("estimates", "s", "prediction_error", "gain"):
            f(name).restype = _DP
            f(name).argtypes = [ctypes.c_void_p]
        for name in ("gain_norm", "forgetting"):
            f(name).restype = ctypes.c_double
            f(name).argtypes = [ctypes.c_void_p]
        a = np.zeros(mm) if a0 is None else _vec(a0, mm, "initial estimates a0")
        f("init").argtypes = [ctypes.c_void_p, ctypes.c_void_p, _DP]
        rc = f("init")(self.state, ctypes.byref(self.cfg), _ptr(a))
        if rc != 0:
            raise ValueError(f"controller init rejected the configuration (code {rc}: {init_message(rc)})")
        self.tau = np.zeros(self.n)
        self.status = 0   # of the last step (codegen.controller_c.STEP_CODES; < 0: sample rejected)

    def set_measured_torque(self, tau):
        f = getattr(self.lib, f"{self.p}_set_measured_torque")
        f.argtypes = [ctypes.c_void_p, _DP]
        f.restype = ctypes.c_int
        return f(self.state, _ptr(_vec(tau, self.n, "measured torque")))

    def reset(self, a0=None) -> int:
        """``_reset``: restart with the accepted configuration (a0 None: keep the current â)."""
        f = getattr(self.lib, f"{self.p}_reset")
        f.argtypes = [ctypes.c_void_p, _DP]
        f.restype = ctypes.c_int
        a = None if a0 is None else np.ascontiguousarray(np.resize(np.asarray(a0, dtype=float), max(self.m, 1)))
        return f(self.state, None if a is None else _ptr(a))

    def _vec(self, name, k):
        return np.ctypeslib.as_array(getattr(self.lib, f"{self.p}_{name}")(self.state), shape=(k,)).copy()

    def step(self, t, q, qd, q_d, qd_d, qdd_d) -> np.ndarray:
        args = [_vec(x, self.n, w) for x, w in zip((q, qd, q_d, qd_d, qdd_d), ("q", "qd", "q_d", "qd_d", "qdd_d"))]
        self.status = self._step(self.state, t, *map(_ptr, args), _ptr(self.tau))
        return self.tau.copy()

    @property
    def estimates(self):
        return self._vec("estimates", self.m)

    @property
    def s(self):
        return self._vec("s", self.n)

    @property
    def prediction_error(self):
        return self._vec("prediction_error", self.n)

    @property
    def gain(self):
        return self._vec("gain", self.m * self.m).reshape(self.m, self.m)

    @property
    def gain_norm(self) -> float:
        return getattr(self.lib, f"{self.p}_gain_norm")(self.state)

    @property
    def forgetting(self) -> float:
        return getattr(self.lib, f"{self.p}_forgetting")(self.state)


class Plant:
    """The generated RK4 plant."""

    def __init__(self, lib: ctypes.CDLL, robot: str, n: int, pi, viscous=None, coulomb=None,
                 tau_max=None, actuator_bandwidth=0.0, q0=None, qd0=None):
        self.lib, self.r, self.n = lib, robot, n
        pi = np.asarray(pi, dtype=float)
        fields = [("pi", ctypes.c_double * pi.size), ("viscous", ctypes.c_double * n),
                  ("coulomb", ctypes.c_double * n), ("tau_max", ctypes.c_double * n),
                  ("actuator_bandwidth", ctypes.c_double)]
        Cfg = type("PlantConfig", (ctypes.Structure,), {"_fields_": fields})
        getattr(lib, f"{robot}_plant_config_size").restype = ctypes.c_ulong
        getattr(lib, f"{robot}_plant_state_size").restype = ctypes.c_ulong
        if ctypes.sizeof(Cfg) != getattr(lib, f"{robot}_plant_config_size")():
            raise RuntimeError("plant config layout mismatch")
        self.cfg = Cfg()
        self.cfg.pi[:] = list(pi)
        self.cfg.viscous[:] = list(np.zeros(n) if viscous is None else _vec(viscous, n, "plant viscous"))
        self.cfg.coulomb[:] = list(np.zeros(n) if coulomb is None else _vec(coulomb, n, "plant coulomb"))
        self.cfg.tau_max[:] = list(np.zeros(n) if tau_max is None else _vec(tau_max, n, "plant tau_max"))
        self.cfg.actuator_bandwidth = actuator_bandwidth
        self.state = ctypes.create_string_buffer(getattr(lib, f"{robot}_plant_state_size")())
        init = getattr(lib, f"{robot}_plant_init")
        init.argtypes = [ctypes.c_void_p, ctypes.c_void_p, _DP, _DP]
        q0 = np.zeros(n) if q0 is None else _vec(q0, n, "plant initial q")
        qd0 = np.zeros(n) if qd0 is None else _vec(qd0, n, "plant initial qd")
        init(self.state, ctypes.byref(self.cfg), _ptr(q0), _ptr(qd0))
        self._adv = getattr(lib, f"{robot}_plant_advance")
        self._adv.argtypes = [ctypes.c_void_p, _DP, ctypes.c_double, ctypes.c_int]
        self._adv.restype = ctypes.c_int
        self._acc = getattr(lib, f"{robot}_plant_accel")
        self._acc.argtypes = [ctypes.c_void_p, _DP, _DP, _DP, _DP]
        self._acc.restype = ctypes.c_int
        # offsets of q, qd, tau_a inside the state struct: cfg, then t, then arrays
        self._off = ctypes.sizeof(Cfg) + ctypes.sizeof(ctypes.c_double)

    def _arr(self, k):
        base = self._off + k * self.n * 8
        return np.frombuffer(self.state, dtype=np.float64, count=self.n, offset=base).copy()

    @property
    def q(self):
        return self._arr(0)

    @property
    def qd(self):
        return self._arr(1)

    @property
    def tau_delivered(self):
        return self._arr(2)

    def advance(self, tau_cmd, T: float, nsub: int):
        tau = _vec(tau_cmd, self.n, "plant torque")
        if self._adv(self.state, _ptr(tau), T, nsub) != 0:
            raise RuntimeError("plant: inertia matrix lost positive definiteness")

    def accel(self, q, qd, tau):
        out = np.zeros(self.n)
        args = [_vec(x, self.n, w) for x, w in zip((q, qd, tau), ("q", "qd", "tau"))]
        if self._acc(self.state, *map(_ptr, args), _ptr(out)) != 0:
            raise RuntimeError("plant: inertia matrix not positive definite")
        return out
