"""Generated C of the θ-space laws (codegen/mechanism_c.py) against the Python reference.

The truth is :class:`roboadapt.runtime.mechanism_control.MechanismController` evaluating the same
CasADi functions of symbolic/integrated.py in NumPy (θ by atan2, Z = Z̃/d by the adjugate,
θ̇ by least squares, the laws, eq. 8-12 by a dense solve); the C computes Z by its own pivoted
LU, θ̇ by normal equations, and runs its own Newton.  Both crank mechanisms, both laws, random
states and a closed loop against MuJoCo; then the error paths (Newton, singular Z, bad input,
bad configuration), strict compilation and byte-identical regeneration.
"""
from __future__ import annotations

import filecmp
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from roboadapt.codegen import mechanism_c as mc
from roboadapt.codegen.generate import CFLAGS
from roboadapt.runtime.mechanism_binding import MechanismControllerC, init_message, step_message
from roboadapt.runtime.mechanism_control import (AdaptiveTheta, ComputedTorqueTheta, MechanismController, ThetaModel,
                                                 min_norm_certificate)
from roboadapt.runtime.mechanism_sim import integrated, sinusoid

ROOT = Path(__file__).resolve().parents[1]
MECHS = ROOT / "robots" / "mechanisms"
CRANKS = ["fourbar_crank", "two_arms_crank"]
#: two_arms_crank's arms declare no torque limits: weights of our own (unequal, so eq. 8-12 is weighted)
WEIGHTS = {"fourbar_crank": None, "two_arms_crank": [50.0, 30.0, 40.0, 20.0]}
DT = 0.002
ADAPTIVE = {"Lambda": 10.0, "Kd": 2.0, "Gamma": 0.5}
CT = {"K1": 20.0, "K2": 100.0}
TOL = 1e-12
CODE = {name: value for name, value, _ in mc.STEP_CODES}


@pytest.fixture(scope="module", params=CRANKS)
def mech(request):
    return request.param, integrated(MECHS / f"{request.param}.yaml")


def pair(im, name, law, gains, project=False, pi=None, **opts):
    """(Python reference, generated C) of the same law, gains and options."""
    tm = ThetaModel(im)
    if law == "adaptive":
        py = AdaptiveTheta(tm, gains["Lambda"], gains["Kd"], gains["Gamma"], gains.get("a0"), gains.get("a_min"),
                           gains.get("a_max"), gains.get("deadzone"), gains.get("lambda_f"))
    else:
        py = ComputedTorqueTheta(tm, gains["K1"], gains["K2"], im.pi_nominal if pi is None else pi)
    P = MechanismController(tm, py, DT, WEIGHTS[name], project=project, **opts)
    C = MechanismControllerC(im, law, gains, DT, WEIGHTS[name], pi=pi, project=project, **opts)
    return P, C


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max(initial=0.0) / max(1.0, np.abs(a).max(initial=0.0)))


def assert_same(P, C, tp, tc):
    assert C.status >= 0, step_message(C.status)
    assert rel(tp, tc) < TOL
    assert rel(P.theta, C.theta) < TOL
    assert rel(P.thd, C.thd) < TOL
    assert rel(P.F, C.F) < TOL
    assert rel(P.Z, C.Z) < TOL
    assert rel(P.law.a, C.law.a) < TOL


def random_sample(im, rng, off_manifold=0.0):
    th = rng.uniform(-math.pi, math.pi)
    q = im.solve_q([th]) + off_manifold * rng.normal(size=sum(t.model.n for t in im.terms))
    qd = rng.normal(size=q.size)
    return q, qd, rng.normal(size=1), rng.normal(size=1), rng.normal(size=1)


# ----------------------------------------------------------------------------- agreement


@pytest.mark.parametrize("law", ["adaptive", "composite", "computed-torque"])
@pytest.mark.parametrize("project", [False, True])
def test_random_states_match_the_python_reference(mech, law, project):
    """40 consecutive samples at random states (the adaptation and the composite law's filters
    carry over between them); with ``project`` the measured q is off the closure by ~1e-3 and
    both sides run Newton."""
    name, im = mech
    gains = dict(ADAPTIVE, a_min=[0.0], a_max=[10.0], deadzone=0.05) if law == "adaptive" else CT
    if law == "composite":
        gains, law = dict(ADAPTIVE, lambda_f=20.0, a_min=[-10.0], a_max=[10.0]), "adaptive"
    pi = im.pi_nominal * (1.0 + 0.2 * np.random.default_rng(7).uniform(-1, 1, im.pi_nominal.size))
    P, C = pair(im, name, law, gains, project=project, pi=None if law == "adaptive" else pi)
    rng = np.random.default_rng(3)
    for _ in range(40):
        s = random_sample(im, rng, 1e-3 if project else 0.0)
        tp, tc = P.step(*s), C.step(*s)
        assert_same(P, C, tp, tc)
        if "lambda_f" in gains:
            assert rel(P.law.e, C.law.e) < TOL
        if project:
            assert rel(P.q_model, C.q_model) < TOL
            assert np.abs(np.array(im.function("closure")(C.q_model, C.theta))).max() <= mc.DEFAULTS["newton_tol"]
    if law == "adaptive":
        assert abs(C.law.a[0] - im.base["nominal"][0]) > 1e-6      # the estimate moved: adaptation was exercised


def test_resolution_is_the_weighted_minimum_norm_solution(mech):
    """τ of the C solves Zᵀτ = F with the Python Z (eq. 8-5) and is optimal (KKT, eq. 8-12)."""
    name, im = mech
    P, C = pair(im, name, "computed-torque", CT)
    rng = np.random.default_rng(11)
    for _ in range(10):
        s = random_sample(im, rng)
        tau = C.step(*s)
        Z = np.array(im.function("Z")(s[0], C.theta))
        cert = min_norm_certificate(Z, C.F, tau, C.c)
        assert cert["residual"] < 1e-9 * max(1.0, np.abs(C.F).max())
        assert cert["kkt"] < 1e-12
        assert cert["null_dim"] == 0 or cert["min_increase"] > 0


@pytest.fixture(scope="module")
def loops(mech):
    """A closed loop of each law against MuJoCo (Python engine), 0.4 s at 500 Hz."""
    pytest.importorskip("mujoco")
    from roboadapt.runtime.mechanism_sim import run_mechanism

    name, im = mech
    out = {}
    for law, gains in (("adaptive", ADAPTIVE), ("computed-torque", CT)):
        out[law] = run_mechanism(MECHS / f"{name}.yaml", law, gains, sinusoid(0.0, 1.0, 2.0), duration=0.4,
                                 rate=500.0, theta0=[0.1], c=WEIGHTS[name],
                                 I_c_true=1.6 * im.pi_nominal[im.param_names.index("I_crank")])
    return out


@pytest.mark.parametrize("law", ["adaptive", "computed-torque"])
def test_closed_loop_against_mujoco_replayed_through_the_c(mech, loops, law):
    """The samples (q, q̇) MuJoCo produced in the Python-controlled loop, fed to the C in order:
    every τ and â equal the reference's to 1e-12 (the C state evolves as the Python one)."""
    name, im = mech
    run = loops[law]
    gains = ADAPTIVE if law == "adaptive" else CT
    pi = None
    if law == "computed-torque":
        pi = im.pi_nominal.copy()
        pi[im.param_names.index("I_crank")] *= 1.6      # run_mechanism's default: the plant's true model
    C = MechanismControllerC(im, law, gains, 1 / 500.0, WEIGHTS[name], pi=pi)
    ref = sinusoid(0.0, 1.0, 2.0)
    for k, t in enumerate(run.t):
        tc = C.step(run.q[k], run.qd[k], *ref(t))
        assert C.status >= 0
        assert rel(run.tau[k], tc) < TOL, k
        assert rel(run.theta[k], C.theta) < TOL
        assert rel(run.a_hat[k], C.law.a) < TOL      # recorded after the step: â_{k+1}


def test_closed_loop_engine_c(mech, loops):
    """run_mechanism(engine="c"): the same loop with the generated controller; it differs from the
    Python-controlled loop only by rounding carried through MuJoCo (1e-9 relative over 200 samples)."""
    from roboadapt.runtime.mechanism_sim import run_mechanism

    name, im = mech
    runc = run_mechanism(MECHS / f"{name}.yaml", "adaptive", ADAPTIVE, sinusoid(0.0, 1.0, 2.0), duration=0.4,
                         rate=500.0, theta0=[0.1], c=WEIGHTS[name],
                         I_c_true=1.6 * im.pi_nominal[im.param_names.index("I_crank")], engine="c")
    run = loops["adaptive"]
    assert runc.metrics["c_rejected"] == 0 and runc.metrics["engine"] == "c"
    assert rel(run.tau, runc.tau) < 1e-9
    assert rel(run.a_hat, runc.a_hat) < 1e-9
    with pytest.raises(ValueError, match="engine"):
        run_mechanism(MECHS / f"{name}.yaml", "adaptive", ADAPTIVE, sinusoid(0.0, 1.0, 2.0), duration=0.01,
                      engine="fortran")


@pytest.mark.parametrize("name", CRANKS)
def test_composite_prediction_error_vanishes_at_the_true_parameters(name):
    """Independent check of the filtered identity the composite law predicts with,
    F = d/dt(Mθ̇) − C_θᵀθ̇ + g_θ + F_θ: in a closed loop against MuJoCo (the generated controller,
    Γ ≈ 0 so that â stays where it starts), e = Wâ − y is small when â is the plant's I_c and
    large when â is half of it.  The residual at the true value is what the zero-order hold
    (F = Zᵀτ varies within a sample while τ is held) and the plant's soft grips leave: measured
    ≤ 1e-4 N·m (four-bar) and ≤ 8e-3 N·m (two arms, internal grip forces) against 0.16 and 0.64
    for the wrong value."""
    pytest.importorskip("mujoco")
    from roboadapt.runtime.mechanism_sim import run_mechanism

    im = integrated(MECHS / f"{name}.yaml")
    I_true = 1.6 * im.pi_nominal[im.param_names.index("I_crank")]
    ref = sinusoid(0.0, 1.0, 2.0)
    err = {}
    for a0 in (I_true, 0.5 * I_true):
        g = dict(ADAPTIVE, Kd=1.0, Gamma=1e-9, lambda_f=20.0, a0=[a0])
        run = run_mechanism(MECHS / f"{name}.yaml", "adaptive", g, ref, I_c_true=I_true, duration=0.6, rate=500.0,
                            theta0=[0.1], c=WEIGHTS[name], engine="c")
        assert abs(run.a_hat[-1, 0] - a0) < 1e-6 * a0
        C = MechanismControllerC(im, "adaptive", g, 1 / 500.0, WEIGHTS[name])
        es = []
        for k, t in enumerate(run.t):
            C.step(run.q[k], run.qd[k], *ref(t))
            es.append(np.abs(C.law.e).max())
        err[a0] = max(es[100:])           # after the filters' start-up (5/λ_f = 0.25 s)
    assert err[I_true] < 0.05 * err[0.5 * I_true], err


def test_bounds_hold_the_estimate_and_report_at_bound():
    """With a_max below the value the adaptation drives to, â stops at a_max in both (AT_BOUND in C)."""
    im = integrated(MECHS / "fourbar_crank.yaml")
    gains = dict(ADAPTIVE, Gamma=50.0, a_min=[0.0], a_max=[0.0501])
    P, C = pair(im, "fourbar_crank", "adaptive", gains)
    rng = np.random.default_rng(5)
    statuses = set()
    for _ in range(60):
        s = random_sample(im, rng)
        tp, tc = P.step(*s), C.step(*s)
        assert_same(P, C, tp, tc)
        statuses.add(C.status)
        assert 0.0 <= C.law.a[0] <= 0.0501
    assert CODE["AT_BOUND"] in statuses


def test_dead_zone_freezes_adaptation_inside_and_not_outside():
    im = integrated(MECHS / "fourbar_crank.yaml")
    q = im.solve_q([0.4])
    Z = np.array(im.function("Z")(q, [0.4])).ravel()
    for dz, moves in ((1.0, False), (1e-3, True)):
        C = MechanismControllerC(im, "adaptive", dict(ADAPTIVE, deadzone=dz), DT)
        a0 = C.law.a.copy()
        # θ̃ = 0, θ̃̇ = 0.1 → s = 0.1; θ̈_d = 3 so that Y = θ̈_r = 3 − Λ·0.1 ≠ 0
        C.step(q, 0.1 * Z, [0.4], [0.0], [3.0])
        assert C.status == CODE["OK"]
        assert (abs(C.law.a[0] - a0[0]) > 1e-6) == moves


# ----------------------------------------------------------------------------- error paths


def test_newton_failure_holds_the_torque_and_leaves_the_state():
    """project = 1, cap 1: a sample whose θ is 1.5 rad from the previous one is not solved from the
    previous solution in one Newton step (ERR_NEWTON, held finite τ, state untouched); the Python
    reference also fails there; the next consistent sample continues as if it had never come."""
    im = integrated(MECHS / "fourbar_crank.yaml")
    gains = ADAPTIVE
    P, C = pair(im, "fourbar_crank", "adaptive", gains, project=True, newton_max_iter=1)
    Pref, _ = pair(im, "fourbar_crank", "adaptive", gains, project=True, newton_max_iter=1)
    good = [(im.solve_q([th]), np.zeros(2), [th], [0.0], [0.0]) for th in (0.3, 0.3 + 1e-9)]
    t1 = C.step(*good[0])
    P.step(*good[0])
    assert C.status == CODE["OK"]
    a_before = C.law.a.copy()
    far = im.solve_q([1.8]) + 1e-3
    t2 = C.step(far, np.zeros(2), [1.8], [0.0], [0.0])
    assert C.status == CODE["ERR_NEWTON"]
    assert np.array_equal(t2, t1) and np.all(np.isfinite(t2))
    assert np.array_equal(C.law.a, a_before)
    Pref.step(*good[0])
    with pytest.raises(RuntimeError, match="closure not solved"):
        Pref.step(far, np.zeros(2), [1.8], [0.0], [0.0])
    t3, tp3 = C.step(*good[1]), P.step(*good[1])
    assert_same(P, C, tp3, t3)
    # with enough iterations the same far sample is solved
    C20 = MechanismControllerC(im, "adaptive", gains, DT, project=True, newton_max_iter=20)
    C20.step(*good[0])
    C20.step(far, np.zeros(2), [1.8], [0.0], [0.0])
    assert C20.status >= 0 and C20.newton_iterations > 1


def singular_q(im):
    """A configuration of the four-bar arm where det Φ_q = 0 (found by bisection on q2)."""
    f = im.function("closure_jac")

    def det(q2):
        return float(np.linalg.det(np.array(f([0.3, q2], [0.0])[0])))
    grid = np.linspace(-math.pi, math.pi, 721)
    vals = [det(x) for x in grid]
    i = next(i for i in range(len(grid) - 1) if vals[i] * vals[i + 1] < 0)
    lo, hi = grid[i], grid[i + 1]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if det(lo) * det(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return np.array([0.3, 0.5 * (lo + hi)])


def test_singular_z_gives_the_error_code_and_a_held_torque():
    im = integrated(MECHS / "fourbar_crank.yaml")
    qs = singular_q(im)
    Jq = np.array(im.function("closure_jac")(qs, [0.0])[0])
    assert abs(np.linalg.det(Jq)) < 1e-12 * np.abs(Jq).max() ** 2       # independent: the determinant vanishes
    for law, gains in (("adaptive", ADAPTIVE), ("computed-torque", CT)):
        C = MechanismControllerC(im, law, gains, DT)
        q0 = im.solve_q([0.5])
        t1 = C.step(q0, np.zeros(2), [0.5], [0.0], [0.0])
        assert C.status == CODE["OK"]
        t2 = C.step(qs, np.array([0.1, -0.1]), [0.5], [0.0], [0.0])
        assert C.status == CODE["ERR_SINGULAR"], step_message(C.status)
        assert np.array_equal(t1, t2) and np.all(np.isfinite(t2))
    # the Python evaluation there: Z = Z̃/d blows up (no finite torque to compare with)
    Zp = np.array(im.function("Z")(qs, ThetaModel(im).im.theta_of_q(qs)))
    assert not np.all(np.isfinite(Zp)) or np.abs(Zp).max() > 1e6
    # near (not at) the singularity, above the threshold, the C agrees with the Python reference
    near = qs + np.array([0.0, 0.05])
    P, C = pair(im, "fourbar_crank", "computed-torque", CT)
    s = (near, np.array([0.1, -0.1]), [0.5], [0.0], [0.0])
    assert_same(P, C, P.step(*s), C.step(*s))


def test_non_finite_input_is_rejected():
    im = integrated(MECHS / "fourbar_crank.yaml")
    C = MechanismControllerC(im, "adaptive", ADAPTIVE, DT)
    q0 = im.solve_q([0.5])
    t1 = C.step(q0, np.zeros(2), [0.6], [0.0], [0.0])
    for bad in ((np.array([np.nan, 0.0]), np.zeros(2), [0.5], [0.0], [0.0]),
                (q0, np.array([0.0, np.inf]), [0.5], [0.0], [0.0]),
                (q0, np.zeros(2), [np.nan], [0.0], [0.0])):
        t = C.step(*bad)
        assert C.status == CODE["ERR_INPUT"]
        assert np.array_equal(t, t1)
    with pytest.raises(ValueError, match="q: expected 2 values"):
        C.step(np.zeros(3), np.zeros(2), [0.5], [0.0], [0.0])


@pytest.mark.parametrize("law, change, field", [
    ("adaptive", {"dt": 0.0}, "dt"),
    ("adaptive", {"dt": float("nan")}, "dt"),
    ("adaptive", {"Lambda": [[1.0, 0.0]]}, None),                      # shape: refused by the binding
    ("adaptive", {"Lambda": -1.0}, "Lambda"),
    ("adaptive", {"Kd": 0.0}, "Kd"),
    ("adaptive", {"Gamma": -2.0}, "Gamma"),
    ("adaptive", {"Gamma": float("nan")}, "NaN"),
    ("adaptive", {"deadzone": -0.1}, "deadzone"),
    ("adaptive", {"a_min": [1.0], "a_max": [0.5]}, "a_min"),
    ("adaptive", {"c": [9.0, 0.0]}, "c"),
    ("adaptive", {"project": 2}, "project"),
    ("adaptive", {"project": 1, "newton_max_iter": 0}, "newton_max_iter"),
    ("adaptive", {"project": 1, "newton_tol": 0.0}, "newton_tol"),
    ("adaptive", {"singular_tol": 1.0}, "singular_tol"),
    ("composite", {"lambda_f": 0.0}, "lambda_f"),
    ("composite", {"lambda_f": float("inf")}, "NaN"),
    ("computed-torque", {"K1": -1.0}, "K1"),
    ("computed-torque", {"K2": 0.0}, "K2"),
    ("computed-torque", {"pi": "nan"}, "NaN"),
])
def test_init_refuses_bad_configurations(law, change, field):
    im = integrated(MECHS / "fourbar_crank.yaml")
    gains = dict(ADAPTIVE if law == "adaptive" else CT)
    if law == "composite":
        law, gains = "adaptive", dict(ADAPTIVE, lambda_f=20.0)
    kw, cfg = {}, {}
    for k, v in change.items():
        if k in gains or k in ("a_min", "a_max", "deadzone"):
            gains[k] = v
        elif k == "dt":
            kw["dt"] = v
        elif k == "c":
            kw["c"] = v
        elif k == "pi":
            pi = im.pi_nominal.copy()
            pi[0] = np.nan
            kw["pi"] = pi
        else:
            cfg[k] = v
    dt = kw.pop("dt", DT)
    with pytest.raises(ValueError) as err:
        MechanismControllerC(im, law, gains, dt, config=cfg, **kw)
    if field:
        assert field in str(err.value)
        assert "rejected the configuration" in str(err.value)


def test_init_and_step_codes_are_documented():
    doc = (ROOT / "docs" / "mechanism-c.md").read_text()
    for name, value, _ in mc.STEP_CODES:
        assert f"`{name}`" in doc and f"{value}" in doc
    for name, value, field, _ in mc.INIT_CODES:
        assert f"`{name}`" in doc
    assert init_message(-5) == "Gamma: not symmetric positive definite"


# ----------------------------------------------------------------------------- sources


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = {}
    for name in CRANKS:
        d = tmp_path_factory.mktemp(name) / name
        mc.write_mechanism(MECHS / f"{name}.yaml", None, d)
        out[name] = d
    return out


@pytest.mark.parametrize("name", CRANKS)
def test_makefile_builds_with_strict_flags_no_globals_only_libm(name, generated, tmp_path):
    work = tmp_path / name
    shutil.copytree(generated[name], work)
    assert CFLAGS.split()[:5] == ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    proc = subprocess.run(["make", "-j2"], cwd=work, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "warning" not in (proc.stdout + proc.stderr).lower()
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(work / f"lib{name}.so")], capture_output=True,
                        text=True).stdout
    allowed = {"sqrt", "cos", "sin", "sincos", "atan2", "floor", "fabs", "memcpy", "memset", "__cxa_finalize",
               "_ITM_deregisterTMCloneTable", "_ITM_registerTMCloneTable", "__gmon_start__", "tan", "pow", "exp", "log"}
    used = {line.split()[-1].split("@")[0] for line in nm.splitlines() if line.strip()}
    assert used <= allowed, used - allowed
    syms = subprocess.run(["nm", str(work / f"lib{name}.a")], capture_output=True, text=True).stdout
    writable = [line for line in syms.splitlines() if len(line.split()) == 3 and line.split()[1] in "BbDdGgSsCV"]
    assert not writable, writable
    src = "".join(p.read_text() for p in work.glob("*_theta_*.c"))
    for word in ("malloc", "calloc", "realloc", "free(", "printf", "fopen"):
        assert word not in src
    import re
    assert not re.findall(r"^static (?!const\b)[\w \*]+?\w+\s*(?:=|\[|;)", src, re.M)   # no mutable file-scope data


@pytest.mark.parametrize("name", CRANKS)
def test_regeneration_is_byte_identical(name, generated, tmp_path):
    again = tmp_path / name
    mc.write_mechanism(MECHS / f"{name}.yaml", None, again)
    names = sorted(p.name for p in again.iterdir())
    assert names == sorted(p.name for p in generated[name].iterdir())
    assert "MANIFEST.txt" in names and f"{name}_theta_adaptive_gradient.c" in names
    assert f"{name}_theta_adaptive_composite_cg.c" in names and f"{name}_theta_computed_torque.c" in names
    assert [n for n in names if not filecmp.cmp(again / n, generated[name] / n, shallow=False)] == []
    committed = ROOT / "generated" / name
    if committed.is_dir():    # once the lead has run `roboadapt generate --bundled`
        assert [n for n in names if not filecmp.cmp(again / n, committed / n, shallow=False)] == []


# ----------------------------------------------------------------------------- CLI


def test_cli_generates_a_mechanism_and_refuses_bad_input(tmp_path, capsys):
    from roboadapt.runtime.cli import main

    out = tmp_path / "ct"
    assert main(["--quiet", "generate", str(MECHS / "fourbar_crank.yaml"), "--law", "theta-computed-torque",
                 "--out", str(out)]) == 0
    assert (out / "fourbar_crank_theta_computed_torque.c").is_file() and (out / "MANIFEST.txt").is_file()
    capsys.readouterr()
    cases = [
        (["--law", "slotine-li"], "--law: 'slotine-li' is a free-motion law"),
        (["--law", "theta-adaptive", "--adaptation", "composite-bgf"], "--adaptation: 'composite-bgf'"),
        (["--law", "theta-computed-torque", "--adaptation", "gradient"], "--adaptation: 'gradient'"),
    ]
    for extra, message in cases:
        bad = tmp_path / "bad"
        assert main(["--quiet", "generate", str(MECHS / "fourbar_crank.yaml"), *extra, "--out", str(bad)]) == 2
        assert message in capsys.readouterr().err
        assert not bad.exists()
    bad = tmp_path / "bad"
    assert main(["--quiet", "generate", str(MECHS / "two_link_line.yaml"), "--law", "theta-adaptive",
                 "--out", str(bad)]) == 2
    # a contour mechanism takes the contour laws (codegen/contour_c.py, tests/test_contour_c.py)
    assert "--law: 'theta-adaptive' is not a contour law" in capsys.readouterr().err and not bad.exists()
    broken = tmp_path / "broken.yaml"
    broken.write_text((MECHS / "fourbar_crank.yaml").read_text().replace("radius: r_c", "radius: -1")
                      .replace("../fourbar_arm.yaml", str(ROOT / "robots" / "fourbar_arm.yaml")))
    assert main(["--quiet", "generate", str(broken), "--law", "theta-adaptive", "--out", str(bad)]) == 2
    assert "radius" in capsys.readouterr().err and not bad.exists()


def test_generate_bundled_writes_the_crank_mechanisms(tmp_path):
    """`generate --bundled` on a root with the two robots the cranks place: generated/<mechanism>/
    for both cranks (computed torque, gradient, composite), identical to write_mechanism's output;
    the contour mechanisms get their contour folders."""
    from roboadapt.runtime.cli import main

    (tmp_path / "robots" / "mechanisms").mkdir(parents=True)
    for r in ("fourbar_arm", "two_link_gravity"):
        shutil.copy(ROOT / "robots" / f"{r}.yaml", tmp_path / "robots")
    for p in MECHS.glob("*.yaml"):
        if p.stem != "elbow_plane":     # the spatial robot's plane contact: tests/test_contour_plane.py
            shutil.copy(p, tmp_path / "robots" / "mechanisms")
    assert main(["--quiet", "generate", "--bundled", "--root", str(tmp_path)]) == 0
    gen = tmp_path / "generated"
    # the contour mechanisms get their folders too (codegen/contour_c.py, tests/test_contour_c.py)
    assert sorted(p.name for p in gen.iterdir()) == sorted(["fourbar_arm", "two_link_gravity", *CRANKS,
                                                            "two_link_circle", "two_link_line"])
    for name in CRANKS:
        own = tmp_path / "own" / name
        mc.write_mechanism(tmp_path / "robots" / "mechanisms" / f"{name}.yaml", None, own)
        names = sorted(p.name for p in own.iterdir())
        assert names == sorted(p.name for p in (gen / name).iterdir())
        assert [n for n in names if not filecmp.cmp(own / n, gen / name / n, shallow=False)] == []
