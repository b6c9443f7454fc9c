"""Contour scenario files: `roboadapt simulate` on a contour mechanism (thesis §8.4.3).

A *contour scenario* is a mechanism scenario (top-level ``mechanism:`` key, see
:mod:`roboadapt.runtime.mechanism_scenario`) whose mechanism document has one ``contour``
constraint.  ``mechanism_scenario.load`` hands such a file to :func:`from_document`; the closed
loop is :func:`roboadapt.runtime.mujoco_contour.run_contour` (the §8.4.3 laws of
:mod:`roboadapt.runtime.contour_control` against MuJoCo's unilateral wall).  The format, with
every default (``docs/mechanism-scenarios.md``, "Contour scenarios")::

    name: two_link_circle_force          # default: the file's stem
    mechanism: ../../mechanisms/two_link_circle.yaml
    law: computed-torque                 # computed-torque (eq. 8-22) | adaptive (eq. 8-8–8-10 along σ)
    gains: {K1: 20, K2: 100}             # adaptive: {Lambda, Kd, Gamma} (scalars: one coordinate)
    model: exact                         # computed-torque only: exact (the plant's parameters) | nominal
    contour: {epsilon0: 10, k0: 20}      # force specification: epsilon0 (ε = m_y ε₀) or epsilon (N), k0,
                                         #   optional D_x, D_y (contact guarantee), v_eps, sensor: {period, alpha}
    trajectory: {type: sinusoid, center: 0, amplitude: 0.5, omega: 1}   # σ_d (or point-to-point)
    plant: {parameters: {m_link2: 2.0}, disturbance: [0.5, -1.0]}       # the true robot, unmodelled (d_x, d_y)
    initial_gap: 0.01                    # m: the tip starts this far off the wall (0: on it), at rest
    rate: 500                            # Hz
    duration: 2                          # s
    tail: 1                              # s: the window of the tail metrics (default 1 s or the run)
    engine: python                       # python | c (the generated contour controller, codegen/contour_c.py)

Decisions:

* ``plant.parameters`` sets standard parameters of the robot (by the names of its model,
  ``m_link2``, ``mx_link2``, ``Izz_link2``, …) in the plant only; the computed-torque law uses them
  too with ``model: exact``, the nominal ones with ``model: nominal``; the adaptive law starts from
  the nominal ones.  ``plant.disturbance`` = (d_x, d_y) constant unmodelled generalized forces
  (eq. 8-29/8-30), added to the plant's torque as Jᵀ(d_x, d_y).
* ``friction``: the wall's Coulomb coefficient μ, in the plant *and* in the controller's friction
  model (default: the document's).  The bundled line scenario sets 0: MuJoCo's sliding frictional
  contact chatters on this arm (an open finding of ``docs/contour-control.md``), and a bundled
  example should show the law, not that finding; ``friction: 0.1`` reproduces it.
* The force metrics (``rn_*``) are taken over the samples after first contact *and* after the
  first ``settle`` seconds (default 0.1 s past first contact): the impact transient is reported
  apart (``first_contact_time``, contact losses, ``max_gap_after_first``).
* σ_d must stay inside the coordinate's declared range (checked on 2001 instants).

Every problem is reported as ``path: reason`` (one :class:`DescriptionError`; the CLI exits 2 and
writes nothing).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationError

from roboadapt.symbolic.description import DescriptionError, _path
from roboadapt.runtime.scenario import timing_problems

Num = Union[float, str]


class _S(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Gains(_S):
    K1: Optional[float] = None
    K2: Optional[float] = None
    Lambda: Optional[float] = None
    Kd: Optional[float] = None
    Gamma: Optional[float] = None


class Sensor(_S):
    period: int = 10
    alpha: float = 0.5


class Force(_S):
    epsilon0: Optional[float] = None
    epsilon: Optional[float] = None
    k0: float = 20.0
    D_x: Optional[float] = None
    D_y: Optional[float] = None
    v_eps: Optional[float] = None
    sensor: Optional[Sensor] = None


class Plant(_S):
    parameters: dict[str, float] = {}
    disturbance: Optional[list[float]] = None


class Document(_S):
    name: Optional[str] = None
    mechanism: str
    law: Literal["adaptive", "computed-torque"]
    gains: Gains = Gains()
    model: Optional[Literal["exact", "nominal"]] = None
    contour: Force
    trajectory: dict = {"type": "sinusoid", "center": 0.0, "amplitude": 0.5, "omega": 1.0}
    plant: Plant = Plant()
    friction: Optional[float] = None
    initial_gap: float = 0.0
    rate: float = 500.0
    duration: float = 2.0
    tail: float = 1.0
    settle: float = 0.1
    engine: Literal["python", "c"] = "python"


@dataclass
class ContourScenario:
    """A validated contour scenario: everything :func:`run` passes to ``run_contour``."""
    name: str
    path: Path
    mechanism_path: Path
    doc: Document
    cm: object                  # ContourModel
    gains: dict
    force: dict
    traj: object                # t -> (σ_d, σ̇_d, σ̈_d), floats
    pi_true: np.ndarray
    pi_controller: np.ndarray
    disturbance: tuple

    @property
    def law(self) -> str:
        return self.doc.law


def has_contour(im) -> bool:
    return any(k.kind == "contour" for k in im.mech.constraints)


def _physical(names: list, pi: np.ndarray, given: dict) -> list:
    """The plant's standard parameters must describe bodies (planar: m_b > 0 and an inertia about the
    centre of mass Izz_b − (mx_b² + my_b²)/m_b > 0; friction coefficients ≥ 0); a problem is reported
    at the first given key of the body it concerns."""
    v = dict(zip(names, (float(x) for x in pi)))
    out = []
    for nm in names:
        if nm.startswith("m_"):
            b = nm[2:]
            keys = [k for k in (f"m_{b}", f"mx_{b}", f"my_{b}", f"Izz_{b}") if k in given]
            if not keys:
                continue
            m = v[nm]
            if not m > 0:
                out.append((f"plant.parameters.{keys[0]}", f"body {b}: the mass must be positive, got {m:g}"))
            elif f"Izz_{b}" in v:
                ic = v[f"Izz_{b}"] - (v.get(f"mx_{b}", 0.0) ** 2 + v.get(f"my_{b}", 0.0) ** 2) / m
                if not ic > 0:
                    out.append((f"plant.parameters.{keys[0]}", f"body {b}: the inertia about the centre of mass "
                                                             f"Izz − (mx² + my²)/m = {ic:.4g} is not positive"))
        elif (nm.startswith("fv_") or nm.startswith("fc_")) and nm in given and v[nm] < 0:
            out.append((f"plant.parameters.{nm}", f"a friction coefficient must be non-negative, got {v[nm]:g}"))
    return out


def _validated(document, raw: dict):
    """``raw`` validated as the pydantic model ``document`` (unknown keys refused, ``path: reason``)."""
    try:
        return document.model_validate(raw)
    except ValidationError as err:
        raise DescriptionError([(_path(e["loc"]), "unknown key" if e["type"] == "extra_forbidden" else e["msg"])
                                for e in err.errors()]) from None


def _law_gains(doc, problems: list) -> dict:
    """The gains ``doc.law`` takes (computed torque: K1, K2; adaptive: Lambda, Kd, Gamma ≥ 0), each
    required, the others refused; ``model`` is for computed torque only.  Problems go to ``problems``."""
    need = {"adaptive": ("Lambda", "Kd", "Gamma"), "computed-torque": ("K1", "K2")}[doc.law]
    gains = {}
    for k in ("K1", "K2", "Lambda", "Kd", "Gamma"):
        v = getattr(doc.gains, k)
        if k not in need:
            if v is not None:
                problems.append((f"gains.{k}", f"not used by law {doc.law} (it takes {', '.join(need)})"))
        elif v is None:
            problems.append((f"gains.{k}", f"required by law {doc.law}"))
        elif not (v > 0 or (k == "Gamma" and v == 0)):
            problems.append((f"gains.{k}", "must be non-negative" if k == "Gamma" else "must be positive"))
        else:
            gains[k] = float(v)
    if doc.law == "adaptive" and doc.model is not None:
        problems.append(("model", "used by law computed-torque only (the adaptive law learns its model)"))
    return gains


def _force_spec(doc, problems: list) -> dict:
    """The force specification ``doc.contour`` as a dict (exactly one of epsilon / epsilon0)."""
    force = {k: v for k, v in doc.contour.model_dump(exclude_none=True).items()}
    if (doc.contour.epsilon is None) == (doc.contour.epsilon0 is None):
        problems.append(("contour", "give exactly one of epsilon (N) and epsilon0 (N/kg, ε = m_y ε₀)"))
    return force


def _timing(doc, problems: list, allow_long: bool) -> None:
    """Rate, duration (≥ 2 samples, ≤ MAX_SAMPLES unless ``allow_long``), tail (default: at most the
    duration), settle, initial_gap (0 to 0.1 m) of a contour scenario."""
    from roboadapt.runtime import mechanism_scenario as ms

    if not 0 < doc.rate <= ms.MAX_RATE:
        problems.append(("rate", f"must be positive and at most {ms.MAX_RATE:g} Hz"))
    if not doc.duration > 0:
        problems.append(("duration", "must be positive"))
    elif doc.rate > 0 and doc.duration * doc.rate < 2:
        problems.append(("duration", "shorter than two controller samples"))
    elif doc.rate > 0 and doc.duration * doc.rate > ms.MAX_SAMPLES and not allow_long:
        problems.append(("duration", f"{doc.duration * doc.rate:.0f} samples exceed {ms.MAX_SAMPLES} "
                                     "(use --allow-long)"))
    if "tail" not in doc.model_fields_set and doc.duration > 0:
        doc.tail = min(doc.tail, doc.duration)
    if not doc.tail > 0:
        problems.append(("tail", "must be positive"))
    elif doc.duration > 0 and doc.tail > doc.duration:
        problems.append(("tail", f"longer than the run ({doc.duration:g} s)"))
    if doc.settle < 0:
        problems.append(("settle", "must be non-negative"))
    if not 0 <= doc.initial_gap <= 0.1:
        problems.append(("initial_gap", f"must be between 0 and 0.1 m, got {doc.initial_gap:g}"))


def _controller_pi(doc, cm, pi_true):
    """π of the controller: the plant's for computed torque with ``model: exact`` (the default), else
    the nominal one (the adaptive law's initial estimate, or a computed torque with the nominal model)."""
    return pi_true.copy() if (doc.law == "computed-torque" and (doc.model or "exact") == "exact") \
        else np.array(cm.pi_nominal, float)


def from_document(raw: dict, path: Path, mpath: Path, im, allow_long: bool = False) -> ContourScenario:
    """Validate a contour scenario (module docstring); ``im``: the mechanism's integrated model."""
    from roboadapt.runtime import mechanism_scenario as ms
    from roboadapt.runtime.contour_control import ContourConfigError, ContourController, ContourModel
    from roboadapt.runtime.contour_plane import is_plane_mechanism

    if is_plane_mechanism(im.mech):     # a plane in space: runtime/contour_plane_scenario.py
        from roboadapt.runtime import contour_plane_scenario
        return contour_plane_scenario.from_document(raw, path, mpath, im, allow_long=allow_long)
    doc = _validated(Document, raw)
    problems: list[tuple[str, str]] = []
    try:
        cm = ContourModel(im)
    except ContourConfigError as err:
        raise DescriptionError([(f"mechanism ({doc.mechanism}): {err.path}", err.reason)]) from None
    # ---- law and gains (scalars: one coordinate σ)
    gains = _law_gains(doc, problems)
    # ---- force specification
    force = _force_spec(doc, problems)
    if doc.friction is not None:
        if doc.friction < 0:
            problems.append(("friction", "must be non-negative"))
        elif doc.friction > 0 and cm.k.shape != "line":
            problems.append(("friction", "a curved wall with friction is not supported by the MuJoCo contour plant "
                                         "(its circle is a frictionless tendon limit)"))
        else:
            import copy
            cm = copy.copy(cm)          # the same compiled functions, another μ
            cm.mu = float(doc.friction)
    # ---- plant
    names = [p.name for p in cm.model.params]
    pi_true = np.array(cm.pi_nominal, float)
    for k, v in doc.plant.parameters.items():
        if k not in names:
            problems.append((f"plant.parameters.{k}", f"not a parameter of {cm.pr.name} (one of {', '.join(names)})"))
        else:
            pi_true[names.index(k)] = float(v)
    if doc.plant.parameters:
        problems += _physical(names, pi_true, doc.plant.parameters)
    dist = (0.0, 0.0)
    if doc.plant.disturbance is not None:
        if len(doc.plant.disturbance) != 2:
            problems.append(("plant.disturbance", f"expected 2 values (d_x, d_y), got {len(doc.plant.disturbance)}"))
        else:
            dist = tuple(float(x) for x in doc.plant.disturbance)
    # ---- timing
    _timing(doc, problems, allow_long)
    # ---- trajectory σ_d (the crank scenarios' trajectory types, one coordinate)
    traj = None
    try:
        tr = ms.Trajectory.model_validate(doc.trajectory)
    except ValidationError as err:
        problems += [(f"trajectory.{_path(e['loc'])}", "unknown key" if e["type"] == "extra_forbidden" else e["msg"])
                     for e in err.errors()]
        tr = None
    if tr is not None:
        used = {"sinusoid": {"type", "center", "amplitude", "omega"},
                "point-to-point": {"type", "waypoints", "move_time", "rest_time", "repeat", "closed"}}[tr.type]
        for k in sorted(tr.model_fields_set - used):
            problems.append((f"trajectory.{k}", f"not used by a trajectory of type {tr.type}"))
        f = None
        if tr.type == "sinusoid":
            c = ms._vec(0.0 if tr.center is None else tr.center, 1, "trajectory.center", problems)
            A = ms._vec(0.5 if tr.amplitude is None else tr.amplitude, 1, "trajectory.amplitude", problems)
            w = ms._vec(1.0 if tr.omega is None else tr.omega, 1, "trajectory.omega", problems, nonneg=True)
            if c is not None and A is not None and w is not None:
                f = ms.sinusoids(c, A, w)
        else:
            wp = tr.waypoints or []
            vals = [ms._number(w, f"trajectory.waypoints[{i}]", problems) if not isinstance(w, list)
                    else problems.append((f"trajectory.waypoints[{i}]", "expected a number (one coordinate)"))
                    for i, w in enumerate(wp)]
            if len(wp) < 2:
                problems.append(("trajectory.waypoints", "expected at least two waypoints"))
            problems.extend(timing_problems(tr))
            if len(wp) >= 2 and all(v is not None for v in vals) and tr.move_time > 0 and tr.rest_time >= 0 \
                    and tr.repeat >= 1:
                f = ms.point_to_point(np.array(vals, float).reshape(-1, 1), tr.move_time, tr.rest_time, tr.repeat,
                                      tr.closed)
        if f is not None:
            def traj(t, f=f):
                a, b, c_ = f(t)
                return float(np.ravel(a)[0]), float(np.ravel(b)[0]), float(np.ravel(c_)[0])
            if doc.duration > 0:
                lo, hi = cm.range
                v = np.array([traj(t)[0] for t in np.linspace(0.0, doc.duration, 2001)])
                if hi - lo < 2 * math.pi - 1e-9 or cm.k.shape == "line":
                    if v.min() < lo or v.max() > hi:
                        problems.append(("trajectory", f"σ_d ({cm.coordinate}) leaves the coordinate range "
                                                       f"[{lo:g}, {hi:g}] of {im.mech.name} (between {v.min():.4g} "
                                                       f"and {v.max():.4g})"))
    if problems:
        raise DescriptionError(problems)
    pi_ctl = _controller_pi(doc, cm, pi_true)
    # the controller's own checks (contact guarantee, sensor, gains), before any work
    try:
        ContourController(cm, doc.law, gains, force, 1.0 / doc.rate, pi_ctl)
    except ContourConfigError as err:
        raise DescriptionError([(err.path, err.reason)]) from None
    except ValueError as err:        # a joint solution that does not exist on the range
        raise DescriptionError([("contour", str(err))]) from None
    if doc.engine == "c":
        try:
            from roboadapt.runtime.contour_binding import ContourControllerC  # noqa: F401
        except ImportError:
            raise DescriptionError([("engine", "'c' needs the generated contour controller "
                                               "(runtime/contour_binding.py), not installed; use engine: python")]) from None
    return ContourScenario(doc.name or path.stem, path, mpath, doc, cm, gains, force, traj, pi_true, pi_ctl, dist)


# ----------------------------------------------------------------------------- run and report


def run(scn: ContourScenario):
    """The closed loop against MuJoCo (``run_contour``); returns the ContourRun with ``metrics`` completed."""
    from roboadapt.runtime.mujoco_contour import run_contour

    d = scn.doc
    dist = scn.disturbance
    kw = {}
    if d.engine == "c":
        from roboadapt.runtime.contour_binding import ContourControllerC
        kw["controller"] = ContourControllerC(scn.cm, scn.law, scn.gains, scn.force, 1.0 / d.rate, scn.pi_controller)
    r = run_contour(scn.cm, scn.law, dict(scn.gains), dict(scn.force), scn.traj, d.duration, rate=d.rate,
                    pi_true=scn.pi_true, pi_controller=scn.pi_controller, y0=-d.initial_gap,
                    disturbance=(lambda t: dist) if any(dist) else None, **kw)
    r.metrics.update(metrics(scn, r))
    return r


def metrics(scn: ContourScenario, r) -> dict:
    """The scenario's summary (module docstring): x̃ (initial, peak, final, tail max), the normal force
    against ε (the controller's command) and against eq. 8-32's prediction, contact losses, peak τ."""
    return _metrics(scn, r, np.abs(np.asarray(r.e)), scn.cm.coordinate)


def _metrics(scn, r, e: np.ndarray, coordinate: str) -> dict:
    """The summary of :func:`metrics` for the tracking error magnitude ``e`` (one value a sample: |x̃|
    on a contour, ‖x̃‖ on a plane) and the coordinate's name ``coordinate``."""
    d = scn.doc
    tail = r.t >= r.t[-1] + 1.0 / d.rate - d.tail - 1e-12
    fc = r.metrics["first_contact_time"]
    out = {"scenario": scn.name, "mechanism": scn.cm.im.mech.name, "law": scn.law, "engine": d.engine,
           "duration": d.duration, "rate": d.rate, "coordinate": coordinate,
           "joints": [f"{scn.cm.pr.name}.{c.name}" for c in scn.cm.pr.robot.coordinates],
           "friction": scn.cm.mu, "disturbance": list(scn.disturbance),
           "x_err_initial": float(e[0]), "x_err_peak": float(e.max()), "x_err_final": float(e[-1]),
           "x_err_tail_max": float(e[tail].max()), "x_err_rms": float(np.sqrt(np.mean(e ** 2))),
           "eps_mean": float(np.mean(r.eps))}
    if fc is not None:
        w = (r.t >= fc + d.settle - 1e-12)
        out["force_window_start"] = fc + d.settle
        if w.any():
            out["rn_mean"] = float(np.mean(r.rn[w]))
            out["rn_minus_cmd_max"] = float(np.max(np.abs(r.rn[w] - r.rn_model[w])))
            out["rn_minus_eps_mean"] = float(np.mean(np.abs(r.rn[w] - r.eps[w])))
            wt = w & tail
            out["rn_minus_eps_tail_max"] = float(np.max(np.abs(r.rn[wt] - r.eps[wt]))) if wt.any() else None
            out["rn_minus_theory_max"] = float(np.max(np.abs(r.rn[w] - r.rn_theory[w])))
            out["force_bound_max"] = float(np.max(r.bound[w]))
            out["rn_peak"] = float(np.max(r.rn[w]))
            out["contact_fraction"] = float(np.mean(r.active[w]))
    out["rn_peak_overall"] = float(np.max(r.rn))
    if scn.law == "adaptive" and scn.cm.unknown:
        names = [p.name for p in scn.cm.model.params]
        out["pi_hat_final"] = {names[i]: float(r.pi_hat[-1][i]) for i in scn.cm.unknown}
        out["pi_true"] = {names[i]: float(scn.pi_true[i]) for i in scn.cm.unknown}
    if getattr(r, "c_rejected", 0):
        out["c_rejected"] = int(r.c_rejected)
    return out


def log_arrays(scn: ContourScenario, r) -> dict:
    """The time histories of a run, for ``--log`` (npz) and the figure."""
    return {"t": r.t, "sigma": r.sig, "sigma_err": r.e, "y": r.y, "tau": r.tau, "rn": r.rn, "rt": r.rt,
            "eps_cmd": r.rn_model, "rn_theory": r.rn_theory, "force_bound": r.bound, "penetration": r.penetration,
            "active": r.active, "eps": r.eps, "m_y": r.m_y, "pi_hat": r.pi_hat, "delta_hat": r.delta_hat}


def summary_lines(m: dict) -> list[str]:
    """The printed result of ``roboadapt simulate`` on a contour scenario."""
    out = [f"{m['scenario']}: {m['law']} along the contour of {m['mechanism']} with force specification, "
           f"{m['duration']:g} s at {m['rate']:g} Hz ({m['engine']}), against MuJoCo",
           f"  {m['coordinate']} error x̃: initial {m['x_err_initial']:.3e}, peak {m['x_err_peak']:.3e}, "
           f"final {m['x_err_final']:.3e}, max over the tail {m['x_err_tail_max']:.3e}"]
    if m.get("first_contact_time") is None:
        out.append("  no contact with the wall during the run")
    else:
        out.append(f"  first contact at {m['first_contact_time']:.3f} s; contact losses after it: "
                   f"{m['contact_losses_after_first']}" + (f" (at {', '.join(f'{t:.3f}' for t in m['contact_loss_times'][:5])}"
                                                           f"{' …' if len(m['contact_loss_times']) > 5 else ''} s)"
                                                           if m['contact_losses_after_first'] else "")
                   + f"; max gap after it {m['max_gap_after_first']:.2e} m, max penetration {m['max_penetration']:.2e} m")
        if "rn_mean" in m:
            out.extend([f"  normal force from {m['force_window_start']:.3f} s: mean {m['rn_mean']:.4g} N for ε "
                       f"{m['eps_mean']:.4g} N (|r_n − ε| mean {m['rn_minus_eps_mean']:.2e} N, over the tail max "
                       f"{m['rn_minus_eps_tail_max'] if m['rn_minus_eps_tail_max'] is not None else float('nan'):.2e} N); "
                       f"peak {m['rn_peak']:.4g} N, in contact {100 * m['contact_fraction']:.1f} %",
                       f"  against the predictions: |r_n − ε_cmd| max {m['rn_minus_cmd_max']:.2e} N, |r_n − eq. 8-32| "
                       f"max {m['rn_minus_theory_max']:.2e} N (soft-contact bound ≤ {m['force_bound_max']:.2e} N)"])
    if "pi_hat_final" in m:
        out.append("  final estimates: " + ", ".join(f"{k} {v:.4g} (true {m['pi_true'][k]:.4g})"
                                                    for k, v in m["pi_hat_final"].items()))
    out.append("  peak |τ|: " + ", ".join(f"{j} {p:.3g} N·m" for j, p in zip(m["joints"], m["tau_peak"])))
    if m.get("c_rejected"):
        out.append(f"  the generated controller rejected {m['c_rejected']} samples (the last good torque was held)")
    return out


def plot(log: dict, metrics: dict, path, title: str = "") -> None:
    """The thesis-style figure of a contour run as PNG: x̃, the normal coordinate y (mm), the normal force
    r_n with ε (the specified force), ε_cmd (the controller's command: ε − δ̂ with the §8.3.2 sensor)
    and eq. 8-32's prediction, the joint torques; legends right of the axes."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(log["t"])
    fig, axes = plt.subplots(4, 1, figsize=(8.5, 8.2), sharex=True)
    cmap = plt.get_cmap("tab10")
    leg = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    axes[0].plot(t, log["sigma_err"], color=cmap(0), lw=1.0, label=f"x̃ ({metrics.get('coordinate', 'σ')})")
    axes[0].axhline(0, color="0.6", lw=0.5)
    axes[0].set_ylabel("x̃")
    axes[1].plot(t, 1e3 * np.asarray(log["y"]), color=cmap(1), lw=1.0, label="y (into the wall > 0)")
    axes[1].axhline(0, color="0.6", lw=0.5)
    axes[1].set_ylabel("y (mm)")
    axes[2].plot(t, log["rn"], color=cmap(2), lw=1.0, label="r_n (MuJoCo)")
    axes[2].plot(t, log["eps"], color="0.5", lw=0.9, label="ε (specified)")
    axes[2].plot(t, log["eps_cmd"], color="0.2", ls="--", lw=0.9, label="ε_cmd")
    axes[2].plot(t, log["rn_theory"], color=cmap(3), ls=":", lw=0.9, label="eq. 8-32")
    axes[2].set_ylabel("normal force (N)")
    tau = np.asarray(log["tau"])
    for j in range(tau.shape[1]):
        axes[3].plot(t, tau[:, j], color=cmap(j), lw=1.0, label=metrics.get("joints", [f"q{j + 1}"] * 9)[j])
    axes[3].set_ylabel("τ (N·m)")
    axes[3].set_xlabel("t (s)")
    for ax in axes:
        ax.legend(**leg)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
