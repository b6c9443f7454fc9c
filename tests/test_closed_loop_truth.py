"""The closed-loop simulator against ground truth built independently of the generated C.

W. Li, *Adaptive Control of Robot Motion*, MIT 1990 (``/work/shared/thesis``), four-bar arm
of §3.4.1 (``robots/fourbar_arm.yaml``, a = (0.15, 0.04, 0.03, 0.025) kg m²), sinusoids of
eq. 3-23, zero initial tracking errors (note 9 of docs/thesis-notes.md).

1. ``runtime.simulate.run`` (generated C controller + generated C RK4 plant) against a
   closed loop written here: controller = ``runtime.reference.ReferenceController`` (numpy +
   CasADi from Python), plant = ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10,
   atol 1e-12) on q̈ = H⁻¹(τ − Cq̇ − g − F) from the model's CasADi functions at
   π = model.pi_nominal, τ held over each sample (ZOH).  Desired trajectory and gains are
   written out here, not taken from the runtime.
2. The Lyapunov function of eq. 3-8 along a near-continuous Slotine–Li + gradient run:
   non-increasing up to O(Δ²) per sample, V(t) − V(0) = −∫sᵀK_d s (eq. 3-13) up to O(Δ),
   substantial decrease, and a Python-only negative control (sign of Γ flipped) where the
   same check fails.
3. The CG composite law (eq. 7-8, 7-9): V(t₂) − V(t₁) ≤ −∫(sᵀK_d s + ‖e‖²) + tol.
4. §3.4.4: Slotine–Li beats PD; â → a.

Indexing convention of the runtime log (runtime/simulate.py): row k holds q, q̇, s, e, τ of
sample t_k = kΔ, but ``a_hat`` is read *after* ``step`` and therefore holds â_{k+1} (the
estimate after the k-th adaptation step).  The â that goes with s_k is a_hat[k−1]
(â(0) = 0 for k = 0); the Lyapunov checks below use that alignment.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import yaml
from scipy.integrate import solve_ivp

from roboadapt.runtime import scenario, simulate
from roboadapt.runtime.reference import ReferenceController
from roboadapt.symbolic.description import load as load_robot
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
ROBOT = ROOT / "robots" / "fourbar_arm.yaml"
SCENARIOS = ROOT / "robots" / "scenarios"

A_TRUE = np.array([0.15, 0.04, 0.03, 0.025])      # §3.4.1, kg m²
KD, LAM, GAMMA, LAMBDA_F = 3.0, 10.0, 0.03, 30.0   # §3.4.4 (and lambda_f of the brief)
I2, I4 = np.eye(2), np.eye(4)


# ------------------------------------------------------------------------------ helpers
def desired(t):
    """Eq. 3-23: q_d = (π/4 + 2(1 − cos 3t), π/6 + (1 − cos 5t)) and its derivatives."""
    t = np.asarray(t, dtype=float)[..., None]
    o, A, w = np.array([np.pi / 4, np.pi / 6]), np.array([2.0, 1.0]), np.array([3.0, 5.0])
    return o + A * (1 - np.cos(w * t)), A * w * np.sin(w * t), A * w ** 2 * np.cos(w * t)


@lru_cache(maxsize=None)
def model():
    return build_model(load_robot(ROBOT))


@lru_cache(maxsize=None)
def dynamics(pi_key: tuple | None = None):
    """(q, q̇) -> (H, Cq̇ + g + F) at the given standard parameters (default: nominal)."""
    m = model()
    pi = m.pi_nominal if pi_key is None else np.array(pi_key)
    q, qd = ca.SX.sym("q", 2), ca.SX.sym("qd", 2)
    fH, fC, fg, fF = (m.function(k) for k in ("H", "C", "g", "F"))
    return ca.Function("truth_dyn", [q, qd],
                       [fH(q, pi), ca.mtimes(fC(q, qd, pi), qd) + fg(q, pi) + fF(qd, pi)])


def H_of(q):
    return np.array(model().function("H")(q, model().pi_nominal))


def accel(dyn, x, tau):
    H, b = dyn(x[:2], x[2:])
    return np.concatenate([x[2:], np.linalg.solve(np.array(H), tau - np.array(b).ravel())])


def write_scenario(tmp_path: Path, law, adaptation, gains: dict, hz, duration, substeps=10, tag=""):
    doc = {"name": f"truth-{law}-{adaptation}{tag}", "robot": str(ROBOT), "law": law,
           "adaptation": adaptation, "gains": gains, "initial_estimates": "zero",
           "trajectory": {"type": "sinusoid", "offset": ["pi/4", "pi/6"], "amplitude": [2, 1],
                          "omega": [3, 5]},
           "rates": {"controller_hz": hz, "plant_substeps": substeps}, "duration": duration}
    p = tmp_path / f"{law}-{adaptation}-{hz:g}-{substeps}{tag}.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return scenario.load(p)


def run_c(tmp_path, law, adaptation, gains, hz, duration, substeps=10, tag=""):
    scn = write_scenario(tmp_path, law, adaptation, gains, hz, duration, substeps, tag)
    return simulate.run(scn, model()).log


def python_loop(cfg, law, adaptation, duration, plant="scipy", nsub=1, pi=None, validate=True):
    """The sampled closed loop, written independently of runtime.simulate.

    Controller: ReferenceController; plant: solve_ivp (``plant="scipy"``) or a numpy RK4
    with ``nsub`` substeps (``plant="rk4"``, for the fast high-rate negative control).
    Returns a log with the runtime's keys and its convention (a_hat after the step).
    """
    dyn = dynamics(None if pi is None else tuple(pi))
    dt = cfg["dt"]
    steps = int(round(duration / dt))
    rc = ReferenceController(model(), law, adaptation, cfg, np.zeros(4), validate=validate)
    q0, qd0, _ = desired(0.0)
    x = np.concatenate([q0, qd0])
    log = {k: [] for k in ("t", "q", "qd", "tau", "a_hat", "s", "e")}
    h = dt / nsub
    for k in range(steps):
        t = k * dt
        qd_, qdd_, qddd_ = desired(t)
        tau = rc.step(t, x[:2], x[2:], qd_, qdd_, qddd_)
        for key, v in (("t", t), ("q", x[:2]), ("qd", x[2:]), ("tau", tau), ("a_hat", rc.a),
                       ("s", rc.s), ("e", rc.e)):
            log[key].append(np.array(v, dtype=float, copy=True))
        if plant == "scipy":
            sol = solve_ivp(lambda _t, y: accel(dyn, y, tau), (t, t + dt), x, method="DOP853",
                            rtol=1e-10, atol=1e-12)
            assert sol.success, sol.message
            x = sol.y[:, -1].copy()
        else:
            for _ in range(nsub):
                k1 = accel(dyn, x, tau)
                k2 = accel(dyn, x + 0.5 * h * k1, tau)
                k3 = accel(dyn, x + 0.5 * h * k2, tau)
                k4 = accel(dyn, x + h * k3, tau)
                x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    out = {k: np.asarray(v) for k, v in log.items()}
    out["a_true"] = A_TRUE.copy()
    return out


def maxabs(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


def lyapunov(log, Gamma, with_e=False):
    """V_k = ½(s_kᵀH(q_k)s_k + ã_kᵀΓ⁻¹ã_k) and the dissipation rate w_k = s_kᵀK_d s_k (+ ‖e_k‖²).

    s is recomputed from the logged q, q̇ and eq. 3-23 (s = q̃̇ + Λq̃); ã_k uses â_k =
    a_hat[k−1] (see the module docstring)."""
    q, qd, t = log["q"], log["qd"], log["t"]
    q_d, qd_d, _ = desired(t)
    s = (qd - qd_d) + LAM * (q - q_d)
    a_hat = np.vstack([np.zeros(4), log["a_hat"][:-1]])
    at = a_hat - log["a_true"]
    H = np.array([H_of(qq) for qq in q])
    V = 0.5 * np.einsum("ki,kij,kj->k", s, H, s) + 0.5 * np.einsum("ki,ij,kj->k", at, np.linalg.inv(Gamma), at)
    w = KD * np.sum(s ** 2, axis=1)
    if with_e:
        w = w + np.sum(log["e"] ** 2, axis=1)
    return V, w, s


def dissipated(w, dt):
    """∫₀^{t_k} w dt by the trapezoidal rule, at every sample."""
    return np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * dt)])


# ------------------------------------------------------------------------------ 1. runtime vs scipy
CASES = {
    "slotine-li+gradient": ("slotine-li", "gradient", {"Kd": KD, "Lambda": LAM, "Gamma": GAMMA},
                            {"Kd": KD * I2, "Lambda": LAM * I2, "Gamma": GAMMA * I4}),
    "pd": ("pd", "none", {"Kp": KD * LAM, "Kd": KD}, {"Kp": KD * LAM * I2, "Kd": KD * I2}),
    "slotine-li+composite-cg": ("slotine-li", "composite-cg",
                                {"Kd": KD, "Lambda": LAM, "Gamma": GAMMA, "lambda_f": LAMBDA_F},
                                {"Kd": KD * I2, "Lambda": LAM * I2, "Gamma": GAMMA * I4,
                                 "lambda_f": LAMBDA_F}),
}
HZ1, T1 = 200.0, 1.5

# Tolerances of test 1.  The C plant is RK4 with h = Δ/10 = 0.5 ms; its global error on this
# smooth, well-damped loop is O(h⁴) and measured (by halving h, and against scipy) at
# ~3e-13 rad in q, ~3e-12 rad/s in q̇; DOP853 at rtol 1e-10/atol 1e-12 is more accurate
# still (C at h/2 agrees with it to 2e-14).  The bounds below leave three orders of magnitude
# for compilers/libm and are still 100x tighter than "~1e-7", while a 1 % change of one
# mass in the plant moves q by 1.7e-4 rad (checked below): any modelling or discretization
# discrepancy (wrong hold, wrong substep, wrong sample of the trajectory, a sign) is far
# above them.  τ, â and e inherit the state error through gains of order 30 N m/rad.
TOL_Q, TOL_QD, TOL_TAU, TOL_A, TOL_E = 1e-9, 1e-8, 1e-7, 1e-10, 1e-7


@lru_cache(maxsize=None)
def truth_200hz(case):
    law, ad, _, cfg = CASES[case]
    return python_loop({"dt": 1.0 / HZ1, **cfg}, law, ad, T1)


@pytest.mark.parametrize("case", list(CASES))
def test_runtime_matches_independent_scipy_closed_loop(case, tmp_path):
    law, ad, gains, _ = CASES[case]
    ref = truth_200hz(case)
    log = run_c(tmp_path, law, ad, gains, HZ1, T1, substeps=10)
    assert log["q"].shape == ref["q"].shape == (int(T1 * HZ1), 2)
    np.testing.assert_allclose(log["t"], ref["t"], rtol=0, atol=1e-12)
    q_d, qd_d, _ = desired(log["t"])
    assert maxabs(log["q_d"], q_d) < 1e-12 and maxabs(log["qd_d"], qd_d) < 1e-12
    # the loop really moves and really has tracking errors: the comparison is not vacuous
    assert np.abs(log["q"] - q_d).max() > 1e-2
    dq, dqd, dtau = maxabs(log["q"], ref["q"]), maxabs(log["qd"], ref["qd"]), maxabs(log["tau"], ref["tau"])
    msg = f"{case}: max|Δq| {dq:.2e} rad, max|Δq̇| {dqd:.2e} rad/s, max|Δτ| {dtau:.2e} N m"
    assert dq <= TOL_Q, msg
    assert dqd <= TOL_QD, msg
    assert dtau <= TOL_TAU, msg
    if ad != "none":
        assert maxabs(log["a_hat"], ref["a_hat"]) <= TOL_A, msg
        assert maxabs(log["s"], ref["s"]) <= TOL_QD + LAM * TOL_Q, msg
    if ad == "composite-cg":
        assert np.abs(log["e"]).max() > 1e-3          # the prediction error is exercised
        assert maxabs(log["e"], ref["e"]) <= TOL_E, msg
    # The remaining difference is RK4 truncation error: halving the substeps (h = 1 ms) must
    # multiply it by ~2⁴ = 16 (required: > 6).  A hold/timing/model mismatch would not scale.
    log5 = run_c(tmp_path, law, ad, gains, HZ1, T1, substeps=5)
    dq5 = maxabs(log5["q"], ref["q"])
    assert dq5 / max(dq, 1e-16) > 6, f"{case}: |Δq| {dq5:.2e} at 5 substeps vs {dq:.2e} at 10"


def test_scipy_comparison_detects_a_one_percent_plant_error(tmp_path):
    """Negative control of test 1: the same comparison against a plant whose load mass is 1 %
    off fails by orders of magnitude."""
    law, ad, gains, cfg = CASES["slotine-li+gradient"]
    m = model()
    pi = m.pi_nominal.copy()
    names = [p.name for p in m.params]
    i = names.index("m_load")
    pi[i] *= 1.01
    wrong = python_loop({"dt": 1.0 / HZ1, **cfg}, law, ad, T1, pi=pi)
    log = run_c(tmp_path, law, ad, gains, HZ1, T1)
    assert maxabs(log["q"], wrong["q"]) > 1e3 * TOL_Q


# ------------------------------------------------------------------------------ 2. Lyapunov, eq. 3-8/3-13
SL_GAINS = {"Kd": KD, "Lambda": LAM, "Gamma": GAMMA}

# Tolerances of test 2 (Δ = 0.1 ms).  In continuous time V̇ = −sᵀK_d s exactly (eq. 3-13).  The
# sampled loop departs from it at second order per sample: the forward-Euler step of â adds
# +½Δ²(Yᵀs)ᵀΓ(Yᵀs) to ½ãᵀΓ⁻¹ã, and the held τ_k differs from Y(t)â − K_d s(t) by O(Δ) over
# the sample.  So each increment V_{k+1} − V_k may exceed 0 by O(Δ²) and V(t) − V(0) + ∫sᵀK_d s
# is O(Δ).  Measured at 10 kHz: max increment 1.1e-6·V(0), max |residual| 7.2e-4·V(0); both are
# checked to scale as Δ² and Δ (5 kHz vs 10 kHz), which identifies them as discretization error.
TOL_STEP_REL, TOL_RESID_REL = 5e-6, 2e-3


def lyapunov_report(log, dt):
    V, w, s = lyapunov(log, GAMMA * I4)
    resid = V - V[0] + dissipated(w, dt)
    return {"V": V, "s": s, "max_step_rel": float(np.max(np.diff(V)) / V[0]),
            "max_resid_rel": float(np.max(np.abs(resid)) / V[0]), "final_rel": float(V[-1] / V[0])}


def test_lyapunov_eq_3_8_non_increasing_slotine_li_gradient(tmp_path):
    hz = 10000.0
    log = run_c(tmp_path, "slotine-li", "gradient", SL_GAINS, hz, 1.0, substeps=2)
    rep = lyapunov_report(log, 1 / hz)
    V = rep["V"]
    assert maxabs(rep["s"], log["s"]) < 1e-12          # the C's s is q̃̇ + Λq̃
    # V(0) = ½ aᵀΓ⁻¹a (s(0) = 0, â(0) = 0)
    assert V[0] == pytest.approx(0.5 * A_TRUE @ A_TRUE / GAMMA, rel=1e-12)
    assert rep["max_step_rel"] <= TOL_STEP_REL, rep["max_step_rel"]
    assert rep["max_resid_rel"] <= TOL_RESID_REL, rep["max_resid_rel"]
    # Substantial decrease: V(1 s) < 15 % of V(0) (measured 8 %); the dissipated energy is
    # most of it.
    assert rep["final_rel"] < 0.15, rep["final_rel"]
    # the discrepancies are discretization error: max increment ~ Δ², residual ~ Δ
    rep5 = lyapunov_report(run_c(tmp_path, "slotine-li", "gradient", SL_GAINS, 5000.0, 1.0, substeps=2),
                           1 / 5000.0)
    r_step = rep5["max_step_rel"] / rep["max_step_rel"]
    r_res = rep5["max_resid_rel"] / rep["max_resid_rel"]
    assert 3.0 < r_step < 5.5, r_step                   # 2² = 4
    assert 1.6 < r_res < 2.5, r_res                     # 2¹ = 2


def test_lyapunov_check_fails_with_the_wrong_adaptation_sign():
    """Negative control (Python only): the same loop with â̇ = +ΓYᵀs (Γ → −Γ in the
    ReferenceController) makes the same V grow; the unflipped Python loop passes the same
    check and reproduces the C run."""
    hz, T = 10000.0, 0.1
    cfg = {"dt": 1 / hz, "Kd": KD * I2, "Lambda": LAM * I2}
    good = python_loop({**cfg, "Gamma": GAMMA * I4}, "slotine-li", "gradient", T, plant="rk4", nsub=1)
    bad = python_loop({**cfg, "Gamma": -GAMMA * I4}, "slotine-li", "gradient", T, plant="rk4", nsub=1,
                      validate=False)     # (the generated _init, and the reference by default, refuse −Γ)
    rg, rb = lyapunov_report(good, 1 / hz), lyapunov_report(bad, 1 / hz)
    assert rg["max_step_rel"] <= TOL_STEP_REL and rg["max_resid_rel"] <= TOL_RESID_REL
    assert rg["final_rel"] < 1.0
    assert rb["max_step_rel"] > 100 * TOL_STEP_REL, rb["max_step_rel"]
    assert rb["max_resid_rel"] > 100 * TOL_RESID_REL, rb["max_resid_rel"]
    assert rb["final_rel"] > 2.0, rb["final_rel"]       # measured ≈ 5


def test_python_high_rate_loop_reproduces_c_run(tmp_path):
    """The 10 kHz Python loop of the negative control is the C loop (so the control is fair)."""
    hz, T = 10000.0, 0.1
    good = python_loop({"dt": 1 / hz, "Kd": KD * I2, "Lambda": LAM * I2, "Gamma": GAMMA * I4},
                       "slotine-li", "gradient", T, plant="rk4", nsub=1)
    log = run_c(tmp_path, "slotine-li", "gradient", SL_GAINS, hz, T, substeps=1)
    assert maxabs(log["q"], good["q"]) < 1e-12
    assert maxabs(log["a_hat"], good["a_hat"]) < 1e-12


# ------------------------------------------------------------------------------ 3. CG composite, eq. 7-9
CG_GAINS = {"Kd": KD, "Lambda": LAM, "Gamma": GAMMA, "lambda_f": LAMBDA_F}

# Tolerance of test 3 (Δ = 0.2 ms): as in test 2 the defect of V̇ = −sᵀK_d s − ‖e‖² is O(Δ²) per
# sample, O(Δ) accumulated; in addition e is the sampled, exactly-filtered prediction error,
# which equals Wã only up to O(Δ).  Measured at 5 kHz: max over 50 ms windows of
# V(t₂) − V(t₁) + ∫(sᵀK_d s + ‖e‖²) = 1.2e-3·V(0) (almost all of it in the first window, where
# s and Y are largest); tolerance 2e-3·V(0), with first-order convergence checked at 10 kHz.
TOL_CG_REL = 2e-3
# The cumulative balance |V − V(0) + ∫(sᵀK_d s + ‖e‖²)| of the CG law carries the first-order defect
# of its discretization: the generated code takes the stiff −PWᵀWã term by backward Euler (stable for
# any gain), whose dissipation per step is slightly less than Δ‖e_k‖².  Measured 9.1e-3, 4.5e-3,
# 2.3e-3, 1.1e-3 of V(0) at 2.5, 5, 10, 20 kHz (exactly first order, which the test also asserts).
TOL_CG_CUMULATIVE_REL = 6e-3


def cg_report(log, dt, window):
    V, w, _ = lyapunov(log, GAMMA * I4, with_e=True)
    resid = V - V[0] + dissipated(w, dt)
    m = int(round(window / dt))
    excess = [resid[i + m] - resid[i] for i in range(0, len(V) - m, m)]
    return V, float(max(excess) / V[0]), float(np.max(np.abs(resid)) / V[0])


def test_cg_composite_eq_7_9(tmp_path):
    hz = 5000.0
    log = run_c(tmp_path, "slotine-li", "composite-cg", CG_GAINS, hz, 1.0, substeps=2)
    V, excess, resid = cg_report(log, 1 / hz, 0.05)
    assert excess <= TOL_CG_REL, excess
    assert resid <= TOL_CG_CUMULATIVE_REL, resid
    assert V[-1] < 0.2 * V[0]
    # the prediction-error term is real and is what eq. 7-9 says: without it the balance is off
    # by ∫‖e‖² ≈ 0.14 = 0.33·V(0) (37 % of the total decrease), ~160x the tolerance
    Vs, ws, _ = lyapunov(log, GAMMA * I4)
    e_energy = float(dissipated(np.sum(log["e"] ** 2, axis=1), 1 / hz)[-1])
    assert e_energy > 0.1 * V[0]
    teb_resid = (Vs[-1] - Vs[0] + dissipated(ws, 1 / hz)[-1]) / V[0]
    assert teb_resid < -50 * TOL_CG_REL, teb_resid
    # first-order convergence of the defect
    _, excess10, resid10 = cg_report(run_c(tmp_path, "slotine-li", "composite-cg", CG_GAINS, 10000.0, 1.0,
                                           substeps=2), 1e-4, 0.05)
    assert 1.6 < excess / excess10 < 2.5, (excess, excess10)
    assert 1.6 < resid / resid10 < 2.5, (resid, resid10)


# ------------------------------------------------------------------------------ 4. §3.4.4
def thesis_run(name, duration=None, tmp_path=None):
    path = SCENARIOS / f"{name}.yaml"
    if duration is not None:
        doc = yaml.safe_load(path.read_text())
        doc["robot"] = str(ROBOT)
        doc["duration"] = duration
        path = tmp_path / f"{name}-{duration:g}.yaml"
        path.write_text(yaml.safe_dump(doc))
    return simulate.run(scenario.load(path), model()).log


def test_slotine_li_beats_pd_on_thesis_setup(tmp_path):
    ad, pd = thesis_run("fourbar_slotine_li"), thesis_run("fourbar_pd")
    for log in (ad, pd):
        assert log["t"][-1] == pytest.approx(3.0 - 1 / 200.0)
    ea, ep = np.degrees(ad["q"] - ad["q_d"]), np.degrees(pd["q"] - pd["q_d"])
    peak_a, peak_p = np.abs(ea).max(axis=0), np.abs(ep).max(axis=0)
    assert np.all(peak_a < peak_p), (peak_a, peak_p)   # measured (3.06, 0.71)° vs (6.69, 4.23)°
    # the thesis numbers (§3.4.4, joints swapped per note 9 of docs/thesis-notes.md): adaptive -3.1°, -0.7°;
    # PD's initial lag -6.5°, -2°.  Read off figures, so ±15 %.
    first = ad["t"] <= 1.0
    np.testing.assert_allclose(ea[first].min(axis=0), [-3.1, -0.7], rtol=0.15)
    np.testing.assert_allclose(ep[first].min(axis=0), [-6.5, -2.0], rtol=0.15)
    # over the last 0.3 s the adaptive errors are small (measured 0.09°, 0.06°), PD's are not
    tail = ad["t"] >= 2.7
    tail_a, tail_p = np.abs(ea[tail]).max(axis=0), np.abs(ep[tail]).max(axis=0)
    assert np.all(tail_a < 0.2), tail_a
    assert np.all(tail_a < tail_p / 10), (tail_a, tail_p)
    np.testing.assert_allclose(ad["a_true"], A_TRUE, rtol=0, atol=1e-12)
    a_err = np.linalg.norm(ad["a_hat"] - A_TRUE, axis=1)
    assert a_err[-1] < 0.01, a_err[-1]                  # measured 0.0078 (‖a‖ = 0.16)
    assert a_err[-1] < 0.1 * a_err[0]


def test_estimates_converge_to_thesis_parameters(tmp_path):
    log = thesis_run("fourbar_slotine_li", 6.0, tmp_path)
    a_hat = log["a_hat"][-1]
    # â(6 s) within 5 % of each of a = (0.15, 0.04, 0.03, 0.025) (measured max 1.3 %)
    np.testing.assert_allclose(a_hat, A_TRUE, rtol=0.05)
    err = np.degrees(log["q"] - log["q_d"])
    assert np.abs(err[log["t"] >= 5.0]).max() < 0.1    # measured 0.07°
