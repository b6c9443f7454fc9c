"""The chapter 4 studies of ``roboadapt reproduce`` (runtime/studies_ch4.py), at reduced duration.

Each claim's verdict is asserted: the claims our runs do not reproduce are listed in
KNOWN_DIFFERENCES and asserted to *fail* (with a reason), every other claim to hold.  The numbers
behind them are checked against independent computations: the four-bar regressor of eq. 3-21
typed by hand with Gauss–Legendre quadrature (weakest directions, the excitation level of the
sinusoid), the thesis's worked Y_d(1,3) expression with numpy's FFT (§4.4A), the Fourier series
evaluated by numpy against the expression the C loop runs, and the non-adaptive runs' constant â.

Reduced: the 40-s runs of the direction study last 20 s, the drift runs 300 s instead of 600 s
(the verdicts are the same at full length: docs/excitation.md).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from roboadapt.runtime import studies_ch4 as ch4
from roboadapt.runtime.trajectories import Expression, Fourier
from tests.oracle.fourbar_hand import Y_hand, sinusoid_hand  # noqa: E402

KNOWN_DIFFERENCES = {
    "'use of them as initial parameters on the new trajectory is likely to cause large initial tracking "
    "errors': the polynomial path's estimates, non-adaptive, give larger first-second errors than "
    "starting adaptive from â = 0 (each joint)",
    "'Y_d will contain both frequency ω and frequency 2ω' (2ω amplitude above 1 % of ω's)",
    "(ours) the excitation level α₁(2π s) of Definition 4.2 ranks the paths as κ does (so the two "
    "claims above hold with it too)",
}
SHORT = {"poly_x10": 20.0, "polyrest_x10": 20.0, "sinusoid_40": 20.0}
DRIFT_T = 300.0


# ---------------------------------------------------------------- independent pieces
def polynomial_hand(t):
    """§3.4.6C: (20°, 70°) ↔ (100°, 140°), 1-s quintic moves, no rest (period 2 s)."""
    A, B = np.radians([20.0, 70.0]), np.radians([100.0, 140.0])
    k, tau = int(t // 1.0) % 2, t % 1.0
    a, b = (A, B) if k == 0 else (B, A)
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    sd = 30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4
    sdd = 60 * tau - 180 * tau ** 2 + 120 * tau ** 3
    return a + (b - a) * s, (b - a) * sd, (b - a) * sdd


def gauss_P(traj, T, panels, order=8):
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, T, panels + 1)
    P = np.zeros((4, 4))
    for a, b in zip(edges[:-1], edges[1:]):
        for xi, wi in zip(x, w):
            Y = Y_hand(*traj(0.5 * (a + b) + 0.5 * (b - a) * xi))
            P += 0.5 * (b - a) * wi * (Y.T @ Y)
    return P


def weakest(P):
    return np.linalg.eigh(P)[1][:, 0]


# ---------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def R():
    out = {}
    for res in (ch4.direction_study(durations=SHORT), ch4.second_path_study(), ch4.harmonic_study(),
                ch4.drift_study(duration=DRIFT_T), ch4.design_study()):
        out.update({k: v for k, v in res.items() if not k.startswith("_")})
    return out


# ---------------------------------------------------------------- verdicts
@pytest.mark.parametrize("study", [s for s in ch4.STUDIES if s.claims], ids=lambda s: s.key)
def test_claim_verdicts(study, R):
    failed = {c.text for c in study.claims if not c.check(R)}
    assert failed == {c.text for c in study.claims} & KNOWN_DIFFERENCES, failed
    for c in study.claims:
        assert c.measure is not None and c.measure(R)
        if c.text in failed:
            assert c.why_not and c.why_not(R), c.text
        if c.rule:
            from roboadapt.runtime.verdicts import WORDING
            assert c.rule in WORDING


def test_known_differences_are_claims():
    texts = {c.text for s in ch4.STUDIES for c in s.claims}
    assert KNOWN_DIFFERENCES <= texts


def test_registered_and_moved():
    """The chapter 4 studies come from STUDY_MODULES; the §4.3 table left studies.py."""
    from roboadapt.runtime import reproduce, studies
    keys = [s.key for s in reproduce.STUDIES]
    for k in ("4.3", "4.3-direction", "4.3-second-path", "4.4A", "4.3-drift", "4.4-design"):
        assert keys.count(k) == 1
    assert "4.3" not in [s.key for s in studies.STUDIES]
    assert "studies_ch4" in reproduce.STUDY_MODULES


# ---------------------------------------------------------------- the numbers, independently
def test_weakest_direction_against_hand_regressor(R):
    """P's weakest eigenvector from eq. 3-21 by hand and Gauss–Legendre: the study's angles agree."""
    d = R["ch4_direction"]
    v_poly = weakest(gauss_P(polynomial_hand, 2.0, 40))        # the path is 2-s periodic: P(20 s) = 10 P(2 s)
    v_sin = weakest(gauss_P(sinusoid_hand, 3.0, 60))
    for key, v in (("poly_x10", v_poly), ("poly", v_poly), ("sinusoid", v_sin)):
        at = np.array(d[key]["a_tilde"])
        ang = math.degrees(math.acos(min(1.0, abs(at @ v) / np.linalg.norm(at))))
        assert ang == pytest.approx(d[key]["angle_deg"], abs=0.05), key
    assert d["poly_x10"]["angle_deg"] < 5.0 < 20.0 < d["sinusoid"]["angle_deg"]


def test_second_path_fixed_estimates_do_not_move(R):
    """Adaptation `none` keeps the learned â: the final ‖â − a‖ is the first path's."""
    s = R["ch4_second"]
    assert s["sin_fixed"]["a_err"] == pytest.approx(s["first"]["sinusoid"]["a_err"], abs=1e-14)
    assert s["poly_fixed"]["a_err"] == pytest.approx(s["first"]["polyrest"]["a_err"], abs=1e-14)
    assert s["scratch"]["a_err"] < ch4.A_NORM      # and the adaptive runs do move


def test_harmonic_amplitudes_from_the_worked_expression(R):
    """§4.4A: the amplitudes of −cos(sin t) sin t + sin(sin t) cos²t by numpy's FFT."""
    N = 256
    t = np.arange(N) * 2 * math.pi / N
    f = -np.cos(np.sin(t)) * np.sin(t) + np.sin(np.sin(t)) * np.cos(t) ** 2
    amp = np.abs(np.fft.rfft(f)) * 2 / N
    np.testing.assert_allclose(R["ch4_harmonic"]["Yd13_amplitudes"][1:8], amp[1:8], atol=1e-12)
    assert R["ch4_harmonic"]["max_difference_from_worked_expression"] < 1e-12


def test_alpha_of_the_sinusoid_against_hand_regressor(R):
    """δ = 2π is the sinusoid's period, so every window's integral is P over one period: α₁ = λ_min
    of it (Gauss–Legendre, hand regressor), up to the windows' trapezoid error."""
    lam = np.linalg.eigvalsh(gauss_P(sinusoid_hand, 2 * math.pi, 120))[0]
    assert R["ch4_drift"]["paths"]["sinusoid"]["alpha1"] == pytest.approx(lam, rel=1e-4)
    assert R["ch4_drift"]["paths"]["polyrest"]["alpha1"] < 1e-3 * lam


def test_designed_trajectory_runs_as_its_fourier_series():
    """The expression the C loop runs is the committed Fourier series (q, q̇, q̈ to 1e-12), and the
    compiled loop's logged q_d is that series."""
    tr = ch4.designed_trajectory()
    F = Fourier(tr["period"], tr["offset"], tr["sin"], tr["cos"])
    E = Expression(ch4.fourier_as_expression(tr)["q"])
    for t in np.linspace(0.0, 13.0, 97):
        for a, b in zip(F(t), E(t)):
            np.testing.assert_allclose(np.asarray(b, dtype=float), a, atol=1e-12, rtol=0)
    doc = ch4.scenario_doc("s3_4_4_adaptive", name="ch4_designed", duration=1.0,
                           trajectory=ch4.fourier_as_expression(tr))
    _, r = ch4.simulate(doc)
    qd = np.array([F(t)[0] for t in r.log["t"]])
    np.testing.assert_allclose(r.log["q_d"], qd, atol=1e-12, rtol=0)


def test_design_limits_and_settling(R):
    """The design's peak |q̇_d|, |q̈_d| from its coefficients by numpy on a grid 10× finer (within the
    sinusoid's peaks, eq. 3-23: A·ω = 6, 5 and A·ω² = 18, 25); the settling times are read off the
    definition."""
    tr = ch4.designed_trajectory()
    w = 2 * math.pi / tr["period"]
    t = np.arange(0.0, tr["period"], 1e-4)[:, None]
    S, C = np.array(tr["sin"]), np.array(tr["cos"])
    k = np.arange(1, S.shape[1] + 1) * w
    for j, (vmax, amax) in enumerate(zip((6.0, 5.0), (18.0, 25.0))):
        v = (S[j] * k * np.cos(k * t) - C[j] * k * np.sin(k * t)).sum(axis=1)
        a = -(S[j] * k ** 2 * np.sin(k * t) + C[j] * k ** 2 * np.cos(k * t)).sum(axis=1)
        assert np.abs(v).max() <= vmax and np.abs(a).max() <= amax
        assert R["ch4_design"]["designed_limits"]["velocity"][j] == pytest.approx(np.abs(v).max(), rel=1e-3)
        assert R["ch4_design"]["designed_limits"]["acceleration"][j] == pytest.approx(np.abs(a).max(), rel=1e-3)
    tt = np.arange(6.0)
    assert ch4.settling_time(tt, [5, 3, 0.5, 2, 0.5, 0.1], 1.0) == 4.0
    assert ch4.settling_time(tt, [0.5] * 6, 1.0) == 0.0
    assert ch4.settling_time(tt, [0.5, 0.5, 0.5, 0.5, 0.5, 2.0], 1.0) == math.inf
    d = R["ch4_design"]
    assert d["designed"]["settle_1"] < d["duration"] and d["sinusoid"]["settle_1"] < d["duration"]


# ---------------------------------------------------------------- in the report
def test_reproduce_writes_the_chapter_4_sections(tmp_path):
    from roboadapt.runtime.reproduce import reproduce
    summary = reproduce(tmp_path, only="4.4A", workers=1)
    text = (tmp_path / "report.md").read_text()
    assert "§4.4A" in text and "DOES NOT HOLD" in text and "3ω" in text
    assert summary["computed"]["4.4A"]["Yd13_amplitudes"]
    summary = reproduce(tmp_path / "b", only="4.3-second", workers=1)
    png = tmp_path / "b" / "s4_3_second_path.png"
    assert png.stat().st_size > 20_000 and "s4_3_second_path.png" in (tmp_path / "b" / "report.md").read_text()
    assert summary["studies"]["4.3-second-path"]["claims"]
