"""Running the thesis studies' scenario files (``robots/scenarios/thesis/``) in parallel, and the
measurements a study makes on a run (:class:`Run`: peaks, windows, ‖â − a‖, oscillation …)."""
from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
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


def _run_one(args):
    name, overrides = args
    from roboadapt.runtime import scenario
    from roboadapt.runtime.simulate import run
    scn = scenario.load(SCEN / f"{name}.yaml")
    doc = scn.doc
    if overrides.get("duration_scale") and doc.duration > 5:
        doc.duration = doc.duration * overrides["duration_scale"]
        doc.trajectory.repeat = max(1, int(round(doc.trajectory.repeat * overrides["duration_scale"])))
    if overrides.get("max_duration"):
        doc.duration = min(doc.duration, overrides["max_duration"])
    res = run(scn)
    keep = ("t", "q", "q_d", "tau", "tau_applied", "tau_delivered", "a_hat", "a_true", "gain_norm", "s", "e")
    return name, res.metrics, {k: res.log[k] for k in keep}


def run_all(names, overrides=None, workers=None, progress=None) -> dict[str, Run]:
    """Run the named study scenarios (in parallel); ``progress(line)`` is told of each finished run."""
    overrides = overrides or {}
    jobs = [(n, overrides.get(n, overrides.get("*", {}))) for n in names]
    workers = workers or max(1, min(len(jobs), os.cpu_count() or 1))
    say = progress or (lambda line: None)
    out = []
    if workers == 1:
        for j in jobs:
            out.append(_run_one(j))
            say(f"run {len(out)}/{len(jobs)}: {out[-1][0]}")
    else:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            for r in ex.map(_run_one, jobs):
                out.append(r)
                say(f"run {len(out)}/{len(jobs)}: {r[0]}")
    return {n: Run(n, m, log) for n, m, log in out}

