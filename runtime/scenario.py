"""Scenario files: robot, law and gains, initial estimates, trajectory, plant, sensors, rates.

The format is documented in README.md ("Scenario files").  Everything is
validated before anything is generated or compiled; problems are reported as
``path: reason`` (exit code 2 from the CLI), e.g. ``gains.Kd: not positive
definite``.  Gains are given as a scalar (times the identity), a list (the
diagonal) or a full matrix (list of rows).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from roboadapt.codegen.laws import ADAPTATIONS, CONTROL_LAWS, LawError, check_combination
from roboadapt.symbolic import expressions as ex
from roboadapt.symbolic.description import (DescriptionError, Robot, _Collector, _check_inertia, _path, load as load_robot,
                                  load_yaml, read_text)

Gain = Union[float, list[float], list[list[float]]]


class _S(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Gains(_S):
    Kp: Optional[Gain] = None
    Kd: Optional[Gain] = None
    omega: Optional[float] = None          # computed torque: Kp = ω², Kd = 2ω
    Lambda: Optional[Gain] = None
    Lambda2: Optional[Gain] = None
    lambda_h: Optional[float] = None
    Gamma: Optional[Gain] = None           # = P0
    Gamma1: Optional[Gain] = None
    lambda_f: Optional[float] = None
    lambda0: Optional[float] = None
    k0: Optional[float] = None
    K0: Optional[Gain] = None
    k_end: float = 1.0
    k_tau: float = 1.0
    deadzone: Optional[Gain] = None
    stiction: Optional[Gain] = None
    lower: Optional[list[Optional[float]]] = None    # parameter bounds (§5.4); null = unbounded
    upper: Optional[list[Optional[float]]] = None


class Trajectory(_S):
    type: Literal["sinusoid", "point-to-point", "expression", "fourier"] = "sinusoid"
    offset: Optional[list[Union[float, str]]] = None
    amplitude: Optional[list[Union[float, str]]] = None
    omega: Optional[list[Union[float, str]]] = None
    waypoints_deg: Optional[list[list[float]]] = None
    waypoints: Optional[list[list[float]]] = None
    move_time: float = 1.0
    rest_time: float = 1.0
    repeat: int = 1
    closed: bool = True                    # A→B→…→A (true) or A→B then hold (false)
    q: Optional[list[str]] = None          # expressions in t
    period: Optional[float] = None         # fourier: s; offset (numbers), sin and cos (n x K, rad)
    sin: Optional[list[list[float]]] = None
    cos: Optional[list[list[float]]] = None


class Payload(_S):
    body: str
    xyz: list[float] = [0, 0, 0]
    mass: float
    com: list[float] = [0, 0, 0]
    inertia: Union[float, list[list[float]]]


class Plant(_S):
    parameters: dict[str, float] = {}      # standard-parameter or declared-parameter name -> true value
    payload: Optional[Payload] = None
    coulomb: Optional[Gain] = None         # unmodeled friction
    viscous: Optional[Gain] = None
    actuator_bandwidth: float = 0.0        # rad/s, 0 = ideal
    saturation: Union[bool, list[float]] = False   # true: the description's torque limits
    delay_samples: float = 0.0            # computation delay in samples; a fraction = within the sample
    prediction_torque: Literal["commanded", "delivered"] = "commanded"   # erratum 11
    engine: Literal["generated", "mujoco"] = "generated"   # the generated C plant, or MuJoCo (runtime/mujoco_plant.py)


class Sensors(_S):
    encoder_bits_per_pi: Optional[float] = None
    velocity_noise: float = 0.0
    tachometer_poles: int = 0
    tachometer_cutoff_hz: float = 50.0
    # rate at which the velocity noise is drawn and held; default: once per plant substep
    # (runtime/sensors.py: the noise belongs to the sensor, not to the integrator)
    velocity_noise_hz: Optional[float] = None


class Rates(_S):
    controller_hz: float = 200.0
    plant_substeps: int = 10


class InitialState(_S):
    q: Optional[list[float]] = None        # rad or m per coordinate; default q_d(0)
    qd: Optional[list[float]] = None       # default q̇_d(0)


class Limits(_S):
    """Caps on the work one run may do (``limits:`` in a scenario, or ``allow_long=True``)."""
    max_samples: int = 2_000_000           # duration × controller_hz
    max_substeps: int = 1_000              # rates.plant_substeps
    max_delay_samples: int = 1_000         # plant.delay_samples
    max_log_rows: int = 100_000            # longer runs are logged every k-th sample (log_every)


MAX_FROM_SCENARIO_DEPTH = 8               # a chain of from_scenario runs longer than this is refused
MAX_ENCODER_BITS = 52                     # a finer quantum than a double's resolution of π is no quantization
MAX_TACHOMETER_POLES = 16
TRAJECTORY_GRID = 2001                    # points of [0, duration] at which trajectory expressions are evaluated


class Document(_S):
    name: Optional[str] = None
    robot: str
    law: str
    adaptation: str = "none"
    gains: Gains = Gains()
    # zero | nominal | [a1, ...] | {from_scenario: other.yaml} (its final estimates; §5.5 second run)
    initial_estimates: Union[Literal["zero", "nominal"], list[float], dict[str, str]] = "zero"
    trajectory: Trajectory = Trajectory()
    initial_state: Optional[InitialState] = None
    plant: Plant = Plant()
    sensors: Sensors = Sensors()
    rates: Rates = Rates()
    duration: float = 3.0
    seed: int = 0
    limits: Limits = Limits()
    log_every: Optional[int] = None        # log every k-th sample (default: 1, or what max_log_rows needs)


@dataclass
class Scenario:
    name: str
    path: Path
    robot_path: Path
    robot: Robot
    doc: Document
    law: str
    adaptation: str
    previous: Optional["Scenario"] = None  # the run whose final estimates start this one (from_scenario)
    log_every: int = 1


def timing_problems(tr) -> list[tuple[str, str]]:
    """The ``path: reason`` problems of a point-to-point trajectory's timing (``move_time`` > 0,
    ``rest_time`` ≥ 0, ``repeat`` ≥ 1), shared by the free-motion, crank and contour scenarios."""
    out = []
    if not tr.move_time > 0:
        out.append(("trajectory.move_time", "must be positive"))
    if tr.rest_time < 0:
        out.append(("trajectory.rest_time", "must be non-negative"))
    if tr.repeat < 1:
        out.append(("trajectory.repeat", "must be at least 1"))
    return out


def matrix(value, k: int, path: str, problems, pd: bool = True, allow_zero=False):
    """scalar → s·I, list → diag, list of rows → matrix; checks symmetric positive definite."""
    if value is None:
        return None
    a = _array(value)
    if a is None:
        problems.append((path, "rows of different lengths"))
        return None
    if a.ndim == 0:
        M = float(a) * np.eye(k)
    elif a.ndim == 1:
        if a.size != k:
            problems.append((path, f"expected {k} diagonal entries, got {a.size}"))
            return None
        M = np.diag(a)
    elif a.shape == (k, k):
        M = a
    else:
        problems.append((path, f"expected a scalar, {k} values or a {k}x{k} matrix"))
        return None
    if not np.all(np.isfinite(M)):
        problems.append((path, "not finite"))
        return None
    if pd:
        if not np.allclose(M, M.T, rtol=0, atol=1e-14 * max(1, np.abs(M).max())):
            problems.append((path, "not symmetric"))
            return None
        w = np.linalg.eigvalsh(M)
        if (w[0] < 0) if allow_zero else (w[0] <= 0):
            problems.append((path, "not positive semidefinite" if allow_zero else "not positive definite"))
            return None
    return M


def _array(value):
    """``value`` as a float array, or None if it is ragged (lists of different lengths)."""
    try:
        return np.asarray(value, dtype=float)
    except (ValueError, TypeError):
        return None


def fourier_problems(tr: Trajectory, n: int, where: str = "trajectory") -> list[tuple[str, str]]:
    """Checks of a ``type: fourier`` block: period > 0, n offsets, sin and cos both n rows of K ≥ 1 numbers."""
    out = []
    if tr.period is None or not (math.isfinite(tr.period) and tr.period > 0):
        out.append((f"{where}.period", "required by type fourier and must be positive"))
    if tr.offset is None or len(tr.offset) != n or not all(isinstance(v, (int, float)) and math.isfinite(v)
                                                           for v in tr.offset):
        out.append((f"{where}.offset", f"expected {n} numbers (rad or m)"))
    shapes = []
    for k in ("sin", "cos"):
        v = getattr(tr, k)
        a = _array(v) if v is not None else None
        if a is None or a.ndim != 2 or a.shape[0] != n or a.shape[1] < 1:
            out.append((f"{where}.{k}", f"expected {n} rows of K >= 1 coefficients"))
        elif not np.all(np.isfinite(a)):
            out.append((f"{where}.{k}", "not finite"))
        else:
            shapes.append(a.shape)
    if len(shapes) == 2 and shapes[0] != shapes[1]:
        out.append((f"{where}.cos", f"expected the same shape as sin {shapes[0]}, got {shapes[1]}"))
    return out


def _non_finite(value, path: str, problems) -> None:
    """Every number anywhere in the document must be finite (NaN/Inf rejected, with its path)."""
    if isinstance(value, bool):
        return
    if isinstance(value, float):
        if not math.isfinite(value):
            problems.append((path, f"not a finite number ({value})"))
    elif isinstance(value, dict):
        for k, v in value.items():
            _non_finite(v, f"{path}.{k}" if path else str(k), problems)
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _non_finite(v, f"{path}[{i}]", problems)


def _vector(value, n: int, path: str, problems, what: str = "values", scalar_ok: bool = True,
            nonneg: bool = False):
    """A scalar (the same for every coordinate, if ``scalar_ok``) or exactly n values."""
    a = _array(value)
    if a is None or a.ndim > 1 or (a.ndim == 0 and not scalar_ok) or (a.ndim == 1 and a.size != n):
        problems.append((path, f"expected {'a scalar or ' if scalar_ok else ''}{n} {what}"
                               + (f", got {a.size}" if a is not None and a.ndim == 1 else "")))
        return None
    if nonneg and np.any(a < 0):
        problems.append((path, "must be non-negative"))
        return None
    return np.broadcast_to(a, (n,)).copy()


def _number(text_or_value, path: str, problems):
    """A trajectory number: a float or an expression in pi (e.g. ``pi/4``)."""
    from roboadapt.symbolic.description import float_value
    if isinstance(text_or_value, (int, float)):
        return float(text_or_value)
    try:
        v = float_value(ex.parse(text_or_value, []), {})
    except (ex.ExpressionError, ValueError, ZeroDivisionError, OverflowError) as err:
        problems.append((path, f"invalid number: {err}"))
        return None
    if not math.isfinite(v):
        problems.append((path, f"not a finite number ({v})"))
        return None
    return v


def _check_trajectory(doc: Document, n: int, problems) -> None:
    """Every field of the chosen type, with n values where it is a vector; nothing of another type;
    q, q̇, q̈ finite over [0, duration] (expression trajectories are evaluated on a grid)."""
    tr = doc.trajectory
    used = {"sinusoid": {"type", "offset", "amplitude", "omega"},
            "point-to-point": {"type", "waypoints_deg", "waypoints", "move_time", "rest_time", "repeat", "closed"},
            "expression": {"type", "q"},
            "fourier": {"type", "period", "offset", "sin", "cos"}}[tr.type]
    for k in sorted(tr.model_fields_set - used):
        problems.append((f"trajectory.{k}", f"not used by a trajectory of type {tr.type}"))
    if tr.type == "sinusoid":
        for k in ("offset", "amplitude", "omega"):
            v = getattr(tr, k)
            if v is None:
                continue
            if len(v) != n:
                problems.append((f"trajectory.{k}", f"expected {n} values (one per coordinate), got {len(v)}"))
                continue
            for i, x in enumerate(v):
                _number(x, f"trajectory.{k}[{i}]", problems)
    elif tr.type == "point-to-point":
        if tr.waypoints_deg is not None and tr.waypoints is not None:
            problems.append(("trajectory.waypoints", "give waypoints_deg or waypoints, not both"))
        key = "waypoints_deg" if tr.waypoints_deg is not None else "waypoints"
        wp = getattr(tr, key)
        if not wp or len(wp) < 2:
            problems.append((f"trajectory.{key}", f"expected at least two waypoints of {n} values"))
        else:
            for i, w in enumerate(wp):
                if len(w) != n:
                    problems.append((f"trajectory.{key}[{i}]", f"expected {n} values, got {len(w)}"))
        problems.extend(timing_problems(tr))
    elif tr.type == "fourier":
        problems.extend(fourier_problems(tr, n))
    else:
        if not tr.q or len(tr.q) != n:
            problems.append(("trajectory.q", f"expected {n} expressions in t"))
            return
        bad = False
        for i, txt in enumerate(tr.q):
            try:
                ex.parse(txt, ["t"])
            except ex.ExpressionError as err:
                problems.append((f"trajectory.q[{i}]", f"invalid expression: {err}"))
                bad = True
        if bad or not (doc.duration > 0 and math.isfinite(doc.duration)):
            return
        _check_expressions_over_run(tr.q, doc.duration, problems)


def _check_expressions_over_run(texts, duration: float, problems) -> None:
    """q_d, q̇_d, q̈_d of each expression finite at t = 0, t = duration and on a uniform grid
    between (``TRAJECTORY_GRID`` points): ``1/t`` or ``log(t)`` are refused here, not after
    compiling.  A grid cannot see a singularity between its points (``1/(t - 0.1234567)``);
    the run stops with "plant state diverged" if one is met."""
    import warnings
    from .trajectories import Expression
    grid = np.linspace(0.0, duration, TRAJECTORY_GRID)
    for i, txt in enumerate(texts):
        try:
            f = Expression([txt]).f[0]
        except Exception as err:       # noqa: BLE001  (sympy may refuse to differentiate)
            problems.append((f"trajectory.q[{i}]", f"cannot be differentiated: {err}"))
            continue
        for t in grid:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    vals = [complex(v) for v in f(float(t))]
                    ok = all(math.isfinite(v.real) and v.imag == 0 for v in vals)
                except (ValueError, ZeroDivisionError, OverflowError, TypeError):
                    ok = False
            if not ok:
                problems.append((f"trajectory.q[{i}]", f"q_d, its velocity or acceleration is not finite (or not "
                                                        f"real) at t = {t:.6g} s, within the run [0, {duration:g}] s"))
                break


def load(path: str | Path, allow_long: bool = False, _chain: tuple = ()) -> Scenario:
    """Load and validate a scenario file (and its robot description, and the scenarios it starts
    from) before anything is generated or compiled.

    ``allow_long`` lifts the caps of ``limits`` (samples, substeps, delay samples); it is what the
    CLI's ``--allow-long`` passes.  Problems are raised together as one ``DescriptionError``.
    """
    path = Path(path)
    return from_document(load_yaml(read_text(path), path.name), path, allow_long=allow_long, _chain=_chain)


def from_document(raw, path: str | Path, robots: dict | None = None, allow_long: bool = False,
                  _chain: tuple = ()) -> Scenario:
    """Validate a scenario document already read (e.g. a sweep point: a base scenario with
    some values changed); ``path`` is where it notionally lives (relative paths in it, such as
    ``robot``, are resolved against its folder). ``robots``: a cache of loaded robot
    descriptions by resolved path, for many documents on the same robot."""
    path = Path(path)
    if not isinstance(raw, dict):
        raise DescriptionError([("<document>", "expected a mapping at the top level")])
    problems: list[tuple[str, str]] = []
    _non_finite(raw, "", problems)
    if problems:
        raise DescriptionError(problems)
    try:
        doc = Document.model_validate(raw)
    except ValidationError as err:
        raise DescriptionError([(_path(e["loc"]), "unknown key" if e["type"] == "extra_forbidden" else e["msg"])
                                for e in err.errors()]) from None
    _non_finite(doc.model_dump(), "", problems)          # e.g. the string "nan" where a number goes
    if problems:
        raise DescriptionError(problems)
    try:
        check_combination(doc.law, doc.adaptation)
    except LawError as err:
        where = "law" if doc.law not in CONTROL_LAWS else "adaptation"
        problems.append((where, str(err)))
    robot_path = (path.parent / doc.robot).resolve()
    try:
        robot = robots.get(robot_path) if robots is not None else None
        if robot is None:
            robot = load_robot(robot_path)
            if robots is not None:
                robots[robot_path] = robot
    except DescriptionError as err:
        raise DescriptionError([(f"robot ({doc.robot}): {p}", r) for p, r in err.problems]) from None
    n = robot.n
    if not doc.rates.controller_hz > 0:
        problems.append(("rates.controller_hz", "must be positive"))
    if doc.rates.plant_substeps < 1:
        problems.append(("rates.plant_substeps", "must be at least 1"))
    if not doc.duration > 0:
        problems.append(("duration", "must be positive"))
    if doc.seed < 0:
        problems.append(("seed", "must be non-negative"))
    log_every = _check_limits(doc, allow_long, problems)
    g = doc.gains
    law, ad = doc.law, ADAPTATIONS.get(doc.adaptation)
    need = {"pd": ["Kp", "Kd"], "computed-torque": [], "slotine-li": ["Kd", "Lambda"],
            "slotine-li-integral": ["Kd", "Lambda", "Lambda2"], "slotine-li-lambda-h": ["Lambda"]}.get(law, [])
    if law == "computed-torque" and g.omega is None and (g.Kp is None or g.Kd is None):
        problems.append(("gains", "computed-torque needs omega, or Kp and Kd"))
    if g.omega is not None and not g.omega > 0:
        problems.append(("gains.omega", "must be positive"))
    for k in need:
        if getattr(g, k) is None:
            problems.append((f"gains.{k}", f"required by law {law}"))
    for k in ("Kp", "Kd", "Lambda", "Lambda2"):
        matrix(getattr(g, k), n, f"gains.{k}", problems)
    if law == "slotine-li-lambda-h" and not (g.lambda_h is not None and g.lambda_h > 0):
        problems.append(("gains.lambda_h", "required by slotine-li-lambda-h and must be positive"))
    if ad is not None and (ad.tracking or ad.prediction):
        if g.Gamma is None:
            problems.append(("gains.Gamma", f"required by adaptation {doc.adaptation} (the gain P0)"))
        if ad.prediction and not (g.lambda_f is not None and g.lambda_f > 0):
            problems.append(("gains.lambda_f", "filter bandwidth required and must be positive"))
        if ad.gain in ("efls", "bgf", "cf") and not (g.lambda0 is not None and g.lambda0 > 0):
            problems.append(("gains.lambda0", "forgetting rate required and must be positive"))
        if ad.gain == "bgf" and not (g.k0 is not None and g.k0 > 0):
            problems.append(("gains.k0", "gain bound required and must be positive"))
        if ad.gain == "cf" and g.K0 is None:
            problems.append(("gains.K0", "gain bound matrix required by the CF gain update"))
        if ad.pi_type and g.Gamma1 is None:
            problems.append(("gains.Gamma1", "required by pi adaptation"))
        if ad.gain == "cf" and g.k_end != 1.0 and not (g.k_end > 0 and g.k_tau > 0):
            problems.append(("gains.k_tau", "k_end and k_tau must be positive"))
    for k in ("lambda_f", "lambda0", "k0", "lambda_h"):
        v = getattr(g, k)
        if v is not None and v < 0:
            problems.append((f"gains.{k}", "must be non-negative"))
    for k in ("deadzone", "stiction"):
        v = getattr(g, k)
        if v is not None:
            _vector(v, n, f"gains.{k}", problems, "values (one per coordinate)", nonneg=True)
    # gains.lower/upper: their length m is known once the model is built (simulate.controller_config)
    _check_trajectory(doc, n, problems)
    if ad is not None and ad.gain == "bgf" and g.lambda0 is not None and doc.rates.controller_hz > 0 \
            and not g.lambda0 / doc.rates.controller_hz < 1:
        problems.append(("gains.lambda0", "BGF's discrete update needs lambda0 · dt < 1"))
    if doc.initial_state is not None:
        for k in ("q", "qd"):
            v = getattr(doc.initial_state, k)
            if v is not None and len(v) != n:
                problems.append((f"initial_state.{k}", f"expected {n} values (one per coordinate: "
                                                       f"{', '.join(robot.coordinate_names)}), got {len(v)}"))
    for k in ("coulomb", "viscous"):
        v = getattr(doc.plant, k)
        if v is not None:
            a = _array(v)
            if a is None or a.ndim > 1 or (a.ndim == 1 and a.size != n):
                problems.append((f"plant.{k}", f"expected a scalar or {n} values"))
            elif np.any(a < 0):
                problems.append((f"plant.{k}", "friction coefficients must be finite and non-negative"))
    sat = doc.plant.saturation
    if isinstance(sat, list):
        if len(sat) != n:
            problems.append(("plant.saturation", f"expected {n} torque limits (or true/false)"))
        elif not all(x > 0 for x in sat):
            problems.append(("plant.saturation", "torque limits must be positive and finite"))
    bits = doc.sensors.encoder_bits_per_pi
    if bits is not None and not 0 < bits <= MAX_ENCODER_BITS:
        problems.append(("sensors.encoder_bits_per_pi", "must be positive" if not bits > 0 else
                         f"at most {MAX_ENCODER_BITS} (a finer quantum is below a double's resolution)"))
    _check_plant_parameters(doc, robot, problems)
    if doc.plant.engine == "mujoco":
        from .mujoco_plant import engine_problems
        rate, nsub = doc.rates.controller_hz, doc.rates.plant_substeps
        problems.extend(engine_problems(robot, 1.0 / (rate * nsub) if rate > 0 and nsub >= 1 else None))
    pl = doc.plant.payload
    if pl is not None:
        if not pl.mass > 0:
            problems.append(("plant.payload.mass", "must be positive"))
        if len(pl.xyz) != 3:
            problems.append(("plant.payload.xyz", f"expected 3 values, got {len(pl.xyz)}"))
        if len(pl.com) not in ((2, 3) if robot.planar else (3,)):
            problems.append(("plant.payload.com", f"expected 3 values{' (or 2 for a planar robot)' if robot.planar else ''}"
                                                  f", got {len(pl.com)}"))
        I = _array(pl.inertia)
        if I is None:
            problems.append(("plant.payload.inertia", "rows of different lengths"))
        elif I.ndim == 0:
            if not robot.planar:
                problems.append(("plant.payload.inertia", "a spatial robot needs the 3x3 inertia tensor"))
            elif not I > 0:
                problems.append(("plant.payload.inertia", "must be positive"))
        elif I.shape != (3, 3):
            problems.append(("plant.payload.inertia", "expected a scalar (planar) or a 3x3 matrix"))
        else:
            col = _Collector()
            _check_inertia(col, "plant.payload.inertia", I, robot.planar)
            problems.extend(col.problems)
        if pl.body not in [b.name for b in robot.bodies]:
            problems.append(("plant.payload.body", f"unknown body {pl.body!r}"))
    if doc.plant.actuator_bandwidth < 0:
        problems.append(("plant.actuator_bandwidth", "must be non-negative"))
    if doc.plant.delay_samples < 0:
        problems.append(("plant.delay_samples", "must be non-negative"))
    if doc.sensors.velocity_noise < 0:
        problems.append(("sensors.velocity_noise", "must be non-negative"))
    if not 0 <= doc.sensors.tachometer_poles <= MAX_TACHOMETER_POLES:
        problems.append(("sensors.tachometer_poles", f"must be between 0 and {MAX_TACHOMETER_POLES}"))
    if not doc.sensors.tachometer_cutoff_hz > 0:
        problems.append(("sensors.tachometer_cutoff_hz", "must be positive"))
    nh = doc.sensors.velocity_noise_hz
    if nh is not None:
        from .sensors import noise_hold
        try:
            noise_hold(doc)
        except ValueError as err:
            problems.append(("sensors.velocity_noise_hz", str(err)))
    previous = None
    ie = doc.initial_estimates
    if isinstance(ie, dict):
        previous = _load_previous(path, ie, robot_path, allow_long, _chain, problems)
    elif isinstance(ie, list) and not ie:
        problems.append(("initial_estimates", "an empty list"))
    if problems:
        raise DescriptionError(problems)
    return Scenario(doc.name or path.stem, path, robot_path, robot, doc, doc.law, doc.adaptation, previous, log_every)


def _check_limits(doc: Document, allow_long: bool, problems) -> int:
    """Bounded work: samples, substeps and delay samples under ``limits`` (unless ``allow_long``);
    returns the log decimation (every k-th sample) that keeps the log under ``max_log_rows``."""
    lim = doc.limits
    for k in ("max_samples", "max_substeps", "max_delay_samples", "max_log_rows"):
        if getattr(lim, k) < 1:
            problems.append((f"limits.{k}", "must be at least 1"))
    if doc.log_every is not None and doc.log_every < 1:
        problems.append(("log_every", "must be at least 1"))
    if not (doc.duration > 0 and doc.rates.controller_hz > 0):
        return 1
    samples = doc.duration * doc.rates.controller_hz
    if samples < 1:
        problems.append(("duration", f"{doc.duration:g} s is shorter than one controller sample "
                                     f"(1/{doc.rates.controller_hz:g} s)"))
    hint = "raise limits.{} in the scenario, or pass --allow-long (simulate) to lift the caps"
    if not allow_long:
        if samples > lim.max_samples:
            problems.append(("duration", f"{doc.duration:g} s at {doc.rates.controller_hz:g} Hz is {samples:.3g} "
                                         f"controller samples, more than limits.max_samples = {lim.max_samples}; "
                                         + hint.format("max_samples")))
        if doc.rates.plant_substeps > lim.max_substeps:
            problems.append(("rates.plant_substeps", f"{doc.rates.plant_substeps} is more than limits.max_substeps = "
                                                     f"{lim.max_substeps}; " + hint.format("max_substeps")))
        if doc.plant.delay_samples > lim.max_delay_samples:
            problems.append(("plant.delay_samples", f"{doc.plant.delay_samples:g} is more than "
                                                    f"limits.max_delay_samples = {lim.max_delay_samples}; "
                                                    + hint.format("max_delay_samples")))
    if samples > 1e15 or doc.rates.plant_substeps > 1e9 or doc.plant.delay_samples > 1e9:
        problems.append(("duration" if samples > 1e15 else "rates", "beyond any machine even with --allow-long"))
    steps = int(round(min(samples, 1e15)))
    if doc.log_every is not None:
        return doc.log_every
    return max(1, -(-steps // max(lim.max_log_rows, 1)))


def _load_previous(path: Path, ie: dict, robot_path: Path, allow_long: bool, chain: tuple, problems):
    """The scenario named by ``initial_estimates: {from_scenario: FILE}``, loaded and validated now,
    following its own from_scenario; a cycle of any length, or a chain deeper than
    ``MAX_FROM_SCENARIO_DEPTH``, is refused."""
    where = "initial_estimates.from_scenario"
    if set(ie) != {"from_scenario"}:
        problems.append(("initial_estimates", "a mapping must be {from_scenario: FILE}"))
        return None
    prev = (path.parent / ie["from_scenario"])
    here = path.resolve()
    seen = chain + (here,)
    if not prev.is_file():
        problems.append((where, f"no such file {ie['from_scenario']!r}"))
        return None
    prev = prev.resolve()
    if prev == here:
        problems.append((where, "a scenario cannot start from itself"))
        return None
    if prev in seen:
        loop = [p.name for p in seen[seen.index(prev):]] + [prev.name]
        problems.append((where, "cycle of from_scenario: " + " -> ".join(loop)))
        return None
    if len(seen) >= MAX_FROM_SCENARIO_DEPTH:
        problems.append((where, f"a chain of more than {MAX_FROM_SCENARIO_DEPTH} from_scenario runs"))
        return None
    try:
        first = load(prev, allow_long, seen)
    except DescriptionError as err:
        problems.extend((f"{where} ({ie['from_scenario']}): {p}", r) for p, r in err.problems)
        return None
    if first.robot_path != robot_path:
        problems.append((where, f"{ie['from_scenario']} simulates {first.robot_path.name}, this scenario "
                                f"{robot_path.name}: its estimates are not this robot's"))
        return None
    return first


def _check_plant_parameters(doc: Document, robot: Robot, problems) -> None:
    """Names in plant.parameters must be declared parameters or standard parameters (checked against
    the model in simulate.plant_parameters, which also rejects a name that would have no effect)."""
    for k in doc.plant.parameters:
        if not isinstance(k, str) or not k:
            problems.append(("plant.parameters", f"invalid name {k!r}"))
