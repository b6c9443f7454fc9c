"""Plane-contact scenario files: `roboadapt simulate` on a spatial robot pressing on a plane (thesis
§8.4.3 with x ∈ R²).

A contour scenario (:mod:`roboadapt.runtime.contour_scenario`) whose mechanism's contour is a
``plane`` is read here (``contour_scenario.from_document`` hands it over).  The format is the
planar contour scenario's, with two in-plane coordinates::

    name: elbow_plane_force              # default: the file's stem
    mechanism: ../../mechanisms/elbow_plane.yaml
    law: computed-torque                 # computed-torque | adaptive (scalar gains, both coordinates)
    gains: {K1: 20, K2: 100}             # adaptive: {Lambda, Kd, Gamma}
    model: exact                         # computed-torque only: exact | nominal
    contour: {epsilon0: 10, k0: 20}      # epsilon0 or epsilon, k0, optional D_x, D_y, v_eps, sensor
    trajectory: {type: circle, center: [-0.05, 0], radius: 0.05, omega: 2, ramp: 0.5}
    plant: {parameters: {m_forearm: 1.5}, disturbance: [0.3, -0.2, -1.0]}   # (d_x1, d_x2, d_y)
    friction: 0                          # the table's μ (plant and controller model; default the document's)
    initial_gap: 0.01                    # m off the table at rest (0: on it)
    rate: 500
    duration: 2
    tail: 1
    settle: 0.1
    engine: python                       # python | c (the generated controller, codegen/contour_plane_c.py)

Decisions:

* **Trajectory.**  ``circle``: σ_d(t) = center + radius·(cos φ, sin φ) with φ(0) = ``phase`` (default 0)
  and φ̇ ramped linearly from 0 to ``omega`` over ``ramp`` seconds (default 0.5 s; 0: no ramp), so the
  grip point starts at rest at σ_d(0).  ``point``: a constant σ_d = ``center`` (pressing in place).
  σ_d must stay inside the declared σ box (checked on 2001 instants).
* ``plant.disturbance`` = (d_x1, d_x2, d_y) constant unmodelled generalized forces (eq. 8-29/8-30)
  added to the plant's torque as Jᵀ(d_x, d_y); ``plant.parameters``: standard parameters of the robot
  (its model's names, ``m_forearm``, ``mx_forearm``, …) in the plant (and in the computed-torque
  law with ``model: exact``), the mass must stay positive.
* The force metrics are those of the planar contour scenarios (after first contact + ``settle``);
  x̃ is reported as the Euclidean norm ‖σ − σ_d‖ (m).

Every problem is ``path: reason`` (one :class:`DescriptionError`; exit 2, nothing written).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional

import numpy as np

from roboadapt.runtime.contour_scenario import (ContourScenario, Force, Gains, _S, _controller_pi, _force_spec,
                                                _law_gains, _timing, _validated)
from roboadapt.symbolic.description import DescriptionError


class Plant(_S):
    parameters: dict[str, float] = {}
    disturbance: Optional[list[float]] = None


class Trajectory(_S):
    type: Literal["circle", "point"] = "circle"
    center: list[float] = [0.0, 0.0]
    radius: Optional[float] = None
    omega: Optional[float] = None
    phase: Optional[float] = None
    ramp: Optional[float] = None


class Document(_S):
    name: Optional[str] = None
    mechanism: str
    law: Literal["adaptive", "computed-torque"]
    gains: Gains = Gains()
    model: Optional[Literal["exact", "nominal"]] = None
    contour: Force
    trajectory: Trajectory = Trajectory()
    plant: Plant = Plant()
    friction: Optional[float] = None
    initial_gap: float = 0.0
    rate: float = 500.0
    duration: float = 2.0
    tail: float = 1.0
    settle: float = 0.1
    engine: Literal["python", "c"] = "python"


@dataclass
class PlaneContourScenario(ContourScenario):
    """A validated plane-contact scenario (``module``: this module, for the CLI's run/report dispatch)."""

    @property
    def module(self):
        return sys.modules[__name__]


def circle_trajectory(center, radius: float, omega: float, phase: float = 0.0, ramp: float = 0.5):
    """t -> (σ_d, σ̇_d, σ̈_d): the circle of the module docstring, φ̇ ramped linearly over ``ramp`` s."""
    c = np.asarray(center, float)

    def f(t):
        if ramp > 0 and t < ramp:
            ph, phd, phdd = phase + omega * t * t / (2 * ramp), omega * t / ramp, omega / ramp
        else:
            ph, phd, phdd = phase + omega * (t - 0.5 * ramp), omega, 0.0
        cs, sn = math.cos(ph), math.sin(ph)
        return (c + radius * np.array([cs, sn]), radius * phd * np.array([-sn, cs]),
                radius * (phdd * np.array([-sn, cs]) - phd ** 2 * np.array([cs, sn])))
    return f


def from_document(raw: dict, path: Path, mpath: Path, im, allow_long: bool = False) -> PlaneContourScenario:
    """Validate a plane-contact scenario (module docstring); ``im``: the mechanism's integrated model."""
    from roboadapt.runtime.contour_control import ContourConfigError
    from roboadapt.runtime.contour_plane import PlaneContourController, PlaneContourModel

    doc = _validated(Document, raw)
    problems: list[tuple[str, str]] = []
    try:
        cm = PlaneContourModel(im)
    except ContourConfigError as err:
        raise DescriptionError([(f"mechanism ({doc.mechanism}): {err.path}", err.reason)]) from None
    gains = _law_gains(doc, problems)
    force = _force_spec(doc, problems)
    if doc.friction is not None:
        if doc.friction < 0:
            problems.append(("friction", "must be non-negative"))
        else:
            import copy
            cm = copy.copy(cm)
            cm.mu = float(doc.friction)
    names = [p.name for p in cm.model.params]
    pi_true = np.array(cm.pi_nominal, float)
    for k, v in doc.plant.parameters.items():
        if k not in names:
            problems.append((f"plant.parameters.{k}", f"not a parameter of {cm.pr.name} (one of {', '.join(names)})"))
        elif k.startswith("m_") and not v > 0:
            problems.append((f"plant.parameters.{k}", f"the mass must be positive, got {v:g}"))
        else:
            pi_true[names.index(k)] = float(v)
    dist = (0.0, 0.0, 0.0)
    if doc.plant.disturbance is not None:
        if len(doc.plant.disturbance) != 3:
            problems.append(("plant.disturbance", f"expected 3 values (d_x1, d_x2, d_y), got "
                                                  f"{len(doc.plant.disturbance)}"))
        else:
            dist = tuple(float(x) for x in doc.plant.disturbance)
    _timing(doc, problems, allow_long)
    tr = doc.trajectory
    traj = None
    if len(tr.center) != 2:
        problems.append(("trajectory.center", f"expected 2 values (σ1, σ2), got {len(tr.center)}"))
    if tr.type == "point":
        for k in ("radius", "omega", "phase", "ramp"):
            if getattr(tr, k) is not None:
                problems.append((f"trajectory.{k}", "not used by a trajectory of type point"))
        if len(tr.center) == 2:
            c = np.array(tr.center, float)
            traj = lambda t, c=c: (c.copy(), np.zeros(2), np.zeros(2))  # noqa: E731
    else:
        radius = 0.05 if tr.radius is None else tr.radius
        omega = 1.0 if tr.omega is None else tr.omega
        ramp = 0.5 if tr.ramp is None else tr.ramp
        if not radius > 0:
            problems.append(("trajectory.radius", "must be positive"))
        if not math.isfinite(omega):
            problems.append(("trajectory.omega", "must be finite"))
        if ramp < 0:
            problems.append(("trajectory.ramp", "must be non-negative"))
        if len(tr.center) == 2 and radius > 0 and ramp >= 0 and math.isfinite(omega):
            traj = circle_trajectory(tr.center, radius, omega, tr.phase or 0.0, ramp)
    if traj is not None and doc.duration > 0:
        v = np.array([traj(t)[0] for t in np.linspace(0.0, doc.duration, 2001)])
        for j, (lo, hi) in enumerate(cm.ranges):
            if v[:, j].min() < lo or v[:, j].max() > hi:
                problems.append(("trajectory", f"σ_d ({cm.coordinate_names[j]}) leaves the coordinate range "
                                               f"[{lo:g}, {hi:g}] of {im.mech.name} (between {v[:, j].min():.4g} "
                                               f"and {v[:, j].max():.4g})"))
    if problems:
        raise DescriptionError(problems)
    pi_ctl = _controller_pi(doc, cm, pi_true)
    try:
        PlaneContourController(cm, doc.law, gains, force, 1.0 / doc.rate, pi_ctl)
    except ContourConfigError as err:
        raise DescriptionError([(err.path, err.reason)]) from None
    except (ValueError, RuntimeError) as err:
        raise DescriptionError([("contour", str(err))]) from None
    return PlaneContourScenario(doc.name or path.stem, path, mpath, doc, cm, gains, force, traj, pi_true, pi_ctl,
                                dist)


def run(scn: PlaneContourScenario):
    """The closed loop against MuJoCo (``run_plane_contour``); returns the PlaneRun with ``metrics`` completed."""
    from roboadapt.runtime.mujoco_contour_space import run_plane_contour

    d = scn.doc
    dist = scn.disturbance
    kw = {}
    if d.engine == "c":
        from roboadapt.runtime.contour_plane_binding import PlaneContourControllerC
        kw["controller"] = PlaneContourControllerC(scn.cm, scn.law, dict(scn.gains), dict(scn.force), 1.0 / d.rate,
                                                   scn.pi_controller)
    r = run_plane_contour(scn.cm, scn.law, dict(scn.gains), dict(scn.force), scn.traj, d.duration, rate=d.rate,
                          pi_true=scn.pi_true, pi_controller=scn.pi_controller, y0=-d.initial_gap,
                          disturbance=(lambda t: (np.array(dist[:2]), dist[2])) if any(dist) else None, **kw)
    r.metrics.update(metrics(scn, r))
    return r


def metrics(scn: PlaneContourScenario, r) -> dict:
    """The planar contour scenario's summary with x̃ = ‖σ − σ_d‖."""
    from roboadapt.runtime import contour_scenario as cs
    return cs._metrics(scn, r, np.linalg.norm(np.asarray(r.e), axis=1), ", ".join(scn.cm.coordinate_names))


def log_arrays(scn, r) -> dict:
    """The time histories of a run, for ``--log`` (npz) and the figure (σ, x̃, friction: two columns)."""
    from roboadapt.runtime import contour_scenario as cs
    return cs.log_arrays(scn, r)


def summary_lines(m: dict) -> list[str]:
    """The printed result (the planar contour's, x̃ as a norm)."""
    from roboadapt.runtime import contour_scenario as cs
    out = cs.summary_lines(m)
    out[0] = out[0].replace("along the contour of", "on the plane of")
    out[1] = out[1].replace("error x̃", "error ‖x̃‖")
    return out


def plot(log: dict, metrics: dict, path, title: str = "") -> None:
    """The thesis-style figure of a plane-contact run as PNG: x̃ per in-plane coordinate, the normal
    coordinate y (mm), the normal force r_n with ε, ε_cmd and eq. 8-32's prediction, the joint torques."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(log["t"])
    fig, axes = plt.subplots(4, 1, figsize=(8.5, 8.2), sharex=True)
    cmap = plt.get_cmap("tab10")
    leg = dict(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    e = np.asarray(log["sigma_err"])
    for j, nm in enumerate(metrics.get("coordinate", "σ1, σ2").split(", ")):
        axes[0].plot(t, 1e3 * e[:, j], color=cmap(j), lw=1.0, label=f"x̃ ({nm})")
    axes[0].axhline(0, color="0.6", lw=0.5)
    axes[0].set_ylabel("x̃ (mm)")
    axes[1].plot(t, 1e3 * np.asarray(log["y"]), color=cmap(4), lw=1.0, label="y (into the table > 0)")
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
