"""Integrated dynamics in θ (thesis §8.1.3, §8.4.1, §8.4.2) against independent computations.

The truth here is written in the test: closed-form two-link inverse kinematics (law of cosines),
Z by central finite differences of that inverse kinematics, and the robots' inertia matrices in
the thesis's closed forms (eq. 2-10 for the two-link arm, eq. 3-19 with a = (0.15, 0.04, 0.03,
0.025) for the four-bar arm), so M(θ) = I_c + zᵀH_r z (eq. 8-3) and I_c + z₁ᵀH₁z₁ + z₂ᵀH₂z₂
(§8.4.2) are computed without the code under test.
"""
from __future__ import annotations

import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from roboadapt.symbolic.integrated import build_integrated
from roboadapt.symbolic.mechanism import load
from roboadapt.symbolic.mechanism_checks import _Ring, _scaled_forms, check_mechanism

MECH = Path(__file__).resolve().parents[1] / "robots" / "mechanisms"


def two_link_ik(P, base, l1, l2, elbow_sign, offset=0.0):
    """Joint angles (q1, relative q2) of a planar two-link arm reaching P (law of cosines);
    ``offset``: angle of the reached point within link 2's frame."""
    x, y = P[0] - base[0], P[1] - base[1]
    D2 = x * x + y * y
    c = (D2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    assert abs(c) < 1
    beta = elbow_sign * math.acos(c)
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(beta), l1 + l2 * math.cos(beta))
    return np.array([q1, beta - offset])


def h_two_link(q2, m1=1.0, m2=1.0, l1=1.0, lc1=0.5, lc2=0.5, I1=1 / 12, I2=1 / 12):
    """Eq. 2-10."""
    c2 = math.cos(q2)
    H11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I2
    H12 = m2 * l1 * lc2 * c2 + m2 * lc2**2 + I2
    H22 = m2 * lc2**2 + I2
    return np.array([[H11, H12], [H12, H22]])


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.fixture(scope="module")
def fourbar():
    m = load(MECH / "fourbar_crank.yaml")
    return m, build_integrated(m)


@pytest.fixture(scope="module")
def two_arms():
    m = load(MECH / "two_arms_crank.yaml")
    return m, build_integrated(m)


def test_one_arm_on_crank_M_equals_Ic_plus_zHz(fourbar):
    """§8.4.1, eq. 8-3 for the four-bar arm: M = I_c + zᵀ H_r z at random θ."""
    mech, im = fourbar
    l1, p = 0.37, np.array([0.3, -0.17])           # link 1, the grip point in link 2's frame
    rho, delta = float(np.hypot(*p)), math.atan2(p[1], p[0])
    a1, a2, a3, a4 = 0.15, 0.04, 0.03, 0.025        # eq. 3-20 values (thesis §3.4.1)
    I_c, pivot, r = 0.05, np.array([0.45, 0.2]), 0.1
    seed = np.array([0.3, 1.6])                     # the document's branch: beta = q2 + delta - q1 > 0
    sign = 1.0 if seed[1] + delta - seed[0] > 0 else -1.0

    def ik(th):                                     # absolute angles (q1, q2) of the four-bar arm
        q1, beta = two_link_ik(pivot + r * np.array([math.cos(th), math.sin(th)]), (0, 0), l1, rho, sign)
        return np.array([q1, q1 + beta - delta])

    fM = im.function("M")
    rng = np.random.default_rng(42)
    for th in rng.uniform(-math.pi, math.pi, 8):
        q = ik(th)
        h = 1e-6
        z = (ik(th + h) - ik(th - h)) / (2 * h)
        c21, s21 = math.cos(q[1] - q[0]), math.sin(q[1] - q[0])
        H = np.array([[a1, a3 * c21 + a4 * s21], [a3 * c21 + a4 * s21, a2]])
        truth = I_c + z @ H @ z
        q_mech = im.solve_q([th])
        assert np.allclose([wrap(x) for x in q_mech - q], 0, atol=1e-9)
        got = float(fM(q_mech, [th], im.pi_nominal))
        assert got == pytest.approx(truth, rel=1e-7)
        # Z from the implicit-function theorem against the finite difference
        assert np.allclose(np.array(im.function("Z")(q_mech, [th])).ravel(), z, atol=1e-7)


def test_two_arms_on_crank_M_equals_Ic_plus_both(two_arms):
    """§8.4.2: M = I_c + z₁ᵀH₁z₁ + z₂ᵀH₂z₂, and g_θ = dV/dθ of the total potential energy."""
    mech, im = two_arms
    I_c, pivot, r, g0, mx_c = 0.2, np.array([1.0, 1.0]), 0.3, 9.81, 0.05
    bases, signs = [(0.0, 0.0), (2.0, 0.0)], [1.0, -1.0]   # the documents' q_seed branches

    def ik(th):
        P = pivot + r * np.array([math.cos(th), math.sin(th)])
        return [two_link_ik(P, b, 1.0, 1.0, s) for b, s in zip(bases, signs)]

    def potential(th):
        V = g0 * mx_c * math.sin(th)                         # the crank's first moment, x along the handle
        for q in ik(th):
            V += g0 * (1.0 * 0.5 * math.sin(q[0]) + 1.0 * (math.sin(q[0]) + 0.5 * math.sin(q[0] + q[1])))
        return V

    fM, fg, fC = im.function("M"), im.function("g"), im.function("C")
    rng = np.random.default_rng(7)
    for th in rng.uniform(-math.pi, math.pi, 8):
        h = 1e-6
        qs = ik(th)
        zs = [(a - b) / (2 * h) for a, b in zip(ik(th + h), ik(th - h))]
        truth = I_c + sum(z @ h_two_link(q[1]) @ z for z, q in zip(zs, qs))
        q_mech = im.solve_q([th])
        assert np.allclose([wrap(x) for x in q_mech - np.concatenate(qs)], 0, atol=1e-9)
        assert float(fM(q_mech, [th], im.pi_nominal)) == pytest.approx(truth, rel=1e-7)
        dV = (potential(th + 1e-5) - potential(th - 1e-5)) / 2e-5
        assert float(fg(q_mech, [th], im.pi_nominal)) == pytest.approx(dV, rel=1e-6, abs=1e-8)
        # eq. 8-16: C = ½ dM/dθ θ̇ for one coordinate, against a finite difference of the truth
        Mp = I_c + sum(z @ h_two_link(q[1]) @ z for z, q in zip(
            [(a - b) / (2 * h) for a, b in zip(ik(th + 1e-4 + h), ik(th + 1e-4 - h))], ik(th + 1e-4)))
        Mm = I_c + sum(z @ h_two_link(q[1]) @ z for z, q in zip(
            [(a - b) / (2 * h) for a, b in zip(ik(th - 1e-4 + h), ik(th - 1e-4 - h))], ik(th - 1e-4)))
        thd = 0.7
        assert float(fC(q_mech, [th], [thd], im.pi_nominal)) == pytest.approx(
            0.5 * (Mp - Mm) / 2e-4 * thd, rel=1e-4, abs=1e-6)


def test_motion_input_is_virtual_work(two_arms):
    """F = Zᵀτ (eq. 8-5): F δθ equals τᵀ δq for a small admissible displacement."""
    mech, im = two_arms
    th, dth = 0.4, 1e-6
    q0, q1 = im.solve_q([th]), im.solve_q([th + dth])
    tau = np.array([1.0, -2.0, 0.5, 3.0])
    F = float(im.function("F")(q0, [th], tau))
    assert F * dth == pytest.approx(tau @ (q1 - q0), rel=1e-5)


def test_checks_exact_on_bundled_crank(fourbar):
    mech, im = fourbar
    res = {r.name: r for r in check_mechanism(mech, im)}
    assert all(r.holds for r in res.values()), [r.name for r in res.values() if not r.holds]
    for name in ("Mdot_minus_2C_skew_symmetric", "C_thetad_equals_b", "M_symmetric", "Z_solves_closure_arm"):
        assert res[name].method == "exact"
    assert res["linear_parametrization_Y"].method == "exact (structural)"
    assert res["base_parameters"].data["base_parameters"][0]["expression"] == "I_crank"
    assert res["base_parameters"].method == "exact"


def test_skew_check_can_fail(fourbar):
    """A Coriolis matrix without the ZᵀHŻ term (a plausible mistake) is refused, exactly."""
    mech, im = fourbar
    t = im.terms[0]
    N, Md4, C4 = _scaled_forms(im, t)
    Zn, d = t.Zn, t.d
    wrong = d * ca.mtimes([Zn.T, ca.substitute(t.model.C, t.model.qd, ca.mtimes(Zn, im.thd)), Zn])
    P = Md4 - 2 * wrong
    r = _Ring(im).zero("skew_wrong", t, [P + P.T])
    assert r.method == "exact" and not r.holds


def test_contour_normal_and_tangent_directions():
    """Line contour (§8.4.3): Z moves the tip along the wall by ds, Z_normal off it into free space."""
    mech = load(MECH / "two_link_line.yaml")
    im = build_integrated(mech)
    # independent forward kinematics of the two-link arm (l1 = l2 = 1)
    fk = lambda q: np.array([math.cos(q[0]) + math.cos(q[0] + q[1]), math.sin(q[0]) + math.sin(q[0] + q[1])])  # noqa: E731
    for s in (-0.4, 0.0, 0.3):
        q = im.solve_q([s])
        assert np.allclose(fk(q), [1.2, s], atol=1e-10)
        eps = 1e-6
        z = np.array(im.function("Z")(q, [s])).ravel()
        zy = np.array(im.function("Z_normal")(q, [s])).ravel()
        assert np.allclose((fk(q + eps * z) - fk(q)) / eps, [0, 1], atol=1e-5)
        assert np.allclose((fk(q + eps * zy) - fk(q)) / eps, [-1, 0], atol=1e-5)   # free space: left of +y


@pytest.mark.parametrize("name", ["two_link_circle", "two_arms_crank"])
def test_theta_of_q_inverts_solve_q(name):
    im = build_integrated(load(MECH / f"{name}.yaml"))
    for th in (-2.5, 0.1, 1.9):
        q = im.solve_q([th])
        assert im.theta_of_q(q, [th + 0.05])[0] == pytest.approx(th, abs=1e-10)
        np.testing.assert_allclose(np.array(im.function("closure")(q, [th])).ravel(), 0, atol=1e-10)


def test_check_main_json(capsys):
    import json

    from roboadapt.symbolic.mechanism_checks import check_main
    assert check_main(str(MECH / "two_link_circle.yaml"), True) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["all_hold"] and doc["dof"] == 1 and doc["coordinates"] == ["phi"]
    by = {c["name"]: c for c in doc["checks"]}
    assert by["Mdot_minus_2C_skew_symmetric"]["method"] == "exact"
    assert by["linear_parametrization_Y"]["method_detail"] == "structural"


def test_skew_lemma_and_its_failure():
    """The free-symbol lemma holds for the factorization, and fails without the ZᵀHŻ term."""
    from roboadapt.symbolic.mechanism_checks import skew_lemma
    for n1 in (1, 2):
        assert skew_lemma(2, n1)[0]
    assert not skew_lemma(2, 1, coriolis=lambda Z, Zd, H, C: ca.mtimes([Z.T, C, Z]))[0]


def test_skew_falls_back_to_the_lemma_when_the_ring_budget_is_spent(monkeypatch):
    """With no time for the concrete normal forms, skew is still proved (by construction) and
    the other identities are labelled sampled."""
    import roboadapt.symbolic.mechanism_checks as mc
    monkeypatch.setattr(mc, "EXACT_BUDGET_MECHANISM", 0.0)
    mech = load(MECH / "two_link_line.yaml")
    res = {r.name: r for r in check_mechanism(mech)}
    assert all(r.holds for r in res.values())
    assert res["Mdot_minus_2C_skew_symmetric"].method == "exact (by construction)"
    assert res["C_thetad_equals_b"].method == "sampled"


def test_base_parameters_exact_only_when_no_relation_is_manifold_specific(tmp_path):
    """Two arms with all links unknown: along the one crank angle their columns combine (a
    relation that holds only on the closure), so the exact off-manifold elimination has one
    column more than the manifold rank and the reduction is (honestly) numeric; the line contour's
    reduction is exact and is the two-link arm's own one (l1 = 1): mx1 + m2, Izz1 + m2, mx2, Izz2."""
    import yaml
    doc = yaml.safe_load((MECH / "two_arms_crank.yaml").read_text())
    for r in doc["robots"]:
        r.pop("parameters")
        r["description"] = str(MECH.parent / "two_link_gravity.yaml")
    p = tmp_path / "m.yaml"
    p.write_text(yaml.safe_dump(doc))
    im = build_integrated(load(p))
    assert im.base["method"] == "sampled" and "only along the closure" in im.base["why_sampled"]
    assert im.base["rank"] == im.base["numeric_rank"] == 8
    line = build_integrated(load(MECH / "two_link_line.yaml"))
    assert line.base["method"] == "exact"
    assert line.base["expressions"] == ["arm_mx_link1 + arm_m_link2", "arm_Izz_link1 + arm_m_link2",
                                        "arm_mx_link2", "arm_Izz_link2"]
