"""The engine of `roboadapt reproduce`'s runs (runtime/study_runs.py, docs/reproduce-engine.md).

* which engine each study scenario gets: the chapter 3, 4, 6, 7 simulations continuous-time where
  ``ct_problems`` allows, the chapter 5 experiments and the §3.4.4-rates runs sampled at their
  scenario's rate, the reason recorded whenever a run is not continuous;
* what is recorded per run (engine, step, halving change) is what it says: the sampled run's
  halving change is recomputed here from two independent runs;
* the acceptance of the continuous-time mode: the continuous-time runs of §3.4.5 γ = 0.1,
  §7.3.2 CG/BGF/CF with P₀ = 0.4 and §7.3.3 TEB with actuators, exactly as `reproduce` runs them
  (full 3 s), agree with a fine fixed-step reference (the same closed-loop ODE by RK4 at a step
  16× finer than the one the halving chose: 1/32 ms or finer) to < 1 % on every number the
  studies quote or claim on those runs; the 10-s §7.3.3 TEB run stays bounded.  (That the C ODE is the closed loop of
  the thesis, written independently in numpy and integrated by DOP853, is
  tests/test_compiled_loop.py's continuous-time test.)
* the report states the engines (header, one *Engine* line per study, metrics.json).
"""
import json
from pathlib import Path

import numpy as np
import pytest

from roboadapt.runtime import scenario
from roboadapt.runtime import study_runs as sr
from roboadapt.runtime.compiled_loop import ct_change, ct_problems, run_compiled

ROOT = Path(__file__).resolve().parents[1]
THESIS = sorted((ROOT / "robots" / "scenarios" / "thesis").glob("*.yaml"))
ACCEPTANCE = ["s3_4_5_gamma_0_1", "s7_3_cg_0_4", "s7_3_bgf_0_4", "s7_3_cf_0_4", "s7_3_teb_0_2_actuator"]


def load(name):
    return scenario.load(sr.SCEN / f"{name}.yaml")


def test_engine_policy_for_every_thesis_scenario():
    for path in THESIS:
        scn = scenario.load(path)
        name = path.stem
        engine, why = sr.engine_of(name, scn)
        ch = sr.chapter_of(name)
        assert ch in ("3", "4", "5", "6", "7"), name
        if ch == "5":
            assert (engine, scn.doc.rates.controller_hz) == ("sampled", 200.0) and "200 Hz" in why, name
        elif name in sr.SAMPLED:
            assert engine == "sampled" and why == sr.SAMPLED[name], name
        elif ct_problems(scn):
            assert engine == "sampled" and why, name          # the reason is recorded
        else:
            assert (engine, why) == ("continuous", None), name
    # the runs the acceptance names are continuous, and so is the §3.4.4 run the studies share
    for name in ACCEPTANCE + ["s3_4_4_adaptive", "s3_4_4_pd"]:
        assert sr.engine_of(name, load(name))[0] == "continuous", name
    # the rate study keeps one run per rate, sampled
    assert {n: load(n).doc.rates.controller_hz for n in sr.SAMPLED if n.startswith("s3_4_4")} == {
        "s3_4_4_adaptive_10khz": 10000.0, "s3_4_4_adaptive_1khz": 1000.0, "s3_4_4_adaptive_200hz": 200.0}
    same = load("s3_4_4_adaptive_1khz").doc.model_dump()
    assert same.pop("name") == "s3_4_4_adaptive_1khz"
    other = load("s3_4_4_adaptive").doc.model_dump()
    other.pop("name")
    assert same == other                    # the sampled 1 kHz run is the continuous run's scenario
    # so is the sampled §7.3.3 run the "crashes" claim cites
    same, other = (load(n).doc.model_dump() for n in ("s7_3_teb_0_3_actuator_1khz", "s7_3_teb_0_3_actuator"))
    assert same.pop("name") != other.pop("name") and same == other


def test_every_study_run_is_a_thesis_scenario():
    from roboadapt.runtime.reproduce import STUDIES
    names = {n for st in STUDIES for n in st.runs}
    assert names <= {p.stem for p in THESIS}
    assert all(sr.chapter_of(n) in ("3", "4", "5", "6", "7") for n in names)


def test_run_all_records_the_engine():
    names = ["s3_4_5_gamma_0_1", "s5_3_pd", "s6_6_sls_0_4", "s3_4_4_adaptive_1khz"]
    runs = sr.run_all(names, {"*": {}}, workers=2)
    assert sorted(runs) == sorted(names)
    for n, r in runs.items():
        e = r.metrics["engine"]
        scn = load(n)
        dt = 1 / scn.doc.rates.controller_hz
        assert e["engine"] == sr.engine_of(n, scn)[0]
        assert e["sample_period"] == dt and len(r.log["t"]) == round(scn.doc.duration / dt)
        if e["engine"] == "continuous":
            ct = r.metrics["continuous"]
            assert e["step"] == ct["step"] <= 1e-3 and e["halving_change"] == ct["halving_change"] <= sr.TOLERANCE
            assert e["converged"] is True and e["why_not_continuous"] is None
        else:
            nsub = scn.doc.rates.plant_substeps
            assert e["step"] == dt / nsub and e["why_not_continuous"]
            # the recorded halving change is the change between the run and the run at half the substep
            model = sr._model(scn.robot)
            a, b = run_compiled(scn, model), run_compiled(sr._with_substeps(scn, 2 * nsub), model)
            assert a.metrics["peak_abs_error_deg"] == r.metrics["peak_abs_error_deg"]
            assert e["halving_change"] == ct_change(b.metrics, a.metrics)
            assert e["converged"] == (e["halving_change"] <= sr.TOLERANCE)


def test_engine_override_and_python_fallback():
    """``engine`` in the overrides forces the sampled loop; a scenario the compiled loop refuses
    (MuJoCo as the plant) runs in the Python loop with the reason recorded."""
    scn = load("s3_4_5_gamma_0_1")
    scn.doc.duration = 0.2
    r = sr.run_scenario("s3_4_5_gamma_0_1", scn, engine="sampled")
    assert r.metrics["engine"]["engine"] == "sampled" and "continuous" not in r.metrics
    assert r.metrics["engine"]["why_not_continuous"] == "forced by the caller"
    from roboadapt.symbolic.description import DescriptionError
    with pytest.raises(DescriptionError) as err:             # a forced engine the scenario cannot have
        sr.run_scenario("s5_3_pd", load("s5_3_pd"), engine="continuous")
    assert err.value.problems[0][0] == "sensors"
    with pytest.raises(DescriptionError) as err:
        sr.run_scenario("s5_3_pd", load("s5_3_pd"), engine="fast")
    assert err.value.problems[0][0] == "engine"
    scn = load("s3_4_4_adaptive")            # MuJoCo as the plant: the compiled loop refuses it
    scn.doc.duration = 0.05
    scn.doc.plant.engine = "mujoco"
    scn.doc.rates.plant_substeps = 10
    r = sr.run_scenario("s3_4_4_adaptive", scn)
    e = r.metrics["engine"]
    assert e["engine"] == "python" and "plant.engine" in e["why_not_continuous"] and e["halving_change"] is None


def _quoted(r) -> dict:
    """Every number the studies quote or claim on a run (studies.py): peaks, the most negative
    error of the first second, peaks after 1 s, the last-second window, RMS, ‖â − a‖ at 1, 2, 3 s,
    the oscillation index of â."""
    run = sr.Run("x", r.metrics, r.log)
    out = {"‖â − a‖ at 1 s": run.a_err(1.0), "‖â − a‖ at 2 s": run.a_err(2.0), "‖â − a‖ final": run.a_err(),
           "oscillation": run.oscillation()}
    for j in (0, 1):
        out |= {f"peak {j}": run.peak(j), f"most negative {j}": run.most_negative(j, 1.0),
                f"peak after 1 s {j}": run.peak(j, t_min=1.0), f"last 1 s {j}": run.window(j, 1.0),
                f"rms {j}": r.metrics["rms_error_deg"][j]}
    return out


@pytest.mark.parametrize("name", ACCEPTANCE)
def test_continuous_runs_agree_with_a_fine_fixed_step_reference(name):
    scn = load(name)
    assert scn.doc.duration == 3.0
    got = sr.run_scenario(name, scn)                   # as `reproduce` runs it
    e = got.metrics["engine"]
    assert e["engine"] == "continuous" and e["converged"] and e["halving_change"] < 0.005
    steps = 16 * round(e["sample_period"] / e["step"])   # 16× finer than the step the halving chose
    assert steps >= 32
    ref = run_compiled(scn, sr._model(scn.robot), _ct_steps=steps)
    assert got.metrics["diverged_at"] is None and ref.metrics["diverged_at"] is None
    a, b = _quoted(got), _quoted(ref)
    rel = {k: abs(a[k] - b[k]) / abs(b[k]) for k in b}
    assert max(rel.values()) < 0.01, {k: v for k, v in rel.items() if v >= 0.01}


def test_the_10_s_teb_run_with_actuators_stays_bounded():
    """§7.3.3 TEB, P = 0.2 I, 30 rad/s actuators, over 10 s as `reproduce` runs it (continuous
    time): no divergence, bounded errors and estimates; forced into the 1 kHz sampled loop the
    same run diverges (between 3 and 4 s)."""
    scn = load("s7_3_teb_0_2_actuator")
    scn.doc.duration = 10.0
    r = sr.run_scenario("s7_3_teb_0_2_actuator", scn)
    e = r.metrics["engine"]
    assert e["engine"] == "continuous" and e["converged"]
    assert r.metrics["diverged_at"] is None and r.log["t"][-1] == pytest.approx(10.0 - 1e-3)
    assert max(r.metrics["peak_abs_error_deg"]) < 60 and np.all(np.abs(r.log["a_hat"]) < 10)
    s = sr.run_scenario("s7_3_teb_0_2_actuator", scn, engine="sampled")
    assert s.metrics["diverged_at"] is not None and 3 < s.metrics["diverged_at"] < 4


def test_report_states_the_engines(tmp_path):
    from roboadapt.runtime.reproduce import reproduce
    summary = reproduce(tmp_path, only="3.4.4", workers=2, figures=False)
    text = (tmp_path / "report.md").read_text()
    header = text.split("## ")[0]
    assert "continuous time" in header and "Runs: 2 continuous" in header and "3 sampled" in header
    rates = text.split("## §3.4.4-rates")[1]
    line = [ln for ln in rates.splitlines() if ln.startswith("Engine: ")][0]
    assert "`s3_4_4_adaptive_1khz`: sampled at 1000 Hz" in line and "compares controller rates" in line
    assert "`s3_4_4_adaptive`: continuous time (RK4, step 0.5 ms" in line
    assert text.count("\nEngine: ") == 2
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["runs"]["s3_4_4_adaptive"]["engine"]["engine"] == "continuous"
    assert saved["runs"]["s3_4_4_adaptive_200hz"]["engine"]["sample_period"] == 0.005
    assert summary["studies"]["3.4.4-rates"]["claims"]
