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
    "§5.3: without stiction compensation 'the transient errors would be basically the same' "
    "(max |q̃| within 10 %, each joint)",
    # the next four fail since the tachometer filter is integrated exactly (docs/tachometer.md): with
    # its full lag the §5.3 adaptive run from a(0) = 0 oscillates and its estimates run away
    "§5.3: adaptive max errors smaller than PD's on both joints",
    "§5.3: the stiction compensation reduces the steady-state errors (|mean of the last 0.1 s|, each joint)",
    "§5.3: 'the PD controller has the same level of steady state errors' (as the adaptive controller "
    "without compensation: PD has none), each joint",
    "§5.3: 'relatively little drift of estimated parameters in a 20-times repetition' (dead zones; "
    "20 runs back to back)",
    # â does not drift, but the second run's max error is the lowest of the ten (criterion on errors)
    "§5.5: 'long-term parameter drift was found to be virtually absent' (10 runs back to back, each from "
    "the previous run's estimates)",
    "§5.4: adaptive max error smaller than computed torque's on joint 2",
    "§5.5: under the large load, adaptive < computed torque on each joint (thesis: 0.9° vs 1.9°, 2.0° vs 4.7°)",
    "§5.5: the load does not increase the adaptive joint-1 error over §5.4 (within 10 %)",
    "§5.5: the second run's maximum errors stay within 1° on both joints",
    "actuator dynamics, P = 0.2 I, commanded τ: CG 'much better' than TEB (max |q̃| after 1 s at most half TEB's)",
    "actuator dynamics: 'further increase of the adaptation gain will lead to instability' of TEB "
    "(P = 0.3 I, the next gain up: the run crashes)",
}
#: The 10-s TEB run is the point of its claim (bounded beyond the thesis's 3 s): not shortened.
OVERRIDES = {"*": {"duration_scale": 0.3}, "s3_4_4_adaptive_10khz": {"max_duration": 1.0},
             "s7_3_teb_0_2_actuator_10s": {}}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    names = sorted({r for s in STUDIES for r in s.runs})
    R = run_all(names, OVERRIDES, workers=2)
    out = tmp_path_factory.mktemp("computed")
    for st in STUDIES:          # computed studies (the §5 repetitions): their results feed the claims too
        if st.compute is not None:
            R.update({k: v for k, v in st.compute(out, False, None).items() if not k.startswith("_")})
    return R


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
    fails.  Our PD error is larger than the thesis's (the move is harder for our model).  The
    9 N·m limit is active and removing it lowers the errors, but it is not the cause of the three
    §5.5 failures: without it they still fail.  The cause of the second-run failure is the
    tachometer filter's lag: from the true a the errors stay above 1°, without the filter they
    are below 0.3°, and with an ideal tachometer the second run is within 1°; the repetitions do not
    bring â closer to a.  Computed torque's small joint-1 error is two errors of opposite sign
    cancelling.  The load raises a₁ and the ideal-tachometer joint-1 peak comes before 0.25 s."""
    r, free = runs["s5_5_adaptive_load"], runs["s5_5_adaptive_load_no_saturation"]
    ct = runs["s5_5_computed_torque_load"]
    assert np.abs(r.log["tau"] - r.log["tau_delivered"]).max() > 1.0
    assert all(free.peak(j) < r.peak(j) for j in (0, 1))
    assert runs["s5_3_pd"].peak(0) > 1.2 * 6.57
    # the limit is not the cause: without it, adaptive joint 1 is still above computed torque's,
    # above 1.1 x the §5.4 error, and the first run is above 1°
    assert free.peak(0) > ct.peak(0) and free.peak(0) > 1.1 * runs["s5_4_adaptive"].peak(0)
    assert max(free.peak(j) for j in (0, 1)) > 1.0
    # the tachometer lag's floor
    ex, exi = runs["s5_5_adaptive_load_exact_estimates"], runs["s5_5_adaptive_load_exact_estimates_ideal_tachometer"]
    assert np.allclose(ex.log["a_hat"][0], ex.log["a_true"], atol=1e-6)       # it does start from the true a
    assert max(ex.peak(j) for j in (0, 1)) > 1.0 > 0.3 > max(exi.peak(j) for j in (0, 1))
    assert max(runs["s5_5_computed_torque_load_exact"].peak(j) for j in (0, 1)) > 1.0
    assert max(runs["s5_5_adaptive_load_second_run_ideal_tachometer"].peak(j) for j in (0, 1)) < 1.0
    rep = runs["s5_5_repeats"]
    assert rep[-1].a_err() >= 0.9 * rep[0].a_err() and all(max(x.peak(j) for j in (0, 1)) > 1.0 for x in rep)
    # computed torque: rough estimates alone lag (negative), the tachometer lag alone leads (positive)
    e = lambda n: runs[n].err()[:, 0][np.argmax(np.abs(runs[n].err()[:, 0]))]  # noqa: E731
    neg, pos, both = (e(n) for n in ("s5_5_computed_torque_load_ideal_tachometer", "s5_5_computed_torque_load_exact",
                                     "s5_5_computed_torque_load"))
    assert neg < 0 < pos and abs(both) < min(abs(neg), pos)
    # the load raises a1; the ideal-tachometer adaptive joint-1 peak comes before adaptation has acted
    assert r.log["a_true"][0] > runs["s5_4_adaptive"].log["a_true"][0] + 0.03
    idl = runs["s5_5_adaptive_load_ideal_tachometer"]
    assert idl.t()[np.argmax(np.abs(idl.err()[:, 0]))] < 0.25
    assert idl.peak(0) > runs["s5_5_computed_torque_load_ideal_tachometer"].peak(0)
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


def test_tachometer_lag_floor():
    """Note 14 of docs/thesis-notes.md: the four-pole 50 Hz filter of the sensor model delays a
    ramp by 4/(2π·50) s = 12.7 ms and lags 1 Hz by about 5° (the thesis's figure); the floor
    lag_floor_deg() derives from it (12.7 ms × the quintic's max |q̈_d| / λ) is above 1° on both
    joints of the §5 move, measured here on the filter itself, independently of the closed loop."""
    from roboadapt.runtime.sensors import Tachometer
    from roboadapt.runtime.studies import lag_floor_deg
    h, slope = 1e-5, 2.0
    tach = Tachometer(1, 0.0, 4, 50.0)
    t = np.arange(0, 0.3, h)
    out = []
    for tk in t:
        tach.update(np.array([slope * tk]), h)
        out.append(tach.read()[0])
    delay = (slope * t[-1] - out[-1]) / slope
    assert delay == pytest.approx(4 / (2 * np.pi * 50), rel=0.01)
    assert np.degrees(4 * np.arctan(1 / 50)) == pytest.approx(4.6, abs=0.1)     # "about 5 degrees at 1 Hz"
    qdd = np.radians([80, 70]) * 10 * np.sqrt(3) / 3 / 0.5 ** 2                  # quintic over 0.5 s
    assert np.allclose(lag_floor_deg(), np.degrees(delay * qdd / np.array([20, 15])), rtol=0.01)
    assert min(lag_floor_deg()) > 1.0


def test_signed_peaks_and_rules():
    """A §5 peak of the opposite sign does not match (verdict keeps signs), and every claim's rule
    is a WORDING key."""
    from roboadapt.runtime.verdicts import WORDING, verdict
    assert verdict(+2.0, -2.0) == "differs" and verdict(-2.05, -2.0) == "matches"
    assert verdict(-2.6, -2.0) == "qualitatively matches"
    assert all(c.rule in WORDING for s in STUDIES for c in s.claims if c.rule)


def test_repeated_runs_are_back_to_back(runs):
    """Each §5 repetition starts from the previous run's final estimates (the log's first row is
    after the first sample's update, hence the tolerance: far below the 0.001–0.1 a run moves â)."""
    for key in ("s5_3_repeats", "s5_5_repeats", "s5_5_repeats_ideal_tachometer"):
        rep = runs[key]
        assert len(rep) >= 5
        for prev, nxt in zip(rep, rep[1:]):
            assert np.abs(nxt.log["a_hat"][0] - prev.a_final()).max() < 1e-4
