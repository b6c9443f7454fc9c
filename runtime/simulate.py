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
from .sensors import Encoder, Tachometer, noise_hold
from .trajectories import Expression, Fourier, PointToPoint, Sinusoid, deg


def trajectory_of(scn: Scenario):
    """The desired trajectory.  The sinusoid's defaults are eq. 3-23's two joints; for another
    number of coordinates they are cut to n, or extended with the last joint's value (the only
    broadcasting: given vectors must have n values, scenario.load checks it)."""
    tr, n = scn.doc.trajectory, scn.robot.n
    if tr.type == "sinusoid":
        from roboadapt.symbolic.description import float_value
        from roboadapt.symbolic import expressions as ex

        def vals(v, default):
            if v is None:
                return np.array(default[:n] if len(default) >= n else default + [default[-1]] * (n - len(default)))
            return np.array([float(x) if isinstance(x, (int, float)) else float_value(ex.parse(x, []), {})
                             for x in v])
        return Sinusoid(vals(tr.offset, [np.pi / 4, np.pi / 6]), vals(tr.amplitude, [2.0, 1.0]),
                        vals(tr.omega, [3.0, 5.0]))
    if tr.type == "point-to-point":
        wp = deg(tr.waypoints_deg) if tr.waypoints_deg else np.asarray(tr.waypoints, dtype=float)
        return PointToPoint(wp, tr.move_time, tr.rest_time, tr.repeat, tr.closed)
    if tr.type == "fourier":
        return Fourier(tr.period, tr.offset, tr.sin, tr.cos)
    return Expression(tr.q)


def plant_parameters(model: Model, scn: Scenario) -> np.ndarray:
    """True standard parameters: nominal, overridden, plus an extra payload.

    Each name of ``plant.parameters`` either takes effect or is rejected:

    * a declared parameter (``parameters:`` of the description) is substituted into every
      standard parameter whose expression uses it (e.g. ``m_pl`` as a payload's mass — also when
      that standard parameter is itself named ``m_pl``); a declared parameter that no standard
      parameter uses (e.g. only in the kinematics, which the generated plant fixes) is rejected;
    * a standard-parameter name (``m_link2``, ``Izz_load``, ``fv_q1``) sets that value;
    * a name that is both a declared parameter and another body's standard parameter is
      ambiguous and rejected; any other name is rejected.
    """
    import sympy as sp
    pi = model.pi_nominal.copy()
    names = [p.name for p in model.params]
    given = scn.doc.plant.parameters
    declared = {k: v for k, v in given.items() if k in scn.robot.parameters}
    problems = []
    for k in declared:
        sym = sp.Symbol(k)
        users = [p for p in model.params if sym in p.expr.free_symbols]
        if not users:
            problems.append((f"plant.parameters.{k}", "a declared parameter that no dynamic parameter of the plant "
                                                      "uses: changing it would have no effect"))
        elif k in names and not (model.params[names.index(k)].expr == sym):
            problems.append((f"plant.parameters.{k}", f"ambiguous: both a declared parameter and the standard "
                                                      f"parameter {k} of {model.params[names.index(k)].owner}"))
    if declared:
        subs = {sp.Symbol(k): p.nominal for k, p in scn.robot.parameters.items()}
        subs.update({sp.Symbol(k): v for k, v in declared.items()})
        for i, p in enumerate(model.params):
            if p.expr.free_symbols & set(subs):
                pi[i] = float(p.expr.subs(subs))
    for k, v in given.items():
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
            a = np.asarray(v, dtype=float)
            if a.ndim > 1 or (a.ndim == 1 and a.size != n):
                problems.append((f"gains.{k}", f"expected a scalar or {n} values (one per coordinate)"))
            else:
                cfg[k] = np.broadcast_to(a, (n,)).copy()
    if g.lower is not None or g.upper is not None:
        if m == 0:
            problems.append(("gains.lower" if g.lower is not None else "gains.upper",
                             "this robot has no adapted parameters"))
        bounds = {}
        for k, default in (("lower", -1e300), ("upper", 1e300)):
            v = getattr(g, k)
            if v is None:
                bounds[k] = np.full(m, default)
            elif len(v) != m:
                problems.append((f"gains.{k}", f"parameter bounds need {m} values (one per base parameter: "
                                               f"{', '.join(model.base.names)}), got {len(v)}"))
            else:
                bounds[k] = np.array([default if x is None else x for x in v], dtype=float)
        if len(bounds) == 2 and m:
            lo, hi = bounds["lower"], bounds["upper"]
            bad = [model.base.names[i] for i in np.flatnonzero(lo > hi)]
            if bad:
                problems.append(("gains.lower", f"a lower bound exceeds its upper bound ({', '.join(bad)})"))
            else:
                cfg["use_bounds"], cfg["a_min"], cfg["a_max"] = 1, np.maximum(lo, -1e300), np.minimum(hi, 1e300)
    ie = scn.doc.initial_estimates
    if ie == "zero":
        a0 = np.zeros(m)
    elif ie == "nominal":
        a0 = model.base.nominal.copy()
    elif isinstance(ie, dict):
        first = scn.previous            # validated (and cycle-checked) by scenario.load
        if first is None:
            from .scenario import load as load_scenario
            first = load_scenario(scn.path)
        a0 = np.asarray(run(first).metrics["final_a_hat"], dtype=float)
        if a0.size != m:
            problems.append(("initial_estimates.from_scenario", f"its run has {a0.size} estimates, this one {m}"))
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
    from .build import BuildError, cache_location
    key = (model.robot.source, model.robot.name, law, adaptation, sanitize, str(cache_location()))
    if key in _SOURCES:
        try:
            return load_lib(_SOURCES[key])       # verified against its record; rebuilt below if it changed
        except (BuildError, OSError):
            del _SOURCES[key]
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


def joint_units(robot) -> tuple[list[str], list[str], list[str]]:
    """Per coordinate: (SI unit of q, display unit of position errors, unit of effort):
    revolute ("rad", "deg", "N m"), prismatic ("m", "m", "N")."""
    pris = [c.type == "prismatic" for c in robot.coordinates]
    return ([("m" if p else "rad") for p in pris], [("m" if p else "deg") for p in pris],
            [("N" if p else "N m") for p in pris])


def _display(err_si: np.ndarray, pris: np.ndarray) -> np.ndarray:
    """Position errors in display units: degrees for revolute coordinates, metres for prismatic."""
    return np.where(pris, err_si, np.degrees(err_si))


LOG_UNITS = {"t": "s", "q": "rad | m (joint_units)", "qd": "rad/s | m/s", "q_d": "rad | m", "qd_d": "rad/s | m/s",
             "tau": "N m | N (effort_units)", "tau_applied": "N m | N", "tau_delivered": "N m | N",
             "a_hat": "SI units of each base parameter (parameter_expressions)", "s": "rad/s | m/s",
             "e": "N m | N", "gain_norm": "SI", "forgetting": "1/s", "a_true": "as a_hat"}


def run(scn: Scenario, model: Model | None = None, progress: bool = False, lib=None) -> Result:
    """Validate the model-dependent values, compile, and run the closed loop.

    The log keeps every ``scn.log_every``-th sample (always the last one); the error and torque
    metrics are accumulated over *every* sample, so they do not depend on the decimation."""
    model = model or build_model(scn.robot)
    cfg, a0 = controller_config(scn, model)
    pi_true = plant_parameters(model, scn)
    doc, n = scn.doc, model.n
    lib = lib or compiled_library(model, scn.law, scn.adaptation)
    traj = trajectory_of(scn)
    q0, qd0, _ = traj(0.0)
    if doc.initial_state is not None:
        if doc.initial_state.q is not None:
            q0 = np.asarray(doc.initial_state.q, dtype=float)
        if doc.initial_state.qd is not None:
            qd0 = np.asarray(doc.initial_state.qd, dtype=float)
    sat = doc.plant.saturation
    tau_max = (np.array([c.torque_limit or 0.0 for c in scn.robot.coordinates]) if sat is True
               else np.asarray(sat, dtype=float) if sat else np.zeros(n))
    coul = np.broadcast_to(np.asarray(doc.plant.coulomb or 0.0, dtype=float), (n,))
    visc = np.broadcast_to(np.asarray(doc.plant.viscous or 0.0, dtype=float), (n,))
    if doc.plant.engine == "mujoco":   # a plant nobody here wrote (runtime/mujoco_plant.py)
        from .mujoco_plant import MujocoPlant
        plant = MujocoPlant(scn.robot, pi_true, [p.name for p in model.params], visc, coul, tau_max,
                            doc.plant.actuator_bandwidth, q0, qd0)
    else:
        plant = Plant(lib, model.robot.name, n, pi_true, visc, coul, tau_max, doc.plant.actuator_bandwidth, q0, qd0)
    ctrl = Controller(lib, c_name(model.robot.name, scn.law, scn.adaptation), cfg, a0)
    rng = np.random.default_rng(doc.seed)
    enc = Encoder(doc.sensors.encoder_bits_per_pi)
    tach = Tachometer(n, doc.sensors.velocity_noise, doc.sensors.tachometer_poles,
                      doc.sensors.tachometer_cutoff_hz, rng, noise_hold(doc))
    dt = cfg["dt"]
    steps = int(round(doc.duration / dt))
    nsub = doc.rates.plant_substeps
    h = dt / nsub
    a_true = model.base.K_array() @ pi_true[model.base.unknown] if model.m else np.zeros(0)
    # tau: commanded at t; tau_applied: the command reaching the actuators (after the delay);
    # tau_delivered: the plant's delivered torque at t (saturated, through the actuator dynamics;
    # for ideal actuators the previous sample's saturated torque), the one a torque sensor reads
    every = max(1, int(scn.log_every))
    rows = -(-steps // every) + 1
    m = model.m
    shapes = {"t": (), "q": (n,), "qd": (n,), "q_d": (n,), "qd_d": (n,), "tau": (n,), "tau_applied": (n,),
              "tau_delivered": (n,), "a_hat": (m,), "s": (n,), "e": (n,), "gain_norm": (), "forgetting": ()}
    log = {k: np.empty((rows,) + sh) for k, sh in shapes.items()}
    filled = 0
    acc = _Accumulator(n, np.array([c.type == "prismatic" for c in scn.robot.coordinates]))
    whole = int(np.floor(doc.plant.delay_samples))
    late = int(round((doc.plant.delay_samples - whole) * nsub))  # substeps before the new torque arrives
    from collections import deque
    queue = deque([np.zeros(n)] * (whole + (1 if late else 0)))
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
        tau_app = queue.popleft()
        tau_next = queue[0] if late else tau_app
        q_now = plant.q
        acc.add(t, q_now - qd_des[0], tau)
        row = None
        if k % every == 0 or k == steps - 1:
            row = (t, q_now, plant.qd, qd_des[0], qd_des[1], tau, tau_app, plant.tau_delivered,
                   ctrl.estimates, ctrl.s, ctrl.prediction_error, ctrl.gain_norm, ctrl.forgetting)
            for name, v in zip(shapes, row):
                log[name][filled] = v
            filled += 1
        try:
            for j in range(nsub):
                plant.advance(tau_app if j < late or not late else tau_next, h, 1)
                tach.update(plant.qd, h)
            if not np.all(np.isfinite(plant.q)) or np.abs(plant.qd).max() > 1e4:
                raise RuntimeError("plant state diverged")
        except RuntimeError as err:
            diverged = (t + dt, str(err))
            if row is None:          # the log always ends with the last sample run
                row = (t, q_now, plant.qd, qd_des[0], qd_des[1], tau, tau_app, plant.tau_delivered,
                       ctrl.estimates, ctrl.s, ctrl.prediction_error, ctrl.gain_norm, ctrl.forgetting)
                for name, v in zip(shapes, row):
                    log[name][filled] = v
                filled += 1
            break
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    out = {k: v[:filled].copy() for k, v in log.items()}
    del log
    out["a_true"] = a_true
    met = metrics(out, model, scn, a_true, acc)
    met["diverged_at"] = None if diverged is None else diverged[0]
    if diverged is not None:
        met["diverged_reason"] = diverged[1]
    met["plant_engine"] = doc.plant.engine
    if doc.plant.engine == "mujoco" and scn.robot.loops:
        met["constraint_violation_m"] = plant.constraint_violation   # largest loop-closure residual
    out.update(log_metadata(model, every))
    return Result(out, met)


def log_metadata(model: Model, every: int) -> dict:
    """Names and units carried by the ``--log`` npz (string arrays, loadable without pickle)."""
    from roboadapt.symbolic.base_parameters import format_expression
    si, _, eff = joint_units(model.robot)
    return {"joint_names": np.array(model.robot.coordinate_names), "joint_units": np.array(si),
            "effort_units": np.array(eff),
            "parameter_names": np.array(model.base.names, dtype=str).reshape(-1),
            "parameter_expressions": np.array([format_expression(e) for e in model.base.expressions],
                                              dtype=str).reshape(-1),
            "units": np.array(sorted(LOG_UNITS.items()), dtype=str), "log_every": np.array(every)}


class _Accumulator:
    """Peak, signed peak, RMS of the position errors and peak torque over every sample."""

    def __init__(self, n, pris):
        self.pris = pris
        self.count = 0
        self.sq = np.zeros(n)
        self.peak_abs = np.zeros(n)
        self.peak_signed = np.zeros(n)
        self.peak_tau = np.zeros(n)

    def add(self, t, err, tau):
        e = _display(np.asarray(err, dtype=float), self.pris)
        self.count += 1
        self.sq += e * e
        a = np.abs(e)
        bigger = a > self.peak_abs
        self.peak_signed[bigger] = e[bigger]
        self.peak_abs = np.maximum(self.peak_abs, a)
        self.peak_tau = np.maximum(self.peak_tau, np.abs(tau))


def metrics(log: dict, model: Model, scn: Scenario, a_true, acc: _Accumulator | None = None) -> dict:
    """Per-coordinate metrics in display units: position errors in degrees (revolute) or metres
    (prismatic); ``joint_units``/``effort_units`` say which.  The keys ``*_deg`` hold the revolute
    coordinates (null for prismatic ones); a robot with prismatic coordinates also gets ``*_m``
    keys (null for revolute ones), so a key's name is always its unit."""
    from roboadapt.symbolic.base_parameters import format_expression
    pris = np.array([c.type == "prismatic" for c in scn.robot.coordinates])
    # only the rows used below (the final window, every stride-th row, the last): each row's
    # numbers are computed alone, so they are those of the whole log's arrays
    tail = log["t"] >= log["t"][-1] - 0.1 * (log["t"][-1] - log["t"][0])
    err_tail = _display(log["q"][tail] - log["q_d"][tail], pris)
    err_last = _display(log["q"][-1] - log["q_d"][-1], pris)
    stride = max(1, len(log["t"]) // 200)
    rows = np.arange(0, len(log["t"]), stride)
    if model.m:
        a_err = np.linalg.norm(log["a_hat"][rows] - a_true, axis=1)
        a_err_last = float(np.linalg.norm(log["a_hat"][-1:] - a_true, axis=1)[0])
    else:
        a_err, a_err_last = np.zeros(len(rows)), 0.0
    if acc is None:
        acc = _Accumulator(model.n, pris)
        for t, e, tau in zip(log["t"], log["q"] - log["q_d"], log["tau"]):
            acc.add(t, e, tau)
    values = {"peak_error": acc.peak_signed, "peak_abs_error": acc.peak_abs,
              "rms_error": np.sqrt(acc.sq / max(acc.count, 1)), "final_error": err_last,
              "final_window_max_abs_error": np.abs(err_tail).max(axis=0)}
    _, disp, eff = joint_units(scn.robot)
    out = {
        "scenario": scn.name, "robot": model.robot.name, "law": scn.law, "adaptation": scn.adaptation,
        "controller_hz": scn.doc.rates.controller_hz, "duration": float(scn.doc.duration),
        "joints": model.robot.coordinate_names, "joint_units": disp, "effort_units": eff,
    }
    for key, v in values.items():
        out[f"{key}_deg"] = [None if p else float(x) for x, p in zip(v, pris)]
        if pris.any():
            out[f"{key}_m"] = [float(x) if p else None for x, p in zip(v, pris)]
    out.update({
        "peak_torque": acc.peak_tau.tolist(),
        "base_parameters": model.base.names,
        "base_parameter_expressions": [format_expression(e) for e in model.base.expressions],
        "a_true": np.asarray(a_true).tolist(),
        "final_a_hat": log["a_hat"][-1].tolist() if model.m else [],
        "param_error_norm": {"t": log["t"][rows].tolist(), "value": a_err.tolist()},
        "final_param_error_norm": a_err_last,
        "log_every": int(scn.log_every),
    })
    return out


def summary_lines(m: dict) -> list[str]:
    """The per-coordinate console lines of ``simulate``, in each coordinate's units
    (deg and N m for revolute coordinates, m and N for prismatic ones)."""
    lines = []
    for j, name in enumerate(m["joints"]):
        u = m.get("joint_units", ["deg"] * len(m["joints"]))[j]
        eu = m.get("effort_units", ["N m"] * len(m["joints"]))[j]
        k = "deg" if u == "deg" else "m"
        pk, rms, fin = (m[f"{key}_{k}"][j] for key in ("peak_error", "rms_error", "final_error"))
        what = "force" if eu == "N" else "torque"
        if u == "deg":
            lines.append(f"  {name}: peak error {pk:+.3f} deg, rms {rms:.3f} deg, final {fin:+.4f} deg, "
                         f"peak {what} {m['peak_torque'][j]:.3f} {eu}")
        else:
            lines.append(f"  {name}: peak error {pk:+.4g} m, rms {rms:.4g} m, final {fin:+.4g} m, "
                         f"peak {what} {m['peak_torque'][j]:.3f} {eu}")
    return lines
