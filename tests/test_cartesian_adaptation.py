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
