"""Benchmark of the compiled closed loop.

    python bench/bench_loop.py                  # a few minutes on 2 cores
    python bench/bench_loop.py --quick          # under a minute
    python bench/bench_loop.py --json out.json

For each scenario (the four-bar §3.4.4 at 200 Hz with 10 RK4 substeps, the Panda payload
scenario at 1 kHz with 4 substeps), in interleaved rounds, best round reported:

* ``python``: runtime.simulate.run, the Python-driven loop (one ctypes call per controller step
  and per plant substep), simulated seconds per wall second;
* ``c``: runtime.compiled_loop.run_compiled, the same scenario in one C call, simulated seconds
  per wall second (whole call, Python set-up included) and wall ns per sample of the C run call;
* ``ctrl``: the controller step alone, in C, replaying the inputs the loop gave it (same
  trajectory, so the same work), ns per step;
* ``plant``: the nsub plant substeps of one sample alone, in C, replaying the applied torques,
  ns per sample;
* ``plant_fd``: one derivative alone (``<robot>_plant_accel``: the forward-dynamics kernel and
  its pivot test), replaying the logged states, ns;
* ``overhead`` = c / (ctrl + plant) − 1: what the loop adds (trajectory, sensors, delay queue,
  log copies, divergence tests);
* ``C/python``: the best C figure over the best Python figure (and the median of the rounds'
  own ratios); an untimed warm-up round runs first (the Python loop's first call loads its
  library);
* every figure twice: by the wall clock, and by the thread's CPU clock (the work done, without
  the time the thread spent preempted; on an oversubscribed machine the two differ widely);
* ``fixed``: the per-run fixed cost of run_compiled with the model and the library cached (a
  one-sample run), ms.

The C timings use clock_gettime(CLOCK_MONOTONIC) in a harness compiled into the same library as
the loop (same flags, runtime.build's cache).  The load average is printed at the start and the
end: on a shared machine the absolute figures move with it, the ratios of one round much less.
Exit status 0; nothing is written into the repository.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

from roboadapt.codegen.laws import c_name  # noqa: E402
from roboadapt.runtime import scenario  # noqa: E402
from roboadapt.runtime.compiled_loop import loop_library, run_compiled  # noqa: E402
from roboadapt.runtime.simulate import run as run_python, trajectory_of  # noqa: E402
from roboadapt.symbolic.model import build_model  # noqa: E402

_HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <string.h>
#include <time.h>
#include "@P@.h"
#include "@R@_plant.h"
#define N @N@

static int use_cpu_clock = 0;   /* 1: CLOCK_THREAD_CPUTIME_ID (the work done, without preemption) */

static double now_ns(void)
{
  struct timespec ts;
  clock_gettime(use_cpu_clock ? CLOCK_THREAD_CPUTIME_ID : CLOCK_MONOTONIC, &ts);
  return 1e9 * (double)ts.tv_sec + (double)ts.tv_nsec;
}

void bench_clock(int cpu) { use_cpu_clock = cpu; }

/* best (over reps passes) ns per controller step, replaying K samples of inputs
   (t, q, qd, q_d, qd_d, qdd_d) from the initial state *init */
double bench_ctrl(const @P@_state *init, const double *in, long K, int reps)
{
  static @P@_state st;
  double tau[N], best = 1e300;
  int r;
  long k;
  for (r = 0; r < reps; ++r) {
    double t0;
    memcpy(&st, init, sizeof st);
    t0 = now_ns();
    for (k = 0; k < K; ++k) {
      const double *x = in + k * (1 + 5 * N);
      (void)@P@_step(&st, x[0], x + 1, x + 1 + N, x + 1 + 2 * N, x + 1 + 3 * N, x + 1 + 4 * N, tau);
    }
    t0 = (now_ns() - t0) / (double)K;
    if (t0 < best) best = t0;
  }
  return best;
}

/* best ns per derivative (<robot>_plant_accel: one plant_fd call and its pivot test) over
   the K logged states (rows of q, qd, tau: 3N doubles) */
double bench_fd(const @R@_plant_state *init, const double *x, long K, int reps)
{
  static @R@_plant_state st;
  double qdd[N], best = 1e300;
  int r;
  long k;
  memcpy(&st, init, sizeof st);
  for (r = 0; r < reps; ++r) {
    double t0 = now_ns();
    for (k = 0; k < K; ++k) (void)@R@_plant_accel(&st, x + k * 3 * N, x + k * 3 * N + N, x + k * 3 * N + 2 * N, qdd);
    t0 = (now_ns() - t0) / (double)K;
    if (t0 < best) best = t0;
  }
  return best;
}

/* best ns per sample of nsub plant substeps of h, replaying K applied torques */
double bench_plant(const @R@_plant_state *init, const double *tau, long K, int nsub, double h, int reps)
{
  static @R@_plant_state st;
  double best = 1e300;
  int r, j;
  long k;
  for (r = 0; r < reps; ++r) {
    double t0;
    memcpy(&st, init, sizeof st);
    t0 = now_ns();
    for (k = 0; k < K; ++k)
      for (j = 0; j < nsub; ++j) (void)@R@_plant_advance(&st, tau + k * N, h, 1);
    t0 = (now_ns() - t0) / (double)K;
    if (t0 < best) best = t0;
  }
  return best;
}
"""

SCENARIOS = [
    ("fourbar_3_4_4_200Hz", "robots/scenarios/fourbar_slotine_li.yaml"),
    ("panda_payload_1kHz", "robots/scenarios/panda_payload_adaptive.yaml"),
]


def load_average():
    try:
        return list(os.getloadavg())
    except OSError:
        return None


def prepare(path, c_duration, py_duration):
    scn = scenario.load(ROOT / path)
    model = build_model(scn.robot)
    P = c_name(model.robot.name, scn.law, scn.adaptation)
    harness = (_HARNESS.replace("@P@", P).replace("@R@", model.robot.name).replace("@N@", str(model.n)))
    lib = loop_library(model, scn.law, scn.adaptation, extra={"bench_harness.c": harness})
    for name in ("bench_ctrl", "bench_plant", "bench_fd"):
        getattr(lib, name).restype = ctypes.c_double
    lib.bench_fd.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_int]
    lib.bench_ctrl.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_int]
    lib.bench_plant.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_double,
                                ctypes.c_int]
    lib.bench_clock.argtypes = [ctypes.c_int]
    lib.bench_clock.restype = None
    return scn, model, lib


def one_round(scn, model, lib, c_duration, py_duration, reps):
    doc = scn.doc
    out = {}
    # Python loop
    doc.duration = py_duration
    t0, c0 = time.perf_counter(), time.thread_time()
    run_python(scn, model)
    out["python_sim_s_per_s"] = py_duration / (time.perf_counter() - t0)
    out["cpu_python_sim_s_per_s"] = py_duration / (time.thread_time() - c0)
    # compiled loop, keeping copies of the initial controller and plant states
    doc.duration = c_duration
    templates = {}

    def grab(api, state):
        P = api.L[:-len("_loop")]
        for what, size_fn in (("ctrl", f"{P}_state_size"), ("plant", f"{model.robot.name}_plant_state_size")):
            getattr(lib, size_fn).restype = ctypes.c_ulong
            getattr(api.lib, f"{api.L}_{'controller' if what == 'ctrl' else 'plant'}").restype = ctypes.c_void_p
            getattr(api.lib, f"{api.L}_{'controller' if what == 'ctrl' else 'plant'}").argtypes = [ctypes.c_void_p]
            ptr = getattr(api.lib, f"{api.L}_{'controller' if what == 'ctrl' else 'plant'}")(state)
            templates[what] = ctypes.create_string_buffer(ctypes.string_at(ptr, getattr(lib, size_fn)()))

    probe = {"init": grab}
    t0, c0 = time.perf_counter(), time.thread_time()
    res = run_compiled(scn, model, lib=lib, probe=probe)
    wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
    K = len(res.log["t"])
    out["c_sim_s_per_s"] = c_duration / wall
    out["cpu_c_sim_s_per_s"] = c_duration / cpu
    out["c_ns_per_sample"] = probe["run_seconds"] / K * 1e9
    out["cpu_c_ns_per_sample"] = probe["run_cpu_seconds"] / K * 1e9
    # the pieces alone, on the inputs the loop produced
    traj = trajectory_of(scn)
    qdd = np.array([traj(t)[2] for t in res.log["t"]])
    inputs = np.ascontiguousarray(np.hstack([res.log["t"][:, None], res.log["q"], res.log["qd"], res.log["q_d"],
                                             res.log["qd_d"], qdd]))
    tau = np.ascontiguousarray(res.log["tau_applied"])
    states = np.ascontiguousarray(np.hstack([res.log["q"], res.log["qd"], res.log["tau_delivered"]]))
    nsub = doc.rates.plant_substeps
    h = (1.0 / doc.rates.controller_hz) / nsub
    for cpu, pre in ((0, ""), (1, "cpu_")):
        lib.bench_clock(cpu)
        out[pre + "ctrl_ns"] = lib.bench_ctrl(templates["ctrl"], inputs.ctypes.data, K, reps)
        out[pre + "plant_ns_per_sample"] = lib.bench_plant(templates["plant"], tau.ctypes.data, K, nsub, h, reps)
        out[pre + "fd_ns"] = lib.bench_fd(templates["plant"], states.ctypes.data, K, reps)
        out[pre + "overhead"] = out[pre + "c_ns_per_sample"] / (out[pre + "ctrl_ns"] + out[pre + "plant_ns_per_sample"]) - 1.0
        out[pre + "c_over_python"] = out[pre + "c_sim_s_per_s"] / out[pre + "python_sim_s_per_s"]   # this round
    # fixed cost: a one-sample run with everything cached
    doc.duration = 1.0 / doc.rates.controller_hz
    best = 1e9
    for _ in range(20):
        t0 = time.perf_counter()
        run_compiled(scn, model, lib=lib)
        best = min(best, time.perf_counter() - t0)
    out["fixed_ms"] = best * 1e3
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rounds", type=int)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    rounds = args.rounds or (3 if args.quick else 7)
    dur = {"fourbar_3_4_4_200Hz": (20.0, 1.0) if args.quick else (60.0, 3.0),
           "panda_payload_1kHz": (2.0, 0.2) if args.quick else (10.0, 0.5)}
    report = {"load_average_start": load_average(), "rounds": rounds, "scenarios": {}}
    prepared = {name: prepare(path, *dur[name]) for name, path in SCENARIOS}
    for name, (scn, model, lib) in prepared.items():       # warm-up, untimed: the Python loop's library,
        one_round(scn, model, lib, 0.05, 0.05, reps=1)     # the first calls of each engine
    per = {name: [] for name in prepared}
    for _ in range(rounds):
        for name, (scn, model, lib) in prepared.items():
            per[name].append(one_round(scn, model, lib, *dur[name], reps=3))
    report["load_average_end"] = load_average()
    print(f"load average at start {report['load_average_start']}, at end {report['load_average_end']}; "
          f"best of {rounds} rounds")
    hdr = ("scenario", "python sim s/s", "C sim s/s", "C/python", "C ns/sample", "ctrl ns", "plant ns/sample",
           "plant_fd ns", "overhead", "fixed ms")
    print(" | ".join(hdr))
    for name, rs in per.items():
        best = {k: (min if k.endswith(("ns_per_sample", "ctrl_ns", "fd_ns", "fixed_ms")) else max)(
            r[k] for r in rs) for k in rs[0]}
        # the overhead and ratio of the best rounds, and of each round (same-time measurements)
        for pre in ("", "cpu_"):
            best[pre + "overhead_best_pieces"] = best[pre + "c_ns_per_sample"] / (
                best[pre + "ctrl_ns"] + best[pre + "plant_ns_per_sample"]) - 1
            best[pre + "overhead_median_round"] = float(np.median([r[pre + "overhead"] for r in rs]))
            best[pre + "c_over_python_median_round"] = float(np.median([r[pre + "c_over_python"] for r in rs]))
            # the ratio of the best figures (the best of each engine over the rounds)
            best[pre + "c_over_python"] = best[pre + "c_sim_s_per_s"] / best[pre + "python_sim_s_per_s"]
        scn = prepared[name][0]
        report["scenarios"][name] = {"scenario": str(SCENARIOS[[n for n, _ in SCENARIOS].index(name)][1]),
                                     "controller_hz": scn.doc.rates.controller_hz,
                                     "plant_substeps": scn.doc.rates.plant_substeps,
                                     "c_duration": dur[name][0], "python_duration": dur[name][1],
                                     "best": best, "rounds": rs}
        for pre, clock in (("", "wall"), ("cpu_", "cpu")):
            print(f"{name} ({clock}) | {best[pre + 'python_sim_s_per_s']:.1f} | {best[pre + 'c_sim_s_per_s']:.0f} | "
                  f"{best[pre + 'c_over_python']:.0f}x (median round {best[pre + 'c_over_python_median_round']:.0f}x) | "
                  f"{best[pre + 'c_ns_per_sample']:.0f} | {best[pre + 'ctrl_ns']:.0f} | "
                  f"{best[pre + 'plant_ns_per_sample']:.0f} | {best[pre + 'fd_ns']:.1f} | "
                  f"{100 * best[pre + 'overhead_best_pieces']:+.1f}% "
                  f"(median round {100 * best[pre + 'overhead_median_round']:+.1f}%) | "
                  + (f"{best['fixed_ms']:.2f}" if not pre else "-"))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
