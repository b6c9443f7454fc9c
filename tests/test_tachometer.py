"""The tachometer filter's discretization (runtime/sensors.py, docs/tachometer.md).

Truths: the matrix exponential of the cascade (scipy.linalg.expm, Van Loan's augmented matrix)
for the coefficients; the closed-form response of n identical first-order stages to a ramp
(t − n/ω + …, which first-order hold reproduces exactly); a tight adaptive ODE solution
(scipy solve_ivp) for a sinusoid; and the §5 runs themselves under halving of the plant substep.
"""
from importlib import resources
import math

import mpmath
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from roboadapt.runtime.sensors import Tachometer, noise_hold, tachometer_coefficients


def _cascade(P, w):
    A = w * (-np.eye(P) + np.eye(P, k=-1))
    B = np.zeros(P)
    B[0] = w
    return A, B


@pytest.mark.parametrize("P,f,h", [(1, 50, 5e-4), (4, 50, 5e-4), (4, 50, 1e-6), (3, 30, 5e-3), (6, 200, 1e-3)])
def test_coefficients_are_the_matrix_exponential(P, f, h):
    mpmath.mp.dps = 40
    """phi, Γ₀ (held step) and Γ₁ (ramp s/h) equal the blocks of expm([[A, B, 0], [0, 0, 1/h], [0, 0, 0]]·h),
    evaluated in 40-digit arithmetic (mpmath) so that even the 1e-17 entries at ωh = 3e-4 are a truth."""
    w = 2 * np.pi * f
    A, B = _cascade(P, w)
    M = np.zeros((P + 2, P + 2))
    M[:P, :P], M[:P, P], M[P, P + 1] = A, B, 1 / h
    E = np.array(mpmath.expm(mpmath.matrix((M * h).tolist())).tolist(), dtype=float)   # 40 digits
    assert np.allclose(E, expm(M * h), rtol=1e-12, atol=1e-15)                            # and double
    phi, gp, gn, gz = tachometer_coefficients(P, w, h)
    Phi = sum(np.diag(np.full(P - k, phi[k]), -k) for k in range(P))
    assert np.allclose(Phi, E[:P, :P], rtol=1e-13, atol=1e-16)
    assert np.allclose(gz, E[:P, P], rtol=1e-12, atol=0)       # relative: nothing cancels, even at ωh = 3e-4
    assert np.allclose(gn, E[:P, P + 1], rtol=1e-12, atol=0)
    assert np.allclose(gp, gz - gn, rtol=1e-12, atol=0)


def test_ramp_is_exact_at_any_substep():
    """A ramp u = c·t from rest: every stage's closed form (n stages: c(t − n/ω + e^{−ωt} Σ_{k<n}
    (n − k)(ωt)^k/(k!·ω))) is reproduced to round-off at the 0.5 ms substep of the §5 runs, and
    the four-pole filter delays the ramp by 4/ω = 12.73 ms (the former per-substep scheme: 11.7 ms)."""
    w, c, h = 2 * np.pi * 50, 2.0, 5e-4
    tach = Tachometer(1, 0.0, 4, 50.0)
    tach.update(np.array([0.0]), h)
    t = 0.0
    for _ in range(600):
        t += h
        tach.update(np.array([c * t]), h)
    for n in range(1, 5):
        exact = c * (t - n / w + math.exp(-w * t) * sum((n - k) * (w * t) ** k / (math.factorial(k) * w)
                                                         for k in range(n)))
        assert tach.x[n - 1][0] == pytest.approx(exact, rel=1e-12)
    assert (c * t - tach.read()[0]) / c == pytest.approx(4 / w, rel=1e-9)


def test_sinusoid_converges_at_second_order():
    """u = sin(2π·5 t) (smooth, not linear): against solve_ivp at rtol 1e-12 the error falls ~4×
    per halving of h (first-order hold), and at the §5 substep it is below 1e-5 of the amplitude."""
    w, W = 2 * np.pi * 50, 2 * np.pi * 5
    A, B = _cascade(4, w)
    T = 0.3
    ref = solve_ivp(lambda t, x: A @ x + B * np.sin(W * t), (0, T), np.zeros(4), method="DOP853",
                    rtol=1e-12, atol=1e-14).y[:, -1]
    errs = []
    for h in (1e-3, 5e-4, 2.5e-4):
        tach = Tachometer(1, 0.0, 4, 50.0)
        tach.update(np.array([0.0]), h)
        steps = int(round(T / h))
        for k in range(1, steps + 1):
            tach.update(np.array([np.sin(W * k * h)]), h)
        errs.append(np.abs(tach.x[:, 0] - ref).max())
    assert errs[1] < 1e-5
    assert 3.5 < errs[0] / errs[1] < 4.5 and 3.5 < errs[1] / errs[2] < 4.5, errs


def test_held_noise_is_substep_independent():
    """The same noise draws held over one substep of h or two of h/2, a linear velocity: the
    outputs agree to round-off (what makes the §5 runs comparable under halving)."""
    c = 1.5
    a = Tachometer(2, 0.3, 4, 50.0, np.random.default_rng(7), noise_hold=1)
    b = Tachometer(2, 0.3, 4, 50.0, np.random.default_rng(7), noise_hold=2)
    h = 5e-4
    a.update(np.zeros(2), h)
    b.update(np.zeros(2), h / 2)
    for k in range(1, 201):
        a.update(np.full(2, c * k * h), h)
        b.update(np.full(2, c * (k - 0.5) * h), h / 2)
        b.update(np.full(2, c * k * h), h / 2)
        assert np.allclose(a.read(), b.read(), rtol=0, atol=1e-13)
    assert np.std([a.read()]) > 0


def test_noise_rate_validation(tmp_path):
    """sensors.velocity_noise_hz must divide controller_hz × plant_substeps: path and reason, exit 2."""
    import subprocess
    import sys
    import yaml
    src = resources.files("roboadapt.robots") / "scenarios" / "thesis" / "s5_3_adaptive.yaml"
    doc = yaml.safe_load(src.read_text())
    doc["robot"] = str(resources.files("roboadapt.robots") / "fourbar_arm.yaml")
    doc["sensors"]["velocity_noise_hz"] = 1500
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(doc))
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "roboadapt", "simulate", str(bad), "--json", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    assert "sensors.velocity_noise_hz" in p.stderr and "whole number" in p.stderr
    assert not out.exists()
    from roboadapt.runtime.scenario import load
    doc["sensors"]["velocity_noise_hz"] = 1000
    good = tmp_path / "good.yaml"
    good.write_text(yaml.safe_dump(doc))
    assert noise_hold(load(good).doc) == 200 * doc["rates"]["plant_substeps"] // 1000


@pytest.mark.parametrize("name", ["s5_3_pd", "s5_4_adaptive", "s5_4_computed_torque", "s5_5_adaptive_load",
                                  "s5_5_computed_torque_load"])
def test_chapter5_runs_converge_under_halving(name):
    """Halving the plant substep (10 → 20 → 40, the noise kept) changes the quoted numbers (peak and
    RMS error per joint, final ‖â − a‖) by less than 0.5 %: the §5 runs are converged in their
    substep (before the exact filter: 1 % to 6 %)."""
    from roboadapt.runtime.compiled_loop import ct_change, run_compiled
    from roboadapt.runtime.scenario import load
    from roboadapt.runtime.study_runs import _library, _model, _with_substeps
    scn = load(resources.files("roboadapt.robots") / "scenarios" / "thesis" / f"{name}.yaml")
    model = _model(scn.robot)
    lib = _library(model, scn.law, scn.adaptation)
    r = [run_compiled(_with_substeps(scn, n), model, lib=lib).metrics for n in (10, 20, 40)]
    assert ct_change(r[1], r[0]) < 0.005 and ct_change(r[2], r[1]) < 0.005


def test_s5_3_adaptive_converges_without_noise():
    """§5.3 adaptive (the run near its stability margin): with the noise off it converges under
    halving (< 0.5 % from 40 substeps on); with the noise its peak errors scatter by 1–2 % (see
    docs/tachometer.md), so only the noise-free run is asserted here."""
    from roboadapt.runtime.compiled_loop import ct_change, run_compiled
    from roboadapt.runtime.scenario import load
    from roboadapt.runtime.study_runs import _library, _model, _with_substeps
    from dataclasses import replace
    scn = load(resources.files("roboadapt.robots") / "scenarios" / "thesis" / "s5_3_adaptive.yaml")
    scn = replace(scn, doc=scn.doc.model_copy(update={"sensors": scn.doc.sensors.model_copy(update={"velocity_noise": 0.0})}))
    model = _model(scn.robot)
    lib = _library(model, scn.law, scn.adaptation)
    r = [run_compiled(_with_substeps(scn, n), model, lib=lib).metrics for n in (40, 80, 160)]
    assert ct_change(r[1], r[0]) < 0.005 and ct_change(r[2], r[1]) < 0.005
