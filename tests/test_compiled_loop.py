"""The closed loop in C (codegen/loop_c.py, runtime/compiled_loop.py) against the Python-driven
loop of runtime/simulate.py, which is the truth: same scenario and seed ⇒ the same log.

Every bundled scenario (robots/scenarios/, the thesis studies included) is run by both
engines and every logged signal is compared bit for bit; the default run caps each scenario at
0.3 simulated seconds, ``ROBOADAPT_FULL_LOOP=1`` runs the full durations.  The options no
bundled scenario uses (expression trajectories, fractional and whole delays, noise without
filters, noise handed over in several blocks, closed point-to-point cycles with repeats, an
initial state off the trajectory, both kinds of divergence, decimation) are tested on
purpose-made scenarios.
"""
import copy
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from roboadapt.runtime import scenario
from roboadapt.runtime.compiled_loop import LOG_KEYS, loop_library, run_compiled
from roboadapt.runtime.simulate import run
from roboadapt.symbolic.description import DescriptionError
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
FULL = os.environ.get("ROBOADAPT_FULL_LOOP") == "1"
BUNDLED = sorted((ROOT / "robots" / "scenarios").glob("*.yaml")) + sorted(
    (ROOT / "robots" / "scenarios" / "thesis").glob("*.yaml"))
FOURBAR = str(ROOT / "robots" / "fourbar_arm.yaml")
BASE = {"robot": FOURBAR, "law": "slotine-li", "adaptation": "gradient",
        "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03}, "duration": 1.0,
        "rates": {"controller_hz": 200, "plant_substeps": 10}}

_MODELS = {}


def model_of(scn):
    if scn.robot.source not in _MODELS:
        _MODELS[scn.robot.source] = build_model(scn.robot)
    return _MODELS[scn.robot.source]


def differences(py, c, rtol=0.0):
    """Signals whose logs differ (shape, or any value beyond rtol·max(1, |x|))."""
    bad = []
    assert set(py.log) == set(c.log) and set(LOG_KEYS) | {"a_true"} <= set(py.log)
    for k in py.log:
        a, b = np.asarray(py.log[k]), np.asarray(c.log[k])
        if a.shape != b.shape or a.dtype != b.dtype:
            bad.append(f"{k}: shape {a.shape} vs {b.shape}")
        elif a.dtype.kind in "US":            # names and units carried by the log
            if not np.array_equal(a, b):
                bad.append(f"{k}: {a} vs {b}")
        elif rtol == 0.0:
            if not np.array_equal(a, b, equal_nan=True):
                bad.append(f"{k}: max diff {np.nanmax(np.abs(a - b)):.3g}")
        elif a.size and not np.all(np.abs(a - b) <= rtol * np.maximum(1.0, np.abs(a))):
            bad.append(f"{k}: max diff {np.nanmax(np.abs(a - b)):.3g}")
    return bad


def scenario_file(tmp_path, doc, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    return scenario.load(p)


def variant(**upd):
    d = copy.deepcopy(BASE)
    d.update(upd)
    return d


@pytest.mark.parametrize("path", BUNDLED, ids=[p.name for p in BUNDLED])
def test_bundled_scenarios_bit_identical(path):
    """Both engines on the same library: every signal of every sample is the same double."""
    scn = scenario.load(path)
    if not FULL:
        scn.doc.duration = min(scn.doc.duration, 0.3)
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    c = run_compiled(scn, model, lib=lib)
    py = run(scn, model, lib=lib)
    if scn.doc.trajectory.type == "fourier":     # numpy's S @ sin(kωt) sums in BLAS's order
        assert differences(py, c, rtol=1e-12) == []
        assert_metrics_close(c.metrics, py.metrics)
    else:
        assert differences(py, c) == []
        assert c.metrics == py.metrics
    if c.metrics["diverged_at"] is None:
        assert len(c.log["t"]) == int(round(scn.doc.duration * scn.doc.rates.controller_hz))


def test_python_loop_with_its_own_library():
    """The Python loop's own library (simulate.compiled_library, no loop source in it) gives the
    same log: the loop source does not change the controller's or the plant's machine code."""
    scn = scenario.load(ROOT / "robots" / "scenarios" / "thesis" / "s5_5_adaptive_load.yaml")
    model = model_of(scn)
    assert differences(run(scn, model), run_compiled(scn, model)) == []


FEATURES = {
    "fractional_delay": {"plant": {"delay_samples": 1.3}},
    "half_sample_delay_everything_on": {
        "plant": {"delay_samples": 0.5, "saturation": [2, 2], "actuator_bandwidth": 40, "coulomb": 0.05,
                  "viscous": [0.01, 0.02], "prediction_torque": "delivered"},
        "adaptation": "composite-bgf",
        "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03, "lambda_f": 30, "lambda0": 1, "k0": 0.1,
                  "stiction": [0.02, 0.01], "deadzone": [0.001, 0.001]},
        "sensors": {"encoder_bits_per_pi": 10, "velocity_noise": 0.05, "tachometer_poles": 2,
                    "tachometer_cutoff_hz": 30},
        "seed": 7},
    "noise_without_filters": {"sensors": {"velocity_noise": 0.01}, "seed": 3},
    "two_whole_samples_of_delay": {"plant": {"delay_samples": 2}, "gains": {"Kd": 1, "Lambda": 5, "Gamma": 0.03}},
    "closed_point_to_point_repeated": {
        "trajectory": {"type": "point-to-point", "waypoints_deg": [[0, 0], [30, 60], [-20, 10]],
                       "move_time": 0.3, "rest_time": 0.05, "repeat": 2}, "duration": 2.5},
    "open_point_to_point_no_rest": {
        "trajectory": {"type": "point-to-point", "waypoints": [[0, 0], [0.5, 1.0], [1.0, -0.5]],
                       "move_time": 0.25, "rest_time": 0.0, "closed": False}, "duration": 1.0},
    "initial_state_off_the_trajectory": {"initial_state": {"q": [0.1, 0.2], "qd": [0.5, -0.5]}},
    "integral_law_pi_adaptation": {"law": "slotine-li-integral", "adaptation": "gradient",
                                   "gains": {"Kd": 3, "Lambda": 10, "Lambda2": 20, "Gamma": 0.03}},
    "lambda_h_cf_time_varying_bound": {
        "law": "slotine-li-lambda-h", "adaptation": "composite-cf",
        "gains": {"Lambda": 10, "lambda_h": 5, "Gamma": 0.03, "lambda_f": 30, "lambda0": 1, "K0": 0.05,
                  "k_end": 0.5, "k_tau": 0.5}},
    "computed_torque_estimator_sls": {"law": "computed-torque", "adaptation": "estimator-sls",
                                      "gains": {"omega": 10, "Gamma": 0.03, "lambda_f": 30},
                                      "initial_estimates": "nominal"},
}


@pytest.mark.parametrize("name", sorted(FEATURES))
def test_features_bit_identical(name, tmp_path):
    scn = scenario_file(tmp_path, variant(**FEATURES[name]))
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    # a small noise block: the noise crosses several C calls
    c = run_compiled(scn, model, lib=lib, noise_block=1000)
    py = run(scn, model, lib=lib)
    assert differences(py, c) == []
    assert c.metrics == py.metrics


def test_expression_trajectory(tmp_path):
    """An expression trajectory runs as CasADi-generated C (derivatives by algorithmic
    differentiation, where the Python loop differentiates with sympy): equal to rounding."""
    scn = scenario_file(tmp_path, variant(trajectory={"type": "expression", "q": [
        "pi/4 + 0.5*sin(2*t)", "0.3*cos(3*t)^2 - exp(-t) + atan2(t, 1 + t^2)"]}, duration=2.0))
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    c, py = run_compiled(scn, model, lib=lib), run(scn, model, lib=lib)
    assert differences(py, c, rtol=1e-12) == []
    # and the trajectory itself is q(t) with its derivatives: compare with the closed form
    t = c.log["t"]
    assert np.allclose(c.log["q_d"][:, 0], np.pi / 4 + 0.5 * np.sin(2 * t), rtol=0, atol=1e-15)
    assert np.allclose(c.log["qd_d"][:, 0], np.cos(2 * t), rtol=0, atol=1e-15)
    qd2 = -1.8 * np.cos(3 * t) * np.sin(3 * t) + np.exp(-t) + (1 - t ** 2) / ((1 + t ** 2) ** 2 + t ** 2)
    assert np.allclose(c.log["qd_d"][:, 1], qd2, rtol=0, atol=1e-14)


def assert_metrics_close(c, py, rtol=1e-10, where="metrics"):
    """The same metric keys (recursively); numbers equal to rtol, strings and None exactly."""
    if isinstance(py, dict):
        assert isinstance(c, dict) and set(c) == set(py), where
        for k in py:
            assert_metrics_close(c[k], py[k], rtol, f"{where}.{k}")
        return
    try:
        x = np.asarray(py, dtype=float)
    except (TypeError, ValueError):
        x = None
    if x is None or isinstance(py, bool) or py is None:
        assert c == py, where
    else:
        assert np.allclose(np.asarray(c, dtype=float), x, rtol=rtol, atol=1e-12, equal_nan=True), where


def test_fourier_trajectory(tmp_path):
    """type: fourier (the designs of roboadapt excite) in the C loop: the Python loop's log to
    rounding (numpy forms S·sin(kωt) by a BLAS product whose summation order is the library's,
    so not bit for bit), and q_d and its derivatives are the series' closed form."""
    S = [[0.3, -0.1, 0.05], [0.2, 0.0, -0.07]]
    C = [[-0.2, 0.04, 0.0], [0.1, 0.08, 0.02]]
    scn = scenario_file(tmp_path, variant(trajectory={"type": "fourier", "period": 2.5, "offset": [0.2, -0.3],
                                                      "sin": S, "cos": C}, duration=2.0,
                                          plant={"delay_samples": 0.5}))
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    c, py = run_compiled(scn, model, lib=lib), run(scn, model, lib=lib)
    assert differences(py, c, rtol=1e-12) == []
    assert_metrics_close(c.metrics, py.metrics)
    t = c.log["t"][:, None]
    w = 2 * np.pi / 2.5 * np.arange(1, 4)
    S, C = np.array(S), np.array(C)
    q = np.array([0.2, -0.3]) + np.sin(t * w) @ S.T + np.cos(t * w) @ C.T
    qd = (np.cos(t * w) * w) @ S.T - (np.sin(t * w) * w) @ C.T
    assert np.allclose(c.log["q_d"], q, rtol=0, atol=1e-15)
    assert np.allclose(c.log["qd_d"], qd, rtol=0, atol=1e-14)


def test_divergence_inertia_loses_definiteness(tmp_path):
    """K_d = 400 at 200 Hz is unstable as a sampled law; the four-bar's H then fails in a
    substep.  Both engines stop at the same sample with the same reason."""
    scn = scenario_file(tmp_path, variant(gains={"Kd": 400, "Lambda": 10, "Gamma": 0.03}, duration=3.0))
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    c, py = run_compiled(scn, model, lib=lib), run(scn, model, lib=lib)
    assert py.metrics["diverged_at"] is not None and len(py.log["t"]) < 600
    assert differences(py, c) == []
    assert c.metrics == py.metrics


def test_decimated_divergence_logs_the_last_sample(tmp_path):
    """A decimated log ends with the sample at which the loop diverged (its pre-substep state)."""
    scn = scenario_file(tmp_path, variant(gains={"Kd": 400, "Lambda": 10, "Gamma": 0.03}, duration=3.0))
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    py = run(scn, model, lib=lib)
    c = run_compiled(scn, model, lib=lib, decimate=2)
    last = len(py.log["t"]) - 1
    assert last % 2 == 1                      # the diverging sample is not a decimation row
    rows = sorted(set(range(0, last + 1, 2)) | {last})
    for k in LOG_KEYS:
        assert np.array_equal(c.log[k], np.asarray(py.log[k])[rows]), k
    assert c.metrics["diverged_at"] == py.metrics["diverged_at"]


def test_divergence_state(tmp_path):
    """The one-link arm's H is constant (it cannot fail); an unstable sampled PD drives q̇ past
    1e4 rad/s: 'plant state diverged' at the same sample in both engines."""
    doc = {"robot": str(ROOT / "robots" / "one_link.yaml"), "law": "pd", "gains": {"Kp": 1, "Kd": 100},
           "trajectory": {"type": "sinusoid", "offset": [0], "amplitude": [1], "omega": [3]},
           "rates": {"controller_hz": 200, "plant_substeps": 2}, "duration": 5.0}
    scn = scenario_file(tmp_path, doc)
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    c, py = run_compiled(scn, model, lib=lib), run(scn, model, lib=lib)
    assert py.metrics["diverged_reason"] == "plant state diverged"
    assert differences(py, c) == []
    assert c.metrics == py.metrics


def test_decimation(tmp_path):
    """decimate = k keeps rows 0, k, 2k, … and the last of the full log; peak errors, RMS and
    peak torques are the full-rate ones, to the bit (the C loop accumulates them at every
    sample with the Python accumulator's operations)."""
    scn = scenario_file(tmp_path, variant(**FEATURES["half_sample_delay_everything_on"]))
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    py = run(scn, model, lib=lib)
    c = run_compiled(scn, model, lib=lib, decimate=7)
    rows = list(range(0, 200, 7)) + [199]
    for k in LOG_KEYS:
        assert np.array_equal(c.log[k], np.asarray(py.log[k])[rows]), k
    for k in ("peak_error_deg", "peak_abs_error_deg", "peak_torque", "rms_error_deg"):
        assert c.metrics[k] == py.metrics[k], k
    assert c.metrics["log_every"] == 7


_SLIDER = """
name: rp_slider_stats
planar: true
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi], torque_limit: 20}
  - {name: d2, type: prismatic, limits: [0, 1], torque_limit: 50}
bodies:
  - {name: link1, parent: base, joint: {type: revolute, axis: [0, 0, 1], position: q1},
     mass: 1.0, com: [0.2, 0], inertia: 0.02}
  - {name: slider, parent: link1, joint: {type: prismatic, axis: [1, 0, 0], position: d2},
     mass: 0.5, com: [0, 0], inertia: 0.01}
"""


@pytest.mark.parametrize("decimate", [1, 4])
def test_statistics_in_display_units_revolute_and_prismatic(tmp_path, decimate):
    """The C loop's full-rate statistics are the Python accumulator's doubles for a revolute
    coordinate (degrees) and a prismatic one (metres), decimated or not, and they are the
    statistics of the full-rate log recomputed here with numpy (first peak, sequential sum)."""
    (tmp_path / "slider.yaml").write_text(_SLIDER)
    scn = scenario_file(tmp_path, {
        "robot": "slider.yaml", "law": "slotine-li", "adaptation": "gradient",
        "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.1}, "duration": 0.6,
        "trajectory": {"type": "sinusoid", "offset": [0, 0.3], "amplitude": [0.5, 0.1], "omega": [2, 3]},
        "initial_state": {"q": [0.05, 0.32]}})
    model = model_of(scn)
    lib = loop_library(model, scn.law, scn.adaptation)
    py = run(scn, model, lib=lib)
    c = run_compiled(scn, model, lib=lib, decimate=decimate)
    for k in ("peak_error_deg", "peak_abs_error_deg", "rms_error_deg", "peak_error_m", "peak_abs_error_m",
              "rms_error_m", "peak_torque"):
        assert c.metrics[k] == py.metrics[k], k
    err = np.asarray(py.log["q"]) - np.asarray(py.log["q_d"])
    e = np.column_stack([np.degrees(err[:, 0]), err[:, 1]])
    first = np.abs(e).argmax(axis=0)
    assert c.metrics["peak_error_deg"][0] == e[first[0], 0] and c.metrics["peak_error_m"][1] == e[first[1], 1]
    sq = [0.0, 0.0]
    for row in e:
        sq = [sq[0] + row[0] * row[0], sq[1] + row[1] * row[1]]
    assert c.metrics["rms_error_deg"][0] == np.sqrt(sq[0] / len(e))
    assert c.metrics["rms_error_m"][1] == np.sqrt(sq[1] / len(e))
    assert c.metrics["peak_error_m"][0] is None and c.metrics["peak_error_deg"][1] is None
    assert abs(c.metrics["peak_error_deg"][0]) > 1.0      # the initial offset, in degrees, not radians


def test_second_run_starts_from_the_first(tmp_path):
    """initial_estimates: {from_scenario: …} runs the first scenario in C too."""
    thesis = ROOT / "robots" / "scenarios" / "thesis"
    first = scenario.load(thesis / "s5_5_adaptive_load.yaml")
    second = scenario.load(thesis / "s5_5_adaptive_load_second_run.yaml")
    c = run_compiled(second, model_of(second))
    py = run(second, model_of(second))
    assert differences(py, c) == []
    assert c.metrics == py.metrics


def test_bad_arguments(tmp_path):
    scn = scenario_file(tmp_path, variant())
    for bad in (0, -1, 2.5):
        with pytest.raises(DescriptionError) as err:
            run_compiled(scn, model_of(scn), decimate=bad)
        assert err.value.problems[0][0] == "decimate"


_SAN_MAIN = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "@L@.h"
#define N @N@
#define M @M@
int main(void)
{
  static @L@_state st;
  @L@_config lc;
  @P@_config cc;
  @R@_plant_config pc;
  static double kw[3] = {2.0, 4.0, 6.0}, fs[3 * N], fc[3 * N];
  static double wp[3 * N], tach[3 * N], tcoef[8] = {0.9, 0.09, 0.005, 0.0, 0.05, 0.045, 0.05, 0.095}, ring[3 * N], noise[50 * 10 * N], noise0[N];
  static double t[2000], q[2000 * N], a_hat[2000 * M], gn[2000];
  @L@_log log;
  double q0[N], qd0[N], pi[] = @PI@;
  long done = 0, r;
  int i, traj, rc;
  for (i = 0; i < 50 * 10 * N; ++i) noise[i] = 0.01 * sin(1.3 * i);
  for (i = 0; i < N; ++i) noise0[i] = 0.001 * i;
  for (i = 0; i < 3 * N; ++i) { wp[i] = 0.3 * (i % 3) - 0.2; fs[i] = 0.1 * (i % 4); fc[i] = -0.05 * (i % 3); }
  for (traj = 0; traj < 5; ++traj) {
    if (traj == 3) continue;     /* the expression type needs its own library */
    memset(&lc, 0, sizeof lc); memset(&cc, 0, sizeof cc); memset(&pc, 0, sizeof pc); memset(&log, 0, sizeof log);
    lc.dt = 0.005; lc.nsub = 10; lc.h = lc.dt / 10; lc.delay_whole = 1; lc.delay_late = 5; lc.delivered = 1;
    lc.enc_delta = 3.14159 / 4096; lc.tach_poles = 2; lc.tach_coef = tcoef; lc.noise = 1; lc.noise_hold = 2; lc.traj = traj;
    for (i = 0; i < N; ++i) { lc.offset[i] = 0.5; lc.amplitude[i] = 0.3; lc.omega[i] = 2 + i; }
    lc.waypoints = wp; lc.n_waypoints = 3; lc.move_time = 0.2; lc.rest_time = 0.05; lc.cycle = 0.75; lc.duration = 1.5;
    lc.harmonics = 3; lc.kw = kw; lc.fsin = fs; lc.fcos = fc;
    lc.decimate = 3; lc.gain_varies = 1;
    cc.dt = lc.dt; cc.lambda_f = 30; cc.lambda0 = 1; cc.k0 = 1; cc.k_end = 1; cc.k_tau = 1;
    for (i = 0; i < N; ++i) { cc.Kd[i * N + i] = 3; cc.Lambda[i * N + i] = 10; cc.deadzone[i] = 1e-3; cc.stiction[i] = 0.01; }
    for (i = 0; i < M; ++i) cc.Gamma[i * M + i] = 0.03;
    memcpy(pc.pi, pi, sizeof pi);
    for (i = 0; i < N; ++i) { pc.tau_max[i] = 5; pc.coulomb[i] = 0.05; }
    pc.actuator_bandwidth = 40;
    for (i = 0; i < N; ++i) { q0[i] = 0.5; qd0[i] = 0; }
    log.t = t; log.q = q; log.a_hat = a_hat; log.gain_norm = gn;
    rc = @L@_init(&st, &lc, &cc, 0, &pc, q0, qd0, tach, ring, noise0);
    if (rc != 0) { printf("init %d\n", rc); return 1; }
    for (done = 0, r = 0; r < 6; ++r) done += @L@_run(&st, 50, noise, &log);
    if (done != 300 || @L@_rows(&st) != 100) { printf("ran %ld rows %ld status %d\n", done, @L@_rows(&st), @L@_status(&st)); return 2; }
    for (i = 0; i < 100 * N; ++i) if (!isfinite(q[i])) return 3;
    printf("traj %d q %.6f a %.6f |P| %.6f\n", traj, q[99 * N], a_hat[99 * M], gn[99]);
  }
  return 0;
}
"""


def test_loop_under_sanitizers(tmp_path):
    """-fsanitize=address,undefined: the loop with every option on (fractional delay, delivered
    torque, encoder, two filters, noise handed over in six calls, decimation, the three built-in
    trajectories and the Fourier series) and composite BGF on the four-bar, in a C harness: no report, finite logs."""
    from roboadapt.codegen.generate import CFLAGS, write_sources
    from roboadapt.codegen.laws import c_name
    from roboadapt.codegen.loop_c import loop_sources
    scn = scenario_file(tmp_path, variant(**FEATURES["half_sample_delay_everything_on"]))
    model = model_of(scn)
    src = tmp_path / "src"
    write_sources(model, [(scn.law, scn.adaptation)], src)
    for name, text in loop_sources(model.robot.name, scn.law, scn.adaptation, model.n, model.m).items():
        (src / name).write_text(text)
    P = c_name(model.robot.name, scn.law, scn.adaptation)
    main = (_SAN_MAIN.replace("@L@", P + "_loop").replace("@P@", P).replace("@R@", model.robot.name)
            .replace("@N@", str(model.n)).replace("@M@", str(model.m))
            .replace("@PI@", "{" + ", ".join(repr(float(x)) for x in model.pi_nominal) + "}"))
    (src / "main.c").write_text(main)
    exe = tmp_path / "loop"
    cmd = ["cc", *CFLAGS.split(), "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g",
           *map(str, sorted(src.glob("*.c"))), "-lm", "-o", str(exe)]
    build = subprocess.run(cmd, capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    r = subprocess.run([str(exe)], capture_output=True, text=True, env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1"})
    assert r.returncode == 0, r.stdout + r.stderr
    assert "runtime error" not in r.stderr and "AddressSanitizer" not in r.stderr
    assert [ln.split()[:2] for ln in r.stdout.splitlines()] == [["traj", "0"], ["traj", "1"], ["traj", "2"], ["traj", "4"]]


# ---------------------------------------------------------------- continuous-time mode (item 2)

def _reference_ode(scn, model, t_eval, estimate=False):
    """The same closed loop written independently in numpy (the law, the adaptation, the
    actuators and the plant's forward dynamics from the model's CasADi functions) and
    integrated by scipy's adaptive, error-controlled DOP853 at tight tolerances.

    State (q, q̇, τ_a, â [â₀ for PI-type], the filters, Q = P⁻¹, ∫q̃); with ``estimate``, also
    returns the estimate in use at t_eval (â, or â₀ − Γ₁Yᵀs for PI-type adaptation)."""
    from scipy.integrate import solve_ivp
    from roboadapt.codegen.laws import ADAPTATIONS
    from roboadapt.runtime.simulate import controller_config, plant_parameters, trajectory_of
    cfg, a0 = controller_config(scn, model)
    pi = plant_parameters(model, scn)
    n, m = model.n, model.m
    traj = trajectory_of(scn)
    f = {k: model.function(k) for k in ("tau_hat", "Yts", "tau_hat_m", "Ymts", "plant_H", "plant_bias", "Yp", "Yb")}
    w = scn.doc.plant.actuator_bandwidth
    law = scn.law
    ad = ADAPTATIONS[scn.adaptation]
    lf = cfg.get("lambda_f", 0.0)
    info = ad.prediction and ad.gain != "constant"
    integral = law == "slotine-li-integral"
    lam_h = cfg.get("lambda_h", 0.0)
    zero = np.zeros((n, n))
    stiction, deadzone = np.asarray(cfg.get("stiction", np.zeros(n))), np.asarray(cfg.get("deadzone", np.zeros(n)))
    k_info = 3 * n + m + (2 * n * m + 3 * n if ad.prediction else 0)
    k_int = k_info + (m * m if info else 0)

    def vec(x):
        return np.asarray(x, dtype=float).ravel()

    def yts(q, qd, qdr, qddr, s):
        if law == "slotine-li-lambda-h":
            return vec(f["Ymts"](q, qd, qdr, qddr, lam_h, s))
        return vec(f["Yts"](q, qd, qdr, qddr, s))

    def rhs(t, x, want_estimate=False):
        q, qd, ta, a = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:3 * n + m]
        q_d, qd_d, qdd_d = traj(t)
        e, ed = q - q_d, qd - qd_d
        L = cfg.get("Lambda", zero)
        qdr, qddr = qd_d - L @ e, qdd_d - L @ ed
        extra_z = []
        if integral:          # eq. 3-36
            z = x[k_int:k_int + n]
            qdr, qddr = qdr - cfg["Lambda2"] @ z, qddr - cfg["Lambda2"] @ e
            extra_z = [e]
        s = qd - qdr
        ahat = a - cfg["Gamma1"] @ yts(q, qd, qdr, qddr, s) if ad.pi_type else a     # eq. 3-35
        if want_estimate:
            return ahat
        if law == "pd":
            tau = -cfg["Kp"] @ e - cfg["Kd"] @ ed
        elif law == "computed-torque":
            tau = vec(f["tau_hat"](q, qd, qd, qdd_d - cfg["Kd"] @ ed - cfg["Kp"] @ e, ahat))
        elif law == "slotine-li-lambda-h":
            tau = vec(f["tau_hat_m"](q, qd, qdr, qddr, lam_h, ahat))
        else:
            tau = vec(f["tau_hat"](q, qd, qdr, qddr, ahat)) - cfg["Kd"] @ s
        tau = tau - stiction * np.sign(s)
        u = tau if tau_max is None else np.where(tau_max > 0, np.clip(tau, -tau_max, tau_max), tau)
        drive = np.zeros(m)
        if ad.tracking:
            drive = drive + yts(q, qd, qdr, qddr, np.where(np.abs(s) < deadzone, 0.0, s))
        extra = []
        applied = ta if w > 0 else u
        fed = applied if scn.doc.plant.prediction_torque == "delivered" else tau
        if ad.prediction:      # filters F = λ_f/(p + λ_f) of Y_p, Y_b, p0, b0 and τ as states (eq. 7-2)
            k = 3 * n + m
            fYp = x[k:k + n * m].reshape(n, m)
            fYb = x[k + n * m:k + 2 * n * m].reshape(n, m)
            fp0, fb0 = x[k + 2 * n * m:k + 2 * n * m + n], x[k + 2 * n * m + n:k + 2 * n * m + 2 * n]
            ftau = x[k + 2 * n * m + 2 * n:k + 2 * n * m + 3 * n]
            Yp, p0 = (np.asarray(v, dtype=float) for v in f["Yp"](q, qd))
            Yb, b0 = (np.asarray(v, dtype=float) for v in f["Yb"](q, qd))
            p0, b0 = p0.ravel(), b0.ravel()
            W = lf * (Yp - fYp) + fYb
            err = W @ ahat - (ftau - (lf * (p0 - fp0) + fb0))
            drive = drive + W.T @ err
            extra = [lf * (Yp - fYp).ravel(), lf * (Yb - fYb).ravel(), lf * (p0 - fp0), lf * (b0 - fb0),
                     lf * (fed - ftau)]
        if info:               # Q = P⁻¹ as a state (eq. 6-16, 6-22, 6-26, 6-33)
            Q = x[k_info:k_info + m * m].reshape(m, m)
            WW = W.T @ W
            if ad.gain == "sls":
                dQ = WW
            elif ad.gain == "efls":
                dQ = -cfg["lambda0"] * Q + WW
            elif ad.gain == "bgf":
                lam = max(0.0, cfg["lambda0"] * (1 - 1 / (np.linalg.eigvalsh(Q).min() * cfg["k0"])))
                dQ = -lam * Q + WW
            else:
                k_end, k_tau = cfg.get("k_end", 1.0), cfg.get("k_tau", 1.0)
                kt = k_end + (1 - k_end) * np.exp(-t / k_tau)
                dkt = -(1 - k_end) / k_tau * np.exp(-t / k_tau)
                K0inv = np.linalg.inv(cfg["K0"])
                dQ = -cfg["lambda0"] * (Q - K0inv / kt) + WW - dkt / kt ** 2 * K0inv
            extra.append(dQ.ravel())
            adot = -np.linalg.solve(Q, drive)
        elif scn.adaptation != "none":
            adot = -cfg["Gamma"] @ drive
        else:
            adot = np.zeros(m)
        H = np.asarray(f["plant_H"](q, pi))
        qdd = np.linalg.solve(H, applied - vec(f["plant_bias"](q, qd, pi)))
        return np.concatenate([qd, qdd, w * (u - ta) if w > 0 else np.zeros(n), adot, *extra, *extra_z])

    sat = scn.doc.plant.saturation
    tau_max = (np.array([c.torque_limit or 0.0 for c in scn.robot.coordinates]) if sat is True
                     else np.asarray(sat, dtype=float) if sat else None)
    q0, qd0, _ = traj(0.0)
    if scn.doc.initial_state is not None:
        q0 = np.asarray(scn.doc.initial_state.q if scn.doc.initial_state.q is not None else q0, dtype=float)
        qd0 = np.asarray(scn.doc.initial_state.qd if scn.doc.initial_state.qd is not None else qd0, dtype=float)
    x0 = np.concatenate([q0, qd0, np.zeros(n), a0[:m]])
    if ad.prediction:
        Yp0, p00 = (np.asarray(v, dtype=float) for v in f["Yp"](q0, qd0))
        x0 = np.concatenate([x0, Yp0.ravel(), np.zeros(n * m), p00.ravel(), np.zeros(2 * n)])
    if info:
        x0 = np.concatenate([x0, np.linalg.inv(cfg["Gamma"]).ravel()])
    if integral:
        x0 = np.concatenate([x0, np.zeros(n)])
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), x0, method="DOP853", t_eval=t_eval, rtol=1e-11, atol=1e-12)
    assert sol.success
    if estimate:
        return sol.y.T, np.array([rhs(t, x, True) for t, x in zip(t_eval, sol.y.T)])
    return sol.y.T


def _check_against_reference(scn, model, tol=1e-9, qd_tol=None):
    """At a 0.1 ms step the compiled mode is the reference ODE's solution to ``tol`` (1e-9 rad;
    a right-hand side with kinks — saturation, sgn(s), the dead zone — costs fixed-step RK4
    its order where the solution crosses them); at the default step (chosen by halving) its
    quoted peak and RMS errors are within 0.1 % (or 1e-6 deg, for errors at rounding level)."""
    from roboadapt.runtime.compiled_loop import run_continuous
    c = run_continuous(scn, model, step=1e-4)      # fine: the ODE itself is the reference's
    assert c.metrics["continuous"]["converged"]
    assert c.metrics["diverged_at"] is None
    ref, ahat = _reference_ode(scn, model, c.log["t"], estimate=True)
    n, m = model.n, model.m
    assert np.max(np.abs(c.log["q"] - ref[:, :n])) < tol
    assert np.max(np.abs(c.log["qd"] - ref[:, n:2 * n])) < (qd_tol or 10 * tol)
    if m:
        assert np.max(np.abs(c.log["a_hat"] - ahat)) < tol
    d = run_continuous(scn, model)
    err = np.degrees(ref[:, :n] - d.log["q_d"])
    assert np.allclose(d.metrics["peak_abs_error_deg"], np.abs(err).max(axis=0), rtol=1e-3, atol=1e-6)
    assert np.allclose(d.metrics["rms_error_deg"], np.sqrt(np.mean(err ** 2, axis=0)), rtol=1e-3, atol=1e-6)
    return c, d


@pytest.mark.parametrize("name", ["s7_3_teb_0_2_actuator.yaml", "s3_4_4_pd.yaml", "s3_4_5_gamma_0_1.yaml",
                                  "s7_3_cg_0_4.yaml", "s7_3_bgf_0_4.yaml", "s7_3_cf_0_4.yaml",
                                  "s6_6_gradient_0_4.yaml", "s6_6_sls_0_4.yaml", "s6_6_bgf_0_4.yaml",
                                  "s6_6_cf_0_4.yaml"])
def test_continuous_time_against_an_adaptive_integrator(name):
    scn = scenario.load(ROOT / "robots" / "scenarios" / "thesis" / name)
    scn.doc.duration = 1.0
    _check_against_reference(scn, model_of(scn))


#: the laws no bundled thesis study runs in continuous time, on the §3.4.4 sinusoids
CT_VARIANTS = {
    "pi_type": {"adaptation": "pi", "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03, "Gamma1": 0.02}},
    "integral_law": {"law": "slotine-li-integral", "gains": {"Kd": 3, "Lambda": 10, "Lambda2": 20, "Gamma": 0.03}},
    "integral_law_pi_type": {"law": "slotine-li-integral", "adaptation": "pi",
                             "gains": {"Kd": 3, "Lambda": 10, "Lambda2": 20, "Gamma": 0.03, "Gamma1": 0.02}},
    "lambda_h": {"law": "slotine-li-lambda-h", "gains": {"Lambda": 10, "lambda_h": 5, "Gamma": 0.03}},
    "lambda_h_composite_cg": {"law": "slotine-li-lambda-h", "adaptation": "composite-cg",
                              "gains": {"Lambda": 10, "lambda_h": 5, "Gamma": 0.1, "lambda_f": 30}},
    "lambda_h_known_parameters": {"law": "slotine-li-lambda-h", "adaptation": "none",
                                  "gains": {"Lambda": 10, "lambda_h": 5}, "initial_estimates": "nominal"},
    "computed_torque": {"law": "computed-torque", "adaptation": "none", "gains": {"omega": 10},
                        "initial_estimates": "nominal", "plant": {"actuator_bandwidth": 60}},
    "computed_torque_estimator_sls": {"law": "computed-torque", "adaptation": "estimator-sls",
                                      "gains": {"omega": 10, "Gamma": 0.03, "lambda_f": 30},
                                      "initial_estimates": "nominal"},
    "pd_estimator_efls": {"law": "pd", "adaptation": "estimator-efls",
                          "gains": {"Kp": 100, "Kd": 20, "Gamma": 0.4, "lambda_f": 30, "lambda0": 2}},
    "slotine_li_estimator_bgf_saturated": {
        "adaptation": "estimator-bgf", "plant": {"saturation": [4, 2], "prediction_torque": "delivered"},
        "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.2, "lambda_f": 30, "lambda0": 1, "k0": 0.5}},
    "gradient_stiction_deadzone": {"gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03, "stiction": [0.02, 0.01],
                                             "deadzone": [0.002, 0.002]},
                                   "initial_state": {"q": [0.85, 0.5], "qd": [0.2, -0.1]}},   # s(0) ≠ 0
}


@pytest.mark.parametrize("name", sorted(CT_VARIANTS))
def test_continuous_time_other_laws_against_an_adaptive_integrator(name, tmp_path):
    """PI-type adaptation (eq. 3-35), the integral law (eq. 3-36), K_d = λĤ (eq. 3-32/3-33),
    computed torque (§5.4), the estimators (gradient, SLS, EFLS, BGF on the filtered W) and
    the stiction/dead-zone terms, against the DOP853 reference."""
    scn = scenario_file(tmp_path, variant(**CT_VARIANTS[name]))
    kinks = "saturated" in name or "stiction" in name
    # at a kink q̈ jumps: an RK4 step that straddles it is first order in q̇ (h·Δq̈ ~ 1e-6 here)
    c, _ = _check_against_reference(scn, model_of(scn), tol=1e-7 if kinks else 1e-9, qd_tol=1e-5 if kinks else None)
    if scn.adaptation == "pi":                # â = â₀ − Γ₁Yᵀs differs from the integral part â₀
        assert np.max(np.abs(c.log["a_hat"][1:] - c.log["a_hat"][0])) > 1e-4


def test_continuous_time_teb_with_actuators_stays_bounded():
    """§7.3.3, TEB with P = 0.2 I and 30 rad/s actuators over 10 s: bounded in continuous time
    (the sampled loop at 1 kHz diverges at 3.4 s), and halving the step changes the quoted
    numbers by less than 0.5 %."""
    from roboadapt.runtime.compiled_loop import run_continuous
    scn = scenario.load(ROOT / "robots" / "scenarios" / "thesis" / "s7_3_teb_0_2_actuator.yaml")
    scn.doc.duration = 10.0
    c = run_continuous(scn, model_of(scn))
    ct = c.metrics["continuous"]
    assert c.metrics["diverged_at"] is None and ct["converged"] and ct["halving_change"] < 0.005
    assert max(c.metrics["peak_abs_error_deg"]) < 60 and np.all(np.abs(c.log["a_hat"]) < 10)
    scn.doc.duration = 4.0
    sampled = run_compiled(scn, model_of(scn))
    assert sampled.metrics["diverged_at"] is not None and 3 < sampled.metrics["diverged_at"] < 4


def test_continuous_time_rejects_what_it_does_not_model(tmp_path):
    from roboadapt.runtime.compiled_loop import run_continuous
    for upd, where in (({"sensors": {"velocity_noise": 0.01}}, "sensors"),
                       ({"sensors": {"encoder_bits_per_pi": 12}}, "sensors"),
                       ({"plant": {"delay_samples": 1}}, "plant.delay_samples")):
        scn = scenario_file(tmp_path, variant(**upd))
        with pytest.raises(DescriptionError) as err:
            run_continuous(scn, model_of(scn))
        assert err.value.problems[0][0] == where, upd


def test_continuous_time_cf_time_varying_bound_and_decimation(tmp_path):
    """CF with the time-varying bound k(t) of eq. 6-36/6-37 against the DOP853 reference, and a
    decimated continuous-time log: every 5th row of the full one, full-rate peaks."""
    from roboadapt.runtime.compiled_loop import run_continuous
    scn = scenario_file(tmp_path, variant(adaptation="composite-cf", gains={
        "Kd": 3, "Lambda": 10, "lambda_f": 30, "Gamma": 0.4, "K0": 0.4, "lambda0": 4, "k_end": 0.3, "k_tau": 0.4},
        plant={"actuator_bandwidth": 60, "prediction_torque": "delivered"}))
    model = model_of(scn)
    c = run_continuous(scn, model, step=1e-4)
    ref = _reference_ode(scn, model, c.log["t"])
    n, m = model.n, model.m
    assert np.max(np.abs(c.log["q"] - ref[:, :n])) < 1e-9
    assert np.max(np.abs(c.log["a_hat"] - ref[:, 3 * n:3 * n + m])) < 1e-9
    d = run_continuous(scn, model, step=1e-4, decimate=5)
    rows = list(range(0, len(c.log["t"]), 5)) + [len(c.log["t"]) - 1]
    for k in LOG_KEYS:
        assert np.array_equal(d.log[k], c.log[k][rows]), k
    assert d.metrics["peak_abs_error_deg"] == c.metrics["peak_abs_error_deg"]


def test_simulate_engine_flag(tmp_path):
    """`roboadapt simulate --engine c` writes the same metrics as the Python loop."""
    import json
    from roboadapt.runtime.cli import main
    scn = ROOT / "robots" / "scenarios" / "fourbar_slotine_li.yaml"
    out = {}
    for engine in ("python", "c"):
        f = tmp_path / f"{engine}.json"
        assert main(["--quiet", "simulate", str(scn), "--engine", engine, "--json", str(f)]) == 0
        out[engine] = json.loads(f.read_text())
    assert out["c"] == out["python"]
