"""Adaptation laws of the Cartesian controllers beyond the gradient law: the dead zone (§5.3) and the
parameter bounds (§5.4) in both variants, the generated C against Python (statuses included),
each rule against its definition written out here, and the init codes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from roboadapt.runtime.cartesian_control import (INIT, STATUS, Circle, CompiledCartesian, ReferenceCartesian,
                                                 build_library, closed_loop, default_config, init_code)
from roboadapt.symbolic.cartesian import CartesianModel, parse_task
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "robots" / "cartesian" / "two_link_payload.yaml"


@pytest.fixture(scope="module")
def cm():
    r = load(ROBOT)
    return CartesianModel(build_model(r), parse_task(r, "link2:1,0"))


@pytest.fixture(scope="module")
def lib(cm):
    return build_library(cm)


def _fk(q):
    return np.array([np.cos(q[0]) + np.cos(q[0] + q[1]), np.sin(q[0]) + np.sin(q[0] + q[1])])


def _state(rng):
    q = np.array([rng.uniform(-np.pi, np.pi), rng.choice([-1, 1]) * rng.uniform(0.4, 2.6)])
    return q, rng.normal(size=2)


@pytest.mark.parametrize("law", ["cartesian-a", "cartesian-b"])
def test_dead_zone_and_bounds_C_matches_python(cm, lib, law):
    rng = np.random.default_rng(11)
    m = cm.model.m
    cfg = default_config(cm, law, lam=7.0, kd=15.0, gamma=50.0, mu0=0.1, w_min=0.3)
    cfg["deadzone"] = np.array([0.3, 0.6])
    cfg["use_bounds"] = 1
    a0 = cm.model.base.nominal.copy()
    cfg["a_min"] = a0 - 0.01
    cfg["a_max"] = np.where(np.arange(m) % 2 == 0, a0 + 0.01, np.inf)
    py, c = ReferenceCartesian(cm, law, cfg, a0), CompiledCartesian(lib, cm, law, cfg, a0)
    seen = set()
    for k in range(80):
        q, qd = _state(rng)
        if k % 7 == 0:
            q[1] = rng.uniform(-0.2, 0.2)
        xd, vd, ad = _fk(q) + rng.normal(scale=0.05, size=2), rng.normal(size=2), rng.normal(size=2)
        tp, tc = py.step(q, qd, xd, vd, ad), c.step(q, qd, xd, vd, ad)
        assert c.status == py.status
        seen.add(py.status)
        assert np.allclose(tc, tp, rtol=1e-12, atol=1e-12)
        assert np.allclose(c.a, py.a, rtol=1e-12, atol=1e-12)
        assert np.all(py.a >= cfg["a_min"][:m]) and np.all(py.a <= cfg["a_max"][:m])
    assert {STATUS["OK"] | STATUS["AT_BOUND"], STATUS["DAMPED"] | STATUS["AT_BOUND"]} <= seen


@pytest.mark.parametrize("law", ["cartesian-a", "cartesian-b"])
def test_dead_zone_is_the_gradient_law_on_s_delta(cm, law):
    """One step with a dead zone: â moves by −ΔΓ·Yᵀs_Δ where s_Δ zeroes the components of s below the
    dead zone; the direction is computed here with the model's Yᵀ(·) and the undamped law's q̇_r, q̈_r
    (variant A) or Yᵀ(J⁻¹ s_Δ) (variant B), and τ is unchanged by the dead zone."""
    m = cm.model
    Yts = m.function("Yts")
    kin = cm.kinematics()
    rng = np.random.default_rng(12)
    for _ in range(10):
        q, qd = _state(rng)
        xd, vd, ad = _fk(q) + rng.normal(scale=0.05, size=2), rng.normal(size=2), rng.normal(size=2)
        cfg = default_config(cm, law, lam=5.0, kd=10.0, gamma=1.0, mu0=0.01, w_min=1e-4)
        base = ReferenceCartesian(cm, law, cfg, m.base.nominal)
        tau0 = base.step(q, qd, xd, vd, ad)
        s = base.s
        dz = np.array([abs(s[0]) * 1.5, abs(s[1]) * 0.5])      # the first component in the dead zone
        cfg2 = {**cfg, "deadzone": dz}
        ref = ReferenceCartesian(cm, law, cfg2, m.base.nominal)
        tau = ref.step(q, qd, xd, vd, ad)
        assert np.array_equal(tau, tau0)
        sd = np.array([0.0, s[1]])
        x, J, Jdqd = (np.array(v, dtype=float) for v in kin(q, qd))
        Ji = np.linalg.inv(J)
        if law == "cartesian-a":
            out = ref.fn(q, qd, xd, vd, ad, m.base.nominal, cfg["Lambda"], cfg["Kd"], cfg["mu0"], cfg["w_min"],
                         cfg["winv"], 0.0, np.zeros(2), dz)
            qdr, qddr = (np.array(o).ravel() for o in out[6:8])
            direction = np.array(Yts(q, qd, qdr, qddr, sd)).ravel()
        else:
            xdr = vd - cfg["Lambda"] @ (x.ravel() - xd)
            xddr = ad - cfg["Lambda"] @ (J @ qd - vd)
            qdr = Ji @ xdr
            qddr = Ji @ (xddr - _jdot(kin, q, qd) @ qdr)
            direction = np.array(Yts(q, qd, qdr, qddr, Ji @ sd)).ravel()
        assert np.allclose(ref.a, m.base.nominal - cfg["dt"] * direction, rtol=1e-9, atol=1e-12)


def _jdot(kin, q, qd, h=1e-6):
    return (np.array(kin(q + h * qd, qd)[1]) - np.array(kin(q - h * qd, qd)[1])) / (2 * h)


def test_init_codes_of_dead_zone_and_bounds(cm, lib):
    law = "cartesian-b"
    good = default_config(cm, law)
    m = cm.model.m
    cases = {"EINIT_NEGATIVE": {"deadzone": np.array([0.1, -0.1])},
             "EINIT_BOUNDS": {"use_bounds": 1, "a_min": np.ones(m), "a_max": np.zeros(m)},
             "EINIT_NONFINITE": {"a_min": np.full(m, np.nan)}}
    for name, change in cases.items():
        cfg = {**good, **change}
        assert init_code(cm, law, cfg) == INIT[name], name
        with pytest.raises(ValueError, match=name):
            CompiledCartesian(lib, cm, law, cfg)
        with pytest.raises(ValueError, match=name):
            ReferenceCartesian(cm, law, cfg)
    # ±inf bounds are accepted (no bound), and a_min > a_max is fine while use_bounds = 0
    assert init_code(cm, law, {**good, "use_bounds": 1}) == 0
    assert init_code(cm, law, {**good, "a_min": np.ones(m), "a_max": np.zeros(m)}) == 0


def test_bounds_hold_the_mass_estimate_in_the_closed_loop(cm, lib):
    """The payload mass (true 1.5 kg) with an upper bound of 1.0 kg: the estimate stops at 1.0 (status
    AT_BOUND from then on in some samples) while without the bound it passes 1.0."""
    m = cm.model
    pi = m.pi_nominal.copy()
    names = [p.name for p in m.params]
    pi[names.index("m_load")] = 1.5
    circle = Circle(center=np.array([1.0, 0.8]), radius=0.4, omega=3.0)
    for bounded in (False, True):
        cfg = default_config(cm, "cartesian-a", lam=10.0, kd=20.0, gamma=[2.0, 5.0, 5.0, 5.0], mu0=0.05,
                             w_min=0.05)
        a0 = m.base.nominal.copy()
        i_mass = int(np.argmax(np.abs(_true(cm, pi) - a0)))
        if bounded:
            cfg["use_bounds"] = 1
            cfg["a_max"] = np.full(max(m.m, 1), np.inf)
            cfg["a_max"][i_mass] = 1.0
        ctl = CompiledCartesian(lib, cm, "cartesian-a", cfg, a0)
        log = closed_loop(cm, ctl, circle, pi, 6.0, 1e-3, q0=np.array([0.3, 1.2]), every=20)
        if not bounded:
            assert log.a_hat[:, i_mass].max() > 1.2
        else:
            assert log.a_hat[:, i_mass].max() <= 1.0 + 1e-15
            assert abs(log.a_hat[-1, i_mass] - 1.0) < 1e-12
            assert np.any(log.status & STATUS["AT_BOUND"])


def _true(cm, pi):
    from roboadapt.runtime.cartesian_control import true_base
    return true_base(cm, pi)


# ------------------------------------------------------------------------------ variant A, joint-space adaptations

JOINT_ADS = ("composite-cg", "composite-bgf", "pi")


def _joint(ad):
    j = {"Kd": 20 * np.eye(2), "Gamma": np.diag([2.0, 5.0, 5.0, 5.0]), "lambda_f": 20.0, "lambda0": 0.5, "k0": 50.0}
    if ad == "pi":
        j["Gamma1"] = 0.1 * np.eye(4)
    return j


@pytest.fixture(scope="module")
def jlib(cm):
    from roboadapt.runtime.cartesian_control import build_joint_library
    return build_joint_library(cm, JOINT_ADS)


@pytest.mark.parametrize("ad", JOINT_ADS)
def test_joint_adaptation_C_matches_python(cm, jlib, ad):
    from roboadapt.runtime.cartesian_control import CompiledCartesianJoint, ReferenceCartesianJoint, joint_config
    m = cm.model
    cfg = joint_config(cm, ad, lam=7.0, mu0=0.1, w_min=0.3, joint=_joint(ad))
    py, c = ReferenceCartesianJoint(cm, ad, cfg, m.base.nominal), CompiledCartesianJoint(jlib, cm, ad, cfg, m.base.nominal)
    rng = np.random.default_rng(13)
    seen = set()
    for k in range(60):
        q, qd = _state(rng)
        if k % 6 == 0:
            q[1] = rng.uniform(-0.2, 0.2)
        xd, vd, ad_ = _fk(q) + rng.normal(scale=0.05, size=2), rng.normal(size=2), rng.normal(size=2)
        if k == 30:      # a measured torque from here on, in both
            tm = rng.normal(size=2)
            assert py.set_measured_torque(tm) == c.set_measured_torque(tm) == 0
        tp, tc = py.step(k * 1e-3, q, qd, xd, vd, ad_), c.step(k * 1e-3, q, qd, xd, vd, ad_)
        assert c.status == py.status
        seen.add(py.status)
        assert np.allclose(tc, tp, rtol=1e-12, atol=1e-12)
        assert np.allclose(c.a, py.a, rtol=1e-12, atol=1e-12)
        assert np.allclose(c.s, py.s, rtol=1e-12, atol=1e-12)
    assert {STATUS["OK"], STATUS["DAMPED"]} <= seen
    a_before, held_c, held_p = c.a, tc, tp
    bad = np.array([np.nan, 0.0])
    tc, tp = c.step(1.0, bad, qd, xd, vd, ad_), py.step(1.0, bad, qd, xd, vd, ad_)
    assert c.status == py.status == STATUS["ERR_INPUT"]
    assert np.array_equal(tc, held_c) and np.array_equal(tp, held_p) and np.array_equal(c.a, a_before)


def test_joint_adaptation_equals_the_joint_space_law_fed_by_hand(cm):
    """Second method: the joint-space truth model with another Λ (3I), fed q̇_r = J⁻¹(ẋ_d − Λx̃),
    q̈_r = J⁻¹(ẍ_d − Λ(Jq̇ − ẋ_d) − J̇q̇_r) written out here (J̇ by central differences): the same τ
    and â over a run of samples."""
    from roboadapt.runtime.cartesian_control import ReferenceCartesianJoint, joint_config
    from roboadapt.runtime.reference import ReferenceController
    m, kin = cm.model, cm.kinematics()
    ad = "composite-cg"
    cfg = joint_config(cm, ad, lam=6.0, mu0=0.01, w_min=1e-4, joint=_joint(ad))
    ref = ReferenceCartesianJoint(cm, ad, cfg, m.base.nominal)
    hand = ReferenceController(m, "slotine-li", ad, {**_joint(ad), "dt": 1e-3, "Lambda": 3 * np.eye(2)},
                               m.base.nominal)
    rng = np.random.default_rng(14)
    q, qd = np.array([0.4, 1.3]), np.array([0.2, -0.3])
    for k in range(40):
        q, qd = q + 1e-3 * qd, qd + 1e-3 * rng.normal(size=2)
        xd, vd, ad_ = _fk(q) + 0.01 * rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        x, J, _ = (np.array(v, dtype=float) for v in kin(q, qd))
        Ji = np.linalg.inv(J)
        Lam = cfg["Lambda"]
        qdr = Ji @ (vd - Lam @ (x.ravel() - xd))
        qddr = Ji @ (ad_ - Lam @ (J @ qd - vd) - _jdot(kin, q, qd) @ qdr)
        t1 = ref.step(k * 1e-3, q, qd, xd, vd, ad_)
        t2 = hand.step(k * 1e-3, q, qd, q, qdr, qddr + 3 * (qd - qdr))
        assert ref.status == hand.status == 0
        assert np.allclose(t1, t2, rtol=1e-6, atol=1e-6)
        assert np.allclose(ref.a, hand.a, rtol=1e-6, atol=1e-9)


def test_joint_adaptation_tracks_and_identifies_the_payload(cm, jlib):
    """Composite BGF on the planar circle (payload 1.5 kg, guess 0.2 kg): x̃ → sub-millimetre and every
    base parameter to within 1 % of its range (the prediction error identifies what the gradient law leaves)."""
    from roboadapt.runtime.cartesian_control import CompiledCartesianJoint, TimedController, joint_config
    m = cm.model
    pi = m.pi_nominal.copy()
    pi[[p.name for p in m.params].index("m_load")] = 1.5
    cfg = joint_config(cm, "composite-bgf", lam=10.0, joint=_joint("composite-bgf"))
    ctl = TimedController(CompiledCartesianJoint(jlib, cm, "composite-bgf", cfg, m.base.nominal), 1e-3)
    log = closed_loop(cm, ctl, Circle(center=np.array([1.0, 0.8]), radius=0.4, omega=3.0), pi, 10.0, 1e-3,
                      q0=np.array([0.3, 1.2]), every=10)
    e = np.linalg.norm(log.x_err, axis=1)
    assert e[log.t < 2].max() > 5e-3 and e[log.t > 8].max() < 5e-4
    assert np.abs(log.a_hat[-1] - log.a_true).max() < 0.01 * np.abs(log.a_true - m.base.nominal).max()
    assert np.all(log.status >= 0)


def test_joint_adaptation_init_codes(cm, jlib):
    from roboadapt.codegen.cartesian_c import JOINT_OFFSET
    from roboadapt.codegen.controller_c import INIT_CODES as JOINT_INIT
    from roboadapt.runtime.cartesian_control import (CompiledCartesianJoint, ReferenceCartesianJoint, joint_config,
                                                     joint_init_code)
    ad = "composite-cg"
    good = joint_config(cm, ad, joint=_joint(ad))
    jgamma = next(v for nm, v, _, _ in JOINT_INIT if nm == "EINIT_GAMMA")
    jlf = next(v for nm, v, _, _ in JOINT_INIT if nm == "EINIT_LAMBDA_F")
    cases = [({"Lambda": -np.eye(2)}, INIT["EINIT_LAMBDA"]), ({"mu0": 0.0}, INIT["EINIT_DAMPING"]),
             ({"joint": {**_joint(ad), "Gamma": -np.eye(4)}}, JOINT_OFFSET + jgamma),
             ({"joint": {**_joint(ad), "lambda_f": 0.0}}, JOINT_OFFSET + jlf)]
    for change, code in cases:
        cfg = {**good, **change}
        assert joint_init_code(cm, ad, cfg) == code
        with pytest.raises(ValueError, match=f"code {code}"):
            CompiledCartesianJoint(jlib, cm, ad, cfg)
        with pytest.raises(ValueError, match=f"code {code}"):
            ReferenceCartesianJoint(cm, ad, cfg)
    # the joint config's own Lambda is ignored (replaced by I): a non-SPD one is accepted
    assert joint_init_code(cm, ad, {**good, "joint": {**_joint(ad), "Lambda": -np.eye(2)}}) == 0


def test_cli_joint_adaptation(tmp_path):
    import subprocess
    import sys

    def cli(*a):
        return subprocess.run([sys.executable, "-m", "roboadapt", *a], capture_output=True, text=True, cwd=tmp_path,
                              timeout=600)
    out = tmp_path / "gen"
    r = cli("generate", str(ROBOT), "--law", "cartesian-a", "--adaptation", "composite-cg", "--task", "link2:1,0",
            "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert (out / "two_link_payload_cartesian_a_composite_cg.c").is_file()
    assert (out / "two_link_payload_slotine_li_composite_cg.c").is_file()
    assert "law cartesian-a, adaptation composite-cg" in (out / "MANIFEST.txt").read_text()
    mk = subprocess.run(["make", "-s"], cwd=out, capture_output=True, text=True, timeout=600)
    assert mk.returncode == 0, mk.stderr
    bad = tmp_path / "bad"
    r = cli("generate", str(ROBOT), "--law", "cartesian-b", "--adaptation", "composite-cg", "--task", "link2:1,0",
            "--out", str(bad))
    assert r.returncode == 2 and "not available with cartesian-b" in r.stderr and not bad.exists()


def test_joint_adaptation_on_the_redundant_panda():
    """The wrapper with the null-space kernel (n = 7, k = 3) and composite CG: C = Python to 1e-12."""
    from roboadapt.runtime import studies_cartesian as S
    from roboadapt.runtime.cartesian_control import (CompiledCartesianJoint, ReferenceCartesianJoint,
                                                     build_joint_library, joint_config)
    cm = S.panda_model()
    m = cm.model
    lib = build_joint_library(cm, ("composite-cg",))
    joint = {"Kd": 10 * np.eye(7), "Gamma": np.diag(S.PANDA_GAMMA), "lambda_f": 20.0}
    cfg = joint_config(cm, "composite-cg", lam=5.0, mu0=0.02, w_min=0.01, k_null=2.0, q_null=S.PANDA_Q0, joint=joint)
    py = ReferenceCartesianJoint(cm, "composite-cg", cfg, m.base.nominal)
    c = CompiledCartesianJoint(lib, cm, "composite-cg", cfg, m.base.nominal)
    rng = np.random.default_rng(15)
    kin = cm.kinematics()
    for k in range(20):
        q, qd = S.PANDA_Q0 + rng.uniform(-0.3, 0.3, 7), rng.normal(size=7)
        x = np.array(kin(q, qd)[0]).ravel()
        args = (q, qd, x + rng.normal(scale=0.02, size=3), rng.normal(size=3), rng.normal(size=3))
        tp, tc = py.step(k * 1e-3, *args), c.step(k * 1e-3, *args)
        assert c.status == py.status == 0
        assert np.allclose(tc, tp, rtol=1e-12, atol=1e-12) and np.allclose(c.a, py.a, rtol=1e-12, atol=1e-12)
