"""Generated C: determinism, strict compilation, agreement with the Python evaluation, sanitizers."""
import filecmp
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roboadapt.codegen.generate import BUNDLED_LAWS, CFLAGS, write_sources
from roboadapt.codegen.laws import c_name
from roboadapt.runtime.binding import Controller, Plant
from roboadapt.runtime.build import build_shared, load as load_lib
from roboadapt.runtime.reference import ReferenceController
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = sorted(p.stem for p in (ROOT / "robots").glob("*.yaml"))


@pytest.fixture(scope="module")
def models():
    return {r: build_model(load(ROOT / "robots" / f"{r}.yaml")) for r in ROBOTS}


@pytest.mark.parametrize("robot", ROBOTS)
def test_generated_is_reproduced_byte_for_byte(robot, models, tmp_path):
    out = tmp_path / robot
    write_sources(models[robot], BUNDLED_LAWS, out)
    committed = ROOT / "generated" / robot
    names = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())   # example/ is a sub-folder
    assert names == sorted(str(p.relative_to(committed)) for p in committed.rglob("*")
                           if p.is_file() and p.suffix not in (".o", ".a", ".so") and p.name != "example_main")
    mismatch = [n for n in names if not filecmp.cmp(out / n, committed / n, shallow=False)]
    assert not mismatch, f"stale generated/{robot}: {mismatch} (run `roboadapt generate --bundled`)"


@pytest.mark.parametrize("robot", ["fourbar_arm", "spatial_elbow"])
def test_makefile_builds_static_and_shared_with_strict_flags(robot, tmp_path):
    work = tmp_path / robot
    shutil.copytree(ROOT / "generated" / robot, work)
    assert CFLAGS.split()[:5] == ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
    proc = subprocess.run(["make", "-j2"], cwd=work, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "warning" not in (proc.stdout + proc.stderr).lower()
    assert (work / f"lib{robot}.a").exists() and (work / f"lib{robot}.so").exists()
    # nothing but libc/libm: undefined symbols of the shared library
    nm = subprocess.run(["nm", "-D", "--undefined-only", str(work / f"lib{robot}.so")],
                        capture_output=True, text=True).stdout
    allowed = {"sqrt", "cos", "sin", "exp", "memcpy", "memset", "__cxa_finalize", "_ITM_deregisterTMCloneTable",
               "_ITM_registerTMCloneTable", "__gmon_start__", "tan", "log", "pow", "fabs", "atan2",
               "sincos"}  # sincos: libm, emitted by gcc when sin and cos of one angle are both needed
    used = {line.split()[-1].split("@")[0] for line in nm.splitlines() if line.strip()}
    assert used <= allowed, used - allowed
    # no global mutable state: no symbol in a writable data or bss section of any object
    syms = subprocess.run(["nm", str(work / f"lib{robot}.a")], capture_output=True, text=True).stdout
    writable = [line for line in syms.splitlines() if len(line.split()) == 3 and line.split()[1] in "BbDdGgSsCV"]
    assert not writable, writable[:5]
    # no allocation, no I/O
    for src in work.glob("*.c"):
        text = src.read_text()
        for banned in ("malloc(", "calloc(", "realloc(", "free(", "printf(", "fopen(", "fprintf("):
            assert banned not in text, (src.name, banned)


def _random_config(n, m, rng):
    mm = max(m, 1)

    def spd(k, s):
        A = rng.normal(size=(k, k))
        return s * (A @ A.T / k + np.eye(k))
    return dict(dt=0.005, Kp=spd(n, 30), Kd=spd(n, 3), Lambda=spd(n, 10), Lambda2=spd(n, 2), lambda_h=5.0,
                Gamma=spd(mm, 0.03), Gamma1=spd(mm, 0.01), lambda_f=30., lambda0=4., k0=0.5, K0=spd(mm, 0.4),
                k_end=0.5, k_tau=1.0, deadzone=np.full(n, 1e-3), stiction=np.full(n, 0.05), use_bounds=1,
                a_min=np.full(mm, -1.), a_max=np.full(mm, 1.))


@pytest.mark.parametrize("robot", ROBOTS)
def test_c_matches_python_evaluation_for_every_law(robot, models):
    """Every bundled law: compiled C τ, â, s, e equal the Python evaluation of the same
    CasADi functions (runtime.reference) to 1e-12 over 40 steps of random inputs."""
    model = models[robot]
    lib = load_lib(build_shared(ROOT / "generated" / robot, robot))
    rng = np.random.default_rng(7)
    n = model.n
    for law, adaptation in BUNDLED_LAWS:
        cfg = _random_config(n, model.m, rng)
        a0 = rng.normal(size=model.m) * 0.05
        c = Controller(lib, c_name(robot, law, adaptation), cfg, a0)
        r = ReferenceController(model, law, adaptation, cfg, a0)
        for k in range(40):
            x = [rng.normal(size=n) for _ in range(5)]
            if k >= 20:  # second half: the prediction error uses a measured torque (note 11 of docs/thesis-notes.md)
                tm = rng.normal(size=n)
                c.set_measured_torque(tm)
                r.set_measured_torque(tm)
            t_c, t_r = c.step(k * cfg["dt"], *x), r.step(k * cfg["dt"], *x)
            scale = max(1.0, np.abs(t_r).max())
            assert np.abs(t_c - t_r).max() <= 1e-12 * scale, (law, adaptation, k, t_c, t_r)
            assert np.allclose(c.estimates, r.a, rtol=1e-12, atol=1e-12), (law, adaptation, k)
            assert np.allclose(c.s, r.s, rtol=1e-12, atol=1e-12)
            e_scale = max(1.0, np.abs(r.e).max())
            assert np.abs(c.prediction_error - r.e).max() <= 1e-12 * e_scale, (law, adaptation, k,
                                                                                c.prediction_error - r.e)
            if r.ad.gain != "constant":
                assert np.allclose(c.gain, r.P, rtol=1e-10, atol=1e-14), (law, adaptation, k)
                assert abs(c.gain_norm - r.pnorm) <= 1e-10 * max(1, r.pnorm)


@pytest.mark.parametrize("adaptation", ["composite-bgf", "estimator-bgf"])
def test_bgf_init_rejects_a_gain_above_its_bound(adaptation, models):
    """BGF's bound ‖P‖ ≤ k₀ needs ‖P(0)‖ ≤ k₀ (thesis §6.3) and λ₀Δ < 1: init refuses otherwise."""
    robot = "fourbar_arm"
    model = models[robot]
    law = "slotine-li" if adaptation.startswith("composite") else "pd"
    lib = load_lib(build_shared(ROOT / "generated" / robot, robot))
    cfg = _random_config(model.n, model.m, np.random.default_rng(3))
    cfg["Gamma"] = 0.4 * np.eye(model.m)
    cfg["k0"] = 0.4
    Controller(lib, c_name(robot, law, adaptation), cfg, None)          # ‖P0‖ = k0 is allowed
    with pytest.raises(ValueError, match=r"code -7"):
        Controller(lib, c_name(robot, law, adaptation), {**cfg, "k0": 0.39}, None)
    with pytest.raises(ValueError, match=r"code -8"):
        Controller(lib, c_name(robot, law, adaptation), {**cfg, "lambda0": 1.0 / cfg["dt"]}, None)


def test_plant_matches_python_forward_dynamics(models):
    model = models["spatial_elbow"]
    lib = load_lib(build_shared(ROOT / "generated" / "spatial_elbow", "spatial_elbow"))
    rng = np.random.default_rng(3)
    pi = model.pi_nominal * rng.uniform(0.8, 1.2, model.pi_nominal.size)
    plant = Plant(lib, "spatial_elbow", model.n, pi)
    H, C, g, F = (model.function(k) for k in ("H", "C", "g", "F"))
    for _ in range(10):
        q, qd, tau = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * 5
        rhs = tau - np.array(C(q, qd, pi)) @ qd - np.array(g(q, pi)).ravel() - np.array(F(qd, pi)).ravel()
        expect = np.linalg.solve(np.array(H(q, pi)), rhs)
        assert np.allclose(plant.accel(q, qd, tau), expect, rtol=1e-12, atol=1e-12)


_HARNESS_HEAD = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
@INCLUDES@
#include "@R@_plant.h"
#define N @N@
#define M @M@
static const double PI_TRUE[@NPI@] = @PI@;
static double a_init[M];
"""

# One function per law: a 10 s closed loop at 200 Hz against the C plant (Coulomb friction,
# saturation, 30 rad/s actuators), every option of the configuration switched on (dead zone,
# stiction compensation, parameter bounds, Γ₁, Λ₂, λ_h, a time-varying CF bound) and, after
# 5 s, the measured torque fed to the prediction error.
_HARNESS_LAW = r"""
static int run_@P@(void) {
  @P@_config cfg; @P@_state st; @R@_plant_config pc; @R@_plant_state ps;
  double q0[N], qd0[N], tau[N]; int i, k;
  memset(&cfg, 0, sizeof cfg);
  cfg.dt = 0.005; cfg.lambda_f = 30.0; cfg.lambda0 = 4.0; cfg.k0 = 0.4; cfg.k_end = 0.5; cfg.k_tau = 1.0;
  cfg.lambda_h = 5.0; cfg.use_bounds = 1;
  for (i = 0; i < N; ++i) {
    cfg.Kd[i * N + i] = 3.0; cfg.Kp[i * N + i] = 30.0; cfg.Lambda[i * N + i] = 10.0; cfg.Lambda2[i * N + i] = 2.0;
    cfg.deadzone[i] = 1e-3; cfg.stiction[i] = 0.05;
  }
  for (i = 0; i < M; ++i) {
    cfg.Gamma[i * M + i] = 0.03; cfg.Gamma1[i * M + i] = 0.01; cfg.K0[i * M + i] = 0.4;
    cfg.a_min[i] = -10.0; cfg.a_max[i] = 10.0;
  }
  memset(&pc, 0, sizeof pc);
  for (i = 0; i < @NPI@; ++i) pc.pi[i] = PI_TRUE[i];
  for (i = 0; i < N; ++i) { pc.viscous[i] = 0.0; pc.coulomb[i] = 0.3; pc.tau_max[i] = 9.0; }
  pc.actuator_bandwidth = 30.0;
  for (i = 0; i < N; ++i) { q0[i] = 0.5; qd0[i] = 0.0; }
  if (@P@_init(&st, &cfg, a_init) != 0) return 3;
  @R@_plant_init(&ps, &pc, q0, qd0);
  for (k = 0; k < 2000; ++k) {
    double t = 0.005 * k, qd_[N], qdd_[N], qdes[N];
    for (i = 0; i < N; ++i) {
      qdes[i] = 0.5 + 0.3 * (1.0 - cos(3.0 * t)); qd_[i] = 0.9 * sin(3.0 * t); qdd_[i] = 2.7 * cos(3.0 * t);
    }
    if (k >= 1000) @P@_set_measured_torque(&st, ps.tau_a);
    { int rc_ = @P@_step(&st, t, ps.q, ps.qd, qdes, qd_, qdd_, tau); if (rc_ < 0) { printf("status %d at step %d\n", rc_, k); return 4; } }
    if (@R@_plant_advance(&ps, tau, 0.005, 10) != 0) return 5;
  }
  for (i = 0; i < N; ++i) if (!(fabs(ps.q[i]) < 1e3)) return 6;
  printf("@P@ %.9f %.9f %.9f\n", ps.q[0], @P@_gain_norm(&st), @P@_estimates(&st)[0]);
  return 0;
}
"""


@pytest.mark.parametrize("robot", ["fourbar_arm", "spatial_elbow"])
def test_ten_second_closed_loops_under_sanitizers(robot, models, tmp_path):
    """-fsanitize=address,undefined: every bundled law, with every option on, runs a 10 s closed
    loop (controller + plant, in C) without a report."""
    model = models[robot]
    src = ROOT / "generated" / robot
    prefixes = [c_name(robot, law, adaptation) for law, adaptation in BUNDLED_LAWS]
    pi = "{" + ", ".join(repr(float(x)) for x in model.pi_nominal) + "}"
    head = (_HARNESS_HEAD.replace("@INCLUDES@", "\n".join(f'#include "{P}.h"' for P in prefixes))
            .replace("@R@", robot).replace("@N@", str(model.n)).replace("@M@", str(max(model.m, 1)))
            .replace("@NPI@", str(len(model.params))).replace("@PI@", pi))
    body = "".join(_HARNESS_LAW.replace("@P@", P).replace("@R@", robot).replace("@NPI@", str(len(model.params)))
                   for P in prefixes)
    main = ("int main(void) {\n  int rc;\n"
            + "".join(f"  if ((rc = run_{P}()) != 0) {{ printf(\"{P} failed: %d\\n\", rc); return rc; }}\n"
                      for P in prefixes) + "  return 0;\n}\n")
    (tmp_path / "main.c").write_text(head + body + main)
    exe = tmp_path / "loop"
    cmd = ["cc", *CFLAGS.split(), "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-g",
           f"-I{src}", str(tmp_path / "main.c"), *[str(src / f"{P}.c") for P in prefixes],
           str(src / f"{robot}_kernels.c"), str(src / f"{robot}_plant.c"), "-lm", "-o", str(exe)]
    build = subprocess.run(cmd, capture_output=True, text=True)
    assert build.returncode == 0, build.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True, env={**os.environ, "ASAN_OPTIONS": "detect_leaks=1"})
    assert run.returncode == 0, run.stdout + run.stderr
    assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr
    lines = run.stdout.split("\n")[:-1]
    assert [ln.split()[0] for ln in lines] == prefixes
    assert np.all(np.isfinite([float(x) for ln in lines for x in ln.split()[1:]]))


def test_generate_cli(tmp_path):
    exe = [sys.executable, "-m", "roboadapt.runtime.cli", "generate"]
    robot = str(ROOT / "robots" / "one_link.yaml")
    ok = subprocess.run(exe + [robot, "--law", "slotine-li", "--adaptation", "composite-bgf", "--out",
                               str(tmp_path / "gen")], capture_output=True, text=True, cwd=ROOT)
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "gen" / "one_link_slotine_li_composite_bgf.h").exists()
    for bad, msg in ((["--law", "sliding-mode"], "unknown control law"),
                     (["--law", "pd", "--adaptation", "gradient"], "needs a Slotine"),
                     (["--adaptation", "composite-xyz"], "unknown adaptation")):
        r = subprocess.run(exe + [robot, "--out", str(tmp_path / "x")] + bad, capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == 2 and msg in r.stderr, (bad, r.stderr)
        assert not (tmp_path / "x").exists()
    # refuses to replace a folder it did not write
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    r = subprocess.run(exe + [robot, "--out", str(tmp_path / "mine")], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and (tmp_path / "mine" / "notes.txt").read_text() == "keep me"
