"""Chapter 5 runs under halving of the plant substep (docs/tachometer.md).

For each §5 scenario: peak error per joint (deg, signed), ‖â − a‖ at the end, and the largest
relative change of the quoted numbers (compiled_loop.ct_change) between consecutive halvings.
The velocity noise keeps the scenario's rate (study_runs._with_substeps).

    python bench/ch5_substep_convergence.py [--subs 10,20,40,80] [--no-noise] [--only s5_3_adaptive]
"""
from __future__ import annotations

import argparse
import time
from importlib import resources

import numpy as np

from roboadapt.runtime.compiled_loop import ct_change, run_compiled
from roboadapt.runtime.scenario import load as load_scenario
from roboadapt.runtime.study_runs import _library, _model, _with_substeps

RUNS = ["s5_3_pd", "s5_3_adaptive", "s5_4_adaptive", "s5_4_computed_torque", "s5_5_pd_load",
        "s5_5_adaptive_load", "s5_5_computed_torque_load"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--subs", default="10,20,40,80")
    ap.add_argument("--no-noise", action="store_true")
    ap.add_argument("--only", default=None)
    args = ap.parse_args()
    subs = [int(x) for x in args.subs.split(",")]
    folder = resources.files("roboadapt.robots") / "scenarios" / "thesis"
    for name in ([args.only] if args.only else RUNS):
        scn = load_scenario(folder / f"{name}.yaml")
        if args.no_noise:
            scn = type(scn)(**{**scn.__dict__, "doc": scn.doc.model_copy(update={
                "sensors": scn.doc.sensors.model_copy(update={"velocity_noise": 0.0})})})
        model = _model(scn.robot)
        lib = _library(model, scn.law, scn.adaptation)
        prev = None
        t0 = time.perf_counter()
        cells = []
        for nsub in subs:
            s = _with_substeps(scn, nsub)
            r = run_compiled(s, model, lib=lib)
            e = np.degrees(r.log["q"] - r.log["q_d"])
            pk = [e[np.argmax(np.abs(e[:, j])), j] for j in range(e.shape[1])]
            aerr = float(np.linalg.norm(r.log["a_hat"][-1] - r.log["a_true"])) if r.log["a_hat"].size else 0.0
            ch = "" if prev is None else f" Δ{100 * ct_change(r.metrics, prev.metrics):.2f}%"
            cells.append(f"{nsub}: {pk[0]:+.3f}/{pk[1]:+.3f} |ã| {aerr:.3f}{ch}")
            prev = r
        print(f"{name:28s} " + " | ".join(cells) + f"  ({time.perf_counter() - t0:.1f} s)", flush=True)


if __name__ == "__main__":
    main()
