"""Mechanism scenario files (runtime/mechanism_scenario.py), ``roboadapt simulate`` on them, and the
chapter 8 studies of ``roboadapt reproduce`` (runtime/studies_ch8.py) at reduced duration.

Validation: every bad value gives ``path: reason`` on stderr, exit 2 and no output file.  The CLI
runs: exit 0, the printed summary, and outputs that agree with each other (the JSON metrics are
recomputed from the npz log).  Studies: each claim's verdict at reduced duration; a claim that does
not hold is listed in KNOWN_DIFFERENCES with its reason and asserted to fail.
"""
from __future__ import annotations

import inspect
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("mujoco")

from roboadapt.runtime import mechanism_scenario as ms  # noqa: E402
from roboadapt.runtime.cli import main  # noqa: E402
from roboadapt.runtime.mechanism_sim import run_mechanism  # noqa: E402

try:  # rootdir on sys.path (python -m pytest)
    from tests import helpers
except ImportError:  # pragma: no cover
    import helpers

ROOT = Path(__file__).resolve().parents[1]
SCN = ROOT / "robots" / "scenarios" / "mechanisms"
MECH = ROOT / "robots" / "mechanisms"
BUNDLED = [p for p in sorted(SCN.glob("*.yaml")) if "crank" in yaml.safe_load(p.read_text())["mechanism"]]
# (the contour scenarios, *_force.yaml, have their own format and tests: tests/test_contour_scenarios.py)


def _doc(name="fourbar_crank_adaptive"):
    d = yaml.safe_load((SCN / f"{name}.yaml").read_text())
    d["mechanism"] = str((SCN / d["mechanism"]).resolve())
    return d


_write = helpers.write_doc


def _cli_rejects(tmp_path, capsys, doc):
    """Run simulate on ``doc``: returns the error lines; asserts exit 2 and nothing written."""
    p = _write(tmp_path, doc)
    out = tmp_path / "m.json"
    code = main(["--quiet", "simulate", str(p), "--json", str(out), "--plot", str(tmp_path / "p.png")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert not out.exists() and not (tmp_path / "p.png").exists()
    return [line[len("error: "):] for line in err.splitlines() if line.startswith("error: ")]


def _set(doc, dotted, value):
    d = doc
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d.setdefault(k, {})
    if value is _DEL:
        d.pop(keys[-1], None)
    else:
        d[keys[-1]] = value
    return doc


_DEL = object()

BAD = [
    ("foo", 1, "foo: unknown key"),
    ("law", "slotine-li", "law: Input should be 'adaptive' or 'computed-torque'"),
    ("gains.Kd", -1.0, "gains.Kd: not positive definite"),
    ("gains.Lambda", [1.0, 2.0], "gains.Lambda: expected 1 diagonal entries, got 2"),
    ("gains.Gamma", _DEL, "gains.Gamma: required by law adaptive"),
    ("gains.K1", 20.0, "gains.K1: not used by law adaptive (it takes Lambda, Kd, Gamma)"),
    ("gains.extra", 1.0, "gains.extra: unknown key"),
    ("adaptation.lower", [0.0, 0.0], "adaptation.lower: expected 1 values (one per adapted base parameter I_crank), got 2"),
    ("adaptation.initial", [2.0], "adaptation.initial: outside [adaptation.lower, adaptation.upper]"),
    ("model", "nominal", "model: used by law computed-torque only (the adaptive law learns its model)"),
    ("trajectory.waypoints", [0, 1], "trajectory.waypoints: not used by a trajectory of type sinusoid"),
    ("trajectory.amplitude", [1.0, 2.0], "trajectory.amplitude: expected a scalar or 1 values (one per coordinate), got 2"),
    ("trajectory.omega", "pi/0", "trajectory.omega: invalid number"),
    ("trajectory.type", "spline", "trajectory.type: Input should be 'sinusoid' or 'point-to-point'"),
    ("plant.inertia", -0.1, "plant.inertia: must be positive"),
    ("plant.viscous", -0.01, "plant.viscous: must be non-negative"),
    ("plant.first_moment", [0.1], "plant.first_moment: expected 2 values (m·x_c, m·y_c), got 1"),
    ("plant.coulomb", 0.1, "plant.coulomb: the crank 'crank' of fourbar_crank has no Coulomb friction term"),
    ("torque_limits", [9.0], "torque_limits: expected 2 values (one per joint of arm), got 1"),
    ("torque_limits", [9.0, 0.0], "torque_limits: every limit must be positive"),
    ("rate", 0.0, "rate: must be positive and at most 20000 Hz"),
    ("rate", float("nan"), "rate: not a finite number (nan)"),
    ("duration", 0.0, "duration: must be positive"),
    ("duration", 1e4, "duration: 5000000 samples exceed 200000 (use --allow-long)"),
    ("tail", 10.0, "tail: longer than the run (6 s)"),
    ("initial_offset", [0.1, 0.2], "initial_offset: expected a scalar or 1 values (one per coordinate), got 2"),
    ("engine", "fortran", "engine: Input should be 'python' or 'c'"),
    ("trajectory.omega", 1e308, "trajectory: θ_d, θ̇_d or θ̈_d is not finite over the run"),
    ("trajectory.omega", 1e4, "trajectory: θ_d too fast for a crank"),
]


@pytest.mark.parametrize("key, value, expected", BAD, ids=[f"{k}={v!r}"[:40] for k, v, _ in BAD])
def test_bad_values_are_named(tmp_path, capsys, key, value, expected):
    lines = _cli_rejects(tmp_path, capsys, _set(_doc(), key, value))
    assert any(line.startswith(expected) for line in lines), lines


def test_computed_torque_checks(tmp_path, capsys):
    d = _doc("fourbar_crank_computed_torque")
    lines = _cli_rejects(tmp_path, capsys, _set(_set(dict(d), "gains.K2", _DEL), "adaptation", {"initial": "nominal"}))
    assert "gains.K2: required by law computed-torque" in lines and "adaptation: used by law adaptive only" in lines
    d = _doc("fourbar_crank_computed_torque")
    d["trajectory"]["waypoints"] = [0]
    d["trajectory"]["move_time"] = 0
    lines = _cli_rejects(tmp_path, capsys, d)
    assert "trajectory.waypoints: expected at least two waypoints" in lines
    assert "trajectory.move_time: must be positive" in lines


def test_review_cases(tmp_path, capsys):
    """An adaptive law with nothing to adapt; Γ = 0 with the generated controller (which needs Γ > 0);
    a point-to-point move shorter than a sample; a huge repeat count is cheap (legs indexed, not built);
    an explicit --engine python overrides the file's engine: c."""
    text = (MECH / "fourbar_crank.yaml").read_text().replace("../fourbar_arm.yaml", str(ROOT / "robots" / "fourbar_arm.yaml"))
    known = tmp_path / "known_crank.yaml"
    known.write_text(text.replace("inertia: I_c", "inertia: 0.05"))
    d = _doc()
    d["mechanism"] = str(known)
    assert any(line.startswith("law: adaptive: fourbar_crank has no unknown parameter") for line in _cli_rejects(tmp_path, capsys, d))
    d = _set(_set(_doc(), "gains.Gamma", 0.0), "engine", "c")
    assert any(line.startswith("gains.Gamma: engine c needs a positive definite Γ") for line in _cli_rejects(tmp_path, capsys, d))
    d = _doc("fourbar_crank_computed_torque")
    d["trajectory"]["move_time"] = 1e-300
    assert any(line.startswith("trajectory.move_time: shorter than one controller sample") for line in _cli_rejects(tmp_path, capsys, d))
    f = ms.point_to_point([[0.0], [1.0]], 0.5, 0.1, repeat=10 ** 15)
    assert f.total_time == pytest.approx(2 * 10 ** 15 * 0.6) and f(0.25)[0][0] == pytest.approx(f(1.45)[0][0])
    d = _set(_set(_doc(), "engine", "c"), "duration", 0.02)
    path = tmp_path / "e1.yaml"
    path.write_text(yaml.safe_dump(d))
    assert main(["simulate", str(path), "--engine", "python", "--quiet"]) == 0
    assert "(python)" in capsys.readouterr().out


def test_mechanism_problems(tmp_path, capsys):
    d = _doc()
    d["mechanism"] = str(tmp_path / "nope.yaml")
    assert _cli_rejects(tmp_path, capsys, d)[0].startswith("mechanism: no such file")
    d["mechanism"] = str(ROOT / "robots" / "fourbar_arm.yaml")
    assert "is not a mechanism document" in _cli_rejects(tmp_path, capsys, d)[0]
    d["mechanism"] = str(MECH / "two_link_line.yaml")
    # a crank scenario on a contour mechanism: read as a contour scenario, whose format differs
    assert "contour: Field required" in _cli_rejects(tmp_path, capsys, d)
    # a problem inside the mechanism document: its own path, with the document named in front
    text = (MECH / "fourbar_crank.yaml").read_text().replace("../fourbar_arm.yaml", str(ROOT / "robots" / "fourbar_arm.yaml"))
    bad = tmp_path / "bad_mech.yaml"
    bad.write_text(text.replace("radius: r_c", "radius: -0.1"))
    d["mechanism"] = str(bad)
    lines = _cli_rejects(tmp_path, capsys, d)
    assert lines and all(line.startswith(f"mechanism ({bad}): ") for line in lines), lines
    assert any("radius" in line for line in lines)


def test_torque_limits_needed_when_the_robots_have_none(tmp_path, capsys):
    d = _doc("two_arms_crank_adaptive")
    del d["torque_limits"]
    lines = _cli_rejects(tmp_path, capsys, d)
    assert lines[0].startswith("torque_limits: not given, and the robots do not give them all: robots[0] (left) "
                               "coordinates[0].torque_limit"), lines


def test_theta_d_must_stay_in_a_partial_coordinate_range(tmp_path, capsys):
    text = (MECH / "fourbar_crank.yaml").read_text().replace("../fourbar_arm.yaml", str(ROOT / "robots" / "fourbar_arm.yaml"))
    narrow = tmp_path / "narrow.yaml"
    narrow.write_text(text.replace("range: [-pi, pi]", "range: [-1.2, 1.2]"))
    d = _doc()
    d["mechanism"] = str(narrow)
    d["trajectory"]["amplitude"] = 1.5
    lines = _cli_rejects(tmp_path, capsys, d)
    assert lines[0].startswith("trajectory: θ_d (theta) leaves the coordinate range [-1.2, 1.2] of fourbar_crank"), lines
    d["trajectory"]["amplitude"] = 1.0
    d["initial_offset"] = 0.5            # θ_d(0) = 0, θ(0) = 0.5 is inside; 1.3 is not
    ms.load(_write(tmp_path, d))
    d["initial_offset"] = 1.3
    assert _cli_rejects(tmp_path, capsys, d)[0].startswith("initial_offset: θ(0) = 1.3 is outside")


@pytest.mark.skipif("engine" in inspect.signature(run_mechanism).parameters,
                    reason="this installation has the generated-C engine")
def test_engine_c_refused_without_the_generated_engine(tmp_path, capsys):
    lines = _cli_rejects(tmp_path, capsys, _set(_doc(), "engine", "c"))
    assert lines[0].startswith("engine: 'c' needs the generated θ-space controller"), lines


def test_cli_refuses_free_motion_options(tmp_path, capsys):
    p = _write(tmp_path, _doc())
    assert main(["--quiet", "simulate", str(p), "--engine", "continuous"]) == 2
    assert "--engine continuous: not available for a mechanism scenario" in capsys.readouterr().err
    assert main(["--quiet", "simulate", str(p), "--generated", str(tmp_path)]) == 2
    assert "--generated: not used by a mechanism scenario" in capsys.readouterr().err


# ----------------------------------------------------------------------------- trajectories


def _fd_check(f, t_grid, h=1e-6):
    for t in t_grid:
        th, thd, thdd = f(t)
        thp, thdp, _ = f(t + h)
        thm, thdm, _ = f(t - h)
        assert np.allclose((thp - thm) / (2 * h), thd, atol=1e-6)
        assert np.allclose((thdp - thdm) / (2 * h), thdd, atol=1e-5)


def test_trajectories_are_consistent():
    """θ̇_d and θ̈_d are the derivatives of θ_d (central differences); the quintic moves start and end
    at rest on the waypoints, take move_time, and the closed sequence returns to the first waypoint."""
    f = ms.point_to_point([[0.0], [math.pi / 2]], 1.0, 0.5, repeat=1, closed=True)
    _fd_check(f, np.linspace(0.01, 3.2, 97))
    for t, target in ((0.0, 0.0), (1.0, math.pi / 2), (1.4, math.pi / 2), (2.5, 0.0), (9.0, 0.0)):
        th, thd, thdd = f(t)
        assert th[0] == pytest.approx(target, abs=1e-12) and abs(thd[0]) < 1e-12 and abs(thdd[0]) < 1e-9
    assert f(0.5)[0][0] == pytest.approx(math.pi / 4, abs=1e-12)      # the quintic is symmetric
    assert f.total_time == pytest.approx(3.0)
    g = ms.sinusoids([0.5], [1.0], [2.0])
    _fd_check(g, np.linspace(0, 3, 31))
    assert g(0.3)[0][0] == pytest.approx(0.5 + math.sin(0.6))


def test_scenario_values_reach_the_run():
    """The plant's I_c, the torque limits and the initial offset are what the run uses."""
    scn = ms.load(SCN / "fourbar_crank_adaptive.yaml", overrides={"duration": 0.2})
    r = ms.run(scn)
    m = r.metrics
    assert m["I_c_true"] == 0.08 and scn.env_true == {"I_crank": 0.08, "fv_crank": 0.01}
    assert np.allclose(m["tau_peak_over_limit"], np.array(m["tau_peak"]) / np.array([9.0, 1.2]))
    assert (r.theta - r.theta_d)[0, 0] == pytest.approx(0.1, abs=1e-9)
    assert r.a_hat[0, 0] == pytest.approx(0.05)          # adaptation.initial: nominal


# ----------------------------------------------------------------------------- CLI simulate


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: p.stem)
def test_simulate_bundled_mechanism_scenarios(tmp_path, capsys, path):
    d = yaml.safe_load(path.read_text())
    d["mechanism"] = str((path.parent / d["mechanism"]).resolve())
    d["duration"] = 0.6
    d["tail"] = 0.2
    p = _write(tmp_path, d, path.name)
    js, lg, pl = tmp_path / "m.json", tmp_path / "l.npz", tmp_path / "p.png"
    code = main(["--quiet", "simulate", str(p), "--json", str(js), "--log", str(lg), "--plot", str(pl)])
    out = capsys.readouterr().out
    assert code == 0, out
    m = json.loads(js.read_text())
    log = np.load(lg)
    assert pl.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"{d['name']}: {d['law']} in θ on" in out and "θ error:" in out and "peak |τ| / c:" in out
    assert "peak handle force:" in out and "grip violation max" in out
    assert ("I_c: estimate" in out) == (d["law"] == "adaptive")
    # the metrics are the log's
    err = np.abs(log["theta_err"][:, 0])
    assert m["theta_err_peak"] == pytest.approx(err.max()) and m["theta_err_final"] == pytest.approx(err[-1])
    assert np.allclose(m["tau_peak"], np.abs(log["tau"]).max(axis=0))
    assert np.allclose(m["handle_force_max_per_grip"], np.linalg.norm(log["handle_force"], axis=2).max(axis=0))
    assert len(log["t"]) == round(0.6 * d["rate"]) + 1
    assert m["violation_max"] < 1e-7 and m["min_norm_residual_max"] < 1e-12
    # the crank torque of the handle forces: their sum drives the crank (I_c θ̈ + f_v θ̇ + gravity of the crank)
    assert log["crank_torque"].shape == (len(log["t"]), len(m["grips"]))


def test_simulate_bundled_name(capsys):
    """``bundled:scenarios/mechanisms/NAME`` from any directory; computed torque with the exact model tracks."""
    code = main(["--quiet", "simulate", "bundled:scenarios/mechanisms/fourbar_crank_computed_torque"])
    out = capsys.readouterr().out
    assert code == 0
    assert "computed-torque in θ on fourbar_crank, 3 s at 500 Hz (python)" in out


def test_crank_torques_balance_the_crank():
    """Σ of the grips' torques on the crank (from MuJoCo's constraint forces, crank_torques) equals the
    crank's own dynamics I_c θ̈ + f_v θ̇ of the plant (I_c 0.08, f_v 0.01, no first moment), with θ̇ and θ̈
    of the plant's crank angle by central differences: an independent check of the geometry (lever
    arm, sign) of crank_torques."""
    scn = ms.load(SCN / "fourbar_crank_adaptive.yaml", overrides={"duration": 0.4})
    r = ms.run(scn)
    T = ms.crank_torques(scn, r).sum(axis=1)
    th = r.theta_plant[:, 0]
    dt = r.t[1] - r.t[0]
    thd = np.gradient(th, dt)
    thdd = np.gradient(thd, dt)
    k = slice(20, -20)
    lhs = 0.08 * thdd[k] + 0.01 * thd[k]
    assert np.abs(lhs - T[k]).max() < 0.02 * np.abs(T[k]).max(), (np.abs(lhs - T[k]).max(), np.abs(T).max())


# ----------------------------------------------------------------------------- studies


KNOWN_DIFFERENCES: set[str] = set()     # every §8.4 claim holds at the reduced durations below (see the report
#                                          for the full runs: the two-arm Î_c ripple exceeds 1 % there)


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    from roboadapt.runtime import studies_ch8 as s
    out = tmp_path_factory.mktemp("ch8")
    R = {}
    figs = []
    for fn, dur in ((s.compute_841, 3.0), (s.compute_842, 3.2)):
        res = fn(out, True, None, duration=dur)
        figs += res.pop("_figures")
        json.dumps(res.pop("_metrics"))       # JSON-able (metrics.json)
        R.update(res)
    return s, R, out, figs


def test_study_claims_at_reduced_duration(studies):
    s, R, _, _ = studies
    claims = s.CLAIMS_841 + s.CLAIMS_842
    failed = {c.text for c in claims if not c.check(R)}
    assert failed == {c.text for c in claims} & KNOWN_DIFFERENCES, failed
    for c in claims:
        assert c.measure(R)


def test_two_arm_estimate_claim_fails_on_a_ripple():
    """The claim Î_c within 1 % over the last third fails on the full-length two-arm runs (reported so);
    its check fails on numbers like theirs and its reason names the ripple."""
    from roboadapt.runtime import studies_ch8 as s
    claim = next(c for c in s.CLAIMS_842 if c.text.startswith("with two arms, Î_c"))
    x = {"I_c_rel_err_last_third": 0.0138, "I_c_hat_final": 0.3979, "I_c_true": 0.4,
         "ripple_by_rate": {500.0: 0.0138, 1000.0: 0.0069, 2000.0: 0.0034}, "ripple_rigid_plant": 0.0138,
         "I_c_hat_rigid_vs_mujoco": 3e-6}
    R = {"c842": {"equal": x, "weak": dict(x, I_c_rel_err_last_third=0.0154, I_c_hat_final=0.4006)}}
    assert not claim.check(R)
    assert "ripples about I_c" in claim.why_not(R) and "0.690 % at 1000 Hz" in claim.why_not(R)


def test_two_arm_ripple_is_first_order_in_the_sample_period(studies):
    """The Î_c ripple of the two-arm run is the sampled loop's discretization error: it halves each time the
    rate doubles (500 → 1000 → 2000 Hz, ratio 2 within 15 %), i.e. it tends to zero with the period."""
    _, R, _, _ = studies
    e = R["c842"]["equal"]
    rb = e["ripple_by_rate"]
    assert rb[500.0] / rb[1000.0] == pytest.approx(2.0, rel=0.15)
    assert rb[1000.0] / rb[2000.0] == pytest.approx(2.0, rel=0.15)
    # and it is not MuJoCo's grip: the rigid reduced model (eq. 8-3/8-4, a second plant) gives the same Î_c
    assert e["I_c_hat_rigid_vs_mujoco"] < 1e-4 * e["I_c_true"]
    assert e["ripple_rigid_plant"] == pytest.approx(rb[500.0], rel=0.02)


def test_reduced_theta_plant_against_mujoco():
    """The rigid reduced plant of the ripple experiment against the MuJoCo plant (a second method): the
    four-bar crank swinging freely under a constant τ from the same state for 0.2 s; θ agrees to the
    grip's compliance, and q stays on the closure (eq. 8-1) with q̇ = Zθ̇ (eq. 8-2)."""
    from roboadapt.runtime import studies_ch8 as s
    from roboadapt.runtime.mechanism_sim import integrated
    from roboadapt.runtime.mujoco_mechanism import MujocoMechanism
    im = integrated(str(Path(s.__file__).resolve().parent.parent / "robots/mechanisms/fourbar_crank.yaml"))
    tau = np.full(sum(t.model.n for t in im.terms), 0.3)
    p = s.ReducedThetaPlant(im, theta0=[0.2], thetad0=[0.5], env={})
    m = MujocoMechanism(im, theta0=np.array([0.2]), thetad0=np.array([0.5]), env={})
    th_r, th_m = [], []
    for _ in range(100):
        p.advance(tau, 0.002, 4)
        m.advance(tau, 0.002, 4)
        th_r.append(p.theta[0])
        th_m.append(float(np.atleast_1d(m.theta)[0]))
    assert abs(th_r[-1] - 0.2) > 0.05                          # it moved
    assert np.abs(np.array(th_r) - th_m).max() < 1e-8             # measured 4e-10 rad
    phi = np.array(im.function("closure")(p.q, p.theta)).ravel()
    assert np.abs(phi).max() < 1e-10
    assert np.allclose(p.qd, p.tm.Z(p.q, p.theta) @ p.thd)


def test_study_numbers_are_within_the_stated_bounds(studies):
    """The numbers the claims rest on are within the bounds docs/mechanism-scenarios.md states
    (closed-form agreement, KKT residual, the overload of the unweighted resolution)."""
    _, R, _, _ = studies
    a = R["c841"]
    assert a["closed_form_rel_diff_max"] < 1e-10 and a["kkt_max"] < 1e-12
    # the unweighted resolution overloads the weak joint 2 somewhere; eq. 8-12 never does
    assert a["alternatives"]["unweighted (Q = I)"]["fraction_over_limit"] > 0
    assert a["eq812_peak_utilization"] < 1
    e, w = R["c842"]["equal"], R["c842"]["weak"]
    assert e["share_right_predicted_mean"] / w["share_right_predicted_mean"] > 10
    assert abs(e["share_right_measured_mean"] + e["share_left_measured_mean"] - 1) < 1e-9


def test_share_prediction_at_one_state():
    """At one state of two arms on the crank, cutting the right arm's limits tenfold multiplies the
    odds of its share of F, s/(1 − s), by exactly 1/100 (eq. 8-12: the weights enter squared)."""
    from roboadapt.runtime.mechanism_control import ThetaModel, resolve_torque
    scn = ms.load(SCN / "two_arms_crank_adaptive.yaml", overrides={"duration": 0.1})
    tm = ThetaModel(scn.im)
    rng = np.random.default_rng(5)
    for th in rng.uniform(-np.pi, np.pi, 4):
        q = scn.im.solve_q([th])
        Z = tm.Z(q, [th])[:, 0]
        F = rng.normal()
        odds = []
        for c in ([50.0] * 4, [50.0, 50.0, 5.0, 5.0]):
            t = resolve_torque(Z[:, None], [F], np.array(c))
            sr = float(Z[2:] @ t[2:]) / F
            odds.append(sr / (1 - sr))
        assert odds[1] / odds[0] == pytest.approx(0.01, rel=1e-9)


def test_study_figures_written(studies):
    _, _, out, figs = studies
    assert [fn for _, fn in figs] == ["fourbar_crank_adaptive.png", "two_arms_crank_adaptive.png",
                                      "two_arms_crank_weak_right.png"]
    for _, fn in figs:
        assert (out / fn).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_studies_are_registered():
    from roboadapt.runtime.reproduce import STUDIES
    keys = [s.key for s in STUDIES]
    assert "8.4.1" in keys and "8.4.2" in keys
