"""Closed-loop simulation: the generated C controller against the generated C plant.

Per controller sample k (period Δ = 1/controller_hz), with zero-order hold:

1. measure: q_m = encoder(q), q̇_m = tachometer(q̇) (filtered over the plant substeps);
2. τ_k = controller.step(t_k, q_m, q̇_m, q_d(t_k), q̇_d(t_k), q̈_d(t_k));
3. the plant receives τ_{k−d} (d = ``delay_samples``; zeros before the first; a fractional
   part f means the newest torque arrives f·Δ into the sample, at substep resolution —
   the computation time of a controller that finishes within its period) and is
   integrated over [t_k, t_k + Δ] by RK4 with ``plant_substeps`` substeps (in C), with
   its saturation, actuator dynamics and unmodeled friction.

Logged rows are the sample instants t_k; ``a_hat`` in row k is the estimate *after* the
k-th update (the one used from t_{k+1} on).  The initial state defaults to zero tracking error, q(0) = q_d(0), q̇(0) = q̇_d(0)
(erratum 9).  The true base parameters used for ‖â − a‖ are a = K π_U of the
plant's standard parameters (payload included).
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from roboadapt.codegen.generate import write_sources
from roboadapt.codegen.laws import ADAPTATIONS, c_name
from roboadapt.symbolic.description import DescriptionError
from roboadapt.symbolic.model import Model, build_model

from .binding import Controller, Plant
from .build import build_shared, load as load_lib
from .scenario import Scenario, matrix
from .sensors import Encoder, Tachometer
from .trajectories import Expression, Fourier, PointToPoint, Sinusoid, deg


def trajectory_of(scn: Scenario):
    tr, n = scn.doc.trajectory, scn.robot.n
    if tr.type == "sinusoid":
        from roboadapt.symbolic.description import float_value
        from roboadapt.symbolic import expressions as ex

        def vals(v, default):
            if v is None:
                return np.array(default[:n] if len(default) >= n else default + [default[-1]] * (n - len(default)))
            return np.array([float_value(ex.parse(x, []), {}) for x in v])
        return Sinusoid(vals(tr.offset, [np.pi / 4, np.pi / 6]), vals(tr.amplitude, [2.0, 1.0]),
                        vals(tr.omega, [3.0, 5.0]))
    if tr.type == "point-to-point":
        wp = deg(tr.waypoints_deg) if tr.waypoints_deg else np.asarray(tr.waypoints, dtype=float)
        return PointToPoint(wp, tr.move_time, tr.rest_time, tr.repeat, tr.closed)
    if tr.type == "fourier":
        return Fourier(tr.period, tr.offset, tr.sin, tr.cos)
    return Expression(tr.q)


def plant_parameters(model: Model, scn: Scenario) -> np.ndarray:
    """True standard parameters: nominal, overridden, plus an extra payload."""
    import sympy as sp
    pi = model.pi_nominal.copy()
    names = [p.name for p in model.params]
    declared = {k: v for k, v in scn.doc.plant.parameters.items() if k in scn.robot.parameters}
    problems = []
    if declared:
        subs = {sp.Symbol(k): p.nominal for k, p in scn.robot.parameters.items()}
        subs.update({sp.Symbol(k): v for k, v in declared.items()})
        for i, p in enumerate(model.params):
            if not (p.expr == sp.Symbol(p.name)):
                pi[i] = float(p.expr.subs(subs))
    for k, v in scn.doc.plant.parameters.items():
        if k in declared:
            continue
        if k not in names:
            problems.append((f"plant.parameters.{k}", "neither a standard nor a declared parameter"))
            continue
        pi[names.index(k)] = v
    pl = scn.doc.plant.payload
    if pl is not None:
        m = pl.mass
        c = np.asarray(pl.xyz, dtype=float) + np.asarray(pl.com + [0] * (3 - len(pl.com)), dtype=float)
        Ic = np.diag([0, 0, pl.inertia]) if np.ndim(pl.inertia) == 0 else np.asarray(pl.inertia, dtype=float)
        Io = Ic + m * (c @ c * np.eye(3) - np.outer(c, c))
        add = {"m": m, "mx": m * c[0], "my": m * c[1], "mz": m * c[2], "Ixx": Io[0, 0], "Ixy": Io[0, 1],
               "Ixz": Io[0, 2], "Iyy": Io[1, 1], "Iyz": Io[1, 2], "Izz": Io[2, 2]}
        for i, p in enumerate(model.params):
            if p.owner == pl.body and p.kind in add:
                pi[i] += add[p.kind]
    problems += physical_problems(model, pi)
    if problems:
        raise DescriptionError(problems)
    return pi


def physical_problems(model: Model, pi: np.ndarray) -> list[tuple[str, str]]:
    """The true plant must be a physical body system: for every body whose standard parameters
    the scenario changed, m > 0 and the inertia about the centre of mass positive definite (and,
    in space, the triangle inequality), unless all its parameters are zero (the body is absent,
    e.g. no payload); friction coefficients non-negative."""
    from roboadapt.symbolic.description import _Collector, _check_inertia
    problems, by_owner = [], {}
    for i, p in enumerate(model.params):
        if p.kind in ("fv", "fc"):
            if pi[i] < 0:
                problems.append((f"plant.parameters.{p.name}", "friction coefficients must be non-negative"))
            continue
        by_owner.setdefault(p.owner, {})[p.kind] = i
    for body, idx in by_owner.items():
        if all(pi[i] == model.pi_nominal[i] for i in idx.values()):
            continue
        v = {k: pi[i] for k, i in idx.items()}
        where = f"plant (true parameters of body {body})"
        if all(x == 0 for x in v.values()):
            continue                       # no such body in the true plant (e.g. no payload)
        if not v["m"] > 0:
            problems.append((where, f"mass {v['m']:.6g} is not positive"))
            continue
        c = np.array([v.get("mx", 0.0), v.get("my", 0.0), v.get("mz", 0.0)]) / v["m"]
        shift = v["m"] * (c @ c * np.eye(3) - np.outer(c, c))
        if "Ixx" not in v:                 # planar: only Izz about the origin enters
            if not v["Izz"] - shift[2, 2] > 0:
                problems.append((where, "inertia about the centre of mass is not positive"))
            continue
        Io = np.array([[v["Ixx"], v["Ixy"], v["Ixz"]], [v["Ixy"], v["Iyy"], v["Iyz"]],
                       [v["Ixz"], v["Iyz"], v["Izz"]]])
        col = _Collector()
        _check_inertia(col, where + ": inertia about the centre of mass", Io - shift, False)
        problems += col.problems
    return problems


def controller_config(scn: Scenario, model: Model) -> tuple[dict, np.ndarray]:
    """The C config dict and â(0); validates the m-sized gains."""
    g, n, m = scn.doc.gains, model.n, model.m
    mm = max(m, 1)
    problems = []
    I = np.eye(n)
    cfg = {"dt": 1.0 / scn.doc.rates.controller_hz}
    if g.omega is not None:
        cfg["Kp"], cfg["Kd"] = g.omega ** 2 * I, 2 * g.omega * I
    for k in ("Kp", "Kd", "Lambda", "Lambda2"):
        M = matrix(getattr(g, k), n, f"gains.{k}", problems)
        if M is not None:
            cfg[k] = M
    for k in ("Gamma", "Gamma1", "K0"):
        M = matrix(getattr(g, k), m, f"gains.{k}", problems) if m else None
        if M is not None:
            cfg[k] = M
    for k in ("lambda_h", "lambda_f", "lambda0", "k0", "k_end", "k_tau"):
        if getattr(g, k) is not None:
            cfg[k] = float(getattr(g, k))
    if ADAPTATIONS[scn.adaptation].gain == "bgf" and "Gamma" in cfg and cfg.get("k0", 0) > 0:
        norm = float(np.linalg.norm(cfg["Gamma"], 2))
        if norm > cfg["k0"] * (1 + 1e-12):   # the generated init refuses it too (code -7)
            problems.append(("gains.Gamma", f"BGF needs ‖P0‖ <= k0 (thesis §6.3); ‖P0‖ = {norm:.6g} > "
                                            f"k0 = {cfg['k0']:.6g}"))
    for k in ("deadzone", "stiction"):
        v = getattr(g, k)
        if v is not None:
            cfg[k] = np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
    if g.lower is not None or g.upper is not None:
        lo = np.asarray(g.lower if g.lower is not None else [-np.inf] * m, dtype=float)
        hi = np.asarray(g.upper if g.upper is not None else [np.inf] * m, dtype=float)
        if lo.size != m or hi.size != m:
            problems.append(("gains.lower", f"parameter bounds need {m} values (one per base parameter)"))
        elif np.any(lo > hi):
            problems.append(("gains.lower", "a lower bound exceeds its upper bound"))
        else:
            cfg["use_bounds"], cfg["a_min"], cfg["a_max"] = 1, np.maximum(lo, -1e300), np.minimum(hi, 1e300)
    ie = scn.doc.initial_estimates
    if ie == "zero":
        a0 = np.zeros(m)
    elif ie == "nominal":
        a0 = model.base.nominal.copy()
    elif isinstance(ie, dict):
        from .scenario import load as load_scenario
        first = load_scenario(scn.path.parent / ie["from_scenario"])
        a0 = np.asarray(run(first).metrics["final_a_hat"], dtype=float)
    else:
        a0 = np.asarray(ie, dtype=float)
        if a0.size != m:
            problems.append(("initial_estimates", f"expected {m} values (base parameters {', '.join(model.base.names)})"))
    if problems:
        raise DescriptionError(problems)
    return cfg, np.concatenate([a0, np.zeros(mm - m)])


_SOURCES: dict = {}


def compiled_library(model: Model, law: str, adaptation: str, sanitize: bool = False):
    """Generate the sources for (law, adaptation) into a private temporary folder and compile them.

    The compiled library is cached by the hash of its sources (runtime.build), so concurrent
    processes never share a source folder and the same sources are compiled once.
    """
    key = (model.robot.source, model.robot.name, law, adaptation, sanitize)
    if key not in _SOURCES:
        with tempfile.TemporaryDirectory(prefix="roboadapt-src-") as tmp:
            out = Path(tmp) / model.robot.name
            write_sources(model, [(law, adaptation)], out)
            flags = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g") if sanitize else ()
            _SOURCES[key] = build_shared(out, model.robot.name, flags)
    return load_lib(_SOURCES[key])


@dataclass
class Result:
    log: dict
    metrics: dict


def run(scn: Scenario, model: Model | None = None, progress: bool = False, lib=None) -> Result:
    model = model or build_model(scn.robot)
    cfg, a0 = controller_config(scn, model)
    pi_true = plant_parameters(model, scn)
    doc, n = scn.doc, model.n
    lib = lib or compiled_library(model, scn.law, scn.adaptation)
    traj = trajectory_of(scn)
    q0, qd0, _ = traj(0.0)
    if doc.initial_state:
        q0 = np.asarray(doc.initial_state.get("q", q0), dtype=float)
        qd0 = np.asarray(doc.initial_state.get("qd", qd0), dtype=float)
    sat = doc.plant.saturation
    tau_max = (np.array([c.torque_limit or 0.0 for c in scn.robot.coordinates]) if sat is True
               else np.asarray(sat, dtype=float) if sat else np.zeros(n))
    coul = np.broadcast_to(np.asarray(doc.plant.coulomb or 0.0, dtype=float), (n,))
    visc = np.broadcast_to(np.asarray(doc.plant.viscous or 0.0, dtype=float), (n,))
    plant = Plant(lib, model.robot.name, n, pi_true, visc, coul, tau_max, doc.plant.actuator_bandwidth, q0, qd0)
    ctrl = Controller(lib, c_name(model.robot.name, scn.law, scn.adaptation), cfg, a0)
    rng = np.random.default_rng(doc.seed)
    enc = Encoder(doc.sensors.encoder_bits_per_pi)
    tach = Tachometer(n, doc.sensors.velocity_noise, doc.sensors.tachometer_poles,
                      doc.sensors.tachometer_cutoff_hz, rng)
    dt = cfg["dt"]
    steps = int(round(doc.duration / dt))
    nsub = doc.rates.plant_substeps
    h = dt / nsub
    a_true = model.base.K_array() @ pi_true[model.base.unknown] if model.m else np.zeros(0)
    # tau: commanded at t; tau_applied: the command reaching the actuators (after the delay);
    # tau_delivered: the plant's delivered torque at t (saturated, through the actuator dynamics;
    # for ideal actuators the previous sample's saturated torque), the one a torque sensor reads
    keys = ("t", "q", "qd", "q_d", "qd_d", "tau", "tau_applied", "tau_delivered", "a_hat", "s", "e", "gain_norm",
            "forgetting")
    log = {k: [] for k in keys}
    whole = int(np.floor(doc.plant.delay_samples))
    late = int(round((doc.plant.delay_samples - whole) * nsub))  # substeps before the new torque arrives
    queue = [np.zeros(n)] * (whole + (1 if late else 0))
    tach.update(qd0, h)
    delivered = doc.plant.prediction_torque == "delivered"
    diverged = None
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=steps, unit="step", leave=False)
    for k in range(steps):
        t = k * dt
        qd_des = traj(t)
        q_m = enc(plant.q)
        qd_m = tach.read()
        if delivered:
            ctrl.set_measured_torque(plant.tau_delivered)
        tau = ctrl.step(t, q_m, qd_m, *qd_des)
        queue.append(tau)
        tau_app = queue.pop(0)
        tau_next = queue[0] if late else tau_app
        for name, v in (("t", t), ("q", plant.q), ("qd", plant.qd), ("q_d", qd_des[0]), ("qd_d", qd_des[1]),
                        ("tau", tau), ("tau_applied", tau_app), ("tau_delivered", plant.tau_delivered),
                        ("a_hat", ctrl.estimates), ("s", ctrl.s), ("e", ctrl.prediction_error), ("gain_norm", ctrl.gain_norm),
                        ("forgetting", ctrl.forgetting)):
            log[name].append(v)
        try:
            for j in range(nsub):
                plant.advance(tau_app if j < late or not late else tau_next, h, 1)
                tach.update(plant.qd, h)
            if not np.all(np.isfinite(plant.q)) or np.abs(plant.qd).max() > 1e4:
                raise RuntimeError("plant state diverged")
        except RuntimeError as err:
            diverged = (t + dt, str(err))
            break
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    out = {k: np.asarray(v) for k, v in log.items()}
    out["a_true"] = a_true
    met = metrics(out, model, scn, a_true)
    met["diverged_at"] = None if diverged is None else diverged[0]
    if diverged is not None:
        met["diverged_reason"] = diverged[1]
    return Result(out, met)


def metrics(log: dict, model: Model, scn: Scenario, a_true) -> dict:
    err = np.degrees(log["q"] - log["q_d"])
    tail = log["t"] >= log["t"][-1] - 0.1 * (log["t"][-1] - log["t"][0])
    idx = np.argmax(np.abs(err), axis=0)
    a_err = np.linalg.norm(log["a_hat"] - a_true, axis=1) if model.m else np.zeros(len(log["t"]))
    stride = max(1, len(log["t"]) // 200)
    return {
        "scenario": scn.name, "robot": model.robot.name, "law": scn.law, "adaptation": scn.adaptation,
        "controller_hz": scn.doc.rates.controller_hz, "duration": float(scn.doc.duration),
        "joints": model.robot.coordinate_names,
        "peak_error_deg": [float(err[i, j]) for j, i in enumerate(idx)],
        "peak_abs_error_deg": np.abs(err).max(axis=0).tolist(),
        "rms_error_deg": np.sqrt(np.mean(err ** 2, axis=0)).tolist(),
        "final_error_deg": err[-1].tolist(),
        "final_window_max_abs_error_deg": np.abs(err[tail]).max(axis=0).tolist(),
        "peak_torque": np.abs(log["tau"]).max(axis=0).tolist(),
        "base_parameters": model.base.names,
        "a_true": np.asarray(a_true).tolist(),
        "final_a_hat": log["a_hat"][-1].tolist() if model.m else [],
        "param_error_norm": {"t": log["t"][::stride].tolist(), "value": a_err[::stride].tolist()},
        "final_param_error_norm": float(a_err[-1]),
    }
