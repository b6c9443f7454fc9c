"""``roboadapt excite`` (§4.4): designed trajectories checked independently of the optimiser.

The designed file is read back with a plain YAML loader; q_d(t) is re-evaluated from its
coefficients with this file's own formula, q̇_d and q̈_d by central finite differences, the torque
by the hand-typed eq. 3-19 at the thesis's nominal a, and κ by the hand-typed eq. 3-21 regressor
with Gauss–Legendre quadrature, on a grid unrelated to the optimiser's.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from roboadapt.runtime import excite
from roboadapt.runtime.trajectories import Fourier
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

from test_excitation import FOURBAR, ROOT, THESIS, Y_hand, cond, gauss_P, sinusoid_hand

A_NOM = (0.15, 0.04, 0.03, 0.025)        # eq. 3-20 values of §3.4.2
V_MAX, ACC_MAX, TAU_MAX = (6.0, 5.0), (18.0, 25.0), 9.0   # the sinusoid's own peaks; the arm's 9 N m


def q_of(doc, t):
    tr = doc["trajectory"]
    w = 2 * math.pi / tr["period"]
    k = np.arange(1, len(tr["sin"][0]) + 1)
    return np.array(tr["offset"]) + np.array(tr["sin"]) @ np.sin(k * w * t) + np.array(tr["cos"]) @ np.cos(k * w * t)


def derivatives(doc, t, h=1e-4):
    q0, qp, qm = q_of(doc, t), q_of(doc, t + h), q_of(doc, t - h)
    return q0, (qp - qm) / (2 * h), (qp - 2 * q0 + qm) / h ** 2


def torque_hand(q, qd, qdd, a=A_NOM):
    """Eq. 3-19 at the parameters a."""
    a1, a2, a3, a4 = a
    c21, s21 = math.cos(q[1] - q[0]), math.sin(q[1] - q[0])
    h12 = a3 * c21 + a4 * s21
    cc = a3 * s21 - a4 * c21
    return np.array([a1 * qdd[0] + h12 * qdd[1] - cc * qd[1] ** 2, h12 * qdd[0] + a2 * qdd[1] + cc * qd[0] ** 2])


@pytest.fixture(scope="module")
def fourbar_design(tmp_path_factory):
    out = tmp_path_factory.mktemp("excite") / "fourbar.yaml"
    argv = [str(FOURBAR), "--out", str(out), "--max-velocity", "6,5", "--max-acceleration", "18,25",
            "--period", "6", "--harmonics", "4", "--starts", "3", "--json",
            "--compare", str(THESIS / "s3_4_4_adaptive.yaml"), "--compare", str(THESIS / "s3_4_6_poly_adaptive.yaml")]
    return out, argv


def test_fourbar_design_within_limits_and_better_than_the_sinusoid(fourbar_design, capsys):
    out, argv = fourbar_design
    rc = excite.excite_main(argv)
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0
    doc = yaml.safe_load(out.read_text())
    T = doc["trajectory"]["period"]
    ts = np.linspace(0.0, T, 6007)            # not a multiple of the optimiser's grid
    peak = np.zeros((4, 2))
    for t in ts:
        q, qd, qdd = derivatives(doc, t)
        tau = torque_hand(q, qd, qdd)
        peak = np.maximum(peak, np.abs([q, qd, qdd, tau]))
    assert np.all(peak[0] <= math.pi)                                   # the description's limits
    assert np.all(peak[1] <= np.array(V_MAX) * (1 + 1e-6))
    assert np.all(peak[2] <= np.array(ACC_MAX) * (1 + 1e-5))
    assert np.all(peak[3] <= TAU_MAX)
    # condition number, independently, against the §3.4.4 sinusoid over its 3 s
    P = gauss_P(Y_hand, lambda t: derivatives(doc, t, 1e-3), T, panels=60)
    P_sin = gauss_P(Y_hand, sinusoid_hand, 3.0, panels=60)
    assert cond(P) < cond(P_sin)
    assert rep["condition_number"] == pytest.approx(cond(P), rel=1e-3)
    assert rep["verification"]["within_limits"]
    # the written file is a trajectory block that ``excitation`` reads back (one period)
    from roboadapt.runtime.excitation import excitation_main
    assert excitation_main([str(FOURBAR), str(out), "--json"]) == 0
    back = json.loads(capsys.readouterr().out)
    assert back["duration"] == T and back["Y"]["condition_number"] == pytest.approx(cond(P), rel=1e-3)
    k_sin, k_poly = (c["condition_number"] for c in rep["comparisons"])
    assert k_sin == pytest.approx(cond(P_sin), rel=1e-6) and rep["condition_number"] < k_sin < k_poly


def test_design_is_reproducible_and_usable_in_a_scenario(tmp_path):
    from roboadapt.runtime import scenario
    from roboadapt.runtime.simulate import trajectory_of
    model = build_model(load(FOURBAR))
    kw = dict(v_max=V_MAX, a_max=ACC_MAX, starts=2, seed=7)
    r1, r2 = excite.design(model, 4.0, 3, **kw), excite.design(model, 4.0, 3, **kw)
    assert np.array_equal(r1["trajectory"].S, r2["trajectory"].S) and np.array_equal(r1["trajectory"].C,
                                                                                    r2["trajectory"].C)
    text = excite.trajectory_yaml(r1, "fourbar_arm", {"condition_number": 1.0, "condition_number_scaled": 1.0})
    block = yaml.safe_load(text)["trajectory"]
    scn_file = tmp_path / "s.yaml"
    scn_file.write_text(yaml.safe_dump({"robot": str(FOURBAR), "law": "slotine-li", "adaptation": "gradient",
                                        "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03},
                                        "trajectory": block, "duration": 4.0}))
    traj = trajectory_of(scenario.load(scn_file))
    for t in (0.0, 0.77, 3.1):
        assert np.allclose(traj(t)[0], r1["trajectory"](t)[0], rtol=0, atol=1e-15)


def test_rest_at_start_and_end():
    model = build_model(load(FOURBAR))
    res = excite.design(model, 4.0, 3, v_max=V_MAX, a_max=ACC_MAX, starts=1, rest=True)
    doc = {"trajectory": {"period": 4.0, "offset": res["trajectory"].c.tolist(),
                          "sin": res["trajectory"].S.tolist(), "cos": res["trajectory"].C.tolist()}}
    for t in (0.0, 4.0):
        _, qd, qdd = derivatives(doc, t, 1e-4)
        assert np.abs(qd).max() < 1e-6 and np.abs(qdd).max() < 1e-4


def test_objectives_differ_as_documented():
    """'cond' reaches a smaller κ; 'min-eig' a larger λ_min (per second), within the same limits."""
    model = build_model(load(FOURBAR))
    out = {}
    for obj in ("cond", "min-eig"):
        r = excite.design(model, 6.0, 4, v_max=V_MAX, a_max=ACC_MAX, starts=2, objective=obj)
        ts = np.linspace(0, 6.0, 3001)
        Ys = np.array([Y_hand(*r["trajectory"](t)) for t in ts])
        P = np.einsum("jia,jib->ab", Ys[:-1], Ys[:-1]) * (ts[1] - ts[0])   # periodic rectangle rule
        out[obj] = (cond(P), np.linalg.eigvalsh(P)[0] / 6.0)
    assert out["cond"][0] < out["min-eig"][0]
    assert out["min-eig"][1] > out["cond"][1]


@pytest.mark.parametrize("argv, where", [
    (["--period", "0"], "--period"), (["--harmonics", "0"], "--harmonics"),
    (["--max-velocity", "1,2,3"], "--max-velocity"), (["--max-velocity", "fast"], "--max-velocity"),
    (["--position-margin", "4"], "--position-margin"),
])
def test_bad_arguments_exit_2(tmp_path, capsys, argv, where):
    out = tmp_path / "t.yaml"
    rc = excite.excite_main([str(FOURBAR), "--out", str(out), *argv])
    err = capsys.readouterr().err
    assert rc == 2 and where in err and not out.exists()


def test_infeasible_limits_exit_1(tmp_path, capsys):
    """Torque limits below the gravity load anywhere in the position box: exit 1, no file written."""
    out = tmp_path / "t.yaml"
    desc = tmp_path / "weak.yaml"
    text = (ROOT / "robots" / "two_link_gravity.yaml").read_text()
    text = text.replace("{name: q1, type: revolute, limits: [-pi, pi]}",
                        "{name: q1, type: revolute, limits: [-0.2, 0.2], torque_limit: 1}")
    text = text.replace("{name: q2, type: revolute, limits: [-pi, pi]}",
                        "{name: q2, type: revolute, limits: [-0.2, 0.2], torque_limit: 1}")
    desc.write_text(text)
    rc = excite.excite_main([str(desc), "--out", str(out), "--starts", "1", "--max-iter", "50",
                             "--period", "4", "--harmonics", "2"])
    assert rc == 1 and not out.exists()
    assert "limit" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("robot, extra", [
    ("spatial_elbow.yaml", ["--max-velocity", "3", "--max-acceleration", "10", "--starts", "2"]),
    ("panda.yaml", ["--max-velocity", "2.175,2.175,2.175,2.175,2.61,2.61,2.61",
                    "--max-acceleration", "15,7.5,10,12.5,15,20,20", "--starts", "1", "--harmonics", "3",
                    "--period", "8"]),
])
def test_larger_robots(tmp_path, capsys, robot, extra):
    out = tmp_path / "t.yaml"
    t0 = time.perf_counter()
    rc = excite.excite_main([str(ROOT / "robots" / robot), "--out", str(out), "--json", *extra])
    rep = json.loads(capsys.readouterr().out)
    assert rc == 0 and rep["verification"]["within_limits"]
    assert math.isfinite(rep["condition_number"])
    print(f"{robot}: {time.perf_counter() - t0:.0f} s, κ = {rep['condition_number']:.4g}")


# ---------------------------------------------------------------- issue item 4: convergence at the same Γ
DESIGNED = ROOT / "robots" / "scenarios" / "fourbar_excited_adaptive.yaml"


def test_committed_design_is_what_the_command_produces(tmp_path, capsys):
    out = tmp_path / "t.yaml"
    rc = excite.excite_main([str(FOURBAR), "--out", str(out), "--max-velocity", "6,5", "--max-acceleration",
                             "18,25", "--period", "6", "--harmonics", "4"])
    capsys.readouterr()
    assert rc == 0
    new, old = yaml.safe_load(out.read_text())["trajectory"], yaml.safe_load(DESIGNED.read_text())["trajectory"]
    for k in ("offset", "sin", "cos"):
        assert np.allclose(new[k], old[k], rtol=1e-6, atol=1e-6), k


def settling_time(t, e, threshold):
    """First time after which e stays below threshold (inf if it never settles)."""
    above = np.nonzero(e >= threshold)[0]
    if not above.size:
        return 0.0
    return math.inf if above[-1] == len(e) - 1 else float(t[above[-1] + 1])


def test_designed_trajectory_converges_faster_than_the_sinusoid(tmp_path):
    """Same controller, gains (Γ = 0.03) and â(0) = 0 as §3.4.4, 8 s each: the relative parameter
    error ‖â − a‖/‖a‖ settles below 1 % sooner on the designed trajectory."""
    from roboadapt.runtime import scenario
    from roboadapt.runtime.simulate import run
    sin = yaml.safe_load((THESIS / "s3_4_4_adaptive.yaml").read_text())
    sin.update(robot=str(FOURBAR), duration=8.0)
    f = tmp_path / "sin8.yaml"
    f.write_text(yaml.safe_dump(sin))
    des = scenario.load(DESIGNED)
    ref = scenario.load(f)
    assert des.doc.gains == ref.doc.gains and des.doc.rates == ref.doc.rates and des.doc.duration == 8.0
    t_settle = {}
    for name, scn in (("designed", des), ("sinusoid", ref)):
        r = run(scn)
        e = np.linalg.norm(r.log["a_hat"] - r.log["a_true"], axis=1) / np.linalg.norm(r.log["a_true"])
        t_settle[name] = settling_time(r.log["t"], e, 0.01)
        assert np.all(np.abs(r.log["tau"]) <= TAU_MAX)     # neither run saturates
    assert t_settle["designed"] < 0.8 * t_settle["sinusoid"], t_settle


def test_limits_hold_between_grid_points_without_velocity_limits():
    """With only the torque and position limits the design runs to high speed, where the torque
    peaks between the optimiser's grid points; the result must still be within 9 N m everywhere."""
    model = build_model(load(FOURBAR))
    res = excite.design(model, 6.0, 4, starts=1)
    doc = {"trajectory": {"period": 6.0, "offset": res["trajectory"].c.tolist(),
                          "sin": res["trajectory"].S.tolist(), "cos": res["trajectory"].C.tolist()}}
    peak_tau = max(np.abs(torque_hand(*derivatives(doc, t, 1e-4))).max() for t in np.linspace(0, 6.0, 12001))
    peak_q = max(np.abs(q_of(doc, t)).max() for t in np.linspace(0, 6.0, 12001))
    assert peak_tau <= TAU_MAX and peak_q <= math.pi
