"""The closed loop at compiled speed: validate → build → one C call → the log.

:func:`run_compiled` runs a scenario through ``<P>_loop_run`` (:mod:`roboadapt.codegen.loop_c`)
and returns the same :class:`roboadapt.runtime.simulate.Result` as
:func:`roboadapt.runtime.simulate.run`: the same log dict (same keys, shapes and dtypes) and
the same metrics.  The Python-driven loop stays the truth: with the same seed both give the
same log, bit for bit for every trajectory but the expression type (whose derivatives CasADi
takes by algorithmic differentiation where the Python loop uses sympy: equal to rounding).

Decisions (docs/compiled-loop.md):

* The loop's C is generated on demand, never committed: the sources of ``generate`` for the
  scenario's (law, adaptation) plus ``<P>_loop.c/.h`` are written to a private temporary folder
  and compiled into the build cache of :mod:`roboadapt.runtime.build` (keyed by the hash of the
  sources and flags), with the generated Makefile's flags, so the controller and the plant are
  the same machine code as in the Python loop.  A library is built once per process and per
  (robot, law, adaptation); an expression trajectory is compiled into a small library of its own
  (also cached) and called through a function pointer, so it never rebuilds the robot's kernels.
* The velocity noise is numpy's ``Generator.normal`` for the scenario's seed (the Python loop's
  sequence), handed to C in blocks of at most ``noise_block`` values; without noise the whole run
  is one C call.
* ``decimate = k`` keeps every k-th log row and the last sample's (and, at a divergence, the
  diverging sample's); the peak, RMS and peak-torque metrics are taken from full-rate
  statistics the C loop accumulates at every sample with the Python accumulator's operations
  (the same doubles, decimated or not), the others from the kept rows.
"""
from __future__ import annotations

import ctypes
import hashlib
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from roboadapt.codegen.generate import write_sources
from roboadapt.codegen.kernels import kernel_functions, work_sizes
from roboadapt.codegen.laws import ADAPTATIONS, c_name
from roboadapt.codegen.loop_c import (CT_LAWS, LOOP_CONFIG_FIELDS, STATUS_CONTROLLER, STATUS_DIVERGED,
                                      STATUS_INDEFINITE, TRAJ_EXPRESSION, TRAJ_FOURIER, TRAJ_P2P_CLOSED,
                                      TRAJ_P2P_OPEN, TRAJ_SINUSOID, loop_prefix, loop_sources,
                                      trajectory_sources)
from roboadapt.symbolic.description import DescriptionError
from roboadapt.symbolic.model import Model, build_model

from .binding import Controller, Plant
from .build import build_shared, load as load_lib
from .scenario import Scenario
from .sensors import noise_hold, tachometer_coefficients
from .simulate import Result, _Accumulator, controller_config, log_metadata, metrics, plant_parameters, trajectory_of
from .trajectories import Expression, Fourier, PointToPoint, Sinusoid

_DP = ctypes.POINTER(ctypes.c_double)
LOG_KEYS = ("t", "q", "qd", "q_d", "qd_d", "tau", "tau_applied", "tau_delivered", "a_hat", "s", "e",
            "gain_norm", "forgetting")

_LIBS: dict = {}
_TRAJ: dict = {}


def loop_library(model: Model, law: str, adaptation: str, generated: Path | None = None,
                 flags: tuple[str, ...] = (), extra: dict[str, str] | None = None) -> ctypes.CDLL:
    """The compiled library of (law, adaptation) with its loop: built once, then cached.

    ``generated``: take the kernels, plant and controller sources from this folder (the output
    of ``roboadapt generate``) instead of generating them; ``extra``: more sources (name → text)
    compiled into the same library (bench/bench_loop.py adds its timing harness)."""
    key = (model.robot.source, model.robot.name, law, adaptation, str(generated), flags,
           tuple(sorted((extra or {}).items())))
    if key not in _LIBS:
        robot = model.robot.name
        with tempfile.TemporaryDirectory(prefix="roboadapt-loop-") as tmp:
            out = Path(tmp) / robot
            if generated is None:
                write_sources(model, [(law, adaptation)], out)
            else:
                prefix = c_name(robot, law, adaptation)
                if not (Path(generated) / f"{prefix}.c").exists():
                    raise DescriptionError([("--generated", f"{generated} has no {prefix}.c (generate it "
                                             f"with --law {law} --adaptation {adaptation})")])
                out.mkdir()
                for f in Path(generated).glob("*.[ch]"):
                    shutil.copy(f, out / f.name)
                for f in out.glob("*_loop.[ch]"):      # a loop from elsewhere is not ours to build
                    f.unlink()
            sizes = work_sizes(kernel_functions(model))
            for name, text in loop_sources(robot, law, adaptation, model.n, model.m, sizes).items():
                (out / name).write_text(text)
            for name, text in (extra or {}).items():
                (out / name).write_text(text)
            _LIBS[key] = build_shared(out, robot, flags)
    return load_lib(_LIBS[key])


def expression_function(texts: list[str], n: int) -> tuple[ctypes.CDLL, int]:
    """(library, address) of the compiled expression trajectory ``int f(t, q, qd, qdd)``."""
    key = (tuple(texts), n)
    if key not in _TRAJ:
        name = "roboadapt_traj_" + hashlib.sha256("\n".join(texts).encode()).hexdigest()[:16]
        with tempfile.TemporaryDirectory(prefix="roboadapt-traj-") as tmp:
            for fname, text in trajectory_sources(name, texts, n).items():
                Path(tmp, fname).write_text(text)
            path = build_shared(Path(tmp), name)
        lib = load_lib(path)
        fn = getattr(lib, name)
        _TRAJ[key] = (lib, ctypes.cast(fn, ctypes.c_void_p).value)
    return _TRAJ[key]


class _Api:
    """ctypes view of one ``<P>_loop`` (structs mirrored from LOOP_CONFIG_FIELDS, checked
    against the C sizeof)."""

    def __init__(self, lib: ctypes.CDLL, prefix: str, n: int):
        self.lib, self.L, self.n = lib, prefix, n
        fields = []
        for ctype, name, length, _ in LOOP_CONFIG_FIELDS:
            base = {"double": ctypes.c_double, "int": ctypes.c_int, "long": ctypes.c_long,
                    "const double *": ctypes.c_void_p,
                    "fn": ctypes.c_void_p}[ctype]
            fields.append((name, base if length is None else base * n))
        self.Config = type(f"LoopConfig_{n}", (ctypes.Structure,), {"_fields_": fields})
        self.Log = type("LoopLog", (ctypes.Structure,), {"_fields_": [(k, _DP) for k in LOG_KEYS]})
        f = self.f
        for name in ("state_size", "config_size", "log_size"):
            f(name).restype = ctypes.c_ulong
        if ctypes.sizeof(self.Config) != f("config_size")() or ctypes.sizeof(self.Log) != f("log_size")():
            raise RuntimeError("loop config/log struct layout mismatch between Python and C")
        self.state_size = f("state_size")()
        f("init").argtypes = [ctypes.c_void_p] * 5 + [_DP, _DP, _DP, _DP, _DP]
        f("init").restype = ctypes.c_int
        f("run").argtypes = [ctypes.c_void_p, ctypes.c_long, _DP, ctypes.c_void_p]
        f("run").restype = ctypes.c_long
        for name, rt in (("status", ctypes.c_int), ("controller_code", ctypes.c_int),
                         ("stop_time", ctypes.c_double), ("samples", ctypes.c_long), ("rows", ctypes.c_long)):
            f(name).argtypes = [ctypes.c_void_p]
            f(name).restype = rt
        f("stats").argtypes = [ctypes.c_void_p, _DP]
        f("stats").restype = None

    def f(self, name):
        return getattr(self.lib, f"{self.L}_{name}")


_APIS: dict = {}


def _api(lib, prefix: str, n: int) -> _Api:
    key = (id(lib), prefix)
    if key not in _APIS:
        _APIS[key] = (_Api(lib, prefix, n), lib)   # keep lib alive with its API
    return _APIS[key][0]


def _ptr(a):
    return None if a is None else a.ctypes.data_as(_DP)


def run_compiled(scn: Scenario, model: Model | None = None, lib=None, decimate: int | None = None,
                 generated: Path | None = None, noise_block: int = 1 << 19, keep=LOG_KEYS,
                 probe: dict | None = None, progress: bool = False, _ct_steps: int | None = None) -> Result:
    """Run ``scn`` in one C call (one per ``noise_block`` noise values with velocity noise).

    Same arguments and result as :func:`roboadapt.runtime.simulate.run`; ``lib`` is a library
    from :func:`loop_library` (built here if None); ``keep`` selects the logged signals (the
    others are empty arrays; ``t``, ``q``, ``q_d``, ``tau`` and ``a_hat`` are needed by the
    metrics and always kept).  ``probe`` (for bench/bench_loop.py): a dict; its ``"init"`` entry,
    if any, is called as ``probe["init"](api, state)`` right after the C init, and
    ``probe["run_seconds"]`` and ``["run_cpu_seconds"]`` receive the wall and CPU time of the
    C run calls.  ``progress`` is accepted for the signature of simulate.run and ignored (one
    call has no progress to show)."""
    if decimate is None:
        decimate = max(1, int(scn.log_every))          # the scenario's log decimation, as simulate.run
    if not (isinstance(decimate, int) and decimate >= 1):
        raise DescriptionError([("decimate", "must be an integer >= 1")])
    if scn.doc.plant.engine != "generated":
        raise DescriptionError([("plant.engine", f"{scn.doc.plant.engine}: the compiled loop runs the generated "
                                                 "plant only (the Python loop, runtime.simulate.run, runs MuJoCo)")])
    model = model or build_model(scn.robot)
    doc, n, m = scn.doc, model.n, model.m
    if isinstance(doc.initial_estimates, dict):          # §5.5 second run: the first run's final â
        from .scenario import load as load_scenario
        first = load_scenario(scn.path.parent / doc.initial_estimates["from_scenario"])
        a_first = run_compiled(first).metrics
        scn = replace(scn, doc=doc.model_copy(update={"initial_estimates": list(a_first["final_a_hat"])}))
        doc = scn.doc
    cfg, a0 = controller_config(scn, model)
    pi_true = plant_parameters(model, scn)
    if lib is None:
        lib = loop_library(model, scn.law, scn.adaptation, generated)
    api = _api(lib, loop_prefix(model.robot.name, scn.law, scn.adaptation), n)

    traj = trajectory_of(scn)
    q0, qd0, _ = traj(0.0)
    if doc.initial_state is not None:      # as simulate.run
        if doc.initial_state.q is not None:
            q0 = np.asarray(doc.initial_state.q, dtype=float)
        if doc.initial_state.qd is not None:
            qd0 = np.asarray(doc.initial_state.qd, dtype=float)
    q0, qd0 = np.ascontiguousarray(q0, dtype=float), np.ascontiguousarray(qd0, dtype=float)
    sat = doc.plant.saturation
    tau_max = (np.array([c.torque_limit or 0.0 for c in scn.robot.coordinates]) if sat is True
               else np.asarray(sat, dtype=float) if sat else np.zeros(n))
    coul = np.broadcast_to(np.asarray(doc.plant.coulomb or 0.0, dtype=float), (n,))
    visc = np.broadcast_to(np.asarray(doc.plant.viscous or 0.0, dtype=float), (n,))
    # the bindings marshal the two configurations exactly as the Python loop does (and the
    # controller's init validates its configuration the same way)
    plant = Plant(lib, model.robot.name, n, pi_true, visc, coul, tau_max, doc.plant.actuator_bandwidth, q0, qd0)
    ctrl = Controller(lib, c_name(model.robot.name, scn.law, scn.adaptation), cfg, a0)

    dt = cfg["dt"]
    steps = int(round(doc.duration / dt))
    nsub = doc.rates.plant_substeps
    h = dt / nsub
    whole = int(np.floor(doc.plant.delay_samples))
    late = int(round((doc.plant.delay_samples - whole) * nsub))
    noise = doc.sensors.velocity_noise
    bits = doc.sensors.encoder_bits_per_pi
    poles = doc.sensors.tachometer_poles

    lc = api.Config()
    lc.dt, lc.h, lc.nsub = dt, h, nsub
    lc.delay_whole, lc.delay_late = whole, late
    lc.delivered = int(doc.plant.prediction_torque == "delivered")
    lc.enc_delta = np.pi / 2.0 ** bits if bits else 0.0      # sensors.Encoder
    lc.tach_poles = poles
    hold = noise_hold(doc)                                    # sensors.Tachometer
    tach_coef = (np.ascontiguousarray(tachometer_coefficients(poles, 2 * np.pi * doc.sensors.tachometer_cutoff_hz, h))
                 if poles else np.zeros(1))
    lc.tach_coef = tach_coef.ctypes.data
    lc.noise, lc.noise_hold = int(noise > 0), hold
    lc.decimate = decimate
    lc.last_sample = steps - 1
    lc.gain_varies = int(ADAPTATIONS[scn.adaptation].gain != "constant")
    pris = np.array([c.type == "prismatic" for c in scn.robot.coordinates])
    lc.err_scale[:] = [1.0 if p else 180.0 / np.pi for p in pris]   # np.degrees(x) is x·(180/π) to the bit
    keep_alive = [tach_coef]
    if isinstance(traj, Sinusoid):
        lc.traj = TRAJ_SINUSOID
        lc.offset[:], lc.amplitude[:], lc.omega[:] = list(traj.o), list(traj.A), list(traj.w)
    elif isinstance(traj, PointToPoint):
        lc.traj = TRAJ_P2P_CLOSED if traj.closed else TRAJ_P2P_OPEN
        wp = np.ascontiguousarray(traj.P, dtype=float)
        keep_alive.append(wp)
        lc.waypoints, lc.n_waypoints = wp.ctypes.data, len(wp)
        lc.move_time, lc.rest_time, lc.cycle, lc.duration = traj.T, traj.R, traj.cycle, traj.duration
    elif isinstance(traj, Expression):
        lc.traj = TRAJ_EXPRESSION
        tlib, addr = expression_function(list(doc.trajectory.q), n)
        keep_alive.append(tlib)
        lc.expr = addr
    elif isinstance(traj, Fourier):      # the designed trajectories of roboadapt excite (§4.4)
        lc.traj = TRAJ_FOURIER
        kw = np.ascontiguousarray(traj.k * traj.w)       # k·ω exactly as Fourier.__call__ forms it
        fs, fc = np.ascontiguousarray(traj.S, dtype=float), np.ascontiguousarray(traj.C, dtype=float)
        keep_alive.extend([kw, fs, fc])
        lc.offset[:] = list(traj.c)
        lc.harmonics, lc.kw, lc.fsin, lc.fcos = fs.shape[1], kw.ctypes.data, fs.ctypes.data, fc.ctypes.data
    else:
        raise DescriptionError([("trajectory.type", f"{doc.trajectory.type}: not supported by the compiled loop")])

    rng = np.random.default_rng(doc.seed)
    tach_work = np.zeros((max(poles, 1) + 1) * n)
    delay_work = np.zeros((whole + (1 if late else 0) + 1) * n)
    noise0 = rng.normal(0.0, noise, n) if noise > 0 else None
    state = ctypes.create_string_buffer(api.state_size)
    rc = api.f("init")(state, ctypes.byref(lc), ctypes.byref(ctrl.cfg), _ptr(np.ascontiguousarray(a0, dtype=float)),
                       ctypes.byref(plant.cfg), _ptr(q0), _ptr(qd0), _ptr(tach_work), _ptr(delay_work), _ptr(noise0))
    if rc != 0:
        raise ValueError(f"controller init rejected the configuration (code {rc})")

    rows = (steps + decimate - 1) // decimate + 1       # + the last sample
    need = {"t", "q", "q_d", "tau", "a_hat"}
    widths = {"t": 0, "gain_norm": 0, "forgetting": 0, "a_hat": m}
    bufs = {}
    for k in LOG_KEYS:
        w = widths.get(k, n)
        if k in keep or k in need:
            bufs[k] = np.zeros((rows,) if k in ("t", "gain_norm", "forgetting") else (rows, w))
        else:
            bufs[k] = None
    log = api.Log(**{k: _ptr(v) for k, v in bufs.items() if v is not None and v.size})

    if probe is not None and "init" in probe:
        probe["init"](api, state)
    run = api.f("run")
    t_run, c_run = time.perf_counter(), time.thread_time()
    if _ct_steps is not None:                            # continuous-time mode (run_continuous)
        ct = api.f("ct_run")
        ct.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_void_p]
        ct.restype = ctypes.c_long
        ct(state, steps, _ct_steps, ctypes.byref(log))
    elif noise > 0:
        draws = nsub // hold                                  # noise draws per sample
        block = max(1, noise_block // (draws * n))
        done = 0
        while done < steps and api.f("status")(state) == 0:
            cnt = min(block, steps - done)
            z = rng.normal(0.0, noise, cnt * draws * n)
            done += run(state, cnt, _ptr(z), ctypes.byref(log))
    else:
        run(state, steps, None, ctypes.byref(log))
    if probe is not None:
        probe["run_seconds"] = time.perf_counter() - t_run
        probe["run_cpu_seconds"] = time.thread_time() - c_run

    status = api.f("status")(state)
    nrows = api.f("rows")(state)
    out = {}
    for k in LOG_KEYS:
        v = bufs[k]
        out[k] = v[:nrows] if v is not None else np.zeros((0,) if k in ("t", "gain_norm", "forgetting") else (0, n))
    a_true = model.base.K_array() @ pi_true[model.base.unknown] if m else np.zeros(0)
    out["a_true"] = a_true
    # the error and torque statistics of simulate.metrics: accumulated in C at every sample with
    # the Python accumulator's operations in its order (display units, first strict peak,
    # sequential sum of squares), so the same doubles; a full-rate log with a non-finite value
    # goes through the Python accumulator, whose NaN rules (np.maximum) differ from C's
    acc = None
    samples = api.f("samples")(state)
    full = decimate == 1 and samples == nrows
    if decimate > 1 or (full and all(np.isfinite(out[k]).all() for k in ("q", "q_d", "tau"))):
        st = np.zeros(3 * n)
        api.f("stats")(state, _ptr(st))
        acc = _Accumulator(n, pris)
        acc.count = samples
        acc.peak_signed = st[:n]
        acc.peak_abs = np.abs(acc.peak_signed)
        acc.sq = st[n:2 * n]
        acc.peak_tau = st[2 * n:]
    met = metrics(out, model, scn, a_true, acc)
    met["diverged_at"] = None
    if status != 0:
        met["diverged_at"] = api.f("stop_time")(state)
        met["diverged_reason"] = {STATUS_DIVERGED: "plant state diverged",
                                  STATUS_INDEFINITE: "plant: inertia matrix lost positive definiteness"}.get(
            status, f"controller step returned code {api.f('controller_code')(state)}")
        if status == STATUS_CONTROLLER and api.f("controller_code")(state) == -100:
            met["diverged_reason"] = "expression trajectory could not be evaluated"
    met["plant_engine"] = "generated"
    met["log_every"] = decimate
    out.update(log_metadata(model, decimate))
    del keep_alive
    return Result(out, met)


#: the metrics whose change under step halving decides the continuous-time step
CT_QUOTED = ("peak_abs_error_deg", "rms_error_deg", "final_param_error_norm")


def ct_problems(scn: Scenario) -> list[tuple[str, str]]:
    """Why ``scn`` cannot run in continuous-time mode (empty: it can)."""
    doc, problems = scn.doc, []
    if (scn.law, scn.adaptation) not in CT_LAWS:
        problems.append(("adaptation" if scn.law == "slotine-li" else "law",
                         f"the continuous-time mode supports {', '.join(f'{l}/{a}' for l, a in CT_LAWS)}, "
                         f"not {scn.law}/{scn.adaptation}"))
    s = doc.sensors
    if s.encoder_bits_per_pi or s.velocity_noise > 0 or s.tachometer_poles > 0:
        problems.append(("sensors", "the continuous-time mode has ideal sensors (no encoder, noise or tachometer)"))
    if doc.plant.delay_samples != 0:
        problems.append(("plant.delay_samples", "the continuous-time mode has no computation delay"))
    return problems


def ct_change(fine: dict, coarse: dict) -> float:
    """Largest relative change of the quoted numbers (CT_QUOTED) between two runs: per entry
    |x_fine − x_coarse| / max(|x_fine|, 1e-9)."""
    worst = 0.0
    for k in CT_QUOTED:
        a, b = np.atleast_1d(fine[k]).astype(float), np.atleast_1d(coarse[k]).astype(float)
        worst = max(worst, float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-9))))
    return worst


def run_continuous(scn: Scenario, model: Model | None = None, lib=None, step: float = 1e-3,
                   tolerance: float = 0.005, max_halvings: int = 6, decimate: int | None = None) -> Result:
    """The continuous-time closed loop: the law evaluated continuously, the
    plant, the actuators and â integrated together as one ODE by classical RK4 (``<P>_loop_ct_run``).

    The log keeps the sample grid of ``rates.controller_hz`` (the log rate here, not a
    controller rate).  The step is chosen by halving: runs at ``step`` (rounded so that a whole
    number of steps fits a log interval) and at half of it; while the quoted numbers
    (peak and RMS errors per joint, final ‖â − a‖) change by more than ``tolerance`` (0.5 %),
    halve again (a run that diverges converges when the divergence time changes by less than
    ``tolerance``).  The finer run is returned; ``metrics["continuous"]`` records the step, the
    steps per log interval, the change of the last halving and the coarse run's numbers."""
    problems = ct_problems(scn)
    if not (step > 0 and tolerance > 0):
        problems.append(("step", "step and tolerance must be positive"))
    if problems:
        raise DescriptionError(problems)
    model = model or build_model(scn.robot)
    lib = lib or loop_library(model, scn.law, scn.adaptation)
    dt = 1.0 / scn.doc.rates.controller_hz
    nct = max(1, int(np.ceil(dt / step - 1e-9)))
    coarse = run_compiled(scn, model, lib=lib, decimate=decimate, _ct_steps=nct)
    history = []
    for _ in range(max_halvings + 1):
        fine = run_compiled(scn, model, lib=lib, decimate=decimate, _ct_steps=2 * nct)
        tf, tc = fine.metrics["diverged_at"], coarse.metrics["diverged_at"]
        if tf is None and tc is None:
            change = ct_change(fine.metrics, coarse.metrics)
        elif tf is not None and tc is not None:      # both diverge: the divergence time must agree
            change = abs(tf - tc) / tf
        else:
            change = float("inf")
        history.append({"steps_per_sample": 2 * nct, "step": dt / (2 * nct), "change": change})
        if change <= tolerance:
            break
        coarse, nct = fine, 2 * nct
    fine.metrics["continuous"] = {
        "integrator": "RK4, fixed step", "step": dt / (2 * nct), "steps_per_sample": 2 * nct,
        "halving_change": change, "tolerance": tolerance, "converged": change <= tolerance,
        "coarse": {k: coarse.metrics[k] for k in CT_QUOTED}, "history": history}
    return fine
