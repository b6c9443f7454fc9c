"""Running the thesis studies' scenario files (``robots/scenarios/thesis/``) in parallel, and the
measurements a study makes on a run (:class:`Run`: peaks, windows, ‖â − a‖, oscillation …).

Every run goes through the compiled closed loop (:mod:`roboadapt.runtime.compiled_loop`: one C
call per run).  The engine of a run is chosen by :func:`engine_of` (docs/reproduce-engine.md):

* **continuous** (``run_continuous``) for the simulation studies of chapters 3, 4, 6 and 7,
  which the thesis ran in continuous time: the closed loop, â, P and the filters integrated as
  one ODE by RK4, the step halved from 1 ms until the quoted numbers (peak and RMS error per
  joint, final ‖â − a‖) change by less than 0.5 %; the log keeps the scenario's 1 kHz grid;
* **sampled** (``run_compiled`` at the scenario's controller rate, zero-order hold, RK4 plant
  substeps) for the chapter 5 experiments (the hardware's 200 Hz), for the runs whose controller
  rate is what their study compares (:data:`SAMPLED`), and for any run
  :func:`~roboadapt.runtime.compiled_loop.ct_problems` refuses (the reason is recorded).  The
  convergence evidence of a sampled run is the change of the same quoted numbers when the
  plant's substep is halved (the controller's sampling is part of the system simulated, the
  plant's integration is not);
* **python** (``simulate.run``) only if the compiled loop itself refuses the scenario (e.g. a
  MuJoCo plant or a designed Fourier trajectory), with its reason.

Each run's ``metrics["engine"]`` records the engine, its step, the halving change and, when not
continuous, why.  A worker process builds the symbolic model once per robot file and the
library once per (robot, law, adaptation) (:func:`_model`, :func:`_library`).
"""
from __future__ import annotations

import hashlib
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

SCEN = Path(__file__).resolve().parents[1] / "robots" / "scenarios" / "thesis"

@dataclass
class Run:
    name: str
    metrics: dict
    log: dict

    @property
    def diverged(self) -> bool:
        return self.metrics.get("diverged_at") is not None

    def err(self):
        e = np.degrees(self.log["q"] - self.log["q_d"])
        if self.diverged:   # a diverged run counts as an unbounded error from then on
            e = np.vstack([e, np.full((1, e.shape[1]), np.inf)])
        return e

    def t(self):
        t = self.log["t"]
        return np.append(t, self.metrics["diverged_at"]) if self.diverged else t

    def most_negative(self, j, t_max=None):
        e, t = self.err()[:, j], self.t()
        return float(e[t <= t_max].min() if t_max else e.min())

    def peak(self, j, t_max=None, t_min=0.0):
        e, t = self.err()[:, j], self.t()
        m = (t >= t_min) & ((t <= t_max) if t_max else True)
        return float(np.abs(e[m]).max()) if m.any() else float("inf")

    def window(self, j, seconds):
        e, t = self.err()[:, j], self.t()
        return float(np.abs(e[t >= t[-1] - seconds]).max())

    def at(self, j, time):
        return float(self.err()[np.argmin(np.abs(self.t() - time)), j])

    def a_err(self, time=None):
        if self.diverged and (time is None or time >= self.log["t"][-1]):
            return float("inf")
        a = self.log["a_hat"]
        k = -1 if time is None else int(np.argmin(np.abs(self.t() - time)))
        return float(np.linalg.norm(a[k] - self.log["a_true"]))

    def a_final(self):
        return self.log["a_hat"][-1]

    def oscillation(self):
        """Total variation of â over its net change (1 = monotone; larger = oscillatory)."""
        a = self.log["a_hat"]
        tv = np.abs(np.diff(a, axis=0)).sum()
        return float(tv / max(np.abs(a[-1] - a[0]).sum(), 1e-12))

    def torque_peak(self, j):
        tau = self.log["tau"][:, j]
        k = int(np.argmax(np.abs(tau)))
        return float(tau[k]), float(self.t()[k])


#: Chapters whose studies the thesis simulated in continuous time (the rest are experiments).
CONTINUOUS_CHAPTERS = ("3", "4", "6", "7")

#: Runs that stay in the sampled loop although their chapter is continuous: their controller
#: rate is what their study compares (§3.4.4-rates).
SAMPLED = {
    "s3_4_4_adaptive_10khz": "§3.4.4-rates compares controller rates",
    "s3_4_4_adaptive_1khz": "§3.4.4-rates compares controller rates",
    "s3_4_4_adaptive_200hz": "§3.4.4-rates compares controller rates",
    "s7_3_teb_0_3_actuator_1khz": "§7.3.3: the sampled loop, to show that the crash comes with sampling",
}

#: the halving tolerance on the quoted numbers (relative), for both engines
TOLERANCE = 0.005


def chapter_of(name: str) -> str:
    """The thesis chapter of a study scenario, from its file name (``s7_3_…`` → ``"7"``)."""
    return name[1:].split("_", 1)[0] if name.startswith("s") else ""


def engine_of(name: str, scn) -> tuple[str, str | None]:
    """(``"continuous"`` or ``"sampled"``, the reason when not continuous) for run ``name``."""
    from roboadapt.runtime.compiled_loop import ct_problems
    ch = chapter_of(name)
    if ch not in CONTINUOUS_CHAPTERS:
        return "sampled", (f"chapter {ch} experiment: the hardware's {scn.doc.rates.controller_hz:g} Hz "
                           "zero-order hold" if ch == "5" else f"not a simulation chapter ({ch or '?'})")
    if name in SAMPLED:
        return "sampled", SAMPLED[name]
    problems = ct_problems(scn)
    if problems:
        short = [f"no continuous-time {scn.law}/{scn.adaptation} yet" if p in ("law", "adaptation") else f"{p}: {r}"
                 for p, r in problems]
        return "sampled", "; ".join(short)
    return "continuous", None


_MODELS: dict = {}


def _model(robot):
    """The symbolic model of ``robot``, built once per worker process per robot file content."""
    src = Path(robot.source) if robot.source else None
    digest = hashlib.sha256(src.read_bytes()).hexdigest() if src and src.is_file() else ""
    key = (str(src), robot.name, digest)
    if key not in _MODELS:
        from roboadapt.symbolic.model import build_model
        _MODELS[key] = build_model(robot)
    return _MODELS[key]


_LIBS: dict = {}


def _library(model, law: str, adaptation: str):
    """The loaded loop library of (robot, law, adaptation), once per worker process (the build
    itself is cached on disk by :mod:`roboadapt.runtime.build`)."""
    from roboadapt.runtime.compiled_loop import loop_library
    key = (id(model), law, adaptation)
    if key not in _LIBS:
        _LIBS[key] = loop_library(model, law, adaptation)
    return _LIBS[key]


def _with_substeps(scn, nsub: int):
    """``scn`` with ``nsub`` plant substeps and the same sensor: the velocity noise keeps the rate
    it has in ``scn`` (by default one draw per substep of ``scn`` as written), so that halving the
    substep refines the integration without drawing a different noise (runtime/sensors.py)."""
    d = scn.doc
    sensors = d.sensors
    if sensors.velocity_noise > 0 and sensors.velocity_noise_hz is None:
        sensors = sensors.model_copy(update={"velocity_noise_hz": d.rates.controller_hz * d.rates.plant_substeps})
    doc = d.model_copy(update={"rates": d.rates.model_copy(update={"plant_substeps": nsub}), "sensors": sensors})
    return replace(scn, doc=doc)


def run_scenario(name: str, scn, engine: str | None = None):
    """Run study scenario ``name`` (a loaded :class:`~roboadapt.runtime.scenario.Scenario`) with the
    engine of :func:`engine_of` (or the one given); returns the ``simulate.Result`` with
    ``metrics["engine"]``: ``engine``, ``step`` (s: the ODE step, or the plant substep of a
    sampled run), ``sample_period`` (s: the log grid, or the controller's zero-order hold),
    ``halving_change`` (largest relative change of the quoted numbers under halving the step),
    ``converged`` (change ≤ :data:`TOLERANCE`), ``why_not_continuous``."""
    from roboadapt.runtime.compiled_loop import ct_change, run_compiled, run_continuous
    from roboadapt.symbolic.description import DescriptionError
    from roboadapt.runtime.compiled_loop import ct_problems
    chosen, why = engine_of(name, scn)
    if engine not in (None, "continuous", "sampled"):
        raise DescriptionError([("engine", f"{engine!r}: must be 'continuous' or 'sampled'")])
    if engine == "continuous" and ct_problems(scn):     # forced, but the mode cannot run it
        raise DescriptionError(ct_problems(scn))
    if engine == "sampled" and chosen == "continuous":
        why = "forced by the caller"
    engine = engine or chosen
    model = _model(scn.robot)
    dt = 1.0 / scn.doc.rates.controller_hz
    try:
        lib = _library(model, scn.law, scn.adaptation)
        if engine == "continuous":
            res = run_continuous(scn, model, lib=lib, tolerance=TOLERANCE)
            c = res.metrics["continuous"]
            info = {"engine": "continuous", "integrator": c["integrator"], "step": c["step"], "sample_period": dt,
                    "halving_change": c["halving_change"], "converged": c["converged"], "why_not_continuous": None}
        else:
            nsub = scn.doc.rates.plant_substeps
            res = run_compiled(scn, model, lib=lib)
            fine = run_compiled(_with_substeps(scn, 2 * nsub), model, lib=lib)
            tr, tf = res.metrics["diverged_at"], fine.metrics["diverged_at"]
            change = (ct_change(fine.metrics, res.metrics) if tr is None and tf is None
                      else abs(tf - tr) / tf if tr is not None and tf is not None else float("inf"))
            info = {"engine": "sampled", "integrator": f"zero-order hold at {1 / dt:g} Hz, RK4 plant substeps",
                    "step": dt / nsub, "sample_period": dt, "halving_change": change,
                    "converged": change <= TOLERANCE, "why_not_continuous": why}
    except DescriptionError as exc:            # the compiled loop refuses it: the Python loop runs it
        from roboadapt.runtime.simulate import run
        res = run(scn, model)
        info = {"engine": "python", "integrator": f"zero-order hold at {1 / dt:g} Hz, RK4 plant substeps",
                "step": dt / scn.doc.rates.plant_substeps, "sample_period": dt, "halving_change": None,
                "converged": None, "why_not_continuous": f"{why + '; ' if why else ''}compiled loop: {exc}"}
    res.metrics["engine"] = info
    return res


def _run_one(args):
    name, overrides = args
    from roboadapt.runtime import scenario
    scn = scenario.load(SCEN / f"{name}.yaml")
    doc = scn.doc
    if overrides.get("duration_scale") and doc.duration > 5:
        doc.duration = doc.duration * overrides["duration_scale"]
        doc.trajectory.repeat = max(1, int(round(doc.trajectory.repeat * overrides["duration_scale"])))
    if overrides.get("max_duration"):
        doc.duration = min(doc.duration, overrides["max_duration"])
    res = run_scenario(name, scn, overrides.get("engine"))
    keep = ("t", "q", "q_d", "tau", "tau_applied", "tau_delivered", "a_hat", "a_true", "gain_norm", "s", "e")
    return name, res.metrics, {k: res.log[k] for k in keep}


def _cost(job) -> float:
    """A rough cost to start the long runs first (so both workers finish together)."""
    from roboadapt.runtime import scenario
    try:
        doc = scenario.load(SCEN / f"{job[0]}.yaml").doc
        return doc.duration * doc.rates.controller_hz
    except Exception:   # the worker reports the problem
        return 0.0


def run_all(names, overrides=None, workers=None, progress=None) -> dict[str, Run]:
    """Run the named study scenarios (in parallel); ``progress(line)`` is told of each finished run.

    ``overrides``: per run name (or ``"*"``) ``duration_scale`` (runs longer than 5 s),
    ``max_duration`` (s) and ``engine`` (``"continuous"`` or ``"sampled"``, instead of
    :func:`engine_of`'s choice)."""
    overrides = overrides or {}
    jobs = [(n, overrides.get(n, overrides.get("*", {}))) for n in names]
    workers = workers or max(1, min(len(jobs), os.cpu_count() or 1))
    say = progress or (lambda line: None)
    out = []

    def told(r):
        e = r[1]["engine"]
        step = f"step {e['step'] * 1e3:.3g} ms" if e.get("step") else ""
        say(f"run {len(out)}/{len(jobs)}: {r[0]} ({e['engine']}{', ' + step if step else ''})")
    if workers == 1:
        for j in jobs:
            out.append(_run_one(j))
            told(out[-1])
    else:
        jobs.sort(key=_cost, reverse=True)
        with ProcessPoolExecutor(max_workers=workers) as ex:
            for fut in as_completed([ex.submit(_run_one, j) for j in jobs]):
                out.append(fut.result())
                told(out[-1])
    return {n: Run(n, m, log) for n, m, log in sorted(out, key=lambda r: r[0])}
