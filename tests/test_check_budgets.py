"""Budgets of ``roboadapt check``: inside one normal-form product, per stage, and the fallbacks.

Timing *targets* live in bench/bench_check_scaling.py; here the budgets are made tiny so that
each fallback path is taken, and every test asserts what the report then says (the method used,
the limit named) and that nothing past a budget is reported as holding without a method that
decided it.
"""
import dataclasses
import importlib.util
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from roboadapt.symbolic.checks import CheckBudgets, CheckResult, check_model, not_decided
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model
from roboadapt.symbolic.trigpoly import Budget, BudgetExceeded, TrigRing, normal_forms, sparse_normal_forms

ROOT = Path(__file__).resolve().parents[1]

_spec = importlib.util.spec_from_file_location("bench_check_scaling", ROOT / "bench" / "bench_check_scaling.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

SIN100 = """
name: sin100
planar: true
gravity: [0, -9.81, 0]
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi]}
  - {name: q2, type: revolute, limits: [-pi, pi]}
  - {name: q3, type: revolute, limits: [-pi, pi]}
bodies:
  - {name: link1, parent: base, joint: {type: revolute, axis: [0, 0, 1], position: q1},
     mass: 1.0, com: [0.5, 0], inertia: 0.08}
  - {name: link2, parent: link1, joint: {type: revolute, origin: {xyz: [1.0, 0, 0]}, axis: [0, 0, 1],
     position: q2 + 0.01*sin(100*q1 + 100*q3)}, mass: 1.0, com: [0.5, 0], inertia: 0.08}
  - {name: link3, parent: link2, joint: {type: revolute, origin: {xyz: [1.0, 0, 0]}, axis: [0, 0, 1],
     position: q3}, mass: 1.0, com: [0.5, 0], inertia: 0.08, unknown: true}
"""

SCALABLE = {"H_symmetric": "exact (structural)", "Hdot_minus_2C_skew_symmetric": "exact (by construction)",
            "C_qd_equals_b": "exact (by construction)"}


def _load_text(text, tmp_path, name="robot.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return load(path)


def assert_honest(results):
    """No result claims more than its method: not decided is never holding, and the JSON says null."""
    for r in results:
        d = r.as_dict()
        if r.method == "not decided" or r.holds is None:
            assert r.holds is None and d["holds"] is None and d["method"] == "not decided", d
            assert r.verdict == "NOT DECIDED" and r.detail, d
        else:
            assert d["method"] in ("exact", "sampled"), d


# ----------------------------------------------------------------------------- inside one product

def _big_square():
    """One OP_SQ instruction whose operand has thousands of terms (cos of 40·(q1 + q2 + q3))."""
    q = ca.SX.sym("q", 3)
    x = ca.cos(40 * q[0] + 40 * q[1] + 40 * q[2])
    return ca.Function("f", [q], [x * x], ["q"], ["r"])


def test_budget_is_tested_inside_one_product():
    fn = _big_square()
    tr = TrigRing(fn, {"q": True})
    ops = [fn.instruction_id(k) for k in range(fn.n_instructions())]
    assert ops.count(ca.OP_SQ) == 1 and ops.count(ca.OP_MUL) == 3    # the square, and 40·q_i
    # the operand alone (cos of the sum) is cheap; the square is ~ (3·41²)² term pairs
    t0 = time.monotonic()
    with pytest.raises(BudgetExceeded) as err:
        normal_forms(fn, tr, Budget(deadline=time.monotonic() + 1.0))
    took = time.monotonic() - t0
    assert err.value.limit == "time"
    assert took < 1.0 + 3.0, took          # budget + margin: stopped inside the product


def test_term_cap_stops_a_product_before_it_is_formed():
    fn = _big_square()
    tr = TrigRing(fn, {"q": True})
    with pytest.raises(BudgetExceeded) as err:
        normal_forms(fn, tr, Budget(deadline=None, max_terms=2_000))
    assert err.value.limit == "terms" and "ROBOADAPT_CHECK_MAX_TERMS" in str(err.value)


def test_memory_cap_is_named():
    fn = _big_square()
    tr = TrigRing(fn, {"q": True})
    with pytest.raises(BudgetExceeded) as err:
        normal_forms(fn, tr, Budget(deadline=None, max_rss_mb=1.0))
    assert err.value.limit == "memory" and "ROBOADAPT_CHECK_MAX_RSS_MB" in str(err.value)


def test_budget_exceptions_pickle():
    import pickle
    e = pickle.loads(pickle.dumps(BudgetExceeded("x grew", "terms")))
    assert isinstance(e, BudgetExceeded) and e.limit == "terms" and str(e) == "x grew"


def test_chunked_product_equals_the_plain_one():
    # the budgeted (chunked) product and the custom reduction against SymPy's own rem()
    q = ca.SX.sym("q", 2)
    a, b = ca.cos(7 * q[0] - 5 * q[1]) + ca.sin(3 * q[1]), ca.sin(6 * q[0] + 4 * q[1]) - q[0] * ca.cos(q[1])
    fn = ca.Function("f", [q], [a, b], ["q"], ["a", "b"])
    tr = TrigRing(fn, {"q": True})
    pa, pb = normal_forms(fn, tr)
    pa, pb = pa[0], pb[0]
    assert len(pa) * len(pb) > 20 * 5
    import roboadapt.symbolic.trigpoly as tp
    old = tp.CHUNK_PAIRS
    try:
        tp.CHUNK_PAIRS = 5                   # force many chunks
        chunked = tr.mul(pa, pb, Budget(deadline=None))
    finally:
        tp.CHUNK_PAIRS = old
    assert chunked == (pa * pb).rem(tr.basis)
    assert chunked == tr.reduce(pa * pb)


def test_sparse_replay_agrees_with_the_ring_and_detects_a_non_identity():
    x = ca.SX.sym("x", 3)
    e = (x[0] + 2 * x[1]) * (x[0] - x[2]) ** 2 / 4 - x[1] * x[1] * 3
    fn = ca.Function("f", [x], [ca.vertcat(e, e - e, (x[0] + x[1]) ** 2 - x[0] ** 2 - 2 * x[0] * x[1] - x[1] ** 2)])
    (sparse,) = sparse_normal_forms(fn, Budget(deadline=None))
    (dense,) = normal_forms(fn, TrigRing(fn, {}))
    assert not sparse[1] and not sparse[2] and sparse[0]
    # same polynomial: evaluate both at a rational point
    pt = [0.5, -1.25, 2.0]
    val_sparse = sum(float(c) * np.prod([pt[i] for i in mon]) for mon, c in sparse[0].items())
    assert val_sparse == pytest.approx(float(dense[0](*pt)), rel=1e-12)
    assert val_sparse == pytest.approx(float(ca.Function("g", [x], [e])(pt)), rel=1e-12)


# ----------------------------------------------------------------------------- the sin(100 q) joint

def test_sin100_joint_finishes_within_its_budget(tmp_path):
    robot = _load_text(SIN100, tmp_path)
    budgets = CheckBudgets(per_check=2.0, exact_total=6.0, total=120.0)
    t0 = time.monotonic()
    model = build_model(robot, base_seconds=2.0)
    results = check_model(model, budgets=budgets)
    took = time.monotonic() - t0
    # ring work ≤ base 2 s + exact 6 s; the rest is building and sampling (a few seconds idle)
    assert took < 2.0 + 6.0 + 45.0, took
    by = {r.name: r for r in results}
    assert_honest(results)
    assert model.base.method == "sampled"
    for name, method in SCALABLE.items():      # the ≤ 4-DOF fallback to the scalable proofs
        if by[name].method != "exact":         # (H_symmetric may still finish in the ring)
            assert by[name].method == method and by[name].holds, (name, by[name])
    budget_hit = [r for r in results if "budget" in r.detail]
    assert budget_hit, [r.detail for r in results]
    for r in budget_hit:
        assert r.method != "exact", r     # nothing past the ring budget claims a ring normal form
    assert all(r.holds for r in results if r.decided)


# ----------------------------------------------------------------------------- each fallback

@pytest.fixture(scope="module")
def elbow():
    return build_model(load(ROOT / "robots" / "spatial_elbow.yaml"))


def test_tiny_ring_budget_takes_the_scalable_proofs_at_3_dof(elbow):
    results = check_model(elbow, budgets=CheckBudgets(per_check=1e-6, exact_total=1e-6))
    by = {r.name: r for r in results}
    assert_honest(results)
    for name, method in SCALABLE.items():
        assert by[name].holds and by[name].method == method, (name, by[name])
        assert "budget" in by[name].detail and "scalable proof" in by[name].detail
    for nm in ("Y", "Ym", "Y1", "Yp", "Yb"):
        r = by[f"linear_parametrization_{nm}"]
        assert r.holds and r.method == "exact (structural)", r
    for name in ("Y1_equals_dYp_dt_plus_Yb", "newton_euler_equals_lagrangian"):
        assert by[name].holds and by[name].method == "sampled" and "budget" in by[name].detail
    assert by["H_positive_definite"].method == "sampled"


def test_scalable_fallback_still_catches_a_wrong_coriolis(elbow):
    # Cᵀ instead of C: the lemma's premise (C = eq. 2-4 of H) is false, so the by-construction
    # proof must not be claimed, and C q̇ = b must fail
    wrong = dataclasses.replace(elbow, C=elbow.C.T)
    by = {r.name: r for r in check_model(wrong, budgets=CheckBudgets(per_check=1e-6, exact_total=1e-6))}
    assert by["C_qd_equals_b"].holds is False and by["C_qd_equals_b"].method == "sampled"
    assert by["Hdot_minus_2C_skew_symmetric"].method == "sampled"
    assert "not eq. 2-4" in by["C_qd_equals_b"].detail


def test_no_time_left_means_not_decided_never_holds(elbow):
    results = check_model(elbow, budgets=CheckBudgets(total=0.0))
    assert results and all(r.holds is None for r in results), [(r.name, r.holds) for r in results]
    assert all("ROBOADAPT_CHECK_SECONDS" in r.detail for r in results)
    assert_honest(results)


def test_memory_budget_means_not_decided(elbow):
    results = check_model(elbow, budgets=CheckBudgets(max_rss_mb=1.0))
    assert_honest(results)
    assert any("ROBOADAPT_CHECK_MAX_RSS_MB" in r.detail for r in results if r.holds is None)
    assert all(r.holds is None for r in results), [(r.name, r.holds) for r in results]


def test_not_decided_record():
    r = not_decided("H_symmetric", "because")
    assert r.as_dict()["holds"] is None and r.as_dict()["method"] == "not decided"
    assert r.verdict == "NOT DECIDED" and not r.decided
    assert CheckResult("x", False, "exact").verdict == "FAILS"


def test_budgets_from_environment(monkeypatch):
    monkeypatch.setenv("ROBOADAPT_CHECK_SECONDS_PER_CHECK", "3.5")
    monkeypatch.setenv("ROBOADAPT_CHECK_MAX_TERMS", "1234")
    b = CheckBudgets.from_env()
    assert b.per_check == 3.5 and b.max_terms == 1234 and isinstance(b.max_terms, int)
    from roboadapt.symbolic.trigpoly import BudgetConfigError
    for bad in ("lots", "0", "-1", "nan", "inf"):
        monkeypatch.setenv("ROBOADAPT_CHECK_MAX_RSS_MB", bad)
        with pytest.raises(BudgetConfigError, match="ROBOADAPT_CHECK_MAX_RSS_MB"):
            CheckBudgets.from_env()


# ----------------------------------------------------------------------------- generated chains

@pytest.fixture(scope="module")
def chain6(tmp_path_factory):
    path = tmp_path_factory.mktemp("chain") / "chain6.yaml"
    path.write_text(bench.chain_yaml(6))
    model = build_model(load(path))
    assert not model.lagrangian          # > 4 coordinates: the large-robot path
    return model


def test_chain_past_the_graph_budget_is_sampled_and_labelled(chain6):
    results = check_model(chain6, budgets=CheckBudgets(max_graph_nodes=1))
    by = {r.name: r for r in results}
    assert_honest(results)
    for name in ("H_symmetric", "Hdot_minus_2C_skew_symmetric", "C_qd_equals_b"):
        assert by[name].method == "sampled" and "ROBOADAPT_CHECK_MAX_GRAPH_NODES" in by[name].detail, by[name]
        assert by[name].holds
    ne = by["newton_euler_equals_lagrangian"]
    assert ne.holds and "automatic differentiation" in ne.detail, ne
    assert by["linear_parametrization_Y"].method == "exact (structural)"


def test_chain_graph_budget_path_catches_wrong_forms(chain6):
    # the AD-evaluated definition is a real comparison: a wrong C or H in the model fails it
    for wrong in (dataclasses.replace(chain6, C=chain6.C.T), dataclasses.replace(chain6, H=2 * chain6.H)):
        by = {r.name: r for r in check_model(wrong, budgets=CheckBudgets(max_graph_nodes=1))}
        assert by["newton_euler_equals_lagrangian"].holds is False


def test_chain_ad_definition_past_the_memory_prediction_is_not_decided(chain6, monkeypatch):
    # The AD form of the definition is one CasADi graph that no memory test can interrupt, so
    # its memory is predicted before it is built.  Hold the RSS reading at 100 MB: a budget of
    # 101 MB lets every stage start, but the prediction (~3.5 MB for this chain) is past it.
    from roboadapt.symbolic import checks
    monkeypatch.setattr(checks, "rss_mb", lambda: 100.0)
    tight = {r.name: r for r in check_model(chain6, budgets=CheckBudgets(max_graph_nodes=1, max_rss_mb=101.0))}
    roomy = {r.name: r for r in check_model(chain6, budgets=CheckBudgets(max_graph_nodes=1, max_rss_mb=1000.0))}
    assert_honest(list(tight.values()))
    ne = tight["newton_euler_equals_lagrangian"]
    assert ne.holds is None and ne.verdict == "NOT DECIDED", ne
    assert "ROBOADAPT_CHECK_MAX_RSS_MB" in ne.detail and "101 MB" in ne.detail, ne.detail
    # the graphs were never built: the stage took a fraction of the time the built one takes
    done = roomy["newton_euler_equals_lagrangian"]
    assert done.holds is True and "automatic differentiation" in done.detail, done
    assert ne.seconds < 0.01 and ne.seconds < done.seconds / 5, (ne.seconds, done.seconds)
    # only that stage: the others are decided as before
    for name, r in tight.items():
        if name != "newton_euler_equals_lagrangian":
            assert r.holds is True and r.method == roomy[name].method, r


def test_chain_past_the_lemma_budget_is_sampled(chain6):
    by = {r.name: r for r in check_model(chain6, budgets=CheckBudgets(max_lemma_symbols=10))}
    for name in ("Hdot_minus_2C_skew_symmetric", "C_qd_equals_b"):
        assert by[name].method == "sampled" and by[name].holds
        assert "ROBOADAPT_CHECK_MAX_LEMMA_SYMBOLS" in by[name].detail
    assert by["H_symmetric"].method == "exact (structural)"


def test_chain_with_no_time_is_not_decided(chain6):
    results = check_model(chain6, budgets=CheckBudgets(total=0.0))
    assert_honest(results)
    assert all(r.holds is None for r in results), [(r.name, r.holds) for r in results]


# ----------------------------------------------------------------------------- a 4-DOF arm from a URDF

UR5_4 = """
name: ur5_4
urdf:
  package: example-robot-data
  path: robots/ur_description/urdf/ur5_robot.urdf
  tip: wrist_1_link
payloads:
  - {name: load, body: wrist_1_link, origin: {xyz: [0, 0.1, 0]}, mass: 2.0, com: [0.0, 0.03, 0.0],
     inertia: {ixx: 0.005, iyy: 0.004, izz: 0.005}, unknown: true}
"""


def test_4dof_urdf_arm_gets_the_scalable_proofs(tmp_path):
    robot = _load_text(UR5_4, tmp_path)
    assert robot.n == 4
    model = build_model(robot)
    assert model.lagrangian
    results = check_model(model, budgets=CheckBudgets(per_check=1.0, exact_total=3.0))
    by = {r.name: r for r in results}
    assert_honest(results)
    assert all(r.holds for r in results), [(r.name, r.detail) for r in results if not r.holds]
    # whatever ran out of the ring budget was proved by the scalable method, not sampled
    for name, method in SCALABLE.items():
        assert by[name].method in ("exact", method), (name, by[name].method)
    assert by["Hdot_minus_2C_skew_symmetric"].method == "exact (by construction)"
    for nm in ("Y", "Ym", "Y1", "Yp", "Yb"):
        assert by[f"linear_parametrization_{nm}"].method.startswith("exact"), by[f"linear_parametrization_{nm}"]
