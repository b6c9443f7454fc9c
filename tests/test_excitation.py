"""``roboadapt excitation`` (thesis ch. 4, §6.5) against independent computations.

Independent truth used here: the four-bar regressor of eq. 3-21 typed by hand (with
q̇_r = q̇, q̈_r = q̈ it is Y_d), the §3.4.4 sinusoid (eq. 3-23) and the §3.4.6 quintic path
written out again, Gauss–Legendre quadrature (not the tool's Simpson rule), and an ODE solver
(scipy) for the filter of §6.5.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from roboadapt.runtime import excitation as exc
from roboadapt.runtime.trajectories import Expression, Sinusoid
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model
from tests.oracle.fourbar_hand import Y_hand, sinusoid_hand  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = ROOT / "robots" / "fourbar_arm.yaml"
THESIS = ROOT / "robots" / "scenarios" / "thesis"


@pytest.fixture(scope="module")
def fourbar():
    return build_model(load(FOURBAR))


# ---------------------------------------------------------------- independent pieces
def polynomial_hand(t):
    """§3.4.6C: A = (20°, 70°) ↔ B = (100°, 140°), 1-s quintic moves with no rest."""
    A, B = np.radians([20.0, 70.0]), np.radians([100.0, 140.0])
    k, tau = int(t // 1.0), t % 1.0
    if t >= 4.0:
        k, tau = 3, 1.0
    a, b = (A, B) if k % 2 == 0 else (B, A)
    s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
    sd = 30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4
    sdd = 60 * tau - 180 * tau ** 2 + 120 * tau ** 3
    return a + (b - a) * s, (b - a) * sd, (b - a) * sdd


def gauss_P(Yfun, traj, T, panels, order=8, breaks=None):
    """∫₀ᵀ YᵀY dt by Gauss–Legendre on equal panels (aligned with ``breaks`` if given)."""
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, T, panels + 1)
    P = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        for xi, wi in zip(x, w):
            t = 0.5 * (a + b) + 0.5 * (b - a) * xi
            Y = Yfun(*traj(t))
            P = P + 0.5 * (b - a) * wi * (Y.T @ Y)
    return P


def cond(P):
    w = np.linalg.eigvalsh(P)
    return w[-1] / w[0]


def run_cli(capsys, *argv):
    rc = exc.excitation_main([str(a) for a in argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


# ---------------------------------------------------------------- acceptance: §3.4.4 / §3.4.6
@pytest.mark.parametrize("scenario, traj, T", [("s3_4_4_adaptive.yaml", sinusoid_hand, 3.0),
                                               ("s3_4_6_poly_adaptive.yaml", polynomial_hand, 4.0),
                                               ("s3_4_6_polyrest_adaptive.yaml", None, 4.0)])
def test_condition_numbers_of_the_thesis_paths(capsys, scenario, traj, T):
    rc, out, err = run_cli(capsys, FOURBAR, THESIS / scenario, "--json")
    assert rc == 0, err
    rep = json.loads(out)
    assert rep["duration"] == T
    if traj is None:   # polynomial + rest: the same moves, with rests where Y_d = 0 (no gravity)
        def traj(t):
            k, tau = int(min(t, 3.999999) // 1.0), t % 1.0
            if k % 2:
                z = np.zeros(2)
                return (np.radians([100.0, 140.0]) if k == 1 else np.radians([20.0, 70.0])), z, z
            return polynomial_hand((k // 2) + tau)
    P = gauss_P(Y_hand, traj, T, panels=int(T * 20))
    assert np.allclose(np.array(rep["Y"]["matrix"]), P, rtol=1e-9, atol=1e-9 * np.abs(P).max())
    assert rep["Y"]["condition_number"] == pytest.approx(cond(P), rel=1e-6)
    d = np.sqrt(np.diag(P))
    assert rep["Y"]["condition_number_scaled"] == pytest.approx(cond(P / np.outer(d, d)), rel=1e-6)
    w, V = np.linalg.eigh(P)
    v = np.array(rep["Y"]["weakest_direction"])
    assert abs(abs(v @ V[:, 0]) - 1) < 1e-8
    names = [b["name"] for b in rep["base_parameters"]]
    assert names == ["a1", "a2", "a3", "a4"]
    assert all(nm in rep["Y"]["weakest_direction_text"] for nm, c in zip(names, v) if abs(c) > 0.01)


def test_sinusoid_is_far_better_conditioned_than_the_polynomial(capsys):
    """§4.4B: polynomial paths are poorly exciting: κ differs by more than three orders."""
    k = {}
    for s in ("s3_4_4_adaptive.yaml", "s3_4_6_poly_adaptive.yaml"):
        rc, out, _ = run_cli(capsys, FOURBAR, THESIS / s, "--json")
        k[s] = json.loads(out)["Y"]["condition_number"]
    assert k["s3_4_6_poly_adaptive.yaml"] > 1000 * k["s3_4_4_adaptive.yaml"]


# ---------------------------------------------------------------- quadrature
def test_simpson_converges_at_fourth_order(fourbar):
    """Composite Simpson on the sinusoid: halving h divides the error by ≈ 16."""
    ref = gauss_P(Y_hand, sinusoid_hand, 3.0, panels=60)
    traj = Sinusoid([math.pi / 4, math.pi / 6], [2, 1], [3, 5])
    errs = []
    for N in (120, 240, 480, 960):
        ts = np.linspace(0, 3.0, N + 1)
        Ys = exc.desired_regressor(fourbar, *exc.sample_trajectory(traj, ts))
        errs.append(np.abs(exc.excitation_matrix(Ys, ts[1] - ts[0]) - ref).max())
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.7) and np.all(orders < 4.3), orders
    assert errs[-1] < 1e-6 * np.abs(ref).max()


# ---------------------------------------------------------------- §6.5 filtered W_d
def test_filtered_excitation_matches_an_ode_solver(fourbar):
    from scipy.integrate import solve_ivp
    lam, T = 30.0, 3.0

    def rhs(t, z):
        W = z[:8].reshape(2, 4)
        Wdot = lam * (Y_hand(*sinusoid_hand(t)) - W)
        return np.concatenate([Wdot.ravel(), (W.T @ W).ravel()])

    sol = solve_ivp(rhs, (0, T), np.zeros(8 + 16), method="DOP853", rtol=1e-11, atol=1e-12)
    P_ref = sol.y[8:, -1].reshape(4, 4)
    res = exc.analyze(fourbar, Sinusoid([math.pi / 4, math.pi / 6], [2, 1], [3, 5]), T, lambda_f=lam,
                      windows=[T])
    P = np.array(res["W"]["matrix"])
    assert np.abs(P - P_ref).max() < 1e-4 * np.abs(P_ref).max()
    assert res["W"]["condition_number"] == pytest.approx(cond(P_ref), rel=1e-4)
    # the filter loses excitation (Theorem 6.5 keeps it positive, not equal)
    assert 0 < res["W"]["eigenvalues"][0] < res["Y"]["eigenvalues"][0]


# ---------------------------------------------------------------- Definition 4.2 windows
def test_window_levels(fourbar):
    T = 3.0
    traj = Sinusoid([math.pi / 4, math.pi / 6], [2, 1], [3, 5])
    res = exc.analyze(fourbar, traj, T, windows=[0.25, 0.5, 1.0, 2.0, 3.0])
    wl = res["Y"]["windows"]
    a1 = [w["alpha1"] for w in wl]
    assert all(x <= y * (1 + 1e-9) for x, y in zip(a1, a1[1:]))     # longer windows excite more
    assert wl[-1]["alpha1"] == pytest.approx(res["Y"]["eigenvalues"][0], rel=1e-5)   # δ = T: P itself
    assert wl[-1]["alpha2"] == pytest.approx(res["Y"]["eigenvalues"][-1], rel=1e-5)
    # the reported worst window, and a few others, by Gauss–Legendre
    w = wl[1]
    t1 = w["t1_at_alpha1"]
    shifted = lambda t: sinusoid_hand(t + t1)  # noqa: E731
    assert np.linalg.eigvalsh(gauss_P(Y_hand, shifted, w["delta"], 10))[0] == pytest.approx(w["alpha1"], rel=1e-4)
    for s in np.linspace(0, T - w["delta"], 7):
        ev = np.linalg.eigvalsh(gauss_P(Y_hand, lambda t: sinusoid_hand(t + s), w["delta"], 10))  # noqa: B023
        assert ev[0] >= w["alpha1"] * (1 - 1e-4) and ev[-1] <= w["alpha2"] * (1 + 1e-4)


# ---------------------------------------------------------------- §4.4A harmonic example
def test_harmonic_example_Yd13(fourbar):
    """§4.4A, read with the velocity squared (eq. 3-21's Y13 with q̇_r = q̇_d): for q_d = (2 sin t,
    sin t), Y_d(1,3) = −cos(sin t) sin t + sin(sin t) cos² t. One input frequency gives a Y_d entry
    with several: energy at ω and 3ω (odd harmonics only, by the half-period antisymmetry)."""
    traj = Expression(["2*sin(t)", "sin(t)"])
    N = 256
    ts = np.arange(N) * 2 * math.pi / N
    Ys = exc.desired_regressor(fourbar, *exc.sample_trajectory(traj, ts))
    closed = -np.cos(np.sin(ts)) * np.sin(ts) + np.sin(np.sin(ts)) * np.cos(ts) ** 2
    assert np.abs(Ys[:, 0, 2] - closed).max() < 1e-12
    amp = np.abs(np.fft.rfft(Ys[:, 0, 2])) * 2 / N
    assert amp[1] > 0.1 and amp[3] > 0.01 * amp[1]          # ω and 3ω
    assert np.abs(amp[0::2]).max() < 1e-12                   # no even harmonic
    # and the single-sinusoid trajectory excites all four parameters (P > 0), as an
    # independent Gauss–Legendre computation confirms
    res = exc.analyze(fourbar, traj, 2 * math.pi, windows=[math.pi])
    P = gauss_P(Y_hand, lambda t: (np.array([2 * math.sin(t), math.sin(t)]),
                                   np.array([2 * math.cos(t), math.cos(t)]),
                                   np.array([-2 * math.sin(t), -math.sin(t)])), 2 * math.pi, 40)
    assert res["Y"]["condition_number"] == pytest.approx(cond(P), rel=1e-6)
    assert res["Y"]["positive_definite"]


# ---------------------------------------------------------------- the command
def test_cli_text_plot_and_block_file(capsys, tmp_path):
    blk = tmp_path / "traj.yaml"
    blk.write_text("duration: 6.283185307179586\ntrajectory:\n  type: expression\n  q: ['2*sin(t)', 'sin(t)']\n")
    png = tmp_path / "pe.png"
    rc, out, err = run_cli(capsys, FOURBAR, blk, "--plot", png)
    assert rc == 0, err
    assert "condition number" in out and "weakest direction" in out
    assert png.stat().st_size > 10_000


def test_cli_not_exciting_exits_1(capsys, tmp_path):
    blk = tmp_path / "still.yaml"
    blk.write_text("trajectory: {type: expression, q: ['0.3', '0.1*t']}\nduration: 2\n")
    rc, out, _ = run_cli(capsys, FOURBAR, blk, "--json")
    assert rc == 1
    assert json.loads(out)["Y"]["positive_definite"] is False


@pytest.mark.parametrize("text, where", [
    ("trajectory: {type: fourier, period: 2, offset: [0, 0], sin: [[1, 2]], cos: [[1], [2]]}\n",
     "trajectory.sin"),
    ("trajectory: {type: fourier, period: -1, offset: [0, 0], sin: [[1], [2]], cos: [[1], [2]]}\n",
     "trajectory.period"),
    ("trajectory: {type: expression, q: ['sin(t)', 'cos(u)']}\nduration: 1\n", "trajectory.q[1]"),
    ("trajectory: {type: sinusoid, omega: [1, 2, 3]}\nduration: 1\n", "trajectory.omega"),
    ("trajectory: {type: expression, q: ['t', 't']}\n", "--duration"),
    ("trajectory: {type: sinusoid}\nspeed: 3\n", "speed"),
])
def test_cli_bad_input_exits_2(capsys, tmp_path, text, where):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    rc, out, err = run_cli(capsys, FOURBAR, f, "--json")
    assert rc == 2 and out == ""
    assert where in err


def test_cli_scenario_of_another_robot(capsys):
    rc, _, err = run_cli(capsys, ROOT / "robots" / "spatial_elbow.yaml", THESIS / "s3_4_4_adaptive.yaml")
    assert rc == 2 and "fourbar_arm" in err


def test_thesis_studies_table():
    """The table offered to ``reproduce``: the same κ as the independent computations above."""
    st = exc.thesis_studies()
    k = {r["scenario"]: r["condition_number"] for r in st["paths"]}
    assert k["s3_4_4_adaptive"] == pytest.approx(cond(gauss_P(Y_hand, sinusoid_hand, 3.0, 60)), rel=1e-6)
    assert k["s3_4_6_poly_adaptive"] == pytest.approx(cond(gauss_P(Y_hand, polynomial_hand, 4.0, 80)), rel=1e-6)
    amp = st["harmonic_example"]["Yd13_amplitudes"]
    assert amp[1] > amp[3] > amp[5] > amp[7] > 0 and max(amp[0::2]) < 1e-12
