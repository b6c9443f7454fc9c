"""Benchmark of the plant's forward-dynamics kernel: articulated-body against Cholesky.

    python bench/bench_plant_kernels.py                      # the bundled arms, ~1 min
    python bench/bench_plant_kernels.py --robots panda ur5 --rounds 15 --json out.json

For each robot, both CasADi kernels of ``<robot>_plant_fd`` (codegen.kernels:
``plant_forward_dynamics_aba`` where the articulated-body algorithm applies, and
``plant_forward_dynamics``, H and the bias factorized by Cholesky) are generated into one C
file, post-processed as ``generate_kernels`` does, with the generated Makefile's flags
(runtime.build's cache), and timed in C on the same
2,000 random states (q uniform in [−π, π], q̇ and τ normal, nominal π), ns per derivative,
best of ``--rounds`` passes by the thread's CPU clock (CLOCK_THREAD_CPUTIME_ID: the work done,
without the time the thread was preempted) and by the wall clock.  The two kernels are checked
to agree (relative difference printed) before timing.  The load average is printed at the
start and the end.  Nothing is written into the repository.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from roboadapt.codegen import kernels  # noqa: E402
from roboadapt.runtime.build import build_shared, load  # noqa: E402
from roboadapt.symbolic import articulated_body  # noqa: E402
from roboadapt.symbolic.description import load as load_robot  # noqa: E402
from roboadapt.symbolic.model import build_model  # noqa: E402

ROBOTS = ["one_link", "two_link_gravity", "planar_3link", "spatial_elbow", "ur5", "panda", "fourbar_arm"]

_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#include "k.h"

static double now_ns(int cpu)
{
  struct timespec ts;
  clock_gettime(cpu ? CLOCK_THREAD_CPUTIME_ID : CLOCK_MONOTONIC, &ts);
  return 1e9 * (double)ts.tv_sec + (double)ts.tv_nsec;
}

/* best ns per call over reps passes of K states (rows of q, qd, tau: 3N doubles) */
double bench_fd(int which, const double *states, long K, int N, const double *pi, const double *zeros,
                double *out, double *w, long *iw, int reps, int cpu)
{
  double best = 1e300, piv[64];
  int r;
  long k;
  for (r = 0; r < reps; ++r) {
    double t0 = now_ns(cpu);
    for (k = 0; k < K; ++k) {
      const double *x = states + k * 3 * N;
      const double *arg[6];
      double *res[2];
      arg[0] = x; arg[1] = x + N; arg[2] = x + 2 * N; arg[3] = pi; arg[4] = zeros; arg[5] = zeros;
      res[0] = out + k * N; res[1] = piv;
      if (which) (void)fd_aba(arg, res, iw, w, 0);
      else (void)fd_chol(arg, res, iw, w, 0);
    }
    t0 = (now_ns(cpu) - t0) / (double)K;
    if (t0 < best) best = t0;
  }
  return best;
}
"""


def load_average():
    try:
        return list(os.getloadavg())
    except OSError:
        return None


def measure(name: str, rounds: int, states: int) -> dict:
    model = build_model(load_robot(ROOT / "robots" / f"{name}.yaml"))
    n = model.n
    fs = {"chol": kernels.plant_forward_dynamics(model)}
    if articulated_body.applicable(model.robot):
        fs["aba"] = kernels.plant_forward_dynamics_aba(model)
    rng = np.random.default_rng(0)
    X = np.ascontiguousarray(np.hstack([rng.uniform(-np.pi, np.pi, (states, n)), rng.normal(size=(states, n)),
                                        rng.normal(size=(states, n)) * 5]))
    pi = np.ascontiguousarray(model.pi_nominal, dtype=float)
    with tempfile.TemporaryDirectory(prefix="roboadapt-bench-fd-") as tmp:
        cg = ca.CodeGenerator("k.c", {"with_header": True, "casadi_real": "double", "casadi_int": "long"})
        for key in ("chol", "aba"):
            f = fs.get(key, fs["chol"])      # without ABA, time the Cholesky kernel twice
            cg.add(ca.Function(f"fd_{key}", f.sx_in(), f.call(f.sx_in())))
        cg.generate(tmp + "/")
        k = Path(tmp, "k.c")
        k.write_text(kernels._silence_unused(k.read_text()))     # as generate_kernels writes them
        Path(tmp, "harness.c").write_text(_HARNESS)
        lib = load(build_shared(Path(tmp), f"benchfd_{name}"))
    lib.bench_fd.restype = ctypes.c_double
    lib.bench_fd.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_void_p,
                             ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int,
                             ctypes.c_int]
    zeros = np.zeros(n)
    w, iw = np.zeros(max(f.sz_w() for f in fs.values()) + 1), np.zeros(16, dtype=np.int64)
    outs = {k: np.zeros((states, n)) for k in ("chol", "aba")}
    res = {"n": n, "instructions": {k: f.n_instructions() for k, f in fs.items()},
           "algorithm": kernels.plant_algorithm(model)}
    for cpu, clock in ((1, "cpu"), (0, "wall")):
        for key, which in (("chol", 0), ("aba", 1)):
            if key not in fs:
                continue
            res[f"{clock}_{key}_ns"] = lib.bench_fd(which, X.ctypes.data, states, n, pi.ctypes.data,
                                                   zeros.ctypes.data, outs[key].ctypes.data, w.ctypes.data,
                                                   iw.ctypes.data, rounds, cpu)
    if "aba" in fs:
        res["max_rel_diff"] = float(np.abs(outs["aba"] - outs["chol"]).max() / max(1.0, np.abs(outs["chol"]).max()))
    return res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", nargs="+", default=ROBOTS)
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--states", type=int, default=2000)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    report = {"load_average_start": load_average(), "rounds": args.rounds, "robots": {}}
    for name in args.robots:
        report["robots"][name] = measure(name, args.rounds, args.states)
    report["load_average_end"] = load_average()
    print(f"load average at start {report['load_average_start']}, at end {report['load_average_end']}; "
          f"best of {args.rounds} passes over {args.states} states")
    print("robot | n | plant_fd | Cholesky ns (cpu / wall) | ABA ns (cpu / wall) | ABA / Cholesky (cpu) | instructions "
          "| max rel diff")
    for name, r in report["robots"].items():
        if "cpu_aba_ns" in r:
            print(f"{name} | {r['n']} | {r['algorithm']} | {r['cpu_chol_ns']:.1f} / {r['wall_chol_ns']:.1f} | "
                  f"{r['cpu_aba_ns']:.1f} / {r['wall_aba_ns']:.1f} | {r['cpu_aba_ns'] / r['cpu_chol_ns']:.2f} | "
                  f"{r['instructions']['chol']} / {r['instructions']['aba']} | {r['max_rel_diff']:.1e}")
        else:
            print(f"{name} | {r['n']} | {r['algorithm']} | {r['cpu_chol_ns']:.1f} / {r['wall_chol_ns']:.1f} | "
                  f"not applicable | - | {r['instructions']['chol']} | -")
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
