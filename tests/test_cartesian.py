"""Cartesian-space adaptive control (thesis §3.7): H_c, C_c against independent computations, the
exact skew proof (and that it catches a wrong C_c), the laws against hand-written formulas, the
generated C against the Python reference, singular configurations, the CLI."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from roboadapt.codegen.cartesian_c import cartesian_sources
from roboadapt.runtime.cartesian_control import (INIT, STATUS, CompiledCartesian, ReferenceCartesian,
                                                 build_library, default_config, init_code)
from roboadapt.symbolic.cartesian import CartesianModel, TaskError, parse_task, prove
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "robots" / "cartesian" / "two_link_payload.yaml"
L1 = L2 = 1.0


@pytest.fixture(scope="module")
def cm():
    r = load(ROBOT)
    return CartesianModel(build_model(r), parse_task(r, "link2:1,0"))


@pytest.fixture(scope="module")
def lib(cm):
    return build_library(cm)


def _pi(cm, rng):
    """Random physical standard parameters (positive masses and inertias)."""
    m = cm.model
    pi = m.pi_nominal.copy()
    for i, p in enumerate(m.params):
        if p.kind in ("m", "Izz", "fv"):
            pi[i] = pi[i] * rng.uniform(0.5, 2.0) + 0.01
        elif p.kind in ("mx", "my"):
            pi[i] = rng.normal(scale=0.1)
    return pi


def _fk(q):
    """Closed form of the two-link tip (independent of the symbolic kinematics)."""
    return np.array([L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]), L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1])])


def _jac_fd(q, h=1e-6):
    """∂x/∂q: the closed form of the two-link Jacobian, checked against central differences once."""
    s1, c1, s12, c12 = np.sin(q[0]), np.cos(q[0]), np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    J = np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])
    fd = np.column_stack([(_fk(q + h * e) - _fk(q - h * e)) / (2 * h) for e in np.eye(2)])
    assert np.allclose(J, fd, atol=1e-8)
    return J


def _state(rng, n=2):
    q = np.array([rng.uniform(-np.pi, np.pi), rng.choice([-1, 1]) * rng.uniform(0.4, 2.6)])
    return q, rng.normal(size=n)


def test_task_map_and_jacobian_match_closed_form(cm):
    rng = np.random.default_rng(0)
    kin = cm.kinematics()
    for _ in range(20):
        q, qd = _state(rng)
        x, J, Jdqd = (np.array(v) for v in kin(q, qd))
        assert np.allclose(x.ravel(), _fk(q), atol=1e-14)
        assert np.allclose(J, _jac_fd(q), atol=1e-8)
        h = 1e-6      # J̇q̇ = d/dt (J) q̇ by central differences along q̇
        Jdot = (_jac_fd(q + h * qd) - _jac_fd(q - h * qd)) / (2 * h)
        assert np.allclose(Jdqd.ravel(), Jdot @ qd, atol=1e-5)


def test_Hc_equals_inverse_transpose_H_inverse_numerically(cm):
    """H_c (the rational form the proofs decide) against J⁻ᵀHJ⁻¹ with numpy's inverse of the
    finite-difference Jacobian of the closed-form tip position."""
    rng = np.random.default_rng(1)
    dyn, Hf, gf = cm.dynamics(), cm.model.function("H"), cm.model.function("g")
    for _ in range(20):
        q, qd = _state(rng)
        pi = _pi(cm, rng)
        Hc, Cc, gc, fc = (np.array(v) for v in dyn(q, qd, pi))
        Ji = np.linalg.inv(_jac_fd(q))
        assert np.allclose(Hc, Ji.T @ np.array(Hf(q, pi)) @ Ji, rtol=1e-7, atol=1e-8)
        assert np.allclose(gc.ravel(), Ji.T @ np.array(gf(q, pi)).ravel(), rtol=1e-7, atol=1e-8)


def test_Cc_is_the_christoffel_matrix_in_x(cm):
    """C_c ẋ = Ḣ_c ẋ − ∂T/∂x with T = ½ẋᵀH_c ẋ (the Lagrangian Coriolis vector in x, eq. 2-2/2-3
    written in Cartesian coordinates), by finite differences of H_c: ∂/∂x = J⁻ᵀ∂/∂q."""
    rng = np.random.default_rng(2)
    dyn = cm.dynamics()
    kin = cm.kinematics()
    for _ in range(10):
        q, qd = _state(rng)
        pi = _pi(cm, rng)
        J = np.array(kin(q, qd)[1])
        xd = J @ qd
        Hc = lambda qq: np.array(dyn(qq, qd, pi)[0])  # noqa: E731
        h = 1e-6
        Hc_dot = (Hc(q + h * qd) - Hc(q - h * qd)) / (2 * h)
        dT_dq = np.array([(xd @ Hc(q + h * e) @ xd - xd @ Hc(q - h * e) @ xd) / (4 * h) for e in np.eye(2)])
        b = Hc_dot @ xd - np.linalg.solve(J.T, dT_dq)
        Cc = np.array(dyn(q, qd, pi)[1])
        assert np.allclose(Cc @ xd, b, rtol=1e-5, atol=1e-6)


def test_exact_proofs_hold(cm):
    res = {r.name: r for r in prove(cm)}
    for name in ("cartesian_det_J_not_identically_zero", "cartesian_Hc_symmetric",
                 "cartesian_Hcdot_minus_2Cc_skew_symmetric", "cartesian_dynamics_equal_joint_dynamics",
                 "cartesian_law_form_equals_Hc_Cc_gc"):
        assert res[name].holds is True and res[name].method == "exact", (name, res[name].detail)


def test_skew_proof_catches_a_wrong_Cc(cm):
    """C_c = J⁻ᵀCJ⁻¹ (forgetting −J⁻ᵀHJ⁻¹J̇J⁻¹) is refused, exactly; so is C_c = 0."""
    m = cm.model
    p = cm.polynomial_forms()
    for wrong in (p["d"] * ca.mtimes([p["adj"].T, m.C, p["adj"]]), ca.SX.zeros(2, 2)):
        res = {r.name: r for r in prove(cm, C_override=wrong)}
        r = res["cartesian_Hcdot_minus_2Cc_skew_symmetric"]
        assert r.holds is False and r.method == "exact"


def _undamped(cm, law, **kw):
    return default_config(cm, law, mu0=0.0, w_min=0.0, **kw)


def test_variant_A_is_eq_3_37_with_its_derivative(cm):
    """τ of variant A against q̇_r = J⁻¹(ẋ_d − Λx̃), q̈_r = J⁻¹(ẍ_d − Λx̃̇ − J̇q̇_r) written out here,
    fed to the joint-space law τ = Y â − K_d s (eq. 3-14)."""
    rng = np.random.default_rng(3)
    m = cm.model
    tau_hat = m.function("tau_hat")
    kin = cm.kinematics()
    f = cm.law("a")
    for _ in range(10):
        q, qd = _state(rng)
        xd, vd, ad = _fk(q) + rng.normal(scale=0.05, size=2), rng.normal(size=2), rng.normal(size=2)
        a = rng.normal(size=m.m)
        Lam = np.diag(rng.uniform(1, 10, 2))
        Kd = np.diag(rng.uniform(1, 10, 2))
        x, J, Jdqd = (np.array(v).squeeze() for v in kin(q, qd))
        Ji = np.linalg.inv(J)
        qdr = Ji @ (vd - Lam @ (x - xd))
        Jdot = (_jac_fd(q + 1e-6 * qd) - _jac_fd(q - 1e-6 * qd)) / 2e-6
        qddr = Ji @ (ad - Lam @ (J @ qd - vd) - Jdot @ qdr)
        expect = np.array(tau_hat(q, qd, qdr, qddr, a)).ravel() - Kd @ (qd - qdr)
        tau = np.array(f(q, qd, xd, vd, ad, a, Lam, Kd, 0.0, 0.0, np.ones(2))[0]).ravel()
        assert np.allclose(tau, expect, rtol=1e-6, atol=1e-6)


def test_variants_coincide_when_Kd1_is_JT_Kd2_J(cm):
    """§3.7: 'they are identical if K_d1 = JᵀK_d2J' — τ and the adaptation direction agree."""
    rng = np.random.default_rng(4)
    fa, fb = cm.law("a"), cm.law("b")
    kin = cm.kinematics()
    for _ in range(10):
        q, qd = _state(rng)
        xd, vd, ad = _fk(q) + rng.normal(scale=0.05, size=2), rng.normal(size=2), rng.normal(size=2)
        a = rng.normal(size=cm.model.m)
        Lam, Kd2 = np.diag(rng.uniform(1, 10, 2)), np.diag(rng.uniform(1, 10, 2))
        J = np.array(kin(q, qd)[1])
        oa = fa(q, qd, xd, vd, ad, a, Lam, J.T @ Kd2 @ J, 0.0, 0.0, np.ones(2))
        ob = fb(q, qd, xd, vd, ad, a, Lam, Kd2, 0.0, 0.0, np.ones(2))
        assert np.allclose(np.array(oa[0]), np.array(ob[0]), rtol=1e-9, atol=1e-9)
        assert np.allclose(np.array(oa[1]), np.array(ob[1]), rtol=1e-9, atol=1e-9)


def test_variant_B_force_is_Hc_xddr_plus_Cc_xdr_plus_gc(cm):
    """Variant B's τ = Jᵀ(Ĥ_c ẍ_r + Ĉ_c ẋ_r + ĝ_c + f̂_c − K_d s) with H_c, C_c, g_c of dynamics()."""
    rng = np.random.default_rng(5)
    m = cm.model
    fb, dyn, kin = cm.law("b"), cm.dynamics(), cm.kinematics()
    for _ in range(50):                 # sampled: links the emitted graph to the proved formula
        q, qd = _state(rng)
        xd, vd, ad = _fk(q) + rng.normal(scale=0.05, size=2), rng.normal(size=2), rng.normal(size=2)
        a = m.base.nominal * rng.uniform(0.5, 2, m.m)
        pi_hat = np.array(m.pi_of(ca.DM(a))).ravel()
        Lam, Kd = np.diag(rng.uniform(1, 10, 2)), np.diag(rng.uniform(1, 10, 2))
        x, J, _ = (np.array(v).squeeze() for v in kin(q, qd))
        Hc, Cc, gc, fc = (np.array(v).squeeze() for v in dyn(q, qd, pi_hat))
        xdr = vd - Lam @ (x - xd)
        xddr = ad - Lam @ (J @ qd - vd)
        F = Hc @ xddr + Cc @ xdr + gc + fc - Kd @ (J @ qd - xdr)
        tau = np.array(fb(q, qd, xd, vd, ad, a, Lam, Kd, 0.0, 0.0, np.ones(2))[0]).ravel()
        assert np.allclose(tau, J.T @ F, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("law", ["cartesian-a", "cartesian-b"])
def test_generated_C_matches_python_reference(cm, lib, law):
    rng = np.random.default_rng(6)
    cfg = default_config(cm, law, dt=1e-3, lam=7.0, kd=15.0, gamma=[2.0, 1.0, 1.5, 3.0], mu0=0.1, w_min=0.3)
    a0 = rng.normal(size=cm.model.m)
    py, c = ReferenceCartesian(cm, law, cfg, a0), CompiledCartesian(lib, cm, law, cfg, a0)
    seen = set()
    for k in range(60):
        q, qd = _state(rng)
        if k % 5 == 0:
            q[1] = rng.uniform(-0.2, 0.2)          # near the stretched-out singularity: damped
        xd, vd, ad = _fk(q) + rng.normal(scale=0.05, size=2), rng.normal(size=2), rng.normal(size=2)
        tp, tc = py.step(q, qd, xd, vd, ad), c.step(q, qd, xd, vd, ad)
        assert c.status == py.status
        seen.add(py.status)
        assert np.allclose(tc, tp, rtol=1e-12, atol=1e-12)
        assert np.allclose(c.a, py.a, rtol=1e-12, atol=1e-12)
        assert np.allclose(c.s, py.s, rtol=1e-12, atol=1e-12)
    assert seen == {STATUS["OK"], STATUS["DAMPED"]}
    # a non-finite input: held torque, state untouched, in both
    a_before = c.a
    bad = np.array([np.nan, 0.0])
    tc, tp = c.step(bad, qd, xd, vd, ad), py.step(bad, qd, xd, vd, ad)
    assert c.status == py.status == STATUS["ERR_INPUT"]
    assert np.array_equal(tc, tp) and np.array_equal(c.a, a_before)


def test_init_codes_agree(cm, lib):
    law = "cartesian-a"
    good = default_config(cm, law)
    cases = {"EINIT_DT": {"dt": 0.0}, "EINIT_NONFINITE": {"mu0": np.inf},
             "EINIT_LAMBDA": {"Lambda": np.array([[1.0, 0.0], [0.0, -1.0]])},
             "EINIT_KD": {"Kd": np.array([[1.0, 0.5], [0.0, 1.0]])}, "EINIT_GAMMA": {"Gamma": -np.eye(4)},
             "EINIT_DAMPING": {"w_min": 0.0}, "EINIT_WINV": {"winv": np.array([1.0, 0.0])},
             "EINIT_NULL": {"k_null": -1.0}}
    for name, change in cases.items():
        cfg = {**good, **change}
        assert init_code(cm, law, cfg) == INIT[name], name
        with pytest.raises(ValueError, match=name):
            CompiledCartesian(lib, cm, law, cfg)
        with pytest.raises(ValueError, match=name):
            ReferenceCartesian(cm, law, cfg)


@pytest.mark.parametrize("law", ["cartesian-a", "cartesian-b"])
def test_singular_configuration_is_reported_and_torque_bounded(cm, lib, law):
    """At the stretched-out arm (q₂ = 0, det J = 0) with damping: status DAMPED, and
    ‖q̇_r‖ = ‖J^#ẋ_r‖ ≤ ‖ẋ_r‖/(2μ₀) (the damped-least-squares bound; μ = μ₀ at w_J = 0), so the
    torque stays of the size of the reference.  A configuration without damping is refused."""
    mu0, w_min = 0.1, 0.2
    cfg = default_config(cm, law, mu0=mu0, w_min=w_min, lam=5.0, kd=10.0)
    ctl = CompiledCartesian(lib, cm, law, cfg, cm.model.base.nominal)
    q, qd = np.array([0.3, 0.0]), np.zeros(2)
    x = _fk(q)
    xd, vd, ad = x + np.array([0.01, -0.02]), np.array([0.3, 0.4]), np.zeros(2)
    tau = ctl.step(q, qd, xd, vd, ad)
    assert ctl.status == STATUS["DAMPED"] and np.all(np.isfinite(tau))
    assert ctl.manipulability < 1e-7          # √(rounding of det JJᵀ = 0)
    xdr = vd - 5.0 * (x - xd)
    if law == "cartesian-a":
        qdr = qd - ctl.s
        assert np.linalg.norm(qdr) <= np.linalg.norm(xdr) / (2 * mu0) * (1 + 1e-9)
    # bounded: the torque at the singularity is within a small factor of the torque at the edge of
    # the damped region (both are the reference's size, not 1/det J)
    edge = np.array([0.3, 0.0])
    while np.abs(np.sin(edge[1])) * L1 * L2 < w_min:
        edge[1] += 1e-3
    ctl_e = CompiledCartesian(lib, cm, law, cfg, cm.model.base.nominal)
    tau_e = ctl_e.step(edge, qd, _fk(edge) + (xd - x), vd, ad)
    assert np.linalg.norm(tau) < 5 * np.linalg.norm(tau_e) + 1.0
    # no damping: refused at init (an undamped inverse would give τ ~ 1/det J)
    for mu, w in ((0.0, w_min), (mu0, 0.0)):
        with pytest.raises(ValueError, match="EINIT_DAMPING"):
            CompiledCartesian(lib, cm, law, default_config(cm, law, mu0=mu, w_min=w))
    # a non-finite output (an input so large the arithmetic overflows) is refused, torque held
    a_before = ctl.a
    t1 = ctl.step(q, np.array([1e200, 1e200]), xd, vd, ad)
    assert ctl.status == STATUS["ERR_OUTPUT"] and np.array_equal(t1, tau) and np.array_equal(ctl.a, a_before)


def test_regeneration_is_byte_identical(cm):
    """The sources of both variants, generated here and in a fresh interpreter (other hash seeds,
    other object ids), are the same bytes."""
    import hashlib
    import json
    here = {law: {k: hashlib.sha256(v.encode()).hexdigest() for k, v in cartesian_sources(cm, law).items()}
            for law in ("cartesian-a", "cartesian-b")}
    code = ("import hashlib, json; from roboadapt.codegen.cartesian_c import cartesian_sources; "
            "from roboadapt.symbolic.cartesian import CartesianModel, parse_task; "
            "from roboadapt.symbolic.description import load; from roboadapt.symbolic.model import build_model; "
            f"r = load({str(ROBOT)!r}); cm = CartesianModel(build_model(r), parse_task(r, {cm.task.spec!r})); "
            "print(json.dumps({law: {k: hashlib.sha256(v.encode()).hexdigest() for k, v in "
            "cartesian_sources(cm, law).items()} for law in ('cartesian-a', 'cartesian-b')}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         env={**__import__("os").environ, "PYTHONHASHSEED": "123"})
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == here


def test_task_errors_name_the_field():
    r = load(ROBOT)
    for spec, words in (("link9:1,0", "unknown body 'link9'"), ("link2:1,x", "component 2 'x' is not a number"),
                        ("link2:1,0,0.5", "z = 0"), ("link2:1", r"1 component\(s\)"), ("", "empty")):
        with pytest.raises(TaskError, match=words):
            parse_task(r, spec)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "roboadapt", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


def test_cli_generate_cartesian(tmp_path):
    out = tmp_path / "gen"
    r = _cli("generate", str(ROBOT), "--law", "cartesian-b", "--task", "link2:1,0", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "proof cartesian_Hcdot_minus_2Cc_skew_symmetric: holds (exact)" in r.stderr
    assert (out / "two_link_payload_cartesian_b.c").is_file()
    assert "cartesian-controller two_link_payload_cartesian_b: law cartesian-b, task link2:1.0,0.0,0.0" in \
        (out / "MANIFEST.txt").read_text()
    mk = subprocess.run(["make", "-s"], cwd=out, capture_output=True, text=True, timeout=600)
    assert mk.returncode == 0, mk.stderr
    for args, words in ((["--task", "nowhere"], "--task: unknown body"), ([], "--task: required"),
                        (["--task", "link2:1,0", "--adaptation", "bogus"], "--adaptation")):
        bad = tmp_path / "bad"
        r = _cli("generate", str(ROBOT), "--law", "cartesian-a", *args, "--out", str(bad), cwd=tmp_path)
        assert r.returncode == 2 and words in r.stderr and not bad.exists(), r.stderr
    r = _cli("generate", str(ROOT / "robots" / "panda.yaml"), "--law", "cartesian-b", "--task", "load",
             "--out", str(tmp_path / "p"), cwd=tmp_path)
    assert r.returncode == 2 and "non-redundant" in r.stderr and not (tmp_path / "p").exists()


def test_a_task_larger_than_the_arm_is_refused():
    """k > n: J W⁻¹ Jᵀ is singular everywhere, the law would be damped at every sample."""
    from roboadapt.symbolic.cartesian import CartesianModel, TaskError, parse_task
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.model import build_model
    robot = load(ROOT / "robots" / "one_link.yaml")
    with pytest.raises(TaskError, match="needs at least 2 joints"):
        CartesianModel(build_model(robot), parse_task(robot, "link:1,0"))


@pytest.mark.parametrize("holds,code", [(False, 1), (None, 3)])
def test_generate_cartesian_b_refuses_when_a_proof_fails(tmp_path, monkeypatch, capsys, holds, code):
    """A proof that does not hold (exit 1) or is not decided (exit 3): a message naming it, nothing written."""
    from roboadapt.runtime.cli import main
    from roboadapt.symbolic import cartesian
    from roboadapt.symbolic.checks import CheckResult
    monkeypatch.setattr(cartesian, "prove", lambda cm, *a, **k: [
        CheckResult("cartesian_Hcdot_minus_2Cc_skew_symmetric", holds, "exact", "forced by the test")])
    out = tmp_path / "gb"
    rc = main(["generate", str(ROOT / "robots" / "cartesian" / "two_link_payload.yaml"), "--law", "cartesian-b",
               "--task", "link2:1,0", "--out", str(out), "--quiet"])
    assert rc == code and not out.exists()
    assert "proof cartesian_Hcdot_minus_2Cc_skew_symmetric" in capsys.readouterr().err
