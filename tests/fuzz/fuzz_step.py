"""Fuzz harness for the generated ``_step`` functions, under ASan/UBSan.

For one robot, every law of ``BUNDLED_LAWS`` is generated into a temporary folder, a C driver
is written next to it and everything is compiled with
``-fsanitize=address,undefined -fno-sanitize-recover=all`` (any report aborts the run).  The
driver, per law, draws random valid configurations (a new one every ``EPOCH`` samples; the
seeded xorshift64* generator makes every run reproducible) and feeds random samples:

* 96 %: moderate finite inputs (each component ±10^u, u uniform in [−3, 1], or 0), t = k·dt, and
  now and then a finite measured torque: the status must be OK or AT_BOUND and τ, â, P finite;
* 2 %: one NaN/+Inf/−Inf in t, q, q̇, q_d, q̇_d, q̈_d or the measured torque: the status must be
  ERR_INPUT, τ the last good torque bit for bit and the whole state struct unchanged byte for
  byte; the next (moderate) sample must be accepted again (status >= 0);
* 2 %: huge finite inputs (±10^u, u in [100, 300]) and a random finite t: any documented status;
  when rejected, τ is the last good torque and â, P, s, e are unchanged.  Such a sample can be
  *accepted* when its outputs are finite (the first sample of a prediction-error law, whose
  W(0) = 0; pd); the filters then hold it and later samples may overflow and be rejected until
  ``_reset`` (an accepted |W| ~ 1e100 makes P⁻¹ + ΔWᵀW too ill-conditioned for Cholesky long
  after, while the filters forget it) — the documented way out, which the driver then takes and
  counts (``reset_after_absurd``); the retried sample must be accepted.  Without an accepted
  absurd sample since the last init/reset, every moderate sample must be accepted.

After every sample τ, â and P must be finite.  Occasionally ``_reset`` is called (warm restart).

Usage (the long run of docs/generated-c.md)::

    python tests/fuzz/fuzz_step.py --robot fourbar_arm --robot spatial_elbow --inputs 1000000

``--inputs`` counts the samples per robot, shared over its laws.  Exit status 0: no violation
and no sanitizer report; 1: a violation (the message names the law, the sample and the check).
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EPOCH = 5000

_HEAD = r"""
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
@INCLUDES@
#define N @N@
#define M @M@
#define MR @MR@

static uint64_t rs;
static double urand(void)          /* [0, 1) from xorshift64* */
{
  rs ^= rs >> 12; rs ^= rs << 25; rs ^= rs >> 27;
  return (double)((rs * 2685821657736338717ULL) >> 11) * (1.0 / 9007199254740992.0);
}
static double signed_mag(double lo, double hi)  /* ±10^u, u in [lo, hi]; 5 % zeros */
{
  double u = urand();
  if (u < 0.05) return 0.0;
  return (urand() < 0.5 ? -1.0 : 1.0) * pow(10.0, lo + (hi - lo) * urand());
}
static void spd(double *A, int k, double s)      /* diagonally dominant, symmetric: SPD */
{
  int i, j;
  for (i = 0; i < k; ++i)
    for (j = 0; j <= i; ++j) {
      double v = (i == j) ? s * (0.5 + urand()) : s * 0.4 * (urand() - 0.5) / k;
      A[i * k + j] = v; A[j * k + i] = v;
    }
}
static double rowsum_max(const double *A, int k)
{
  int i, j; double best = 0.0;
  for (i = 0; i < k; ++i) { double r = 0.0; for (j = 0; j < k; ++j) r += fabs(A[i * k + j]); if (r > best) best = r; }
  return best;
}
static int all_finite(const double *x, int k) { int i; for (i = 0; i < k; ++i) if (!isfinite(x[i])) return 0; return 1; }
static long violations = 0;
#define FAIL(...) do { fprintf(stderr, __VA_ARGS__); fprintf(stderr, "\n"); ++violations; return 1; } while (0)
"""

_LAW = r"""
static int fuzz_@P@(long samples, long counts[6])
{
  static @P@_config cfg;
  static @P@_state st, before;
  double in[5][N], tau[N], last[N], a0[M], tm[N];
  double a_b[M], P_b[M * M], s_b[N], e_b[N];
  const int k_sq = MR * MR;
  long k, epoch_k = 0;
  int i, j, rc, recover = 0, absurd = 0;
  double t = 0.0;
  for (k = 0; k < samples; ++k, ++epoch_k) {
    double r;
    if (k == 0 || epoch_k == @EPOCH@) {             /* a new random valid configuration */
      epoch_k = 0;
      memset(&cfg, 0, sizeof cfg);
      cfg.dt = pow(10.0, -4.0 + 2.0 * urand());
      spd(cfg.Kp, N, 50.0); spd(cfg.Kd, N, 5.0); spd(cfg.Lambda, N, 10.0); spd(cfg.Lambda2, N, 2.0);
      cfg.lambda_h = 1.0 + 9.0 * urand();
      spd(cfg.Gamma, MR, 0.05); spd(cfg.Gamma1, MR, 0.01); spd(cfg.K0, MR, 0.5);
      cfg.lambda_f = 5.0 + 45.0 * urand();
      cfg.lambda0 = 0.1 + 5.0 * urand();
      cfg.k0 = 2.0 * rowsum_max(cfg.Gamma, MR) + 1e-3;   /* ≥ ‖Γ‖ (Gershgorin) */
      cfg.k_end = urand() < 0.5 ? 1.0 : 0.2 + 1.8 * urand();
      cfg.k_tau = 0.1 + 2.0 * urand();
      for (i = 0; i < N; ++i) { cfg.deadzone[i] = 1e-2 * urand(); cfg.stiction[i] = 0.1 * urand(); }
      cfg.use_bounds = urand() < 0.5;
      for (j = 0; j < MR; ++j) {
        cfg.a_min[j] = -pow(10.0, -1.0 + 3.0 * urand()); cfg.a_max[j] = pow(10.0, -1.0 + 3.0 * urand());
        a0[j] = 0.1 * (urand() - 0.5);   /* inside the smallest box, ±0.1 */
      }
      t = 0.0;
      if ((rc = @P@_init(&st, &cfg, a0)) != 0) FAIL("@P@: init refused a valid configuration: %d", rc);
      for (i = 0; i < N; ++i) last[i] = 0.0;
      absurd = 0;
    }
    r = recover ? 1.0 : urand();
    if (r < 0.02) {                                     /* one non-finite input */
      const double bad[3] = {NAN, INFINITY, -INFINITY};
      const int where = (int)(urand() * 7.0), comp = (int)(urand() * N);
      const double v = bad[(int)(urand() * 3.0)];
      double tb = t;
      for (j = 0; j < 5; ++j) for (i = 0; i < N; ++i) in[j][i] = signed_mag(-3.0, 1.0);
      if (where == 0) tb = v;
      else if (where <= 5) in[where - 1][comp] = v;
      else {
        for (i = 0; i < N; ++i) tm[i] = signed_mag(-3.0, 1.0);
        tm[comp] = v;
        if (@P@_set_measured_torque(&st, tm) != @PU@_ERR_INPUT) FAIL("@P@ sample %ld: non-finite measured torque accepted", k);
      }
      memcpy(&before, &st, sizeof st);
      rc = @P@_step(&st, tb, in[0], in[1], in[2], in[3], in[4], tau);
      if (rc != @PU@_ERR_INPUT) FAIL("@P@ sample %ld: non-finite input (slot %d) gave status %d", k, where, rc);
      if (memcmp(tau, last, sizeof tau) != 0) FAIL("@P@ sample %ld: rejected sample did not hold the last torque", k);
      if (memcmp(&before, &st, sizeof st) != 0) FAIL("@P@ sample %ld: rejected input changed the state", k);
      if (where == 6) {                                 /* a finite measured torque again */
        for (i = 0; i < N; ++i) tm[i] = signed_mag(-3.0, 1.0);
        if (@P@_set_measured_torque(&st, tm) != @PU@_OK) FAIL("@P@ sample %ld: finite measured torque refused", k);
      }
      counts[2]++;
      recover = 1;
      continue;
    }
    if (r < 0.04) {                                     /* huge finite inputs */
      const double tb = signed_mag(0.0, 300.0);
      for (j = 0; j < 5; ++j) for (i = 0; i < N; ++i) in[j][i] = signed_mag(100.0, 300.0);
      memcpy(a_b, @P@_estimates(&st), sizeof a_b); memcpy(P_b, @P@_gain(&st), sizeof P_b);
      memcpy(s_b, @P@_s(&st), sizeof s_b); memcpy(e_b, @P@_prediction_error(&st), sizeof e_b);
      rc = @P@_step(&st, tb, in[0], in[1], in[2], in[3], in[4], tau);
      if (rc < 0) {
        if (rc != @PU@_ERR_OUTPUT && rc != @PU@_ERR_GAIN) FAIL("@P@ sample %ld: undocumented status %d", k, rc);
        if (memcmp(tau, last, sizeof tau) != 0) FAIL("@P@ sample %ld: rejected sample did not hold the last torque", k);
        if (memcmp(a_b, @P@_estimates(&st), sizeof a_b) || memcmp(P_b, @P@_gain(&st), sizeof P_b) ||
            memcmp(s_b, @P@_s(&st), sizeof s_b) || memcmp(e_b, @P@_prediction_error(&st), sizeof e_b))
          FAIL("@P@ sample %ld: rejected sample was not rolled back", k);
        counts[rc == @PU@_ERR_OUTPUT ? 3 : 4]++;
      } else {
        if (rc > 1) FAIL("@P@ sample %ld: undocumented status %d", k, rc);
        memcpy(last, tau, sizeof last);
        counts[rc]++;
        absurd = 1;       /* an accepted absurd sample now sits in the filters (see the docs) */
      }
    } else {                                            /* moderate finite inputs */
      t += cfg.dt;
      for (j = 0; j < 5; ++j) for (i = 0; i < N; ++i) in[j][i] = signed_mag(-3.0, 1.0);
      if (urand() < 0.1) {
        for (i = 0; i < N; ++i) tm[i] = signed_mag(-3.0, 1.0);
        if (@P@_set_measured_torque(&st, tm) != @PU@_OK) FAIL("@P@ sample %ld: finite measured torque refused", k);
      }
      rc = @P@_step(&st, t, in[0], in[1], in[2], in[3], in[4], tau);
      if (rc < 0 && absurd && (rc == @PU@_ERR_OUTPUT || rc == @PU@_ERR_GAIN)) {
        /* the filters still hold an accepted absurd sample: the documented way out is _reset */
        if (@P@_reset(&st, NULL) != 0) FAIL("@P@ sample %ld: reset failed", k);
        for (i = 0; i < N; ++i) last[i] = 0.0;
        counts[5]++;
        absurd = 0;
        rc = @P@_step(&st, t, in[0], in[1], in[2], in[3], in[4], tau);
      }
      if (rc != @PU@_OK && rc != @PU@_AT_BOUND)
        FAIL("@P@ sample %ld: finite moderate input%s gave status %d", k, recover ? " after a rejected one" : "", rc);
      memcpy(last, tau, sizeof last);
      counts[rc]++;
      recover = 0;
      if (urand() < 1e-4) {
        if (@P@_reset(&st, NULL) != 0) FAIL("@P@ sample %ld: reset failed", k);
        for (i = 0; i < N; ++i) last[i] = 0.0;
        absurd = 0;
      }
    }
    if (!all_finite(tau, N) || !all_finite(@P@_estimates(&st), MR) || !all_finite(@P@_gain(&st), k_sq))
      FAIL("@P@ sample %ld: non-finite output", k);
  }
  printf("@P@ ok=%ld at_bound=%ld err_input=%ld err_output=%ld err_gain=%ld reset_after_absurd=%ld\n",
         counts[0], counts[1], counts[2], counts[3], counts[4], counts[5]);
  return 0;
}
"""


def write_driver(robot: str, prefixes: list[str], n: int, m: int, per_law: int, seed: int) -> str:
    head = (_HEAD.replace("@INCLUDES@", "\n".join(f'#include "{P}.h"' for P in prefixes))
            .replace("@N@", str(n)).replace("@M@", str(max(m, 1))).replace("@MR@", str(m)))
    body = "".join(_LAW.replace("@PU@", P.upper()).replace("@P@", P).replace("@EPOCH@", str(EPOCH)) for P in prefixes)
    main = ("int main(void) {\n  long counts[6];\n"
            f"  rs = {seed}ULL * 0x9E3779B97F4A7C15ULL + 1ULL;\n"
            + "".join(f"  memset(counts, 0, sizeof counts); fuzz_{P}({per_law}L, counts);\n" for P in prefixes)
            + '  if (violations) { fprintf(stderr, "%ld violation(s)\\n", violations); return 1; }\n'
              "  return 0;\n}\n")
    return head + body + main


def run(robot: str, inputs: int, seed: int = 1, workdir: Path | None = None, quiet: bool = False) -> dict:
    """Generate, compile under ASan/UBSan and fuzz one robot with ``inputs`` samples over its
    laws; returns {prefix: {status: count}} and raises AssertionError on a violation."""
    from roboadapt.codegen.generate import BUNDLED_LAWS, CFLAGS, write_sources
    from roboadapt.codegen.laws import c_name
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.model import build_model

    model = build_model(load(ROOT / "robots" / f"{robot}.yaml"))
    with tempfile.TemporaryDirectory(prefix="roboadapt-fuzz-", dir=workdir) as tmp:
        src = Path(tmp) / robot
        write_sources(model, BUNDLED_LAWS, src)
        prefixes = [c_name(robot, law, a) for law, a in BUNDLED_LAWS]
        per_law = max(1, inputs // len(prefixes))
        (Path(tmp) / "fuzz.c").write_text(write_driver(robot, prefixes, model.n, model.m, per_law, seed))
        exe = Path(tmp) / "fuzz"
        flags = [f for f in CFLAGS.split() if f not in ("-O2", "-fPIC")]
        cmd = ["cc", *flags, "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
               "-fno-omit-frame-pointer", f"-I{src}", str(Path(tmp) / "fuzz.c"),
               *[str(src / f"{P}.c") for P in prefixes], str(src / f"{robot}_kernels.c"), "-lm", "-o", str(exe)]
        build = subprocess.run(cmd, capture_output=True, text=True)
        if build.returncode != 0:
            raise RuntimeError(f"fuzz driver does not compile:\n{build.stderr[-4000:]}")
        t0 = time.perf_counter()
        proc = subprocess.run([str(exe)], capture_output=True, text=True)
        elapsed = time.perf_counter() - t0
    if not quiet:
        print(proc.stdout, end="", flush=True)
        print(f"{robot}: {per_law * len(prefixes)} samples in {elapsed:.1f} s", file=sys.stderr)
    report = proc.stderr
    assert proc.returncode == 0 and "runtime error" not in report and "Sanitizer" not in report, \
        f"{robot}: fuzzing failed (exit {proc.returncode}):\n{report[-4000:]}"
    counts = {}
    for line in proc.stdout.splitlines():
        name, *kv = line.split()
        counts[name] = {k: int(v) for k, v in (x.split("=") for x in kv)}
    assert sorted(counts) == sorted(prefixes), proc.stdout
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", action="append", help="bundled robot (repeatable; default fourbar_arm, spatial_elbow)")
    ap.add_argument("--inputs", type=int, default=1_000_000, help="samples per robot (default 10^6)")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    for robot in args.robot or ["fourbar_arm", "spatial_elbow"]:
        try:
            run(robot, args.inputs, args.seed)
        except AssertionError as e:
            print(str(e), file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
