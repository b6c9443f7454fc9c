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
    lower: Optional[list[float]] = None    # parameter bounds (§5.4)
    upper: Optional[list[float]] = None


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


class Sensors(_S):
    encoder_bits_per_pi: Optional[float] = None
    velocity_noise: float = 0.0
    tachometer_poles: int = 0
    tachometer_cutoff_hz: float = 50.0


class Rates(_S):
    controller_hz: float = 200.0
    plant_substeps: int = 10


class Document(_S):
    name: Optional[str] = None
    robot: str
    law: str
    adaptation: str = "none"
    gains: Gains = Gains()
    # zero | nominal | [a1, ...] | {from_scenario: other.yaml} (its final estimates; §5.5 second run)
    initial_estimates: Union[Literal["zero", "nominal"], list[float], dict[str, str]] = "zero"
    trajectory: Trajectory = Trajectory()
    initial_state: Optional[dict[str, list[float]]] = None
    plant: Plant = Plant()
    sensors: Sensors = Sensors()
    rates: Rates = Rates()
    duration: float = 3.0
    seed: int = 0


@dataclass
class Scenario:
    name: str
    path: Path
    robot_path: Path
    robot: Robot
    doc: Document
    law: str
    adaptation: str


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


def load(path: str | Path) -> Scenario:
    """Load and validate a scenario file (and its robot description)."""
    path = Path(path)
    return from_document(load_yaml(read_text(path), path.name), path)


def from_document(raw, path: str | Path, robots: dict | None = None) -> Scenario:
    """Validate a scenario document already read (e.g. a sweep point: a base scenario with
    some values changed); ``path`` is where it notionally lives (relative paths in it, such as
    ``robot``, are resolved against its folder). ``robots``: a cache of loaded robot
    descriptions by resolved path, for many documents on the same robot."""
    path = Path(path)
    if not isinstance(raw, dict):
        raise DescriptionError([("<document>", "expected a mapping at the top level")])
    try:
        doc = Document.model_validate(raw)
    except ValidationError as err:
        raise DescriptionError([(_path(e["loc"]), "unknown key" if e["type"] == "extra_forbidden" else e["msg"])
                                for e in err.errors()]) from None
    problems: list[tuple[str, str]] = []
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
    if not (doc.rates.controller_hz > 0 and math.isfinite(doc.rates.controller_hz)):
        problems.append(("rates.controller_hz", "must be positive"))
    if doc.rates.plant_substeps < 1:
        problems.append(("rates.plant_substeps", "must be at least 1"))
    if not doc.duration > 0:
        problems.append(("duration", "must be positive"))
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
    for k in ("deadzone", "stiction"):
        v = getattr(g, k)
        if v is not None and np.any(np.asarray(v, dtype=float) < 0):
            problems.append((f"gains.{k}", "must be non-negative"))
    if doc.trajectory.type == "expression":
        if not doc.trajectory.q or len(doc.trajectory.q) != n:
            problems.append(("trajectory.q", f"expected {n} expressions in t"))
        else:
            for i, txt in enumerate(doc.trajectory.q):
                try:
                    ex.parse(txt, ["t"])
                except ex.ExpressionError as err:
                    problems.append((f"trajectory.q[{i}]", f"invalid expression: {err}"))
    if doc.trajectory.type == "fourier":
        problems.extend(fourier_problems(doc.trajectory, n))
    if doc.trajectory.type == "point-to-point":
        wp = doc.trajectory.waypoints_deg or doc.trajectory.waypoints
        if not wp or len(wp) < 2 or any(len(w) != n for w in wp):
            problems.append(("trajectory.waypoints_deg", f"expected at least two waypoints of {n} values"))
        if not doc.trajectory.move_time > 0 or doc.trajectory.rest_time < 0 or doc.trajectory.repeat < 1:
            problems.append(("trajectory", "move_time must be positive, rest_time non-negative, repeat >= 1"))
    if ad is not None and ad.gain == "bgf" and g.lambda0 is not None and doc.rates.controller_hz > 0 \
            and not g.lambda0 / doc.rates.controller_hz < 1:
        problems.append(("gains.lambda0", "BGF's discrete update needs lambda0 · dt < 1"))
    for k in ("coulomb", "viscous"):
        v = getattr(doc.plant, k)
        if v is not None:
            a = _array(v)
            if a is None or a.ndim > 1 or (a.ndim == 1 and a.size != n):
                problems.append((f"plant.{k}", f"expected a scalar or {n} values"))
            elif not np.all(np.isfinite(a)) or np.any(a < 0):
                problems.append((f"plant.{k}", "friction coefficients must be finite and non-negative"))
    sat = doc.plant.saturation
    if isinstance(sat, list):
        if len(sat) != n:
            problems.append(("plant.saturation", f"expected {n} torque limits (or true/false)"))
        elif not all(math.isfinite(x) and x > 0 for x in sat):
            problems.append(("plant.saturation", "torque limits must be positive and finite"))
    bits = doc.sensors.encoder_bits_per_pi
    if bits is not None and not (math.isfinite(bits) and bits > 0):
        problems.append(("sensors.encoder_bits_per_pi", "must be positive"))
    for k, v in doc.plant.parameters.items():
        if not math.isfinite(v):
            problems.append((f"plant.parameters.{k}", "not a finite number"))
    pl = doc.plant.payload
    if pl is not None:
        if not (math.isfinite(pl.mass) and pl.mass > 0):
            problems.append(("plant.payload.mass", "must be positive"))
        if len(pl.xyz) != 3 or len(pl.com) not in ((2, 3) if robot.planar else (3,)):
            problems.append(("plant.payload", "xyz needs 3 values and com 3 (2 for a planar robot)"))
        I = np.asarray(pl.inertia, dtype=float)
        if I.ndim == 0:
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
    if doc.plant.actuator_bandwidth < 0:
        problems.append(("plant.actuator_bandwidth", "must be non-negative"))
    if doc.plant.delay_samples < 0:
        problems.append(("plant.delay_samples", "must be non-negative"))
    if doc.sensors.velocity_noise < 0:
        problems.append(("sensors.velocity_noise", "must be non-negative"))
    if doc.sensors.tachometer_poles < 0 or not doc.sensors.tachometer_cutoff_hz > 0:
        problems.append(("sensors", "tachometer_poles >= 0 and tachometer_cutoff_hz > 0 required"))
    if doc.plant.payload is not None and doc.plant.payload.body not in [b.name for b in robot.bodies]:
        problems.append(("plant.payload.body", f"unknown body {doc.plant.payload.body!r}"))
    ie = doc.initial_estimates
    if isinstance(ie, dict):
        if set(ie) != {"from_scenario"}:
            problems.append(("initial_estimates", "a mapping must be {from_scenario: FILE}"))
        elif not (path.parent / ie["from_scenario"]).exists():
            problems.append(("initial_estimates.from_scenario", f"no such file {ie['from_scenario']!r}"))
        elif (path.parent / ie["from_scenario"]).resolve() == path.resolve():
            problems.append(("initial_estimates.from_scenario", "a scenario cannot start from itself"))
    if problems:
        raise DescriptionError(problems)
    return Scenario(doc.name or path.stem, path, robot_path, robot, doc, doc.law, doc.adaptation)
