"""The first closed loop of a constrained mechanism (thesis §8.4.1): one arm turning a crank.

The controller works on the reduced model in θ (symbolic/integrated.py); the plant is MuJoCo
integrating every joint of the four-bar arm and the crank, with the grip and the arm's own
parallelogram as soft equality constraints (runtime/mujoco_mechanism.py).  Thresholds are
derived from what the plant's constraint softness and the controller's zero-order hold allow
(docs/mechanism-control.md, "Measured").
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

from roboadapt.runtime.mechanism_control import (AdaptiveTheta, MechanismController, ThetaModel,  # noqa: E402
                                                 min_norm_certificate, resolve_torque, torque_weights)
from roboadapt.runtime.mechanism_sim import crank_inertia_index, integrated, run_mechanism, sinusoid  # noqa: E402
from roboadapt.runtime.mujoco_mechanism import MujocoMechanism  # noqa: E402
from roboadapt.runtime.mujoco_plant import LOOP_SOLIMP, LOOP_SOLREF  # noqa: E402
from roboadapt.symbolic.mechanism import grip_functions  # noqa: E402

ROOT = Path(__file__).resolve().parents[1] / "robots" / "mechanisms"
FOURBAR = ROOT / "fourbar_crank.yaml"
TWO_ARMS = ROOT / "two_arms_crank.yaml"
I_TRUE = 0.08                       # the plant's crank inertia; the document's nominal is 0.05
THETA_D = sinusoid(0.0, 1.0, 2.0)   # θ_d = sin 2t: θ̈_d ≠ 0 most of the time, so I_c is excited
RATE = 500.0
ADAPTIVE = {"Lambda": 10.0, "Kd": 1.0, "Gamma": 1.0}
CT = {"K1": 20.0, "K2": 100.0}      # double pole at −10 rad/s


@pytest.fixture(scope="module")
def im():
    return integrated(FOURBAR)


@pytest.fixture(scope="module")
def adaptive_run():
    return run_mechanism(FOURBAR, "adaptive", ADAPTIVE, THETA_D, I_c_true=I_TRUE, duration=6.0, rate=RATE,
                         theta0=[0.1])


def _leak_bound(pl, radius):
    """(1 − d)·‖J q̈_unconstrained‖∞ / r: the part of the unconstrained constraint acceleration a soft
    constraint of impedance d lets through, as a crank angular acceleration."""
    d = pl.data
    J = np.array(d.efc_J).reshape(d.nefc, pl.model.nv)
    return (1 - LOOP_SOLIMP[0]) * np.abs(J @ d.qacc_smooth).max() / radius


# ----------------------------------------------------------------------------- (a) plant vs. model


@pytest.mark.parametrize("path, radius", [(FOURBAR, 0.1), (TWO_ARMS, 0.3)])
def test_mujoco_theta_acceleration_equals_integrated_model(path, radius):
    """From a consistent state (q = Q(θ), q̇ = Zθ̇) and random joint torques τ, MuJoCo's crank θ̈
    equals M⁻¹(Zᵀτ − C_θθ̇ − g_θ − F_θ) of the integrated model (eq. 8-3/8-4), to the soft
    constraint's leak: the error is below (1 − d)·‖J q̈₀‖/r, it scales with (1 − d) (×10 from
    d = 0.9999 to 0.999), and extrapolated to a hard constraint (d → 1) it is below 1e-4."""
    im = integrated(path)
    tm = ThetaModel(im)
    soft = MujocoMechanism(im, theta0=[0.0], solimp=(0.999, 0.999, 0.001))
    hard = MujocoMechanism(im, theta0=[0.0])
    rng = np.random.default_rng(7)
    for _ in range(6):
        th = rng.uniform(-np.pi, np.pi, 1)
        thd = rng.normal(size=1) * 2
        tau = rng.normal(size=hard.n) * 2
        errs = []
        for pl in (hard, soft):
            pl.set_state(th, thd)
            assert pl.grip_violation() < 1e-12 and pl.loop_violation() < 1e-12
            pl.forward(tau)
            model = tm.accel(pl.q, th, pl.thetad, tau, im.pi_nominal)
            errs.append(float(pl.thetadd[0] - model[0]))
        assert abs(errs[0]) <= _leak_bound(hard, radius), errs
        assert 9.0 < errs[1] / errs[0] < 11.0, errs
        extrapolated = (10 * errs[0] - errs[1]) / 9
        assert abs(extrapolated) < 1e-4 * max(1.0, abs(model[0])), (errs, model)


# ----------------------------------------------------------------------------- (b) adaptive


def test_adaptive_theta_controller_tracks_and_learns_I_c(adaptive_run, im):
    """§8.4.1 with unknown I_c (true 0.08, nominal 0.05): θ̃ → small and Î_c → I_c.

    Thresholds from the measured run (500 Hz): the last second's |θ̃| is 7.5e-5 rad and Î_c stays
    within 0.31 % of I_c over the last 2 s; both halve at 1000 Hz (the zero-order hold's first-order
    error), so the limits are 4× / 3× the measured values.  Without adaptation (Γ = 0) the last
    second's |θ̃| is 1.2e-2 rad: the controller's learning is what makes the error small."""
    r = adaptive_run
    m = r.metrics
    assert crank_inertia_index(im) == 0 and m["I_c_true"] == I_TRUE
    assert m["theta_err_peak"] == pytest.approx(0.1, abs=1e-9)      # the initial error
    assert m["theta_err_tail_max"] < 3e-4
    last = r.t >= r.t[-1] - 2.0
    a = r.a_hat[:, 0]
    assert a[0] == pytest.approx(0.05)
    assert np.abs(a[last] - I_TRUE).max() < 0.01 * I_TRUE
    assert abs(m["I_c_hat_final"] - I_TRUE) < 0.01 * I_TRUE
    # the plant's own hinge angle agrees with the θ the controller computed from the joints
    assert np.abs(r.theta - r.theta_plant).max() < 1e-5
    assert m["violation_max"] < 1e-8
    assert max(m["tau_peak_over_limit"]) < 1.0


def test_without_adaptation_the_error_stays_large():
    r = run_mechanism(FOURBAR, "adaptive", {**ADAPTIVE, "Gamma": 0.0}, THETA_D, I_c_true=I_TRUE, duration=4.0,
                      rate=RATE, theta0=[0.1])
    assert r.metrics["theta_err_tail_max"] > 5e-3
    assert r.a_hat[-1, 0] == pytest.approx(0.05)


def test_adaptation_bounds_hold():
    r = run_mechanism(FOURBAR, "adaptive", {**ADAPTIVE, "a_min": [0.0], "a_max": [0.07]}, THETA_D,
                      I_c_true=I_TRUE, duration=2.0, rate=RATE, theta0=[0.1])
    assert r.a_hat.max() <= 0.07 + 1e-15 and r.a_hat[-1, 0] == pytest.approx(0.07)


# ----------------------------------------------------------------------------- (c) computed torque


def test_computed_torque_in_theta_with_the_exact_model_tracks(im):
    """Eq. 8-17 with the plant's true parameters: θ̃ decays with the double pole at −10 rad/s from
    0.1 rad; the last second's |θ̃| is 7.1e-5 rad at 500 Hz (3.5e-5 at 1000 Hz: zero-order hold).
    With the nominal (wrong) I_c the same law leaves 2e-2 rad."""
    exact = run_mechanism(FOURBAR, "computed-torque", CT, THETA_D, I_c_true=I_TRUE, duration=3.0, rate=RATE,
                          theta0=[0.1])
    assert exact.metrics["theta_err_tail_max"] < 3e-4
    t = exact.t
    err = np.abs(exact.theta - exact.theta_d)[:, 0]
    assert err[np.searchsorted(t, 0.5)] < 0.1 * 6 * np.exp(-5) * 1.5       # ≈ 0.1 (1 + 10t) e^{−10t}
    wrong = run_mechanism(FOURBAR, "computed-torque", CT, THETA_D, I_c_true=I_TRUE, duration=3.0, rate=RATE,
                          theta0=[0.1], pi_controller=im.pi_nominal)
    assert wrong.metrics["theta_err_tail_max"] > 30 * exact.metrics["theta_err_tail_max"]


# ----------------------------------------------------------------------------- (d) torque minimization


def test_commanded_torque_is_the_weighted_minimum_norm_solution(adaptive_run):
    """Every certified sample of the closed loop: Zᵀτ = F to 1e-12, NᵀQτ = 0 (the optimality
    condition, so every other solution τ + Nw costs wᵀNᵀQNw more), and random null-space
    perturbations indeed cost more."""
    m = adaptive_run.metrics
    assert len(adaptive_run.certificates) > 100
    assert m["min_norm_residual_max"] < 1e-12
    assert m["min_norm_kkt_max"] < 1e-12
    assert m["min_norm_increase_min"] > 0


def test_resolution_against_a_second_method_and_two_arms():
    """eq. 8-12 against the scaled pseudo-inverse τ = C (ZᵀC)⁺F (C = diag c: minimizing ‖C⁻¹τ‖
    with Zᵀτ = F), on the real stacked Z of two arms on one crank (4 × 1) and a random 6 × 2 Z."""
    im2 = integrated(TWO_ARMS)
    tm2 = ThetaModel(im2)
    rng = np.random.default_rng(3)
    cases = []
    for th in rng.uniform(-np.pi, np.pi, 5):
        q = im2.solve_q([th])
        cases.append((tm2.Z(q, [th]), rng.normal(size=1), rng.uniform(1, 50, 4)))
    cases.append((rng.normal(size=(6, 2)), rng.normal(size=2), rng.uniform(1, 50, 6)))
    for Z, F, c in cases:
        tau = resolve_torque(Z, F, c)
        other = c * (np.linalg.pinv(Z.T * c) @ F)
        assert np.allclose(tau, other, rtol=1e-10, atol=1e-12)
        cert = min_norm_certificate(Z, F, tau, c, trials=200, rng=rng)
        assert cert["residual"] < 1e-12 and cert["kkt"] < 1e-12 and cert["min_increase"] > 0
        assert cert["null_dim"] == Z.shape[0] - Z.shape[1]
        # a solution that ignores the weights (plain pseudo-inverse) is never cheaper
        plain = np.linalg.pinv(Z.T) @ F
        assert np.sum((plain / c) ** 2) >= np.sum((tau / c) ** 2) * (1 - 1e-12)
    # eq. 8-12 shifts load away from the weaker actuator: lower one arm's limits, its share drops
    Z, F, c = cases[0]
    weak = c.copy()
    weak[:2] /= 10
    share = lambda t: np.abs(t[:2]).sum() / np.abs(t).sum()  # noqa: E731
    assert share(resolve_torque(Z, F, weak)) < share(resolve_torque(Z, F, c))


def test_torque_weights_need_limits(im):
    assert torque_weights(im).tolist() == [9.0, 9.0]
    pr = im.mech.robots[0]
    old = pr.robot.coordinates[1].torque_limit
    try:
        pr.robot.coordinates[1].torque_limit = None
        with pytest.raises(ValueError, match=r"robots\[0\] \(arm\) coordinates\[1\]\.torque_limit"):
            torque_weights(im)
    finally:
        pr.robot.coordinates[1].torque_limit = old


def test_bad_arguments_are_named(im):
    with pytest.raises(ValueError, match="law"):
        run_mechanism(FOURBAR, "pd", {}, THETA_D, duration=0.1)
    with pytest.raises(ValueError, match="I_link"):
        MujocoMechanism(im, env={"I_link": 1.0})
    pl = MujocoMechanism(im, theta0=[0.0])
    with pytest.raises(ValueError, match="tau"):
        pl.forward(np.zeros(3))
    with pytest.raises(ValueError, match=r"gains\.Lambda"):
        AdaptiveTheta(ThetaModel(im), np.eye(2), 1.0, 1.0)
    with pytest.raises(ValueError, match="substeps"):
        pl.advance(np.zeros(2), 0.002, 1)
    with pytest.raises(ValueError, match=r"constraints: .*cranks only"):
        MujocoMechanism(integrated(ROOT / "two_link_line.yaml"))


# ----------------------------------------------------------------------------- (e) handle force


def test_handle_force_agrees_with_the_arm_dynamics(im, adaptive_run):
    """The force MuJoCo's grip constraint transmits (efc_force) equals the one the arm's own
    dynamics imply, Jᵀf = τ − Hq̈ − Cq̇ − g − F(q̇) with q̈ from the plant.

    Tolerance from the constraint stiffness: the arm model assumes rigid closures; MuJoCo's soft
    equalities (solref 1 ms, d = 0.9999) carry a residual constraint acceleration of at most
    k|r| + b|ṙ| (k = 1/(d² t_c²), b = 2/(d t_c), r, ṙ the equality rows' efc_pos, efc_vel), which
    at the grip costs at most m_eff·(k|r| + b|ṙ|), m_eff the largest eigenvalue of (J H⁻¹ Jᵀ)⁻¹.
    That bound holds after 10 ms (10 time constants; at a freshly set state the leak (1 − d)a₀
    dominates instead).  On the run's records the error is also below 1e-3 of the peak force."""
    t = im.terms[0]
    model = t.model
    pi = model.pi_nominal
    H, C, g, Ff = (model.function(k) for k in ("H", "C", "g", "F"))
    grip = grip_functions(im.mech, im.mech.constraints[0].grips[0])

    def implied(q, qd, qdd, tau):
        rhs = (tau - np.array(H(q, pi)) @ qdd - np.array(C(q, qd, pi)) @ qd - np.array(g(q, pi)).ravel()
               - np.array(Ff(qd, pi)).ravel())
        J = grip(q)[1]
        return np.linalg.solve(J.T, rhs), J

    # convention: the grip rows' Jacobian is J(robot site) − J(handle site), world frame
    tm = ThetaModel(im)
    pl = MujocoMechanism(im, theta0=[0.1], env={"I_crank": I_TRUE})
    import mujoco
    J_rows, f_rows = pl.grip_rows(0)
    ja, jb = np.zeros((3, pl.model.nv)), np.zeros((3, pl.model.nv))
    mujoco.mj_jacSite(pl.model, pl.data, ja, None, pl.model.site("arm_grip_crank").id)
    mujoco.mj_jacSite(pl.model, pl.data, jb, None, pl.model.site("env_crank_handle").id)
    assert np.allclose(J_rows, ja - jb, atol=1e-12)

    ctl = MechanismController(tm, AdaptiveTheta(tm, ADAPTIVE["Lambda"], ADAPTIVE["Kd"], ADAPTIVE["Gamma"]), 1 / RATE)
    k_c = 1 / (LOOP_SOLIMP[1] ** 2 * LOOP_SOLREF[0] ** 2 * LOOP_SOLREF[1] ** 2)
    b_c = 2 / (LOOP_SOLIMP[1] * LOOP_SOLREF[0])
    worst = 0.0
    for i in range(int(RATE)):
        q, qd = pl.q, pl.qd
        tau = ctl.step(q, qd, *THETA_D(i / RATE))
        pl.forward(tau)
        if i >= 5:
            f, J = implied(q, qd, pl.qdd, tau)
            err = np.linalg.norm(f - pl.handle_forces()[0][:2])
            Hm = np.array(H(q, pi))
            m_eff = np.linalg.eigvalsh(np.linalg.inv(J @ np.linalg.solve(Hm, J.T))).max()
            d = pl.data
            bound = m_eff * (k_c * np.abs(d.efc_pos).max() + b_c * np.abs(d.efc_vel).max())
            assert err <= bound, (i, err, bound)
            worst = max(worst, err / np.linalg.norm(f))
        pl.advance(tau, 1 / RATE, 4)
    assert worst < 1e-3

    r = adaptive_run
    fmax = np.linalg.norm(r.handle_force, axis=2).max()
    assert fmax == r.metrics["handle_force_max"] and fmax > 1.0
    errs = [np.linalg.norm(implied(r.q[k], r.qd[k], r.qdd[k], r.tau[k])[0] - r.handle_force[k, 0, :2])
            for k in range(5, len(r.t), 7)]
    assert max(errs) < 1e-3 * fmax
    assert np.abs(r.handle_force[:, 0, 2]).max() < 1e-9 * fmax      # planar: no out-of-plane force


# ----------------------------------------------------------------------------- the law's form, two arms


def test_crank_adaptation_is_the_thesis_explicit_law(im):
    """§8.4.1: with the arm known, a = (I_c) and Y = θ̈_r (I_c enters M additively, eq. 8-3), so
    eq. 8-10 is the thesis's İ_c = −γ θ̈_r s; one controller step changes Î_c by exactly that."""
    tm = ThetaModel(im)
    rng = np.random.default_rng(5)
    for th in rng.uniform(-np.pi, np.pi, 4):
        q = im.solve_q([th])
        thd, thdr, thddr = rng.normal(size=3)
        Y, _ = tm.regressor(q, [th], [thd], [thdr], [thddr])
        assert Y.shape == (1, 1) and Y[0, 0] == pytest.approx(thddr, rel=1e-12, abs=1e-14)
    law = AdaptiveTheta(tm, 10.0, 1.0, 2.0)
    q = im.solve_q([0.3])
    a0 = law.a.copy()
    th_d, thd_d, thdd_d = np.array([0.25]), np.array([0.4]), np.array([-1.0])
    thd = np.array([0.1])
    law.motion_input(q, np.array([0.3]), thd, thd_d, thdd_d, th_d, 0.002)
    s = (thd - thd_d) + 10.0 * (0.3 - th_d)
    thddr = thdd_d - 10.0 * (thd - thd_d)
    assert law.a[0] - a0[0] == pytest.approx(-0.002 * 2.0 * thddr[0] * s[0], rel=1e-12)


def test_two_arms_on_one_crank_loop():
    """§8.4.2 through the same code (Z stacks both arms, 4 × 1): the adaptive loop tracks and learns
    I_c (true 0.4, nominal 0.2) against MuJoCo with two grips (measured at 500 Hz over 4 s: last
    second |θ̃| 2.2e-4 rad, Î_c within 0.6 % over the last 2 s); each grip reports its own force;
    lowering the right arm's torque limits tenfold moves the load to the left arm (eq. 8-12)."""
    td = sinusoid(0.5, 1.0, 2.0)
    gains = {"Lambda": 10.0, "Kd": 5.0, "Gamma": 5.0}
    r = run_mechanism(TWO_ARMS, "adaptive", gains, td, I_c_true=0.4, duration=4.0, theta0=[0.6], c=[50] * 4)
    m = r.metrics
    assert m["theta_err_tail_max"] < 1e-3
    last = r.t >= r.t[-1] - 2.0
    assert np.abs(r.a_hat[last, 0] - 0.4).max() < 0.02 * 0.4
    assert r.handle_force.shape[1] == 2 and np.linalg.norm(r.handle_force, axis=2).min(axis=0).max() > 0
    assert m["min_norm_residual_max"] < 1e-12 and m["min_norm_kkt_max"] < 1e-12 and m["min_norm_increase_min"] > 0
    weak = run_mechanism(TWO_ARMS, "adaptive", gains, td, I_c_true=0.4, duration=1.0, theta0=[0.6],
                         c=[50, 50, 5, 5])
    k = r.t <= 1.0
    assert np.abs(weak.tau[:, 2:]).max() < 0.2 * np.abs(r.tau[k, 2:]).max()
    assert np.abs(weak.tau[:, :2]).max() > np.abs(r.tau[k, :2]).max()


def test_plant_saturates_at_tau_max(im):
    """``tau_max`` (also through run_mechanism's ``plant_options``) clips the delivered torque: a
    command beyond the limits moves the crank exactly as the clipped command does."""
    sat = MujocoMechanism(im, theta0=[0.2], tau_max=[1.0, 1.0])
    ref = MujocoMechanism(im, theta0=[0.2])
    sat.forward([5.0, -3.0])
    ref.forward([1.0, -1.0])
    assert sat.thetadd[0] == pytest.approx(ref.thetadd[0], rel=1e-12)
    assert np.allclose(sat.data.actuator_force, [1.0, -1.0])
