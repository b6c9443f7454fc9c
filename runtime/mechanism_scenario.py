"""Mechanism scenario files: a crank mechanism, a θ-space law, its gains, θ_d, the true plant (thesis ch. 8).

A *mechanism scenario* is to a mechanism document (``robots/mechanisms/*.yaml``, see
``docs/mechanisms.md``) what a scenario file is to a robot description: everything a closed-loop
run needs.  It is recognised by its top-level ``mechanism:`` key (a free-motion scenario has
``robot:``).  The format, with every default (``docs/mechanism-scenarios.md``)::

    name: fourbar_crank_adaptive        # default: the file's stem
    mechanism: ../../mechanisms/fourbar_crank.yaml   # relative to this file
    law: adaptive                       # adaptive (eq. 8-8–8-10) | computed-torque (eq. 8-7/8-17)
    gains: {Lambda: 10, Kd: 1, Gamma: 1}   # computed-torque: {K1: 20, K2: 100}
    adaptation: {initial: nominal, lower: null, upper: null}   # adaptive only
    model: exact                        # computed-torque only: exact (the plant's parameters) | nominal
    trajectory: {type: sinusoid, center: 0, amplitude: 1, omega: 2}
    plant: {inertia: 0.08, viscous: 0.01, coulomb: 0, saturation: false}
    torque_limits: [9, 9]               # c_i of eq. 8-12 (default: the robots' torque_limit)
    rate: 500                           # controller samples per second
    duration: 6                         # s
    initial_offset: 0.1                 # θ(0) − θ_d(0), rad
    tail: 1                             # s: the window of the "tail" error metric (default: 1 s or the run)
    engine: python                      # python | c (the generated θ-space controller, when available)

Decisions:

* Gains are a scalar (times I), a list (the diagonal) or a full matrix, n₁ × n₁ for Λ, K_d,
  K₁, K₂ (positive definite) and m × m for Γ (m: the number of base parameters adapted;
  positive *semi*definite, so Γ = 0 — no adaptation — can be compared).
* ``plant`` sets the true environment of the crank the first coordinate turns: its inertia
  I_c about the pivot (> 0), viscous and Coulomb friction (≥ 0) and its first moment (2 values).
  What is not given keeps the mechanism document's nominal value, so a scenario without
  ``plant`` runs on the controller's own nominal model.  ``saturation: true`` makes the plant
  clip each joint torque at its ``torque_limits`` value (the commanded τ is still recorded).
* ``trajectory``: ``sinusoid`` θ_d = center + amplitude·sin(ωt) (scalars, or n₁ values), or
  ``point-to-point`` through ``waypoints`` (numbers, or n₁-lists) with quintic
  (minimum-jerk) moves of ``move_time`` and rests of ``rest_time``, ``repeat`` times,
  returning to the first waypoint if ``closed``.  Numbers may be expressions in ``pi``.
  θ_d must stay inside the document's coordinate range unless that range spans a full turn.
* ``engine: c`` is passed to ``run_mechanism`` only when asked for; if this installation's
  ``run_mechanism`` has no ``engine`` argument the scenario is refused (``engine: ...``).
* Work is bounded: duration × rate ≤ 200 000 samples (``allow_long`` lifts it).

* A scenario whose mechanism has a ``contour`` constraint is read by
  :mod:`roboadapt.runtime.contour_scenario` (its own format: force specification, §8.4.3) and
  :func:`load` returns a ``ContourScenario``.

Every problem is reported as ``path: reason`` (one :class:`DescriptionError` with all of them;
the CLI exits 2 and writes nothing).  Problems in the mechanism document carry its name in front.
"""
from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from roboadapt.symbolic.description import DescriptionError, _path, load_yaml, read_text
from roboadapt.runtime.scenario import timing_problems

Num = Union[float, str]
Gain = Union[float, list[float], list[list[float]]]
MAX_SAMPLES = 200_000
MAX_RATE = 20_000.0
#: the fastest desired crank motion a scenario may ask for (rad/s, rad/s²): far beyond any real
#: crank, small enough that the closed loop stays finite
MAX_TRAJ_RATE = 1.0e3
MAX_TRAJ_ACCEL = 1.0e5


class _S(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Gains(_S):
    Lambda: Optional[Gain] = None
    Kd: Optional[Gain] = None
    Gamma: Optional[Gain] = None
    K1: Optional[Gain] = None
    K2: Optional[Gain] = None


class Adaptation(_S):
    initial: Union[Literal["nominal"], list[float]] = "nominal"
    lower: Optional[list[float]] = None
    upper: Optional[list[float]] = None


class Trajectory(_S):
    type: Literal["sinusoid", "point-to-point"] = "sinusoid"
    center: Optional[Union[Num, list[Num]]] = None
    amplitude: Optional[Union[Num, list[Num]]] = None
    omega: Optional[Union[Num, list[Num]]] = None
    waypoints: Optional[list[Union[Num, list[Num]]]] = None
    move_time: float = 1.0
    rest_time: float = 0.5
    repeat: int = 1
    closed: bool = True


class Plant(_S):
    inertia: Optional[float] = None
    viscous: Optional[float] = None
    coulomb: Optional[float] = None
    first_moment: Optional[list[float]] = None
    saturation: bool = False


class Document(_S):
    name: Optional[str] = None
    mechanism: str
    law: Literal["adaptive", "computed-torque"]
    gains: Gains = Gains()
    adaptation: Optional[Adaptation] = None
    model: Optional[Literal["exact", "nominal"]] = None
    trajectory: Trajectory = Trajectory()
    plant: Plant = Plant()
    torque_limits: Optional[list[float]] = None
    rate: float = 500.0
    duration: float = 6.0
    initial_offset: Union[float, list[float]] = 0.0
    tail: float = 1.0
    engine: Literal["python", "c"] = "python"


@dataclass
class MechanismScenario:
    """A validated mechanism scenario: everything :func:`run` passes to ``run_mechanism``."""
    name: str
    path: Path
    mechanism_path: Path
    doc: Document
    im: object                 # the integrated model (symbolic/integrated.py)
    crank: str                 # the crank whose true parameters ``plant`` sets
    gains: dict                # numpy gains (+ a0, a_min, a_max for the adaptive law)
    theta_d: object            # t -> (θ_d, θ̇_d, θ̈_d)
    theta0: np.ndarray
    c: np.ndarray              # torque-limit weights (eq. 8-12)
    env_true: dict             # the plant's crank parameters by name (I_crank, fv_crank, ...)
    pi_controller: Optional[np.ndarray] = None

    @property
    def law(self) -> str:
        return self.doc.law


def is_mechanism_scenario(path) -> bool:
    """True if the YAML file at ``path`` is a mapping with a ``mechanism`` key (and no ``robot``)."""
    try:
        doc = load_yaml(read_text(Path(path)), Path(path).name)
    except DescriptionError:
        return False
    return isinstance(doc, dict) and "mechanism" in doc and "robot" not in doc


# ----------------------------------------------------------------------------- trajectories


def sinusoids(center, amplitude, omega):
    """θ_d(t) = c + A·sin(ωt) per coordinate, returning (θ_d, θ̇_d, θ̈_d)."""
    c, A, w = (np.asarray(v, float) for v in (center, amplitude, omega))

    def f(t):
        s, co = np.sin(w * t), np.cos(w * t)
        return c + A * s, A * w * co, -A * w ** 2 * s
    return f


def point_to_point(waypoints, move_time: float, rest_time: float, repeat: int = 1, closed: bool = True):
    """θ_d through the waypoints (k × n₁): each move a quintic 10σ³ − 15σ⁴ + 6σ⁵ of ``move_time``
    (zero velocity and acceleration at both ends), then a rest of ``rest_time``; the sequence
    (with the return to the first waypoint if ``closed``) is done ``repeat`` times, then held."""
    W = np.asarray(waypoints, float)
    seq = list(W) + ([W[0]] if closed else [])
    base = [(seq[i], seq[i + 1]) for i in range(len(seq) - 1)]   # one pass; the repeats index it modulo
    total = len(base) * int(repeat)
    seg = move_time + rest_time

    def f(t):
        k = int(t // seg) if t >= 0 else 0
        if k >= total:
            return base[-1][1].copy(), np.zeros(W.shape[1]), np.zeros(W.shape[1])
        a, b = base[k % len(base)]
        tau = (t - k * seg) / move_time
        if tau >= 1.0:
            return b.copy(), np.zeros(W.shape[1]), np.zeros(W.shape[1])
        s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
        sd = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / move_time
        sdd = (60 * tau - 180 * tau ** 2 + 120 * tau ** 3) / move_time ** 2
        return a + (b - a) * s, (b - a) * sd, (b - a) * sdd
    f.total_time = total * seg
    return f


# ----------------------------------------------------------------------------- validation helpers


def _number(v, path, problems):
    from roboadapt.runtime.scenario import _number as num
    return num(v, path, problems)


def _vec(v, n: int, path: str, problems, positive=False, nonneg=False):
    """A scalar (broadcast) or n numbers (or pi-expressions)."""
    if isinstance(v, list):
        if len(v) != n:
            problems.append((path, f"expected a scalar or {n} values (one per coordinate), got {len(v)}"))
            return None
        vals = [_number(x, f"{path}[{i}]", problems) for i, x in enumerate(v)]
    else:
        vals = [_number(v, path, problems)] * n
    if any(x is None for x in vals):
        return None
    a = np.array(vals, float)
    if positive and np.any(a <= 0):
        problems.append((path, "must be positive"))
        return None
    if nonneg and np.any(a < 0):
        problems.append((path, "must be non-negative"))
        return None
    return a


def _gain(value, k, path, problems, allow_zero=False):
    from roboadapt.runtime.scenario import matrix
    return matrix(value, k, path, problems, pd=True, allow_zero=allow_zero)


def _non_finite(raw, problems):
    from roboadapt.runtime.scenario import _non_finite as nf
    nf(raw, "", problems)


# ----------------------------------------------------------------------------- load


def load(path, overrides: dict | None = None, allow_long: bool = False) -> MechanismScenario:
    """Read and validate a mechanism scenario (module docstring); ``overrides``: top-level keys
    replaced before validation (e.g. ``{"duration": 1.0}`` for a shorter run)."""
    path = Path(path)
    raw = load_yaml(read_text(path), path.name)
    if isinstance(raw, dict) and overrides:
        raw = {**raw, **overrides}
    return from_document(raw, path, allow_long=allow_long)


def from_document(raw, path, allow_long: bool = False) -> MechanismScenario:
    from roboadapt.runtime.mechanism_sim import integrated

    path = Path(path)
    if not isinstance(raw, dict):
        raise DescriptionError([("<document>", "expected a mapping at the top level")])
    problems: list[tuple[str, str]] = []
    _non_finite(raw, problems)
    if problems:
        raise DescriptionError(problems)
    if not isinstance(raw.get("mechanism"), str):
        raise DescriptionError([("mechanism", "required: the path of a mechanism document (relative to this file)")])
    try:
        import mujoco  # noqa: F401  (the plant of every mechanism scenario)
    except ImportError:
        raise DescriptionError([("mechanism", "a mechanism scenario runs against MuJoCo, which is not installed "
                                              "(pip install 'roboadapt[mujoco]')")]) from None
    mpath = (path.parent / raw["mechanism"]).resolve()
    if mpath.is_file():
        from roboadapt.symbolic.mechanism import is_mechanism_document
        if is_mechanism_document(mpath):
            try:
                im0 = integrated(mpath)
            except DescriptionError as err:
                raise DescriptionError([(f"mechanism ({raw['mechanism']}): {p}", r) for p, r in err.problems]) from None
            from roboadapt.runtime import contour_scenario
            if contour_scenario.has_contour(im0):  # §8.4.3: its own format (runtime/contour_scenario.py)
                return contour_scenario.from_document(raw, path, mpath, im0, allow_long=allow_long)
    try:
        doc = Document.model_validate(raw)
    except ValidationError as err:
        raise DescriptionError([(_path(e["loc"]), "unknown key" if e["type"] == "extra_forbidden" else e["msg"])
                                for e in err.errors()]) from None
    # ---- the mechanism document
    mpath = (path.parent / doc.mechanism).resolve()
    if not mpath.is_file():
        raise DescriptionError([("mechanism", f"no such file {mpath}")])
    from roboadapt.symbolic.mechanism import is_mechanism_document
    if not is_mechanism_document(mpath):
        raise DescriptionError([("mechanism", f"{doc.mechanism} is not a mechanism document (no top-level "
                                              "'robots' list)")])
    try:
        im = integrated(mpath)
    except DescriptionError as err:
        raise DescriptionError([(f"mechanism ({doc.mechanism}): {p}", r) for p, r in err.problems]) from None
    mech = im.mech
    n1 = im.n1
    n = sum(t.model.n for t in im.terms)
    m = int(im.base["rank"])
    crank = mech.constraints[mech.coordinates[0].constraint].name
    # ---- law and gains
    g = doc.gains
    need = {"adaptive": ("Lambda", "Kd", "Gamma"), "computed-torque": ("K1", "K2")}[doc.law]
    gains = {}
    for k in ("Lambda", "Kd", "Gamma", "K1", "K2"):
        v = getattr(g, k)
        if k not in need:
            if v is not None:
                problems.append((f"gains.{k}", f"not used by law {doc.law} (it takes {', '.join(need)})"))
            continue
        if v is None:
            problems.append((f"gains.{k}", f"required by law {doc.law}"))
            continue
        if k == "Gamma" and m == 0:
            continue          # nothing to adapt: refused below with the reason
        M = _gain(v, m if k == "Gamma" else n1, f"gains.{k}", problems, allow_zero=(k == "Gamma"))
        if M is not None:
            gains[k] = M
    if doc.law == "adaptive" and m == 0:
        problems.append(("law", f"adaptive: {mech.name} has no unknown parameter to adapt (every parameter is "
                                "known); use computed-torque"))
    if doc.law == "adaptive" and m > 0:
        ad = doc.adaptation or Adaptation()
        lo = hi = None
        for key in ("lower", "upper"):
            v = getattr(ad, key)
            if v is not None and len(v) != m:
                problems.append((f"adaptation.{key}", f"expected {m} values (one per adapted base parameter "
                                                      f"{', '.join(im.base['expressions'])}), got {len(v)}"))
            elif v is not None:
                gains["a_min" if key == "lower" else "a_max"] = np.array(v, float)
        lo, hi = gains.get("a_min"), gains.get("a_max")
        if lo is not None and hi is not None and np.any(lo > hi):
            problems.append(("adaptation.lower", "greater than adaptation.upper"))
        if ad.initial == "nominal":
            a0 = np.array(im.base["nominal"], float).reshape(m)
        elif len(ad.initial) != m:
            problems.append(("adaptation.initial", f"expected 'nominal' or {m} values, got {len(ad.initial)}"))
            a0 = None
        else:
            a0 = np.array(ad.initial, float)
        if a0 is not None:
            if (lo is not None and np.any(a0 < lo)) or (hi is not None and np.any(a0 > hi)):
                problems.append(("adaptation.initial", "outside [adaptation.lower, adaptation.upper]"))
            gains["a0"] = a0
        if doc.model is not None:
            problems.append(("model", "used by law computed-torque only (the adaptive law learns its model)"))
    elif doc.law != "adaptive" and doc.adaptation is not None:
        problems.append(("adaptation", "used by law adaptive only"))
    # ---- rates and duration
    if not 0 < doc.rate <= MAX_RATE:
        problems.append(("rate", f"must be positive and at most {MAX_RATE:g} Hz"))
    if not doc.duration > 0:
        problems.append(("duration", "must be positive"))
    elif doc.rate > 0 and doc.duration * doc.rate < 1:
        problems.append(("duration", "shorter than one controller sample"))
    elif doc.rate > 0 and doc.duration * doc.rate > MAX_SAMPLES and not allow_long:
        problems.append(("duration", f"{doc.duration * doc.rate:.0f} samples exceed {MAX_SAMPLES} "
                                     "(use --allow-long)"))
    if "tail" not in doc.model_fields_set and doc.duration > 0:
        doc.tail = min(doc.tail, doc.duration)      # the default window, cut to a short run
    if not 0 < doc.tail:
        problems.append(("tail", "must be positive"))
    elif doc.duration > 0 and doc.tail > doc.duration:
        problems.append(("tail", f"longer than the run ({doc.duration:g} s)"))
    # ---- trajectory
    tr = doc.trajectory
    used = {"sinusoid": {"type", "center", "amplitude", "omega"},
            "point-to-point": {"type", "waypoints", "move_time", "rest_time", "repeat", "closed"}}[tr.type]
    for k in sorted(tr.model_fields_set - used):
        problems.append((f"trajectory.{k}", f"not used by a trajectory of type {tr.type}"))
    theta_d = None
    if tr.type == "sinusoid":
        c = _vec(0.0 if tr.center is None else tr.center, n1, "trajectory.center", problems)
        A = _vec(1.0 if tr.amplitude is None else tr.amplitude, n1, "trajectory.amplitude", problems)
        w = _vec(2.0 if tr.omega is None else tr.omega, n1, "trajectory.omega", problems, nonneg=True)
        if c is not None and A is not None and w is not None:
            theta_d = sinusoids(c, A, w)
    else:
        wp = tr.waypoints
        rows = []
        if not wp or len(wp) < 2:
            problems.append(("trajectory.waypoints", "expected at least two waypoints"))
        else:
            for i, w in enumerate(wp):
                r = _vec(w, n1, f"trajectory.waypoints[{i}]", problems) if isinstance(w, list) or n1 == 1 else None
                if not isinstance(w, list) and n1 != 1:
                    problems.append((f"trajectory.waypoints[{i}]", f"expected {n1} values"))
                rows.append(r)
        problems.extend(timing_problems(tr))
        if rows and all(r is not None for r in rows) and not problems:
            theta_d = point_to_point(np.array(rows), tr.move_time, tr.rest_time, tr.repeat, tr.closed)
    if tr.type == "point-to-point" and tr.move_time > 0 and doc.rate > 0 and tr.move_time * doc.rate < 1:
        problems.append(("trajectory.move_time", f"shorter than one controller sample (1/{doc.rate:g} s)"))
        theta_d = None
    off = _vec(doc.initial_offset, n1, "initial_offset", problems)
    if theta_d is not None and doc.duration > 0 and doc.rate > 0:
        grid = np.linspace(0.0, doc.duration, 2001)
        with np.errstate(all="ignore"):
            try:
                samples = [theta_d(t) for t in grid]
            except (ZeroDivisionError, OverflowError):
                samples = None
        bad = samples is None or not all(np.all(np.isfinite(np.concatenate([np.atleast_1d(x) for x in s_])))
                                         for s_ in samples)
        if bad:
            problems.append(("trajectory", "θ_d, θ̇_d or θ̈_d is not finite over the run (check the amplitudes, "
                                           "frequencies and move times)"))
            theta_d = None
        else:
            vel = max(float(np.abs(np.atleast_1d(s_[1])).max()) for s_ in samples)
            acc = max(float(np.abs(np.atleast_1d(s_[2])).max()) for s_ in samples)
            if vel > MAX_TRAJ_RATE or acc > MAX_TRAJ_ACCEL:
                problems.append(("trajectory", f"θ_d too fast for a crank: peak |θ̇_d| {vel:.3g} rad/s, |θ̈_d| "
                                               f"{acc:.3g} rad/s² (limits {MAX_TRAJ_RATE:g}, {MAX_TRAJ_ACCEL:g})"))
                theta_d = None
    if theta_d is not None and doc.duration > 0 and doc.rate > 0:
        vals = np.array([s_[0] for s_ in samples])
        for i, co in enumerate(mech.coordinates):
            lo_, hi_ = float(co.range[0]), float(co.range[1])
            if hi_ - lo_ >= 2 * math.pi - 1e-9:
                continue      # a full turn: any angle is reachable
            v = vals[:, i]
            if v.min() < lo_ or v.max() > hi_:
                problems.append((f"trajectory", f"θ_d ({co.name}) leaves the coordinate range [{lo_:g}, {hi_:g}] "
                                                f"of {mech.name} (between {v.min():.4g} and {v.max():.4g})"))
            elif off is not None and not lo_ <= vals[0, i] + off[i] <= hi_:
                problems.append((f"initial_offset", f"θ(0) = {vals[0, i] + off[i]:.4g} is outside the coordinate "
                                                    f"range [{lo_:g}, {hi_:g}]"))
    # ---- plant
    pl = doc.plant
    env = {}
    for key, pname, rule in (("inertia", "I", "positive"), ("viscous", "fv", "nonneg"), ("coulomb", "fc", "nonneg")):
        v = getattr(pl, key)
        if v is None:
            continue
        if (rule == "positive" and not v > 0) or (rule == "nonneg" and v < 0):
            problems.append((f"plant.{key}", "must be positive" if rule == "positive" else "must be non-negative"))
        else:
            env[f"{pname}_{crank}"] = float(v)
    if pl.first_moment is not None:
        if len(pl.first_moment) != 2:
            problems.append(("plant.first_moment", f"expected 2 values (m·x_c, m·y_c), got {len(pl.first_moment)}"))
        else:
            env[f"mx_{crank}"], env[f"my_{crank}"] = (float(x) for x in pl.first_moment)
    if pl.coulomb:
        env_names = {p.name for p in im.env_params}
        if f"fc_{crank}" not in env_names:
            problems.append(("plant.coulomb", f"the crank {crank!r} of {mech.name} has no Coulomb friction term in "
                                              "the controller's model; declare it in the mechanism document"))
    # ---- torque limits (eq. 8-12)
    c = None
    if doc.torque_limits is not None:
        if len(doc.torque_limits) != n:
            problems.append(("torque_limits", f"expected {n} values (one per joint of "
                                              f"{', '.join(pr.name for pr in mech.robots)}), got "
                                              f"{len(doc.torque_limits)}"))
        elif any(not v > 0 for v in doc.torque_limits):
            problems.append(("torque_limits", "every limit must be positive"))
        else:
            c = np.array(doc.torque_limits, float)
    else:
        from roboadapt.runtime.mechanism_control import torque_weights
        try:
            c = torque_weights(im)
        except ValueError as err:
            problems.append(("torque_limits", f"not given, and the robots do not give them all: {err}"))
    # ---- engine
    if doc.engine == "c" and gains.get("Gamma") is not None and m > 0 \
            and not np.linalg.eigvalsh(0.5 * (gains["Gamma"] + gains["Gamma"].T)).min() > 0:
        problems.append(("gains.Gamma", "engine c needs a positive definite Γ (the generated controller refuses a "
                                        "semidefinite one); use engine: python to run Γ = 0"))
    if doc.engine == "c":
        from roboadapt.runtime.mechanism_sim import run_mechanism
        if "engine" not in inspect.signature(run_mechanism).parameters:
            problems.append(("engine", "'c' needs the generated θ-space controller, which this installation's "
                                       "run_mechanism does not offer; use engine: python"))
    if problems:
        raise DescriptionError(problems)
    pi_ctl = None
    if doc.law == "computed-torque":
        pi_true = im.pi_nominal.copy()
        if (doc.model or "exact") == "exact":
            names = im.param_names
            for k, v in env.items():
                if k in names:
                    pi_true[names.index(k)] = v
        pi_ctl = pi_true
    th0 = theta_d(0.0)[0] + off
    return MechanismScenario(doc.name or path.stem, path, mpath, doc, im, crank, gains, theta_d, th0, c, env, pi_ctl)


# ----------------------------------------------------------------------------- run and report


def run(scn: MechanismScenario, certify_every: int = 10, plant_class=None):
    """The closed loop of the scenario (``run_mechanism`` against MuJoCo, or ``plant_class``); returns
    the MechanismRun with ``metrics`` completed (:func:`metrics`)."""
    from roboadapt.runtime.mechanism_sim import run_mechanism

    d = scn.doc
    kw = dict(duration=d.duration, rate=d.rate, theta0=scn.theta0, env_true=scn.env_true, c=scn.c, tail=d.tail,
              certify_every=certify_every)
    if scn.law == "computed-torque":
        kw["pi_controller"] = scn.pi_controller
    if d.plant.saturation:
        kw["plant_options"] = {"tau_max": scn.c}
    if d.engine == "c":             # only then: works with and without the generated-C engine
        kw["engine"] = "c"
    if plant_class is not None:
        kw["plant_class"] = plant_class
    r = run_mechanism(scn.mechanism_path, scn.law, dict(scn.gains), scn.theta_d, **kw)
    r.metrics.update(metrics(scn, r))
    return r


def crank_torques(scn: MechanismScenario, r) -> np.ndarray:
    """(samples, grips): the torque about the pivot that each grip's handle force (MuJoCo's
    constraint force) exerts on the crank, τ_k = (∂p_handle/∂θ)·f_k with p_handle = pivot +
    r(cos θ, sin θ) at the plant's crank angle."""
    from roboadapt.symbolic.description import float_value
    k = next(k for k in scn.im.mech.constraints if k.name == scn.crank)
    rad = float_value(k.radius, scn.im.mech.constant_values)
    th = np.asarray(r.theta_plant)[:, 0]
    dp = rad * np.stack([-np.sin(th), np.cos(th)], axis=1)
    return np.einsum("sj,sgj->sg", dp, np.asarray(r.handle_force)[:, :, :2])


def metrics(scn: MechanismScenario, r) -> dict:
    """The scenario's summary: law, mechanism, θ̃ (peak, final, tail), Î_c vs I_c, |τ|/c per joint,
    handle force per grip, grip violation (the run's own metrics are kept)."""
    im = scn.im
    joints = [f"{pr.name}.{c.name}" for pr in im.mech.robots for c in pr.robot.coordinates]
    grips = [f"{im.mech.robots[g.robot].name}@{k.name}" for k in im.mech.constraints for g in k.grips]
    hf = np.linalg.norm(np.asarray(r.handle_force), axis=2)
    out = {"scenario": scn.name, "mechanism": im.mech.name, "law": scn.law, "duration": scn.doc.duration,
           "rate": scn.doc.rate, "engine": scn.doc.engine, "joints": joints, "grips": grips,
           "torque_limits": scn.c.tolist(), "theta_err_initial": float(abs((r.theta - r.theta_d)[0, 0])),
           "handle_force_max_per_grip": hf.max(axis=0).tolist(),
           "base_parameters": list(im.base["expressions"]),
           "a_hat_final": np.asarray(r.a_hat)[-1].tolist() if np.asarray(r.a_hat).size else []}
    return out


def log_arrays(scn: MechanismScenario, r) -> dict:
    """The time histories of a run, for ``--log`` (npz) and the figure."""
    return {"t": r.t, "theta": r.theta, "theta_plant": r.theta_plant, "theta_d": r.theta_d,
            "theta_err": r.theta - r.theta_d, "tau": r.tau, "F": r.F, "a_hat": r.a_hat,
            "handle_force": r.handle_force, "crank_torque": crank_torques(scn, r), "q": r.q, "qd": r.qd,
            "violation": r.violation, "torque_limits": scn.c}


def summary_lines(m: dict) -> list[str]:
    """The printed result of ``roboadapt simulate`` on a mechanism scenario."""
    out = [f"{m['scenario']}: {m['law']} in θ on {m['mechanism']}, {m['duration']:g} s at {m['rate']:g} Hz "
           f"({m['engine']}), against MuJoCo",
           f"  θ error: initial {m['theta_err_initial']:.3e} rad, peak {m['theta_err_peak']:.3e} rad, "
           f"final {m['theta_err_final']:.3e} rad, max over the tail {m['theta_err_tail_max']:.3e} rad"]
    if "I_c_hat_final" in m:
        out.append(f"  I_c: estimate {m['I_c_hat_final']:.5g}, true {m['I_c_true']:.5g} "
                   f"({100 * (m['I_c_hat_final'] / m['I_c_true'] - 1):+.2f} %)")
    elif m["a_hat_final"]:
        out.append("  final estimates: " + ", ".join(f"{e} = {v:.5g}" for e, v in zip(m["base_parameters"],
                                                                                    m["a_hat_final"])))
    out.append("  peak |τ| / c: " + ", ".join(f"{j} {p:.3g} N·m / {c:g} ({100 * u:.0f} %)" for j, p, c, u in
                                            zip(m["joints"], m["tau_peak"], m["torque_limits"],
                                                m["tau_peak_over_limit"])))
    out.append("  peak handle force: " + ", ".join(f"{g} {f:.4g} N" for g, f in
                                                  zip(m["grips"], m["handle_force_max_per_grip"])))
    if m.get("c_rejected"):
        out.append(f"  the generated controller rejected {m['c_rejected']} samples (the last good torque was held)")
    out.append(f"  grip violation max {m['violation_max']:.3e} m; minimum norm: ‖Zᵀτ − F‖ ≤ "
               f"{m['min_norm_residual_max']:.1e}, KKT ≤ {m['min_norm_kkt_max']:.1e}")
    return out
