"""Contour following with force specification (thesis §8.3.2, §8.4.3): the laws against hand
derivations and a second method, and the closed loop against the MuJoCo contact plant."""
from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from roboadapt.runtime.contour_control import ContourConfigError, ContourController, ContourModel
from roboadapt.runtime.mechanism_sim import integrated

pytest.importorskip("mujoco")

LINE = "robots/mechanisms/two_link_line.yaml"
CIRCLE = "robots/mechanisms/two_link_circle.yaml"
CT = {"K1": 20.0, "K2": 100.0}
G = 9.81


@pytest.fixture(scope="module")
def line():
    return ContourModel(integrated(LINE))


@pytest.fixture(scope="module")
def circle():
    return ContourModel(integrated(CIRCLE))


# --------------------------------------------------------------------------- hand model of the two-link arm
# robots/two_link_gravity.yaml: l1 = 1, lc1 = lc2 = 0.5, m1 = m2 = 1, I1 = I2 = 1/12 (about the centres of
# mass), gravity −y; the grip point is 1.0 m along link 2.
L1, L2, LC, M1, M2, I = 1.0, 1.0, 0.5, 1.0, 1.0, 0.0833333333333


def hand_H(q):
    c2 = math.cos(q[1])
    h11 = I + M1 * LC ** 2 + I + M2 * (L1 ** 2 + LC ** 2 + 2 * L1 * LC * c2)
    h12 = I + M2 * (LC ** 2 + L1 * LC * c2)
    return np.array([[h11, h12], [h12, I + M2 * LC ** 2]])


def hand_bias(q, qd):
    h = M2 * L1 * LC * math.sin(q[1])
    c1, c12 = math.cos(q[0]), math.cos(q[0] + q[1])
    cor = np.array([-h * (2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
    grav = np.array([(M1 * LC + M2 * L1) * G * c1 + M2 * LC * G * c12, M2 * LC * G * c12])
    return cor + grav


def hand_point(q, qd):
    """p, J_p and J̇_p q̇ of the grip point, by hand."""
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s12, c12 = math.sin(q[0] + q[1]), math.cos(q[0] + q[1])
    p = np.array([L1 * c1 + L2 * c12, L1 * s1 + L2 * s12])
    J = np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])
    w1, w12 = qd[0], qd[0] + qd[1]
    jdqd = np.array([-L1 * c1 * w1 ** 2 - L2 * c12 * w12 ** 2, -L1 * s1 * w1 ** 2 - L2 * s12 * w12 ** 2])
    return p, J, jdqd


def test_line_model_against_hand_derivation(line):
    """On the line x = 1.2 (direction +y, free space towards −x): A = [d, n] with d = (0, 1), n = (1, 0)
    constant, so J = Aᵀ J_p, M = Aᵀ J_p⁻ᵀ H J_p⁻¹ A and b = Aᵀ J_p⁻ᵀ (bias − H J_p⁻¹ J̇_p q̇) (eq. 8-19),
    with H, bias and the kinematics written by hand, at random states on and off the wall."""
    rng = np.random.default_rng(3)
    A = np.array([[0.0, 1.0], [1.0, 0.0]])          # columns: tangent d, inward normal n
    assert line.mu == pytest.approx(0.1)
    for _ in range(6):
        s = rng.uniform(-0.4, 0.4)
        q = line.im.solve_q([s]) + rng.normal(scale=0.02, size=2)
        qd = rng.normal(size=2)
        sig, y, sigd, yd = line.measure(q, qd, s)
        p, Jp, jdqd = hand_point(q, qd)
        assert sig == pytest.approx(p[1], abs=1e-12) and y == pytest.approx(p[0] - 1.2, abs=1e-12)
        assert [sigd, yd] == pytest.approx(list(A.T @ Jp @ qd), abs=1e-12)
        M, b, J, _ = line.quantities(q, qd, sig, y, sigd, yd, line.pi_nominal)
        Jpi = np.linalg.inv(Jp)
        H = hand_H(q)
        assert np.allclose(J, A.T @ Jp, atol=1e-12)
        assert np.allclose(M, A.T @ Jpi.T @ H @ Jpi @ A, atol=1e-9)
        assert np.allclose(b, A.T @ Jpi.T @ (hand_bias(q, qd) - H @ Jpi @ jdqd), atol=1e-8)


@pytest.mark.parametrize("path", [LINE, CIRCLE])
def test_surface_quantities_equal_the_integrated_model(path):
    """On the surface M₁₁ = ZᵀHZ is the integrated model's M(σ) (eq. 8-3), b₁ = C_θσ̇ + g_θ + F_θ, and
    the adaptive row Y π is M σ̈_r + C_θ σ̇_r + g_θ + F_θ (eq. 8-9), from symbolic/integrated.py."""
    cm = ContourModel(integrated(path))
    im, pi = cm.im, cm.pi_nominal
    rng = np.random.default_rng(5)
    lo, hi = cm.range
    for s in rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo), 5):
        q = im.solve_q([s])
        Z = np.array(im.function("Z")(q, [s])).ravel()
        thd, sdr, sddr = rng.normal(size=3)
        qd = Z * thd
        sig, y, sigd, yd = cm.measure(q, qd, s)
        assert abs(y) < 1e-12 and abs(yd) < 1e-12 and sigd == pytest.approx(thd, abs=1e-12)
        M, b, _, _ = cm.quantities(q, qd, sig, y, sigd, yd, pi)
        Mi = float(im.function("M")(q, [s], pi))
        C = float(im.function("C")(q, [s], [thd], pi))
        g = float(im.function("g")(q, [s], pi))
        F = float(im.function("Ffr")(q, [s], [thd], pi))
        assert M[0, 0] == pytest.approx(Mi, rel=1e-12)
        assert b[0] == pytest.approx(C * thd + g + F, abs=1e-10)     # q from Newton to |Φ| < 1e-12 m
        Y = cm.regressor(q, qd, sig, y, sigd, yd, sdr, sddr)
        assert float(Y @ pi) == pytest.approx(Mi * sddr + C * sdr + g + F, abs=1e-11)


def _rigid_solution(cm, q, qd, tau, mu, sgn):
    """A second method: the rigid constrained dynamics H q̈ + bias = τ − J_pᵀ(f n + μ f sgn d) with the
    constraint n·p̈ = 0 of the line (unknowns q̈, f), by hand kinematics; returns (f, σ̈)."""
    n, d = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    _, Jp, jdqd = hand_point(q, qd)
    H = hand_H(q)
    w = n + mu * sgn * d
    K = np.block([[H, (Jp.T @ w).reshape(2, 1)], [(n @ Jp).reshape(1, 2), np.zeros((1, 1))]])
    sol = np.linalg.solve(K, np.concatenate([tau - hand_bias(q, qd), [-n @ jdqd]]))
    return sol[2], float(d @ (Jp @ sol[:2] + jdqd))


def test_force_specification_gives_r_n_equal_epsilon_rigid(line):
    """Computed torque with force specification (eq. 8-22, 8-25, ε = m_y ε₀ of eq. 8-28) on the line with
    Coulomb friction μ = 0.1: the rigid constrained dynamics solved independently give r_n = ε and σ̈ = u."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        s = rng.uniform(-0.4, 0.4)
        q = line.im.solve_q([s])
        Z = np.array(line.im.function("Z")(q, [s])).ravel()
        qd = Z * rng.uniform(0.1, 0.5) * rng.choice([-1, 1])
        ctl = ContourController(line, "computed-torque", CT, {"epsilon0": 8.0, "k0": 20.0}, 0.002)
        xd, xdd, xddd = rng.normal(scale=0.2, size=3)
        tau = ctl.step(q, qd, xd, xdd, xddd)
        L = ctl.last
        u = xddd - CT["K1"] * (L["sigd"] - xdd) - CT["K2"] * (L["sig"] - xd)
        f, sdd = _rigid_solution(line, q, qd, tau, 0.1, np.sign(L["sigd"]))
        assert f == pytest.approx(L["eps"], rel=1e-9)
        assert L["eps"] == pytest.approx(8.0 * L["m_y"], rel=1e-12)
        assert sdd == pytest.approx(u, rel=1e-9, abs=1e-9)


def test_circle_rigid_normal_force(circle):
    """The same on the circle (free space inside the ring of radius 0.3 about (1, 0.5), no friction), with
    the constraint |p − c| = R differentiated by hand: u·p̈ + (|ṗ|² − (u·ṗ)²)/|p − c| = 0, u = (p − c)/|p − c|."""
    rng = np.random.default_rng(2)
    c = np.array([1.0, 0.5])
    for s in rng.uniform(-2.5, 2.5, 4):
        q = circle.im.solve_q([s])
        Z = np.array(circle.im.function("Z")(q, [s])).ravel()
        qd = Z * rng.normal()
        ctl = ContourController(circle, "computed-torque", CT, {"epsilon": 3.0, "k0": 10.0}, 0.002)
        tau = ctl.step(q, qd, s + 0.05, 0.1, 0.0)
        p, Jp, jdqd = hand_point(q, qd)
        r = np.linalg.norm(p - c)
        un = (p - c) / r
        pd = Jp @ qd
        H = hand_H(q)
        K = np.block([[H, (Jp.T @ un).reshape(2, 1)], [(un @ Jp).reshape(1, 2), np.zeros((1, 1))]])
        rhs = np.concatenate([tau - hand_bias(q, qd), [-un @ jdqd - (pd @ pd - (un @ pd) ** 2) / r]])
        assert np.linalg.solve(K, rhs)[2] == pytest.approx(3.0, rel=1e-9)


def test_contact_guarantee_refusal_and_config_errors(circle):
    """ε ≥ D_y + |M₁₁⁻¹M₂₁|D_x (§8.4.3C) over the declared range; a violating config is refused with
    ``contour.epsilon: …``; other bad keys name their field; the error pickles."""
    ok = ContourController(circle, "computed-torque", CT, {"epsilon": 8.0, "k0": 5.0, "D_x": 1.0, "D_y": 1.0}, 0.002)
    g = ok.guarantee
    assert g["margin"] >= 0 and g["needed"] > 1.0      # |M21/M11| reaches 2.85 on this circle
    with pytest.raises(ContourConfigError, match=r"^contour\.epsilon: below the contact guarantee") as ei:
        ContourController(circle, "computed-torque", CT, {"epsilon": 3.0, "k0": 5.0, "D_x": 1.0, "D_y": 1.0}, 0.002)
    e2 = pickle.loads(pickle.dumps(ei.value))
    assert str(e2) == str(ei.value)
    with pytest.raises(ContourConfigError, match=r"^contour\.epsilon0: below"):
        ContourController(circle, "computed-torque", CT, {"epsilon0": 1.0, "k0": 5.0, "D_y": 1.0}, 0.002)
    for force, msg in [({"epsilon": 1.0, "k0": -1.0}, r"^contour\.k0: must be non-negative"),
                       ({"epsilon": 1.0, "epsilon0": 2.0}, r"^contour: give exactly one"),
                       ({"epsilon": 1.0, "bogus": 1}, r"^contour\.bogus: unknown key"),
                       ({"epsilon": 1.0, "sensor": {"period": 0}}, r"^contour\.sensor\.period")]:
        with pytest.raises(ContourConfigError, match=msg):
            ContourController(circle, "computed-torque", CT, force, 0.002)
    with pytest.raises(ContourConfigError, match=r"^gains\.K2: expected a number"):
        ContourController(circle, "computed-torque", {"K1": 1.0, "K2": "x"}, {"epsilon": 1.0}, 0.002)


def test_plant_geometry_choices(line, circle):
    from roboadapt.runtime.mujoco_contour import MujocoContour, circle_of
    c, R = circle_of(circle)
    assert np.allclose(c, [1.0, 0.5], atol=1e-12) and R == pytest.approx(0.3, rel=1e-12)
    assert circle_of(line) is None
    with pytest.raises(ContourConfigError, match=r"friction: a curved wall with friction is not supported"):
        MujocoContour(circle, mu=0.2)


def test_plant_contact_force_agrees_with_prediction(circle):
    """Against MuJoCo, in contact from the start: the measured normal force equals the controller's
    ε at every sample after 20 ms within the soft contact's admissible error m_eff(k|δ| + b|δ̇|) + (1 − d)f
    (evaluated per sample from MuJoCo's own rows; at most 0.2 N here for ε ≈ 4–5 N, a worst case: at rest
    the regularization term is balanced by the contact's spring); measured ≤ 1e-4 N, so 1e-3 N is also
    asserted (10× the measured value, a regression guard)."""
    from roboadapt.runtime.mujoco_contour import run_contour
    run = run_contour(circle, "computed-torque", CT, {"epsilon0": 10.0, "k0": 20.0},
                      lambda t: (0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t)), 0.4)
    w = run.t > 0.02
    err = np.abs(run.rn - run.rn_model)[w]
    assert np.all(err <= run.bound[w]) and run.bound[w].max() < 0.25
    assert err.max() < 1e-3
    assert run.metrics["contact_losses_after_first"] == 0 and run.metrics["micro_separations"] == 0
    assert 0 < run.metrics["max_penetration"] < 1e-5


def _threshold_run(cm, factor, duration=0.1):
    from roboadapt.runtime.mujoco_contour import run_contour
    q0 = cm.im.solve_q([0.0])
    _, ratio = cm.shaping_mass(q0, 0.0)
    Dx, Dy = 1.0, 1.5
    eps_star = Dy + abs(ratio) * Dx
    return run_contour(cm, "computed-torque", CT, {"epsilon": factor * eps_star, "k0": 20.0},
                       lambda t: (0.0, 0.0, 0.0), duration, disturbance=lambda t: (math.copysign(Dx, ratio), -Dy))


def test_contact_lost_below_the_bound_and_held_above(circle):
    """Worst-case constant disturbances d_x = ±D_x, d_y = −D_y at φ = 0: with ε 10 % below
    D_y + |M₁₁⁻¹M₂₁|D_x the contact opens at once (eq. 8-32 < 0) and the gap grows; 50 % above it holds
    and r_n matches eq. 8-32."""
    below = _threshold_run(circle, 0.9)
    assert not below.active[1:].any() and below.metrics["max_gap_after_first"] > 1e-6
    above = _threshold_run(circle, 1.5)
    assert above.active[1:].all()
    assert np.abs(above.rn - above.rn_theory)[5:].max() < 1e-3


def test_force_sensor_option_reduces_the_force_error(circle):
    """§8.3.2: under constant unmodelled forces, the filtered estimate of the unexplained normal force
    (updated every 10 samples) brings the mean |r_n − ε| after 0.2 s down by more than 90 %."""
    from roboadapt.runtime.mujoco_contour import run_contour
    traj = lambda t: (0.5 * math.sin(t), 0.5 * math.cos(t), -0.5 * math.sin(t))   # noqa: E731
    dist = lambda t: (0.5, -1.0)                                                    # noqa: E731
    plain = run_contour(circle, "computed-torque", CT, {"epsilon0": 10.0, "k0": 20.0}, traj, 0.4, disturbance=dist)
    sens = run_contour(circle, "computed-torque", CT, {"epsilon0": 10.0, "k0": 20.0,
                                                       "sensor": {"period": 10, "alpha": 0.5}}, traj, 0.4,
                       disturbance=dist)
    w = plain.t > 0.2
    e_plain = np.abs(plain.rn - plain.eps)[w].mean()
    e_sens = np.abs(sens.rn - sens.eps)[w].mean()
    assert e_plain > 1.0 and e_sens < 0.1 * e_plain
    # and without the sensor, the shift is the one eq. 8-32 predicts
    assert np.abs(plain.rn - plain.rn_theory)[plain.t > 0.02].max() < 1e-3


def test_approach_follows_eq_8_28_to_the_hold_error(circle):
    """Off the wall the normal motion is ÿ + k₀ẏ = ε₀ (eq. 8-28); the measured approach differs from the
    continuous-time solution by the zero-order hold, so the error halves from 500 Hz to 1 kHz."""
    from roboadapt.runtime.mujoco_contour import run_contour
    from roboadapt.runtime.studies_contour import ode_y
    errs = []
    for rate, nsub in ((500.0, 4), (1000.0, 2)):
        r = run_contour(circle, "computed-torque", CT, {"epsilon0": 10.0, "k0": 5.0}, lambda t: (0.0, 0.0, 0.0),
                        0.04, rate=rate, nsub=nsub, y0=-0.01)
        assert not r.active.any()
        errs.append(np.abs(r.y - ode_y(-0.01, 0.0, 5.0, 10.0, r.t)).max())
    assert errs[0] < 0.01 * 0.01
    assert 1.7 < errs[0] / errs[1] < 2.3


def test_adaptive_law_with_unknown_payload(circle):
    """The adaptive law along the contour (eq. 8-8–8-10 in σ, standard parameters adapted) against a plant
    whose link 2 carries an unknown payload: the tracking error over the last 0.3 s of 1.2 s is at least
    30× smaller than with Γ = 0; the normal force is *not* ε from the adapted model (the estimates need not
    converge), and the §8.3.2 sensor option restores it."""
    from roboadapt.runtime.mujoco_contour import run_contour
    from roboadapt.runtime.studies_contour import ADAPT, PAYLOAD, sinus
    pt = circle.pi_nominal.copy()
    names = [p.name for p in circle.model.params]
    for k, v in PAYLOAD.items():
        pt[names.index(k)] = v
    out = {}
    for name, gains, extra in (("g0", dict(ADAPT, Gamma=0.0), {}), ("ad", ADAPT, {}),
                               ("sens", ADAPT, {"sensor": {"period": 10, "alpha": 0.5}})):
        r = run_contour(circle, "adaptive", gains, {"epsilon0": 10.0, "k0": 20.0, **extra}, sinus(0.5, 2.0), 1.2,
                        pi_true=pt)
        w = r.t > 0.9
        out[name] = (np.abs(r.e[w]).max(), np.abs(r.rn - r.eps)[w].mean(), r)
    assert out["ad"][0] * 30 < out["g0"][0]
    assert not np.allclose(out["ad"][2].pi_hat[-1], circle.pi_nominal)
    assert out["ad"][1] > 1.0 and out["sens"][1] < 0.05 * out["ad"][1]


def test_line_plane_contact_frictionless_and_with_sliding_friction(line):
    """The plane plant: sliding along the frictionless line, r_n = ε within the per-sample bound at every
    sample after 20 ms and no separation.  With the document's μ = 0.1 and MuJoCo's default friction
    reference the same sliding run chatters; with the plant's friction reference (t_f = 0.5 s) the contact
    does not open, and the friction force sits on the cone (|f_t| = μ r_n) while sliding."""
    from roboadapt.runtime.mujoco_contour import run_contour
    from roboadapt.runtime.studies_contour import sinus
    mu = line.mu
    try:
        line.mu = 0.0
        r = run_contour(line, "computed-torque", CT, {"epsilon0": 10.0, "k0": 20.0}, sinus(0.2), 0.4,
                        plant_options={"mu": 0.0})
    finally:
        line.mu = mu
    w = r.t > 0.02
    assert np.all(np.abs(r.rn - r.rn_model)[w] <= r.bound[w])
    assert r.metrics["micro_separations"] == 0 and r.metrics["contact_losses_after_first"] == 0
    rd = run_contour(line, "computed-torque", CT, {"epsilon0": 10.0, "k0": 20.0}, sinus(0.2), 0.3,
                     plant_options={"solreffriction": None})
    assert rd.metrics["contact_losses_after_first"] > 0          # MuJoCo's default chatters
    assert np.mean(~rd.active[rd.t > 0.02]) > 0.1
    rf = run_contour(line, "computed-torque", CT, {"epsilon0": 10.0, "k0": 20.0}, sinus(0.2), 0.6)
    assert rf.metrics["contact_losses_after_first"] == 0
    sd = np.gradient(rf.sig, rf.t)
    sl = (rf.t > 0.02) & rf.active & (np.abs(sd) > 0.02)
    assert sl.sum() > 100
    assert np.allclose(np.abs(rf.rt[sl]), mu * rf.rn[sl], rtol=1e-6)
    late = (rf.t > 0.4) & rf.active
    assert np.median(np.abs(rf.rn - rf.rn_model)[late]) < 0.01 * rf.eps.mean()


def test_sliding_friction_artefact_is_the_dual_cone(line):
    """The cause of the chatter, at one sliding state (0.2 m/s) of the frictional line: MuJoCo puts the
    residual λ = J q̈ − a_ref + R f of its sliding contact on the dual cone's boundary, λ_n = μ|λ_t|, so the
    normal row is pushed off by μ times the friction rows' unmet reference (≈ b v_t = 400 m/s²): the normal
    force is several times ε and the normal acceleration separating.  With the plant's friction reference the
    same relation holds but λ_t is small and r_n is within 5 % of ε.  Slower sliding, smaller artefact."""
    from roboadapt.runtime.mujoco_contour import CONTACT_SOLREFFRICTION
    from roboadapt.runtime.studies_contour import sliding_probe
    d = sliding_probe(line, 0.2, None)
    assert d["lam_n"] == pytest.approx(d["mu_lam_t"], rel=1e-6)
    assert d["aref_t"] > 300 and d["acc_n"] > 30                 # separating normal acceleration
    assert d["normal"] > 4 * d["eps"]
    # the excess force is the normal row's share of λ_n: m_n λ_n (to 10 %: the spring and R make the rest)
    assert d["normal"] - d["eps"] == pytest.approx(d["m_n"] * d["lam_n"], rel=0.1)
    slow = sliding_probe(line, 0.05, None)
    assert slow["eps"] < slow["normal"] < d["normal"]
    c = sliding_probe(line, 0.2, CONTACT_SOLREFFRICTION)
    assert c["lam_n"] == pytest.approx(c["mu_lam_t"], rel=1e-6)
    assert abs(c["normal"] - c["eps"]) < 0.05 * c["eps"]
    with pytest.raises(ValueError, match="solreffriction: expected"):
        from roboadapt.runtime.mujoco_contour import MujocoContour
        MujocoContour(line, solreffriction=(0.0, 1.0))


def test_normal_row_needs_only_identifiable_combinations(circle):
    """The adapted model's force error is not structural: on the circle the normal row's parameter gradient
    (b₂ + M₂₁σ̈, linear in π) lies in the row space of the tangential regressor stacked over random surface
    states (4 of the 6 unknowns identifiable), so an estimate that converged on the identifiable
    combinations would give r_n = ε."""
    from roboadapt.runtime.studies_contour import tangential_identifiable
    d = tangential_identifiable(circle, samples=60)
    assert d["rank"] == 4 and d["n_unknown"] == 6
    assert d["normal_outside"] < 1e-9
    assert d["sv_rel"][4] < 1e-12 < d["sv_rel"][3]


def test_reproduce_reports_the_contour_study(tmp_path, monkeypatch):
    """`roboadapt reproduce` runs the §8.4.3 study: every claim is reported, the two that do not hold in our
    runs (the adapted model's normal force, sliding friction on the line) are reported as not holding."""
    from roboadapt.runtime import reproduce as rep
    from roboadapt.runtime.studies_contour import STUDIES
    monkeypatch.setattr(rep, "STUDIES", list(STUDIES))
    summary = rep.reproduce(tmp_path, only="8.4.3", figures=True)
    claims = summary["studies"]["8.4.3"]["claims"]
    failed = {c["claim"] for c in claims if not c["holds"]}
    assert len(claims) == 12 and failed == {
        "With an unknown payload the force specification from the adapted model still gives r_n = ε (within 5 %)",
        "On the line with the document's Coulomb friction μ = 0.1 the contact is held at r_n = ε (no opening, "
        "force on ≥ 99 % of the samples, r_n = ε within the soft contact's admissible error at ≥ 99 % of the "
        "samples in contact)"}, failed
    assert all(c["why"] for c in claims if not c["holds"])      # each failure carries its explanation
    assert (tmp_path / "s8_4_3_bounce.png").exists() and (tmp_path / "s8_4_3_forces.png").exists()
