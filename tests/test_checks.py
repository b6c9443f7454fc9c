"""roboadapt check on the bundled robots, and the checks' power to detect wrong models."""
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import casadi as ca
import pytest

from roboadapt.symbolic.checks import check_model
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = sorted((ROOT / "robots").glob("*.yaml"))
EXACT = ("H_symmetric", "Hdot_minus_2C_skew_symmetric", "C_qd_equals_b", "linear_parametrization_Y",
         "linear_parametrization_Ym", "linear_parametrization_Y1", "linear_parametrization_Yp",
         "linear_parametrization_Yb", "Y1_equals_dYp_dt_plus_Yb", "base_parameters")


@pytest.fixture(scope="module", params=ROBOTS, ids=lambda p: p.stem)
def model(request):
    return build_model(load(request.param))


LARGE_EXACT = {"H_symmetric": "exact (structural)", "Hdot_minus_2C_skew_symmetric": "exact (by construction)",
               "C_qd_equals_b": "exact (by construction)", "linear_parametrization_Y": "exact (structural)"}


def test_every_check_holds_and_is_exact(model):
    results = {r.name: r for r in check_model(model)}
    if not model.lagrangian:   # 6-7 DOF: structural / by-construction proofs, the rest sampled
        for name, method in LARGE_EXACT.items():
            assert results[name].holds and results[name].method == method, (name, results[name])
        assert all(r.holds for r in results.values()), [(r.name, r.detail) for r in results.values() if not r.holds]
        return
    for name in EXACT:
        assert results[name].holds, (name, results[name].detail)
        assert results[name].method == "exact", (name, results[name].method)
    assert results["H_positive_definite"].holds
    assert results["H_positive_definite"].method.startswith("exact")
    for r in results.values():
        assert r.holds, (r.name, r.detail)


def by_name(model):
    return {r.name: r for r in check_model(model)}


@pytest.fixture(scope="module")
def fourbar():
    return build_model(load(ROOT / "robots" / "fourbar_arm.yaml"))


def test_transposed_coriolis_is_caught(fourbar):
    # Ḣ − 2Cᵀ is skew whenever Ḣ − 2C is (both say Ḣ = C + Cᵀ), so Cᵀ passes the skew check;
    # it is caught by C q̇ = b (eq. 2-2/2-3)
    r = by_name(dataclasses.replace(fourbar, C=fourbar.C.T))
    assert r["Hdot_minus_2C_skew_symmetric"].holds
    assert not r["C_qd_equals_b"].holds and r["C_qd_equals_b"].method == "exact"


def test_perturbed_coriolis_is_caught(fourbar):
    C = ca.SX(fourbar.C)
    C[0, 1] = C[0, 1] + 1e-9 * fourbar.qd[0] * ca.sin(fourbar.q[1])
    assert not by_name(dataclasses.replace(fourbar, C=C))["Hdot_minus_2C_skew_symmetric"].holds


def test_asymmetric_inertia_is_caught(fourbar):
    H = ca.SX(fourbar.H)
    H[0, 1] = H[0, 1] + fourbar.pi[0] * ca.cos(fourbar.q[0]) ** 2
    assert not by_name(dataclasses.replace(fourbar, H=H))["H_symmetric"].holds


def test_wrong_base_map_is_caught(fourbar):
    from fractions import Fraction
    base = fourbar.base
    K = [list(row) for row in base.K]
    K[2][K[2].index(next(x for x in K[2] if x not in (0, 1)))] += Fraction(1, 10**9)
    bad = dataclasses.replace(fourbar, base=dataclasses.replace(base, K=K))
    assert not by_name(bad)["linear_parametrization_Y"].holds


def test_fourbar_reference_map_is_eq_3_20():
    """The thesis's a of eq. 3-20 is (a1, a2, l1·a3, −l1·a4) of the automatic base set."""
    m = build_model(load(ROOT / "robots" / "fourbar_arm.yaml"))
    r = by_name(m)["reference_parameters_map"]
    assert r.holds and r.method == "exact"
    assert r.data["map"] == [["1", "0", "0", "0"], ["0", "1", "0", "0"],
                             ["0", "0", "37/100", "0"], ["0", "0", "0", "-37/100"]]
    assert [round(v, 12) for v in r.data["reference_nominal"].values()] == [0.15, 0.04, 0.03, 0.025]


def test_cli_json_and_exit_codes(tmp_path):
    out = subprocess.run([sys.executable, "-m", "roboadapt.runtime.cli", "check", "--json",
                          str(ROOT / "robots" / "fourbar_arm.yaml")], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["all_hold"] and {c["name"] for c in doc["checks"]} >= set(EXACT)
    assert all(c["method"] == "exact" for c in doc["checks"] if c["name"] in EXACT)
    # a failing check gives exit code 1: a loop that does not close
    text = (ROOT / "robots" / "fourbar_arm.yaml").read_text().replace("point: [-r_a, 0, 0]", "point: [-0.05, 0, 0]")
    bad = tmp_path / "fourbar_open.yaml"
    bad.write_text(text)
    out = subprocess.run([sys.executable, "-m", "roboadapt.runtime.cli", "check", str(bad)],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 1
    assert "FAILS  loop_closure_coupler_pin" in out.stdout


@pytest.fixture(scope="module")
def ur5():
    return build_model(load(ROOT / "robots" / "ur5.yaml"))


@pytest.mark.parametrize("what", ["C", "H", "rnea"])
def test_large_robot_check_reads_the_evaluated_forms(ur5, what):
    """Above four coordinates the exact items are about the Lagrangian definition; a wrong
    Newton–Euler C, H or torque (the forms the generated code and the plant evaluate) must still
    fail the check, through the sampled comparison with the definition."""
    assert not ur5.lagrangian
    m = ur5
    X = ca.SX(getattr(m, what))
    if what == "C":
        X[0, 1] = X[0, 1] + 1e-6 * m.qd[0] * ca.sin(m.q[2])
    elif what == "H":
        X[0, 1] = X[0, 1] + 1e-6 * m.pi[0] * ca.cos(m.q[1])
    else:
        X[2] = X[2] + 1e-6 * m.pi[0] * m.qdr[1] * m.qd[2]
    r = by_name(dataclasses.replace(m, **{what: X}))
    assert not r["newton_euler_equals_lagrangian"].holds, r["newton_euler_equals_lagrangian"].detail
    assert all(v.holds for k, v in r.items() if k != "newton_euler_equals_lagrangian")
    assert all(v.holds for v in by_name(m).values())


GENERIC_ANGLES = {
    # a DH twist of 0.7 rad: cos and sin irrational
    "dh_twist": """\
name: dh2
gravity: [0, 0, -9.81]
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi]}
  - {name: q2, type: revolute, limits: [-pi, pi]}
bodies:
  - {name: b1, parent: base, dh: {convention: standard, a: 0.3, alpha: 0.7, d: 0.1, theta: q1}, mass: 1.2,
     com: [-0.1, 0, 0], inertia: {ixx: 0.02, iyy: 0.025, izz: 0.015}}
  - {name: b2, parent: b1, dh: {convention: standard, a: 0.25, alpha: 0, d: 0, theta: q2}, mass: 0.8,
     com: [-0.1, 0, 0], inertia: {ixx: 0.01, iyy: 0.012, izz: 0.008}}
""",
    # a tilted joint axis, (0, 1, 1)/√2, and a URDF-style origin rotation
    "tilted_axis": """\
name: tilt
gravity: [0, 0, -9.81]
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi]}
bodies:
  - {name: b1, parent: base, joint: {type: revolute, origin: {rpy: [0.3, 0, 0]}, axis: [0, 1, 1], position: q1},
     mass: 1.2, com: [0.1, 0.02, 0], inertia: {ixx: 0.02, iyy: 0.025, izz: 0.015}}
""",
}


@pytest.mark.parametrize("kind", sorted(GENERIC_ANGLES))
def test_constant_angles_with_irrational_cosine_are_proved(kind, tmp_path):
    """A constant angle whose cosine and sine are irrational (DH twist 0.7, a tilted axis) enters
    the proof as a free point of the unit circle, so the identities stay exact instead of failing
    on cos² + sin² ≠ 1 of two rounded constants."""
    p = tmp_path / f"{kind}.yaml"
    p.write_text(GENERIC_ANGLES[kind])
    model = build_model(load(p))
    assert model.kin.constants.circles
    r = by_name(model)
    assert all(v.holds for v in r.values()), {k: v.detail for k, v in r.items() if not v.holds}
    for name in ("Hdot_minus_2C_skew_symmetric", "C_qd_equals_b", "newton_euler_equals_lagrangian",
                 "linear_parametrization_Y"):
        assert r[name].method == "exact" and "unit circle" in r[name].detail, (name, r[name])
    # a wrong Coriolis matrix is still caught (numerically, since the constant angles are free)
    C = ca.SX(model.C)
    C[0, 0] = C[0, 0] + 1e-6 * model.qd[0]
    assert not by_name(dataclasses.replace(model, C=C))["Hdot_minus_2C_skew_symmetric"].holds
