#!/usr/bin/env python3
"""Benchmark of the generated controllers.

For every bundled robot (``robots/*.yaml``) and every law in
``codegen.generate.BUNDLED_LAWS`` this measures, in one run and on the same
pre-generated random inputs, the time of one controller step of

* ``C``      — the generated C controller, timed *from C* by a small harness
               (generated here per controller, linked against the generated
               controller and kernel objects, clock_gettime(CLOCK_MONOTONIC));
* ``ctypes`` — the same compiled C called from Python through
               ``runtime.binding.Controller.step`` (what the simulator pays);
* ``numpy``  — a plain numpy implementation of the same sampled law, with the
               regressors lambdified (sympy, ``math`` module) from their exact
               trigonometric normal forms, no CasADi at call time;
* ``Python`` — ``runtime.reference.ReferenceController.step`` (numpy plus the
               model's CasADi functions called from Python).

Before anything is timed, every implementation is run on the same input
sequence from the same initial state and its torque and estimates are
compared with the C at every sample (tolerance 1e-9, relative to max(1, |x|));
an implementation that disagrees is not timed.

It also reports closed-loop simulated seconds per wall-clock second of
``runtime.simulate.run`` on ``robots/scenarios/fourbar_slotine_li.yaml`` and
``robots/scenarios/fourbar_pd.yaml``.

    python bench/bench_controllers.py [--quick] [--json out.json]

See bench/README.md.
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import casadi as ca  # noqa: E402
import sympy as sp  # noqa: E402

from roboadapt.codegen.controller_c import CONFIG_FIELDS  # noqa: E402
from roboadapt.codegen.generate import BUNDLED_LAWS, CFLAGS, write_sources  # noqa: E402
from roboadapt.codegen.laws import ADAPTATIONS, c_name  # noqa: E402
from roboadapt.runtime.binding import Controller, eval_length  # noqa: E402
from roboadapt.runtime.build import compiler  # noqa: E402
from roboadapt.runtime.reference import ReferenceController  # noqa: E402
from roboadapt.symbolic.description import load as load_robot  # noqa: E402
from roboadapt.symbolic.model import Model, build_model  # noqa: E402
from roboadapt.symbolic.trigpoly import function_normal_forms  # noqa: E402

TOL = 1e-9
DT = 0.005  # 200 Hz, the thesis sample rate

# ----------------------------------------------------------------------------- settings


@dataclass(frozen=True)
class Settings:
    rounds: int            # measurement rounds; each round times every implementation once
    c_inputs: int          # samples in the C input buffer; one timed pass steps through all of them
    c_seconds: float       # per round, the C harness runs passes until at least this long ...
    c_passes: int          # ... and at least this many passes
    py_steps: int          # per round, each Python-side implementation runs this many steps
                           # (a fresh controller each round); also the verification length
    py_chunk: int          # Python steps are timed in chunks of this many consecutive steps
    loop_repeats: int      # closed-loop runs per scenario


QUICK = Settings(rounds=5, c_inputs=1000, c_seconds=0.01, c_passes=3, py_steps=200, py_chunk=20,
                 loop_repeats=3)
FULL = Settings(rounds=9, c_inputs=2000, c_seconds=0.05, c_passes=10, py_steps=1000, py_chunk=20,
                loop_repeats=7)


def law_config(n: int, m: int, law: str, adaptation: str) -> dict:
    """One configuration for every law (thesis-like gains; unused fields are ignored by the C)."""
    I, J = np.eye(n), np.eye(m)
    cfg = {"dt": DT, "Kp": 30.0 * I, "Kd": 3.0 * I, "Lambda": 10.0 * I, "Lambda2": 5.0 * I,
           "lambda_h": 10.0, "Gamma": 0.03 * J, "Gamma1": 0.01 * J, "lambda_f": 20.0,
           "lambda0": 1.0, "k0": 1.0, "K0": 1.0 * J, "k_end": 0.5, "k_tau": 1.0,
           "deadzone": np.zeros(n), "stiction": np.zeros(n), "use_bounds": 0,
           "a_min": np.zeros(m), "a_max": np.zeros(m)}
    if law == "computed-torque":
        omega = 10.0
        cfg["Kp"], cfg["Kd"] = omega ** 2 * I, 2 * omega * I
    return cfg


def random_inputs(n: int, k: int, seed: int) -> np.ndarray:
    """k samples of (t, q, qd, q_d, qd_d, qdd_d), row-major (k, 1 + 5n)."""
    rng = np.random.default_rng(seed)
    q_d = rng.uniform(-np.pi, np.pi, (k, n))
    q = q_d + 0.05 * rng.standard_normal((k, n))
    qd_d = rng.standard_normal((k, n))
    qd = qd_d + 0.1 * rng.standard_normal((k, n))
    qdd_d = 3.0 * rng.standard_normal((k, n))
    t = DT * np.arange(k)[:, None]
    return np.ascontiguousarray(np.hstack([t, q, qd, q_d, qd_d, qdd_d]), dtype=np.float64)


def split_inputs(X: np.ndarray, n: int, k: int):
    """Per-sample Python arguments (t, q, qd, q_d, qd_d, qdd_d), prepared outside any timing."""
    out = []
    for row in X[:k]:
        out.append((float(row[0]),) + tuple(np.ascontiguousarray(row[1 + i * n:1 + (i + 1) * n])
                                            for i in range(5)))
    return out


# ----------------------------------------------------------------------------- numpy implementation


def lambdified_regressor(fn: ca.Function, n: int, m: int):
    """A plain-Python (math module) evaluation of a regressor kernel (Y, tau0), no CasADi at call time.

    The kernel's exact normal form over Q[sᵢ, cᵢ, …] (symbolic.trigpoly) is turned
    into a sympy expression with sᵢ = sin qᵢ, cᵢ = cos qᵢ, σ = sign(q̇ᵢ), and
    lambdified with common-subexpression elimination.  The returned callable takes
    the flat scalar inputs (in the kernel's input order) and returns a float64
    array: Y row-major (n·m values), then tau0 (n values).
    """
    tr, outs = function_normal_forms(fn, {"q": True})
    syms, args = {}, []
    for i in range(fn.n_in()):
        for e in range(fn.nnz_in(i)):
            s = sp.Symbol(f"{fn.name_in(i)}{e}", real=True)
            syms[(i, e)] = s
            args.append(s)
    gen = [None] * len(tr.names)
    for key, (si, ci) in tr.angle_of.items():
        gen[si], gen[ci] = sp.sin(syms[key]), sp.cos(syms[key])
    for key, idx in tr.plain_of.items():
        gen[idx] = syms[key]
    for idx, sg in tr.sign_of.items():
        gen[sg] = sp.sign(gen[idx])

    def to_expr(poly):
        terms = []
        for monom, coeff in poly.terms():
            factors = [g ** e for g, e in zip(gen, monom) if e]
            terms.append(sp.Float(float(coeff), 17) * sp.Mul(*factors))
        return sp.Add(*terms)

    dense = []
    for o, shape in ((0, (n, m)), (1, (n, 1))):
        M = [[sp.Integer(0)] * shape[1] for _ in range(shape[0])]
        rows, cols = fn.sparsity_out(o).get_triplet()
        for poly, r, c in zip(outs[o], rows, cols):
            M[r][c] = to_expr(poly)
        dense.append(M)
    flat = [dense[0][i][j] for i in range(n) for j in range(m)] + [dense[1][i][0] for i in range(n)]
    f = sp.lambdify(args, flat, modules="math", cse=True)
    return f


class NumpyRegressors:
    def __init__(self, model: Model, names=("Y", "Ym", "Y1", "Yp", "Yb")):
        self.n, self.m = model.n, model.m
        self.f = {k: lambdified_regressor(model.function(k), self.n, self.m) for k in names}

    def check(self, model: Model, rng, samples: int = 20) -> float:
        """Largest relative difference to the CasADi functions at random points."""
        n, m, worst = self.n, self.m, 0.0
        for name, f in self.f.items():
            fn = model.function(name)
            for _ in range(samples):
                ins = [rng.uniform(-np.pi, np.pi, fn.nnz_in(i)) if i == 0 else rng.standard_normal(fn.nnz_in(i))
                       for i in range(fn.n_in())]
                Y, t0 = fn(*ins)
                ref = np.concatenate([np.array(Y).reshape(n, m).ravel(), np.array(t0).ravel()])
                got = np.array(f(*[x for v in ins for x in v.tolist()]), dtype=float)
                worst = max(worst, rel_diff(got, ref))
        return worst


class NumpyController:
    """The sampled law of codegen/controller_c.py (see the header it writes), in plain numpy."""

    def __init__(self, reg: NumpyRegressors, law: str, adaptation: str, cfg: dict, a0):
        ad = ADAPTATIONS[adaptation]
        n, m = reg.n, reg.m
        self.n, self.m, self.law, self.ad = n, m, law, ad
        self.fY, self.fYm, self.fY1 = reg.f["Y"], reg.f["Ym"], reg.f["Y1"]
        self.fYp, self.fYb = reg.f["Yp"], reg.f["Yb"]
        self.nm = n * m
        g = lambda k, size: np.array(cfg[k], dtype=float).reshape(size, size)  # noqa: E731
        self.dt = float(cfg["dt"])
        self.Kp, self.Kd, self.Lam, self.Lam2 = g("Kp", n), g("Kd", n), g("Lambda", n), g("Lambda2", n)
        self.lam_h = float(cfg["lambda_h"])
        self.Gamma, self.Gamma1, K0 = g("Gamma", m), g("Gamma1", m), g("K0", m)
        self.lf, self.l0, self.k0 = float(cfg["lambda_f"]), float(cfg["lambda0"]), float(cfg["k0"])
        self.k_end, self.k_tau = float(cfg["k_end"]), float(cfg["k_tau"])
        dead = np.asarray(cfg["deadzone"], dtype=float)
        self.dead = dead if np.any(dead > 0) else None
        sti = np.asarray(cfg["stiction"], dtype=float)
        self.stiction = sti if np.any(sti != 0) else None
        self.bounds = (np.asarray(cfg["a_min"], float), np.asarray(cfg["a_max"], float)) if cfg["use_bounds"] else None
        self.a = np.array(a0, dtype=float)[:m].copy()
        self.a0 = self.a.copy()
        self.P = self.Gamma.copy()
        self.Q = np.linalg.inv(self.Gamma) if ad.gain != "constant" else None
        self.K0inv = np.linalg.inv(K0) if ad.gain == "cf" else None
        self.Ginv = np.linalg.inv(self.Gamma) if ad.prediction and ad.gain == "constant" else None
        self.pnorm = self._power()
        self.lam = 0.0
        self.z = np.zeros(n)
        self.s = np.zeros(n)
        self.e = np.zeros(n)
        self.FYp = self.FYb = None
        self.Fp0 = self.Fb0 = self.Ftau = np.zeros(n)
        self.alpha = math.exp(-self.lf * self.dt)
        self.beta = 1.0 - math.exp(-self.lf * self.dt)
        # first-order-hold weights of the continuous signals' filters
        self.b_now = 1.0 - (1.0 - self.alpha) / (self.lf * self.dt)
        self.b_prev = (1.0 - self.alpha) / (self.lf * self.dt) - self.alpha
        self.k = 0

    def _power(self) -> float:
        """‖P‖₂ = λ_max(P) (the C uses Jacobi rotations)."""
        return float(np.linalg.eigvalsh(self.P)[-1])

    def _reg(self, f, *vecs):
        flat = []
        for v in vecs:
            flat.extend(v.tolist() if isinstance(v, np.ndarray) else (v,))
        out = np.array(f(*flat), dtype=float)
        return out[:self.nm].reshape(self.n, self.m), out[self.nm:]

    def step(self, t, q, qd, q_d, qd_d, qdd_d):
        dt, law = self.dt, self.law
        qt = q - q_d
        qtd = qd - qd_d
        qdr = qd_d - self.Lam @ qt
        qddr = qdd_d - self.Lam @ qtd
        if law == "slotine-li-integral":
            qdr = qdr - self.Lam2 @ self.z
            qddr = qddr - self.Lam2 @ qt
            self.z = self.z + dt * qt
        s = qd - qdr
        self.s = s
        Y = None
        if law == "pd":
            tau = -(self.Kp @ qt) - self.Kd @ qtd
        elif law == "computed-torque":
            Y1, t0 = self._reg(self.fY1, q, qd, qdd_d - self.Kd @ qtd - self.Kp @ qt)
            tau = Y1 @ self.a + t0
        else:
            if law == "slotine-li-lambda-h":
                Y, t0 = self._reg(self.fYm, q, qd, qdr, qddr, self.lam_h)
            else:
                Y, t0 = self._reg(self.fY, q, qd, qdr, qddr)
                t0 = t0 - self.Kd @ s
            if self.ad.pi_type:
                self.a = self.a0 - self.Gamma1 @ (Y.T @ s)
            tau = Y @ self.a + t0
        if self.stiction is not None:
            tau = tau - self.stiction * np.sign(s)
        ad = self.ad
        if not (ad.tracking or ad.prediction):
            self.k += 1
            return tau
        drive = np.zeros(self.m)
        if ad.tracking:
            sd = s if self.dead is None else np.where(np.abs(s) < self.dead, 0.0, s)
            drive = Y.T @ sd
        if ad.prediction:
            Yp, p0 = self._reg(self.fYp, q, qd)
            Yb, b0 = self._reg(self.fYb, q, qd)
            al, bn, bp = self.alpha, self.b_now, self.b_prev
            if self.k == 0:
                self.FYp, self.Fp0, self.FYb, self.Fb0 = Yp.copy(), p0.copy(), np.zeros_like(Yb), np.zeros_like(b0)
            else:
                self.FYp = al * self.FYp + bn * Yp + bp * self.pYp
                self.FYb = al * self.FYb + bn * Yb + bp * self.pYb
                self.Fp0 = al * self.Fp0 + bn * p0 + bp * self.pp0
                self.Fb0 = al * self.Fb0 + bn * b0 + bp * self.pb0
            self.pYp, self.pYb, self.pp0, self.pb0 = Yp, Yb, p0, b0
            W = self.lf * (Yp - self.FYp) + self.FYb
            y = self.Ftau - (self.lf * (p0 - self.Fp0) + self.Fb0)
            self.e = W @ self.a - y
            drive = drive + W.T @ self.e
            self.Ftau = al * self.Ftau + self.beta * tau
        if ad.prediction:   # backward Euler in the stiff −PWᵀWã term, as the C does
            Pinv = self.Q if ad.gain != "constant" else self.Ginv
            rate = -np.linalg.solve(Pinv + dt * (W.T @ W), drive)
        else:
            rate = -((self.Gamma if ad.pi_type else self.P) @ drive)
        x = self.a0 if ad.pi_type else self.a
        if self.bounds is not None:
            lo, hi = self.bounds
            rate = np.where(((x >= hi) & (rate > 0)) | ((x <= lo) & (rate < 0)), 0.0, rate)
            x = np.clip(x + dt * rate, lo, hi)
        else:
            x = x + dt * rate
        if ad.pi_type:
            self.a0 = x
        else:
            self.a = x
        if ad.prediction and ad.gain != "constant":
            WW = W.T @ W
            if ad.gain == "cf":
                self.lam = self.l0
                k_now = k_next = 1.0
                if self.k_end != 1.0:
                    k_now = self.k_end + (1.0 - self.k_end) * math.exp(-t / self.k_tau)
                    k_next = self.k_end + (1.0 - self.k_end) * math.exp(-(t + dt) / self.k_tau)
                self.Q = (self.K0inv / k_next + math.exp(-self.lam * dt) * (self.Q - self.K0inv / k_now)
                          + dt * WW)
            else:
                if ad.gain == "sls":
                    self.lam = 0.0
                elif ad.gain == "efls":
                    self.lam = self.l0
                else:  # bgf
                    self.lam = max(self.l0 * (1.0 - self.pnorm / self.k0), 0.0)
                self.Q = math.exp(-self.lam * dt) * self.Q + dt * WW
            P = np.linalg.inv(self.Q)
            self.P = 0.5 * (P + P.T)
            self.pnorm = self._power()
        self.k += 1
        return tau


# ----------------------------------------------------------------------------- C harness

_HARNESS = r"""/* Timing harness for @P@ (generated by bench/bench_controllers.py; not part of roboadapt). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "@P@.h"

#define NN @PU@_N
#define MM @PU@_M
#define STRIDE (1 + 5 * NN)

static @P@_state st0, st;

static void configure(@P@_config *c)
{
  memset(c, 0, sizeof(*c));
@ASSIGN@
}

static const double a_init[MM] = { @A0@ };

static double now_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static void run_pass(const double *x, long k, double *tau)
{
  long i;
  for (i = 0; i < k; ++i) {
    const double *r = x + i * STRIDE;
    (void)@P@_step(&st, r[0], r + 1, r + 1 + NN, r + 1 + 2 * NN, r + 1 + 3 * NN, r + 1 + 4 * NN, tau);
  }
}

int main(int argc, char **argv)
{
  @P@_config cfg;
  double tau[NN], *x, checksum = 0.0;
  long k, i;
  int rc, j;
  FILE *fp;
  if (argc < 4) {
    fprintf(stderr, "usage: %s verify|time INPUTS K [MIN_SECONDS MIN_PASSES]\n", argv[0]);
    return 2;
  }
  k = atol(argv[3]);
  x = (double *)malloc(sizeof(double) * (size_t)(k * STRIDE));
  fp = fopen(argv[2], "rb");
  if (!x || !fp || fread(x, sizeof(double), (size_t)(k * STRIDE), fp) != (size_t)(k * STRIDE)) {
    fprintf(stderr, "cannot read %ld samples from %s\n", k, argv[2]);
    return 2;
  }
  fclose(fp);
  configure(&cfg);
  rc = @P@_init(&st0, &cfg, a_init);
  if (rc != 0) {
    fprintf(stderr, "init failed: %d\n", rc);
    return 3;
  }
  if (strcmp(argv[1], "verify") == 0) {
    st = st0;
    for (i = 0; i < k; ++i) {
      const double *r = x + i * STRIDE;
      const double *a;
      rc = @P@_step(&st, r[0], r + 1, r + 1 + NN, r + 1 + 2 * NN, r + 1 + 3 * NN, r + 1 + 4 * NN, tau);
      if (rc != 0) {
        fprintf(stderr, "step failed: %d\n", rc);
        return 3;
      }
      a = @P@_estimates(&st);
      for (j = 0; j < NN; ++j) printf("%.17g ", tau[j]);
      for (j = 0; j < @P@_m(); ++j) printf("%.17g ", a[j]);
      printf("\n");
    }
  } else {
    /* passes over the k inputs until at least MIN_SECONDS and MIN_PASSES; one line per pass */
    double min_ns = 1e9 * (argc > 4 ? atof(argv[4]) : 0.1), elapsed = 0.0;
    long passes = 0, min_passes = argc > 5 ? atol(argv[5]) : 5;
    st = st0;
    run_pass(x, k, tau);  /* warm-up */
    checksum += tau[0];
    while (elapsed < min_ns || passes < min_passes) {
      double t0, t1;
      memcpy(&st, &st0, sizeof(st));  /* every pass starts from the initial state (not timed) */
      t0 = now_ns();
      run_pass(x, k, tau);
      t1 = now_ns();
      elapsed += t1 - t0;
      passes += 1;
      checksum += tau[0];
      printf("pass %ld %.1f\n", k, t1 - t0);
    }
    printf("checksum %.17g\n", checksum);
  }
  free(x);
  return 0;
}
"""


def _c_double(v: float) -> str:
    if not math.isfinite(v):
        raise ValueError("non-finite configuration value")
    return repr(float(v))


def harness_source(prefix: str, n: int, m: int, cfg: dict, a0) -> str:
    lines = []
    for ctype, name, length, _ in CONFIG_FIELDS:
        if name not in cfg:
            continue
        if length is None:
            v = cfg[name]
            lines.append(f"  c->{name} = {int(v) if ctype == 'int' else _c_double(v)};")
            continue
        arr = np.asarray(cfg[name], dtype=float).ravel()
        if arr.size != eval_length(length, n, max(m, 1)):
            raise ValueError(f"config.{name}: wrong size {arr.size}")
        for i, v in enumerate(arr):
            if v != 0.0:
                lines.append(f"  c->{name}[{i}] = {_c_double(v)};")
    a0s = ", ".join(_c_double(v) for v in np.asarray(a0, dtype=float)) or "0.0"
    return (_HARNESS.replace("@ASSIGN@", "\n".join(lines)).replace("@A0@", a0s)
            .replace("@PU@", prefix.upper()).replace("@P@", prefix))


def run_cmd(cmd, cwd=None):
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd)
    if proc.returncode != 0:
        raise RuntimeError(f"command failed ({proc.returncode}): {' '.join(map(str, cmd))}\n{proc.stderr}")
    return proc.stdout


# ----------------------------------------------------------------------------- measurements


def rel_diff(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return math.inf
    if a.size == 0:
        return 0.0
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return math.inf
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


def run_sequence(ctrl, samples, estimates):
    """τ and â after each sample (for verification)."""
    taus, ests = [], []
    for t, *v in samples:
        taus.append(np.array(ctrl.step(t, *v), dtype=float))
        ests.append(np.array(estimates(ctrl), dtype=float))
    return np.array(taus), np.array(ests)


def time_python(make, samples, chunk: int) -> list[float]:
    """One run through the samples with a fresh controller (built outside the timing):
    ns per step of each chunk of ``chunk`` consecutive steps."""
    out = []
    chunks = [samples[i:i + chunk] for i in range(0, len(samples), chunk)]
    clock = time.perf_counter_ns
    step = make().step
    for part in chunks:
        t0 = clock()
        for t, q, qd, q_d, qd_d, qdd_d in part:
            step(t, q, qd, q_d, qd_d, qdd_d)
        out.append((clock() - t0) / len(part))
    return out


def summary(rounds: list[list[float]]) -> dict:
    """``ns``: the lowest over the rounds of the round's median ns per step (per-pass for C,
    per-chunk for Python).  A median discards short interruptions within a round; the best
    round discards rounds spent entirely next to another busy process."""
    meds = [statistics.median(r) for r in rounds]
    pooled = [x for r in rounds for x in r]
    return {"ns": min(meds), "round_medians_ns": meds, "pooled_median_ns": statistics.median(pooled),
            "min_ns": min(pooled), "samples": len(pooled)}


@dataclass
class RobotBuild:
    name: str
    model: Model
    src: Path
    obj: Path
    kernels_o: Path
    inputs_file: Path
    inputs: np.ndarray
    lib: object = None
    regs: NumpyRegressors | None = None
    reg_check: float = math.nan
    controllers: dict = field(default_factory=dict)   # prefix -> exe path


def cc_flags() -> list[str]:
    return CFLAGS.split()


def build_all(robots, laws, work: Path, settings: Settings, seed: int, log) -> list[RobotBuild]:
    cc = compiler()
    flags = cc_flags()
    builds = []
    for i, path in enumerate(robots):
        robot = load_robot(path)
        model = build_model(robot)
        src = work / "src" / robot.name
        write_sources(model, laws, src)
        obj = work / "obj" / robot.name
        obj.mkdir(parents=True, exist_ok=True)
        X = random_inputs(model.n, settings.c_inputs, seed + i)
        inputs_file = work / f"inputs_{robot.name}.bin"
        X.tofile(inputs_file)
        builds.append(RobotBuild(robot.name, model, src, obj, obj / f"{robot.name}_kernels.o", inputs_file, X))
        log(f"  generated {robot.name} (n={model.n}, m={model.m})")
    workers = max(1, os.cpu_count() or 1)
    with cf.ThreadPoolExecutor(workers) as pool:
        jobs = []
        # the big kernel files first, so they overlap with everything else
        for b in sorted(builds, key=lambda b: -(b.src / f"{b.name}_kernels.c").stat().st_size):
            jobs.append(pool.submit(run_cmd, [cc, *flags, "-c", str(b.src / f"{b.name}_kernels.c"),
                                              "-o", str(b.kernels_o)]))
            for law, ad in laws:
                p = c_name(b.name, law, ad)
                jobs.append(pool.submit(run_cmd, [cc, *flags, "-c", str(b.src / f"{p}.c"), "-o",
                                                  str(b.obj / f"{p}.o")]))
        for j in jobs:
            j.result()
        log("  compiled kernels and controllers")
        jobs = []
        for b in builds:
            n, m = b.model.n, b.model.m
            a0 = b.model.base.nominal
            for law, ad in laws:
                p = c_name(b.name, law, ad)
                h = b.obj / f"harness_{p}.c"
                h.write_text(harness_source(p, n, m, law_config(n, m, law, ad), a0))
                exe = b.obj / f"harness_{p}"
                b.controllers[p] = exe
                jobs.append(pool.submit(run_cmd, [cc, *flags, f"-I{b.src}", str(h), str(b.obj / f"{p}.o"),
                                                  str(b.kernels_o), "-lm", "-o", str(exe)]))
            so = b.obj / f"lib{b.name}_bench.so"
            objs = [str(b.kernels_o)] + [str(b.obj / f"{c_name(b.name, l, a)}.o") for l, a in laws]
            jobs.append(pool.submit(run_cmd, [cc, *flags, "-shared", "-o", str(so), *objs, "-lm"]))
        for j in jobs:
            j.result()
    import ctypes
    for b in builds:
        b.lib = ctypes.CDLL(str(b.obj / f"lib{b.name}_bench.so"))
    log("  linked harnesses and shared libraries")
    return builds


def c_verify(exe: Path, b: RobotBuild, k: int):
    out = run_cmd([str(exe), "verify", str(b.inputs_file), str(k)])
    rows = np.array([[float(x) for x in line.split()] for line in out.strip().splitlines()])
    n = b.model.n
    return rows[:, :n], rows[:, n:]


def c_time(exe: Path, b: RobotBuild, s: Settings) -> list[float]:
    out = run_cmd([str(exe), "time", str(b.inputs_file), str(s.c_inputs), str(s.c_seconds), str(s.c_passes)])
    res = []
    for line in out.splitlines():
        if line.startswith("pass "):
            _, steps, ns = line.split()
            res.append(float(ns) / int(steps))
    return res


def bench_controller(b: RobotBuild, law: str, ad: str, s: Settings, errors: list) -> dict:
    model, n, m = b.model, b.model.n, b.model.m
    p = c_name(b.name, law, ad)
    cfg = law_config(n, m, law, ad)
    a0 = model.base.nominal
    samples = split_inputs(b.inputs, n, s.py_steps)
    rec = {"robot": b.name, "law": law, "adaptation": ad, "prefix": p, "n": n, "m": m}

    exe = b.controllers[p]
    tau_c, a_c = c_verify(exe, b, s.py_steps)
    if not (np.all(np.isfinite(tau_c)) and np.all(np.isfinite(a_c))):
        errors.append(f"{p}: C produced non-finite values")

    impls = {
        "ctypes": (lambda: Controller(b.lib, p, cfg, a0), lambda c: c.estimates),
        "python": (lambda: ReferenceController(model, law, ad, cfg, a0), lambda c: c.a),
        "numpy": (lambda: NumpyController(b.regs, law, ad, cfg, a0), lambda c: c.a),
    }
    rec["verification"] = {"steps": s.py_steps, "tol": TOL}
    for name, (make, est) in list(impls.items()):
        try:
            tau, a = run_sequence(make(), samples, est)
            d = max(rel_diff(tau, tau_c), rel_diff(a, a_c))
        except Exception as err:  # a failing implementation is reported, not timed
            d, why = math.inf, f"{type(err).__name__}: {err}"
        else:
            why = None
        rec["verification"][name] = d
        if not d <= TOL:
            del impls[name]
            rec[name] = None
            errors.append(f"{p}: {name} disagrees with the C (max rel diff {d:.3g})" + (f" [{why}]" if why else ""))
    # only verified implementations are timed; the rounds interleave all of them in time
    times = {name: [] for name in ("c", *impls)}
    for _ in range(s.rounds):
        times["c"].append(c_time(exe, b, s))
        for name, (make, _) in impls.items():
            times[name].append(time_python(make, samples, s.py_chunk))
    for name, rounds in times.items():
        rec[name] = summary(rounds)
    c_ns = rec["c"]["ns"]
    rec["ratios"] = {f"{k}_over_c": (rec[k]["ns"] / c_ns if rec[k] else None)
                     for k in ("ctypes", "numpy", "python")}
    return rec


def closed_loop(paths, repeats: int, log) -> list[dict]:
    from roboadapt.runtime import scenario as scenario_mod
    from roboadapt.runtime.simulate import compiled_library, run

    out = []
    for path in paths:
        scn = scenario_mod.load(path)
        model = build_model(scn.robot)
        lib = compiled_library(model, scn.law, scn.adaptation)   # compile outside the timing
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            run(scn, model, lib=lib)
            walls.append(time.perf_counter() - t0)
        steps = int(round(scn.doc.duration * scn.doc.rates.controller_hz))
        wall = min(walls)
        out.append({"scenario": scn.name, "file": str(Path(path).relative_to(ROOT)), "law": scn.law,
                    "adaptation": scn.adaptation, "simulated_s": scn.doc.duration,
                    "controller_hz": scn.doc.rates.controller_hz, "plant_substeps": scn.doc.rates.plant_substeps,
                    "wall_s": wall, "wall_s_median": statistics.median(walls), "wall_s_runs": walls,
                    "sim_s_per_wall_s": scn.doc.duration / wall,
                    "sim_s_per_wall_s_median": scn.doc.duration / statistics.median(walls),
                    "wall_us_per_controller_sample": wall / steps * 1e6})
        log(f"  closed loop {scn.name}: {scn.doc.duration / wall:.2f} simulated s per wall s")
    return out


# ----------------------------------------------------------------------------- report


def fmt_ns(v) -> str:
    if v is None:
        return "n/a"
    return f"{v:,.0f}" if v >= 100 else f"{v:.1f}"


def fmt_x(v) -> str:
    return "n/a" if v is None else (f"{v:,.0f}x" if v >= 100 else f"{v:.1f}x")


def table(records, loops) -> str:
    head = ("robot", "law / adaptation", "n", "m", "C ns", "ctypes ns", "numpy ns", "Python ns",
            "numpy/C", "Python/C", "max diff")
    rows = []
    for r in records:
        v = r["verification"]
        worst = max(x for k, x in v.items() if k in ("ctypes", "python", "numpy"))
        rows.append((r["robot"], f"{r['law']} / {r['adaptation']}", str(r["n"]), str(r["m"]),
                     fmt_ns(r["c"]["ns"]), fmt_ns(r["ctypes"] and r["ctypes"]["ns"]),
                     fmt_ns(r["numpy"] and r["numpy"]["ns"]), fmt_ns(r["python"] and r["python"]["ns"]),
                     fmt_x(r["ratios"]["numpy_over_c"]), fmt_x(r["ratios"]["python_over_c"]),
                     "FAIL" if not worst <= TOL else f"{worst:.0e}"))
    w = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(head)]
    right = {2, 3, 4, 5, 6, 7, 8, 9, 10}

    def line(cells):
        return "  ".join(c.rjust(w[i]) if i in right else c.ljust(w[i]) for i, c in enumerate(cells)).rstrip()
    out = [line(head), line(["-" * x for x in w])]
    prev = None
    for row in rows:
        if prev is not None and row[0] != prev:
            out.append("")
        out.append(line(row))
        prev = row[0]
    if loops:
        out += ["", "closed loop (runtime.simulate.run, C controller + C plant driven from Python):"]
        lh = ("scenario", "law / adaptation", "simulated s", "wall s", "sim s / wall s", "wall us / sample")
        lrows = [(x["scenario"], f"{x['law']} / {x['adaptation']}", f"{x['simulated_s']:g}",
                  f"{x['wall_s']:.3f}", f"{x['sim_s_per_wall_s']:.2f}",
                  f"{x['wall_us_per_controller_sample']:.0f}") for x in loops]
        lw = [max(len(h), *(len(r[i]) for r in lrows)) for i, h in enumerate(lh)]
        fmt = lambda cells: "  ".join(c.rjust(lw[i]) if i >= 2 else c.ljust(lw[i])  # noqa: E731
                                      for i, c in enumerate(cells)).rstrip()
        out += [fmt(lh), fmt(["-" * x for x in lw])] + [fmt(r) for r in lrows]
    return "\n".join(out)


def json_safe(x):
    """Non-finite floats (a failed verification) become strings, so the file stays strict JSON."""
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x


def machine_info(cc: str) -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        cc_version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        cc_version = "?"
    return {"cpu": cpu, "cpus": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__, "sympy": sp.__version__,
            "casadi": ca.__version__, "cc": cc, "cc_version": cc_version, "cflags": CFLAGS}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="5 rounds of short measurements (about a minute on 2 cores) instead of 9 longer ones")
    ap.add_argument("--json", metavar="PATH", help="write every measurement to this JSON file")
    ap.add_argument("--robots", nargs="*", metavar="NAME", help="only these robots (file stems)")
    ap.add_argument("--laws", nargs="*", metavar="LAW/ADAPT",
                    help="only these controllers, e.g. slotine-li/gradient pd/none")
    ap.add_argument("--no-closed-loop", action="store_true", help="skip the closed-loop simulations")
    ap.add_argument("--seed", type=int, default=1, help="seed of the random inputs")
    ap.add_argument("--work-dir", metavar="DIR", help="build here (default: a temporary directory, removed)")
    args = ap.parse_args(argv)
    s = QUICK if args.quick else FULL
    log = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731

    robots = sorted((ROOT / "robots").glob("*.yaml"))
    if args.robots:
        robots = [r for r in robots if r.stem in args.robots]
    else:
        # the plain-numpy column expands the regressor's exact normal form, which is practical
        # up to four coordinates; the 6-7 DOF URDF arms are benchmarked by bench_pinocchio.py
        from roboadapt.symbolic.description import load as load_robot
        robots = [r for r in robots if load_robot(r).n <= 4]
    laws = list(BUNDLED_LAWS)
    if args.laws:
        want = {tuple(x.split("/", 1)) if "/" in x else (x, "none") for x in args.laws}
        laws = [la for la in laws if la in want]
    if not robots or not laws:
        print("error: nothing selected", file=sys.stderr)
        return 2

    work = Path(args.work_dir) if args.work_dir else Path(tempfile.mkdtemp(prefix="roboadapt-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    load_start = os.getloadavg()
    if load_start[0] > 0.5:
        log(f"note: load average {load_start[0]:.2f} at start; other processes share the CPUs")
    errors: list[str] = []
    try:
        log(f"building in {work} ({'quick' if args.quick else 'full'} settings)")
        builds = build_all(robots, laws, work, s, args.seed, log)
        rng = np.random.default_rng(args.seed + 1000)
        for b in builds:
            b.regs = NumpyRegressors(b.model)
            b.reg_check = b.regs.check(b.model, rng)
            if not b.reg_check <= TOL:
                errors.append(f"{b.name}: lambdified regressors disagree with CasADi ({b.reg_check:.3g})")
        log("  lambdified the numpy regressors")
        # one discarded measurement first, so that no record pays for first-call effects
        bench_controller(builds[0], *laws[0], s, [])
        records = []
        for b in builds:
            for law, ad in laws:
                records.append(bench_controller(b, law, ad, s, errors))
            log(f"  measured {b.name}")
        loops = [] if args.no_closed_loop else closed_loop(
            [ROOT / "robots/scenarios/fourbar_slotine_li.yaml", ROOT / "robots/scenarios/fourbar_pd.yaml"],
            s.loop_repeats, log)
    finally:
        if not args.work_dir:
            shutil.rmtree(work, ignore_errors=True)

    print(table(records, loops))
    print(f"\nns per controller step: the best of {s.rounds} interleaved rounds of each round's median "
          f"(C: per pass of {s.c_inputs} steps, timed in C; ctypes/numpy/Python: per chunk of {s.py_chunk} "
          f"steps, timed in Python); ratios are of these numbers, all from this run.  'max diff' is the "
          f"largest |x - x_C| / max(1, |x_C|) of tau and a_hat over {s.py_steps} consecutive samples, over "
          f"the ctypes, numpy and Python implementations, checked before timing (tolerance {TOL:g}).  "
          f"Closed loop: best of {s.loop_repeats} runs.")
    if errors:
        print("\nPROBLEMS:\n  " + "\n  ".join(errors))
    info = machine_info(compiler())
    info["loadavg_start"], info["loadavg_end"] = list(load_start), list(os.getloadavg())
    print(f"\n{info['cpu']} ({info['cpus']} cpus), {info['cc_version']}, CFLAGS {CFLAGS}; "
          f"python {info['python']}, numpy {info['numpy']}, casadi {info['casadi']}; "
          f"load average {load_start[0]:.2f} at start, {info['loadavg_end'][0]:.2f} at end; "
          f"{'quick' if args.quick else 'full'} run took {time.perf_counter() - t_start:.0f} s")
    if args.json:
        doc = {"settings": {"mode": "quick" if args.quick else "full", **s.__dict__, "dt": DT, "seed": args.seed,
                            "tolerance": TOL},
               "machine": info,
               "numpy_regressor_check": {b.name: b.reg_check for b in builds},
               "controllers": records, "closed_loop": loops, "problems": errors,
               "elapsed_s": time.perf_counter() - t_start}
        Path(args.json).write_text(json.dumps(json_safe(doc), indent=2, allow_nan=False) + "\n")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
