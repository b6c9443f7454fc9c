"""The thesis studies: each section's qualitative claims hold in our runs (reduced duration).

Runs come from robots/scenarios/thesis/ (the same files `roboadapt reproduce` uses); the long
repetition runs are shortened to 3 cycles and the 10 kHz run to 1 s so the set stays within a
couple of minutes on two cores.  Claims our runs do not reproduce are listed in KNOWN_DIFFERENCES
with the reason (also printed in the report) and are asserted to *fail* — so a change that makes
them hold, or breaks another claim, is noticed.
"""
import numpy as np
import pytest

from roboadapt.runtime.studies import STUDIES
from roboadapt.runtime.study_runs import run_all

KNOWN_DIFFERENCES = {
    "CG (P0 = 0.03 I): 'less oscillation is noted in these plots' than TEB (Fig. 3-6)",
    "CF (K0 = 0.03 I): 'essentially undistinguishable' from BGF (‖â_CF − â_BGF‖ at every sample within 2 % of ‖a‖)",
    "BGF on polynomial + rest: 'very similar but somewhat better' than TEB (Fig. 3-14): peak errors "
    "within 10 % and smaller by ≥ 2 %, each joint",
    "actuator dynamics, delivered τ: BGF 'similar to but somewhat better than' CG (max |q̃| after 1 s within 25 % "
    "and smaller by ≥ 2 %)",
    "γ = 0.1: 'the tracking errors are now considerably smaller' than with γ = 0.03 (peak |q̃|, each joint)",
    "γ = 0.1: 'the estimated parameters rise more quickly, and converge faster' (‖â − a‖ smaller at 1, 2 and 3 s)",
    "K_d = 6, Λ = 5: 'the initial tracking errors are considerably smaller' than Fig. 3-6 "
    "(peak |q̃| in the first 0.5 s, each joint)",
    "Λ = 20: 'the estimated parameters are somewhat worse' (‖â − a‖ larger by ≥ 2 % at 2 s and at 3 s)",
    "Λ = 5 (a smaller Λ): 'converse effects' — worse tracking (peak |q̃|, each joint) and better "
    "estimates (‖â − a‖ at 3 s smaller) than Fig. 3-6",
    "§5.4: adaptive max error no larger than computed torque's on joint 2",
    "§5.5: under the large load, adaptive < computed torque on each joint (thesis: 0.9° vs 1.9°, 2.0° vs 4.7°)",
    "§5.5: the load does not increase the adaptive joint-1 error over §5.4 (within 10 %)",
    "§5.5: the second run's maximum errors stay within 1° on both joints",
    "actuator dynamics, P = 0.2 I, commanded τ: CG better than TEB (after 1 s)",
}
OVERRIDES = {"*": {"duration_scale": 0.3}, "s3_4_4_adaptive_10khz": {"max_duration": 1.0}}


@pytest.fixture(scope="module")
def runs():
    names = sorted({r for s in STUDIES for r in s.runs})
    return run_all(names, OVERRIDES, workers=2)


@pytest.mark.parametrize("study", [s for s in STUDIES if s.claims], ids=lambda s: s.key)
def test_study_claims(study, runs):
    failed = [c.text for c in study.claims if not c.check(runs)]
    assert set(failed) == {c.text for c in study.claims} & KNOWN_DIFFERENCES, failed


def test_thesis_numbers_of_3_4_4(runs):
    """§3.4.4 (note 9 of docs/thesis-notes.md): adaptive −3.1°, −0.7°; PD −6.5°, −2° — within 10 %."""
    a, p = runs["s3_4_4_adaptive"], runs["s3_4_4_pd"]
    for ours, thesis in ((a.most_negative(0, 1.0), -3.1), (a.most_negative(1, 1.0), -0.7),
                         (p.most_negative(0, 1.0), -6.5), (p.most_negative(1, 1.0), -2.0)):
        assert abs(ours / thesis - 1) < 0.10, (ours, thesis)


def test_note_11_both_readings(runs):
    """§7.3.3 with 30 rad/s actuators at P = 0.2 I: with the delivered torque in the prediction
    error, CG stays within 1° after the initial adaptation and beats TEB; with the commanded
    torque the biased prediction error drives CG unstable (diverges or ends far worse)."""
    teb, cmd, dlv = (runs[n] for n in ("s7_3_teb_0_2_actuator", "s7_3_cg_0_2_actuator_commanded",
                                         "s7_3_cg_0_2_actuator_delivered"))
    late = lambda r: max(r.peak(j, t_min=1.0) for j in (0, 1))  # noqa: E731
    assert late(dlv) < 1.0 and late(dlv) < late(teb)
    assert cmd.diverged or late(cmd) > 5 * late(dlv)


def test_pe_condition_numbers():
    from roboadapt.runtime.studies_ch4 import pe_condition_numbers
    c = pe_condition_numbers()
    vals = list(c.values())
    assert np.all(np.isfinite(vals)) and vals[0] < min(vals[1:])


def test_reproduce_writes_report_and_figures(tmp_path):
    from roboadapt.runtime.reproduce import reproduce
    summary = reproduce(tmp_path, only="3.4.5", workers=2)
    text = (tmp_path / "report.md").read_text()
    assert "§3.4.5" in text and "Fig. 3-8" in text
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == 6 and all(p.stat().st_size > 20_000 for p in pngs)
    assert summary["studies"]["3.4.5"]["claims"]


def test_every_difference_is_explained(runs):
    """The report gives a reason for every quoted number that does not match and for every claim
    that does not hold ('differs, and why')."""
    from roboadapt.runtime.reproduce import _text
    from roboadapt.runtime.verdicts import quote_verdict
    missing = []
    for st in STUDIES:
        for qt in st.quotes:
            ours = float(qt.ours(runs))
            if quote_verdict(qt, ours) != "matches" and not _text(qt.note, runs):
                missing.append((st.key, qt.quantity, ours))
        for cl in st.claims:
            if not cl.check(runs) and not _text(cl.why_not, runs):
                missing.append((st.key, cl.text))
    assert not missing, missing


def test_the_premises_of_the_section_5_explanations(runs):
    """The §5 explanations rest on facts about our runs; assert them, so that a stale reason
    fails: the 9 N·m limit is active in the large-load adaptive run and removing it lowers the
    errors; our PD error is larger than the thesis's (the move is harder for our model)."""
    r, free = runs["s5_5_adaptive_load"], runs["s5_5_adaptive_load_no_saturation"]
    assert np.abs(r.log["tau"] - r.log["tau_delivered"]).max() > 1.0
    assert all(free.peak(j) < r.peak(j) for j in (0, 1))
    assert runs["s5_3_pd"].peak(0) > 1.2 * 6.57
    pd, pd_free = runs["s5_5_pd_load"], runs["s5_5_pd_load_no_saturation"]
    assert pd_free.peak(0) < pd.peak(0)
    # note 11 of docs/thesis-notes.md: the commanded-torque CG run is bounded when the actuators are fast
    assert max(runs["s7_3_cg_0_2_actuator100_commanded"].peak(j, t_min=1.0) for j in (0, 1)) < 1.0


def test_last_seconds_window():
    """Fig. 3-15 shows the last 4 s of the ten repetitions: the report's figure is sliced so."""
    from roboadapt.runtime.reproduce import last_seconds
    t = np.arange(0, 40.0001, 0.001)
    log = {"t": t, "q": np.c_[t, -t], "a_true": np.ones(4)}
    w = last_seconds(log, 4.0)
    assert w["t"][0] == pytest.approx(36.0) and w["t"][-1] == pytest.approx(40.0)
    assert w["q"].shape == (len(w["t"]), 2) and w["a_true"].shape == (4,)
    st = [s for s in STUDIES if s.key == "3.4.6"][0]
    assert st.windows["s3_4_6_polyrest_adaptive_x10"] == 4.0


def test_computed_study_is_reported(tmp_path, monkeypatch):
    """A study with ``compute`` (no scenario files): its results feed the quotes and claims, its
    figures are listed and its metrics land in metrics.json."""
    import json
    from roboadapt.runtime import reproduce as rep
    from roboadapt.runtime.verdicts import Claim, Quote, Study

    def compute(out, figures, say):
        return {"x": {"v": 4.0}, "_metrics": {"v": 4.0}, "_figures": [("Fig. X", "x.png")] if figures else []}
    st = Study("9.1", "computed", [], {}, quotes=[Quote("v", 2.0, lambda R: R["x"]["v"], "")],
               claims=[Claim("v > 1", lambda R: R["x"]["v"] > 1), Claim("v > 5", lambda R: R["x"]["v"] > 5)],
               compute=compute)
    monkeypatch.setattr(rep, "STUDIES", [st])
    summary = rep.reproduce(tmp_path, figures=True)
    report = (tmp_path / "report.md").read_text()
    assert "| v | 2  | +4.000  | differs |" in report and "[Fig. X](x.png)" in report
    assert [c["holds"] for c in summary["studies"]["9.1"]["claims"]] == [True, False]
    assert json.loads((tmp_path / "metrics.json").read_text())["computed"]["9.1"] == {"v": 4.0}
