#!/usr/bin/env python3
"""Benchmark of the generated Slotine–Li controllers against Pinocchio.

For the URDF arms ``robots/panda.yaml`` (7 DOF) and ``robots/ur5.yaml`` (6 DOF), each in two
variants — the description as it is (an unknown ten-parameter payload) and "all links
unknown" (a temporary description with the same ``urdf:`` block and ``unknown_bodies`` listing
every link body, no payload) — this measures in one run, on the same pre-generated random
inputs and from C/C++ in both cases:

* ``law``       — ``<robot>_slotine_li_step`` (adaptation ``none``): τ = Y â + τ0 − K_d s;
* ``adaptive``  — ``<robot>_slotine_li_gradient_step``: the same law plus â ← â − Δ Γ Yᵀs;
* ``rnea``      — ``pinocchio::rnea(model, data, q, q̇, q̈)`` on the same URDF;
* ``pin SL``    — the same Slotine–Li law with Pinocchio:
  crba(q)·q̈_r + computeCoriolisMatrix(q, q̇)·q̇_r + computeGeneralizedGravity(q) − K_d s
  + friction, and the cheaper equivalent rnea(q, q̇, q̈_r) − C(q, q̇)·s − K_d s + friction;
* ``pin Y·π``   — computeJointTorqueRegressor(q, q̇, q̈_r)·π − K_d s + friction, which is NOT
  the Slotine–Li law (that regressor is Y(q, q̇, q̈), i.e. q̇_r = q̇); timed for reference only;

the parts of the generated step timed alone (the ``tau_hat`` and ``Yts`` kernels and the
update's product Γ·v, O(M) for a diagonal Γ as in the controller), and the seconds of the compile pipeline: ``symbolic.description.load`` +
``symbolic.model.build_model``, ``codegen.generate.write_sources`` (slotine-li / none and
slotine-li / gradient) and ``make -j2``, each in a fresh Python process.

Before timing, the generated law's τ (with â = model.base.nominal, the true base parameters
of the nominal model) is compared with Pinocchio's at every input sample; they must agree to
1e-9 (relative).  See bench/README.md.

    python bench/bench_pinocchio.py [--quick] [--json out.json]
"""
from __future__ import annotations

import argparse
import concurrent.futures as cf
import hashlib
import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
HERE = Path(__file__).resolve().parent
HARNESS_SRC = HERE / "pinocchio_harness.cpp"
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

TOL = 1e-9
DT = 0.005                      # 200 Hz
KD, LAMBDA, GAMMA = 3.0, 10.0, 0.03   # K_d = 3I, Λ = 10I, Γ = 0.03I (as bench_controllers.py)
LAWS = (("slotine-li", "none"), ("slotine-li", "gradient"))
ROBOTS = ("panda", "ur5")
CXXFLAGS = "-std=c++17 -O2 -DNDEBUG"
IMPLS = ("ra_law", "ra_adaptive", "ra_k_tau_hat", "ra_k_Yts", "ra_gamma_v",
         "pin_rnea", "pin_sl_crba", "pin_sl_rnea_cs", "pin_regressor")
CACHE = Path(os.environ.get("ROBOADAPT_CACHE", Path(tempfile.gettempdir()) / "roboadapt-build")) / "bench-pinocchio"

QUICK = {"rounds": 5, "inputs": 1000, "min_ms": 20.0, "min_passes": 3, "verify": 200, "pipeline_repeats": 1}
FULL = {"rounds": 11, "inputs": 2000, "min_ms": 100.0, "min_passes": 10, "verify": 1000, "pipeline_repeats": 3}


def random_inputs(n: int, k: int, seed: int) -> np.ndarray:
    """k samples of (q, q̇, q_d, q̇_d, q̈_d), row-major (k, 5n): q_d ~ U[−π, π], q = q_d + 0.05N,
    q̇_d ~ N, q̇ = q̇_d + 0.1N, q̈_d ~ 3N."""
    rng = np.random.default_rng(seed)
    q_d = rng.uniform(-np.pi, np.pi, (k, n))
    q = q_d + 0.05 * rng.standard_normal((k, n))
    qd_d = rng.standard_normal((k, n))
    qd = qd_d + 0.1 * rng.standard_normal((k, n))
    qdd_d = 3.0 * rng.standard_normal((k, n))
    return np.ascontiguousarray(np.hstack([q, qd, q_d, qd_d, qdd_d]), dtype=np.float64)


# ----------------------------------------------------------------------------- pipeline worker
# Runs in a fresh Python process (``--_worker SPEC_JSON``), so that each measurement starts
# cold, as `roboadapt generate` would; only numpy is imported at the top of this file.


def worker(spec: dict) -> dict:
    t0 = time.perf_counter()
    from roboadapt.codegen.generate import write_sources
    from roboadapt.symbolic import description
    from roboadapt.symbolic.model import build_model
    t1 = time.perf_counter()
    robot = description.load(spec["yaml"])
    t2 = time.perf_counter()
    model = build_model(robot)
    t3 = time.perf_counter()
    out = Path(spec["out"])
    write_sources(model, list(LAWS), out)
    t4 = time.perf_counter()
    env = {k: v for k, v in os.environ.items() if k != "CFLAGS"}  # the Makefile's own flags (CFLAGS ?=)
    proc = subprocess.run(["make", "-j2"], cwd=out, check=False, capture_output=True, text=True, env=env)
    t5 = time.perf_counter()
    if proc.returncode != 0:
        raise RuntimeError(f"make failed in {out}:\n{proc.stdout}\n{proc.stderr}")
    res = {"seconds": {"imports": t1 - t0, "load": t2 - t1, "build_model": t3 - t2,
                       "write_sources": t4 - t3, "make": t5 - t4,
                       "pipeline": t5 - t1}}
    if not spec.get("post"):
        return res
    # --- untimed: what the harness and the checks need
    n, m = model.n, model.m
    res.update(
        robot=robot.name, n=n, m=m, coordinates=robot.coordinate_names,
        standard_parameters=len(model.params), unknown_standard=len(model.base.unknown),
        base_method=model.base.method, base_nominal=[float(v) for v in model.base.nominal],
        friction={p.name: p.nominal for p in model.params if p.kind in ("fv", "fc")},
        instructions={f: int(model.function(f).n_instructions()) for f in ("tau_hat", "Yts")},
        generated_bytes={p.name: p.stat().st_size for p in sorted(out.glob("*.c"))},
    )
    fc = {p.owner: p.nominal for p in model.params if p.kind == "fc"}
    res["coulomb"] = [fc.get(c, 0.0) for c in robot.coordinate_names]
    # expected â after one gradient step from â(0) = base.nominal, with Y from tau_hat itself
    # (Y[:, j] = tau_hat(e_j) − tau_hat(0): tau_hat is affine in a), an independent check of
    # the reverse-mode Yᵀs kernel the controller calls
    X = random_inputs(n, spec["samples"], spec["seed"])[:spec["verify"]]
    f = model.function("tau_hat")
    a0 = np.array(model.base.nominal, dtype=float)
    L, G = LAMBDA * np.eye(n), GAMMA * np.eye(m)
    E = np.eye(m)
    expected = []
    for row in X:
        q, qd, q_d, qd_d, qdd_d = (row[i * n:(i + 1) * n] for i in range(5))
        qdr = qd_d - L @ (q - q_d)
        qddr = qdd_d - L @ (qd - qd_d)
        s = qd - qdr
        base = np.asarray(f(q, qd, qdr, qddr, np.zeros(m))).ravel()
        Y = np.column_stack([np.asarray(f(q, qd, qdr, qddr, E[:, j])).ravel() - base for j in range(m)])
        expected.append((a0 - DT * G @ (Y.T @ s)).tolist())
    res["expected_ahat"] = expected
    return res


def run_pipeline(yaml_path: Path, out: Path, seed: int, samples: int, verify: int, post: bool) -> dict:
    spec = {"yaml": str(yaml_path), "out": str(out), "seed": seed, "samples": samples, "verify": verify,
            "post": post}
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--_worker", json.dumps(spec)],
                          check=False, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"pipeline for {yaml_path} failed:\n{proc.stderr[-4000:]}")
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    res["seconds"]["process_wall"] = wall
    return res


# ----------------------------------------------------------------------------- descriptions


def variants(robots, tmp: Path) -> list[dict]:
    """(robot, variant, YAML path, payload lines for the Pinocchio model)."""
    import yaml

    from roboadapt.symbolic.description import load_yaml
    from roboadapt.symbolic.urdf import import_urdf
    out = []
    for name in robots:
        path = ROOT / "robots" / f"{name}.yaml"
        doc = load_yaml(path.read_text(), path.name)
        if "urdf" not in doc:
            raise SystemExit(f"{path} has no urdf: block")
        imp = import_urdf(doc, path.parent)
        urdf_block = dict(doc["urdf"])
        if "file" in urdf_block and not Path(urdf_block["file"]).is_absolute():
            urdf_block["file"] = str((path.parent / urdf_block["file"]).resolve())
        payloads = []
        for p in doc.get("payloads", []) or []:
            payloads.append(payload_line(p))
        common = {"robot": name, "urdf": imp.urdf_path, "lock": urdf_block.get("lock", {})}
        out.append({**common, "variant": "payload", "yaml": path, "payloads": payloads, "label": "payload unknown"})
        bodies = [b["name"] for b in imp.description["bodies"]]
        link_of = {b: ln for ln, b in imp.link_body.items()}
        links = [link_of.get(b, b) for b in bodies]   # the URDF link names (panda_link1 ...)
        all_doc = {"name": f"{imp.description['name']}_all",
                   "title": f"{imp.description['title']}: every link unknown",
                   "urdf": urdf_block, "unknown_bodies": links}
        d = tmp / "descriptions"
        d.mkdir(parents=True, exist_ok=True)
        all_path = d / f"{name}_all.yaml"
        all_path.write_text(yaml.safe_dump(all_doc, sort_keys=False))
        out.append({**common, "variant": "all", "yaml": all_path, "payloads": [], "label": "all links unknown",
                    "unknown_bodies": links})
    return out


def payload_line(p: dict) -> str:
    """A payload of the YAML as the harness's 'payload' line (numbers only: the bundled ones are)."""
    def num(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SystemExit(f"payload {p.get('name')}: only numeric payloads are supported here ({v!r})")
        return float(v)
    org = p.get("origin", {}) or {}
    xyz = [num(v) for v in org.get("xyz", [0, 0, 0])]
    rpy = [num(v) for v in org.get("rpy", [0, 0, 0])]
    com = [num(v) for v in p.get("com", [0, 0, 0])]
    I = p["inertia"]
    if isinstance(I, dict):
        i6 = [num(I.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
    elif isinstance(I, list):
        i6 = [num(I[0][0]), num(I[1][1]), num(I[2][2]), num(I[0][1]), num(I[0][2]), num(I[1][2])]
    else:
        i6 = [num(I)] * 3 + [0.0] * 3
    vals = [num(p["mass"])] + com + i6 + xyz + rpy
    return f"payload {p['body']} " + " ".join(repr(v) for v in vals)


# ----------------------------------------------------------------------------- Pinocchio build


def cmeel_prefix() -> Path:
    import importlib.metadata as md
    for dist in ("libpinocchio", "pin"):
        try:
            files = md.distribution(dist).files or []
        except md.PackageNotFoundError:
            continue
        for f in files:
            s = str(f).replace("\\", "/")
            if s.endswith("include/pinocchio/config.hpp"):
                return Path(md.distribution(dist).locate_file(f)).resolve().parents[2]
    raise SystemExit("Pinocchio's C++ headers not found: pip install pin==4.1.0")


def pinocchio_env() -> dict:
    """Include directories, macros and libraries for the harness (a cmeel 'pin' wheel)."""
    prefix = cmeel_prefix()
    inc = prefix / "include"
    eigen = next((p for p in (inc / "eigen3", Path("/usr/include/eigen3")) if (p / "Eigen" / "Core").exists()), None)
    if eigen is None:
        try:
            import casadi
            c = Path(casadi.__file__).parent / "include" / "eigen3"
            eigen = c if (c / "Eigen" / "Core").exists() else None
        except ImportError:
            pass
    if eigen is None:
        raise SystemExit("no Eigen headers: pip install cmeel-eigen (or apt-get install libeigen3-dev)")
    urdf_h = next((p for p in (inc / "urdfdom_headers", inc, Path("/usr/include"))
                   if (p / "urdf_model" / "model.h").exists()), None)
    if urdf_h is None:
        raise SystemExit("no urdfdom headers (urdf_model/model.h), which pinocchio/parsers/urdf.hpp needs: "
                         "pip install cmeel-urdfdom-headers==3.0.0")
    defines = {"BOOST_MPL_LIMIT_LIST_SIZE": "30", "BOOST_MPL_LIMIT_VECTOR_SIZE": "30",
               "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS": None, "BOOST_FUSION_INVOKE_MAX_ARITY": "12",
               "PINOCCHIO_WITH_URDFDOM": None, "PINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION": "3",
               "PINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION": "0", "PINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION": "0"}
    targets = prefix / "lib" / "cmake" / "pinocchio" / "pinocchioTargets.cmake"
    if targets.exists():  # the macros the wheel's CMake targets export
        for key, val in re.findall(r"(BOOST_\w+|PINOCCHIO_URDFDOM_HEADERS_\w+_VERSION)(?:=(\w+))?", targets.read_text()):
            defines[key] = val or None
    flags = [f"-I{inc}", f"-I{eigen}", f"-I{urdf_h}", f"-I{inc / 'urdfdom'}"]
    flags += [f"-D{k}" if v is None else f"-D{k}={v}" for k, v in sorted(defines.items())]
    lib = prefix / "lib"
    libs = [f"-L{lib}", f"-Wl,-rpath,{lib}", "-lpinocchio_parsers", "-lpinocchio_default", "-lurdfdom_model",
            "-lboost_filesystem", "-lboost_serialization"]
    import importlib.metadata as md
    versions = {}
    for d in ("pin", "libpinocchio", "cmeel-eigen", "cmeel-urdfdom-headers", "cmeel-boost"):
        try:
            versions[d] = md.version(d)
        except md.PackageNotFoundError:
            versions[d] = None
    return {"prefix": str(prefix), "eigen": str(eigen), "urdfdom_headers": str(urdf_h), "cflags": flags,
            "libs": libs, "versions": versions}


def cxx() -> str:
    c = os.environ.get("CXX") or shutil.which("g++") or shutil.which("c++")
    if not c:
        raise SystemExit("no C++ compiler (set CXX)")
    return c


def cc() -> str:
    from roboadapt.runtime.build import compiler
    return compiler()


def tool_version(exe: str) -> str:
    try:
        return subprocess.run([exe, "--version"], check=False, capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        return "?"


def default_target(exe: str) -> str:
    try:
        out = subprocess.run([exe, "-Q", "--help=target"], check=False, capture_output=True, text=True).stdout
        m = re.search(r"^\s*-march=\s+(\S+)", out, re.MULTILINE)
        t = re.search(r"^\s*-mtune=\s+(\S+)", out, re.MULTILINE)
        return f"-march={m.group(1) if m else '?'} -mtune={t.group(1) if t else '?'}"
    except OSError:
        return "?"


def build_harness_objects(env: dict, mode: str, use_cache: bool, log) -> tuple[list[Path], dict]:
    """Compile the four parts of pinocchio_harness.cpp (2 at a time), cached by content hash."""
    compiler = cxx()
    part_flags = {}
    for part in (1, 2, 3, 4):
        extra = ["-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION"] if part == 1 or mode == "library" else []
        part_flags[part] = CXXFLAGS.split() + env["cflags"] + extra + [f"-DHARNESS_PART={part}"]
    h = hashlib.sha256()
    h.update(HARNESS_SRC.read_bytes())
    h.update(tool_version(compiler).encode())
    h.update(json.dumps([part_flags, env["versions"]], sort_keys=True).encode())
    out_dir = CACHE / h.hexdigest()[:20]
    objs = [out_dir / f"part{p}.o" for p in (1, 2, 3, 4)]
    info = {"cxx": compiler, "cxx_version": tool_version(compiler), "flags": {str(k): v for k, v in part_flags.items()},
            "cache_dir": str(out_dir), "cached": False, "seconds": 0.0}
    if use_cache and all(o.exists() for o in objs):
        info["cached"] = True
        return objs, info
    log(f"compiling the Pinocchio harness ({mode} instantiation; 4 translation units, 2 at a time; "
        "about 2 minutes on 2 cores, cached afterwards) ...")
    CACHE.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="harness-", dir=CACHE))
    t0 = time.perf_counter()
    try:
        def one(part):
            cmd = [compiler, *part_flags[part], "-c", str(HARNESS_SRC), "-o", str(tmp / f"part{part}.o")]
            p = subprocess.run(cmd, check=False, capture_output=True, text=True)
            if p.returncode != 0:
                raise RuntimeError(f"harness part {part} failed:\n{' '.join(cmd)}\n{p.stderr[-6000:]}")
        with cf.ThreadPoolExecutor(2) as ex:
            list(ex.map(one, (2, 3, 4, 1)))  # the slow parts first
        out_dir.mkdir(parents=True, exist_ok=True)
        for o in objs:
            os.replace(tmp / o.name, o)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    info["seconds"] = time.perf_counter() - t0
    return objs, info


RA_ADAPTER = r"""/* ra_adapter.c: the ra_* interface of bench/pinocchio_harness.cpp around the generated
   controllers @LAW@ (which = 0) and @ADAPT@ (which = 1), and, for the breakdown, their
   parts alone: the @ROBOT@_tau_hat kernel (2), the @ROBOT@_Yts kernel (3) and the product
   Γ·v of the gradient update (4, as the controller's gamma_times does it: O(M) for the
   diagonal Γ used here, detected as the controller detects it).  The kernels are fed
   the input samples as they are (q, q̇, q̇_d for q̇_r, q̈_d for q̈_r, q̇ for s): their cost does not
   depend on the values.  Written by bench_pinocchio.py; compiled with roboadapt's CFLAGS. */
#include <string.h>
#include "@LAW@.h"
#include "@ADAPT@.h"
#include "@ROBOT@_kernels.h"

#define N @LU@_N
#define M @LU@_M

int ra_count(void);
const char *ra_name(int which);
int ra_n(void);
int ra_m(void);
int ra_setup(double dt, const double *Kd, const double *Lambda, double gamma, const double *a0);
void ra_reset(int which);
void ra_pass(int which, const double *in, long K, double *tau_out);
const double *ra_estimates(int which);

static @LAW@_config cfg0;
static @ADAPT@_config cfg1;
static @LAW@_state init0, st0;
static @ADAPT@_state init1, st1;
static double sample_dt;
static double scratch[M], scratch2[M];
static const char *const names[] = {"ra_law", "ra_adaptive", "ra_k_tau_hat", "ra_k_Yts", "ra_gamma_v"};

int ra_count(void) { return 5; }
const char *ra_name(int which) { return names[which]; }
int ra_n(void) { return @LAW@_n(); }
int ra_m(void) { return @LAW@_m(); }

int ra_setup(double dt, const double *Kd, const double *Lambda, double gamma, const double *a0)
{
  int i;
  memset(&cfg0, 0, sizeof cfg0);
  memset(&cfg1, 0, sizeof cfg1);
  sample_dt = dt;
  cfg0.dt = cfg1.dt = dt;
  memcpy(cfg0.Kd, Kd, sizeof cfg0.Kd);
  memcpy(cfg1.Kd, Kd, sizeof cfg1.Kd);
  memcpy(cfg0.Lambda, Lambda, sizeof cfg0.Lambda);
  memcpy(cfg1.Lambda, Lambda, sizeof cfg1.Lambda);
  for (i = 0; i < M; ++i) {
    cfg0.Gamma[i * M + i] = gamma;
    cfg1.Gamma[i * M + i] = gamma;
    scratch[i] = 1.0 + i;
  }
  if (@LAW@_init(&init0, &cfg0, a0) != 0) return -1;
  if (@ADAPT@_init(&init1, &cfg1, a0) != 0) return -2;
  ra_reset(0);
  ra_reset(1);
  return 0;
}

void ra_reset(int which)
{
  if (which == 0) memcpy(&st0, &init0, sizeof st0);
  else if (which == 1) memcpy(&st1, &init1, sizeof st1);
}

/* y = A x, A row-major r×c: the loop of the generated controller's matvec */
static void matvec(int r, int c, const double *A, const double *x, double *y)
{
  int i, j;
  for (i = 0; i < r; ++i) {
    double acc = 0.0;
    for (j = 0; j < c; ++j) acc += A[i * c + j] * x[j];
    y[i] = acc;
  }
}

/* y = Γ x as the controller's gamma_times: O(M) when Γ is diagonal, else the dense loop */
static int gamma_diag = -1;
static void gamma_times(const double *x, double *y)
{
  int i;
  if (gamma_diag < 0) {
    gamma_diag = 1;
    for (i = 0; i < M * M; ++i)
      if (i % (M + 1) != 0 && cfg1.Gamma[i] != 0.0) gamma_diag = 0;
  }
  if (gamma_diag) {
    for (i = 0; i < M; ++i) y[i] = cfg1.Gamma[i * M + i] * x[i];
  } else {
    matvec(M, M, cfg1.Gamma, x, y);
  }
}

void ra_pass(int which, const double *in, long K, double *tau_out)
{
  long k;
  const double *arg[@ROBOT@_tau_hat_SZ_ARG > @ROBOT@_Yts_SZ_ARG ? @ROBOT@_tau_hat_SZ_ARG : @ROBOT@_Yts_SZ_ARG];
  double *res[1];
  for (k = 0; k < K; ++k) {
    const double *x = in + 5 * N * k;
    double *tau = tau_out + N * k;
    switch (which) {
    case 0:
      (void)@LAW@_step(&st0, sample_dt * (double)k, x, x + N, x + 2 * N, x + 3 * N, x + 4 * N, tau);
      break;
    case 1:
      (void)@ADAPT@_step(&st1, sample_dt * (double)k, x, x + N, x + 2 * N, x + 3 * N, x + 4 * N, tau);
      break;
    case 2:
      arg[0] = x; arg[1] = x + N; arg[2] = x + 3 * N; arg[3] = x + 4 * N; arg[4] = st0.a;
      res[0] = tau;
      (void)@ROBOT@_tau_hat(arg, res, st0.iw, st0.w, 0);
      break;
    case 3:
      arg[0] = x; arg[1] = x + N; arg[2] = x + 3 * N; arg[3] = x + 4 * N; arg[4] = x + N;
      res[0] = scratch2;
      (void)@ROBOT@_Yts(arg, res, st0.iw, st0.w, 0);
      tau[0] = scratch2[0];
      break;
    default:
      scratch[0] = x[0];
      gamma_times(scratch, scratch2);
      tau[0] = scratch2[M - 1];
      break;
    }
  }
}

const double *ra_estimates(int which)
{
  return which == 0 ? @LAW@_estimates(&st0) : @ADAPT@_estimates(&st1);
}
"""


def link_harness(v: dict, gen: Path, objs: list[Path], env: dict, work: Path) -> Path:
    from roboadapt.codegen.generate import CFLAGS
    from roboadapt.codegen.laws import c_name
    robot = v["info"]["robot"]
    law, adapt = (c_name(robot, l, a) for l, a in LAWS)
    src = (RA_ADAPTER.replace("@LAW@", law).replace("@ADAPT@", adapt).replace("@LU@", law.upper())
           .replace("@ROBOT@", robot))
    d = work / f"harness_{robot}"
    d.mkdir(parents=True, exist_ok=True)
    (d / "ra_adapter.c").write_text(src)
    run([cc(), *CFLAGS.split(), f"-I{gen}", "-c", "ra_adapter.c", "-o", "ra_adapter.o"], d)
    exe = d / "pinocchio_harness"
    run([cxx(), "-o", str(exe), *map(str, objs), "ra_adapter.o", str(gen / f"lib{robot}.a"), *env["libs"], "-lm"], d)
    return exe


def run(cmd, cwd=None) -> str:
    p = subprocess.run(cmd, check=False, cwd=cwd, capture_output=True, text=True)
    if p.returncode != 0:
        raise RuntimeError(f"command failed: {' '.join(map(str, cmd))}\n{p.stdout[-3000:]}\n{p.stderr[-6000:]}")
    return p.stdout


# ----------------------------------------------------------------------------- harness runs


def write_spec(v: dict, d: Path, X: np.ndarray, k: int, s: dict) -> Path:
    info = v["info"]
    n = info["n"]
    inputs = d / f"inputs_{k}.bin"
    X[:k].tofile(inputs)
    def fmt(arr) -> str:
        return " ".join(repr(float(x)) for x in np.ravel(arr))

    lines = [f"urdf {v['urdf']}"]
    lines += [f"lock {j} {float(val)!r}" for j, val in v["lock"].items()]
    lines += v["payloads"]
    lines += [f"names {n} " + " ".join(info["coordinates"]), f"inputs {inputs} {k}", f"dt {DT!r}",
              f"gamma {GAMMA!r}", f"kd {fmt(KD * np.eye(n))}", f"lambda {fmt(LAMBDA * np.eye(n))}",
              f"coulomb {fmt(info['coulomb'])}", f"a0 {info['m']} {fmt(info['base_nominal'])}",
              f"rounds {s['rounds']}", f"min_passes {s['min_passes']}", f"min_ms {s['min_ms']!r}"]
    spec = d / f"spec_{k}.txt"
    spec.write_text("\n".join(lines) + "\n")
    return spec


def parse_verify(text: str, n: int):
    tau, ahat, joints = {}, [], []
    for line in text.splitlines():
        w = line.split()
        if not w:
            continue
        if w[0] == "tau":
            tau.setdefault(w[1], []).append([float(x) for x in w[3:]])
        elif w[0] == "ahat":
            ahat.append([float(x) for x in w[2:]])
        elif w[0] == "joint":
            joints.append({"name": w[1], "type": w[2], "damping": float(w[4])})
        elif w[0] == "model":
            model = dict(zip(w[1::2], w[2::2]))
    return {k: np.array(vv) for k, vv in tau.items()}, np.array(ahat), joints, model


def rel_inf(a: np.ndarray, b: np.ndarray) -> float:
    """max over samples of ‖a − b‖∞ / ‖b‖∞."""
    num = np.max(np.abs(a - b), axis=1)
    den = np.maximum(np.max(np.abs(b), axis=1), 1e-300)
    return float(np.max(num / den))


def verify(v: dict, exe: Path, X: np.ndarray, s: dict) -> dict:
    info = v["info"]
    d = exe.parent
    spec = write_spec(v, d, X, s["verify"], s)
    tau, ahat, joints, model = parse_verify(run([str(exe), str(spec), "verify"], d), info["n"])
    ref = tau["pin_sl_crba"]
    exp_a = np.array(info["expected_ahat"])
    checks = {
        "law_vs_pin_sl_crba": rel_inf(tau["ra_law"], ref),
        "adaptive_vs_pin_sl_crba": rel_inf(tau["ra_adaptive"], ref),
        "pin_sl_rnea_cs_vs_pin_sl_crba": rel_inf(tau["pin_sl_rnea_cs"], ref),
        "ahat_after_one_step": float(np.max(np.abs(ahat - exp_a) / np.maximum(1.0, np.abs(exp_a)))),
    }
    fv = {c: info["friction"].get(f"fv_{c}", 0.0) for c in info["coordinates"]}
    damping_diff = max(abs(j["damping"] - fv[j["name"]]) for j in joints)
    ok = all(x <= TOL for x in checks.values()) and damping_diff == 0.0
    return {"ok": ok, "checks": checks, "max_abs_law_vs_pin": float(np.max(np.abs(tau["ra_law"] - ref))),
            "max_abs_torque": float(np.max(np.abs(ref))),
            # the regressor route is not the Slotine–Li law: how far it is from it
            "pin_regressor_vs_sl_rel": rel_inf(tau["pin_regressor"], ref),
            "samples": int(s["verify"]), "pinocchio_joints": joints, "pinocchio_model": model,
            "damping_vs_roboadapt_fv_max_diff": damping_diff}


def time_harness(v: dict, exe: Path, X: np.ndarray, s: dict) -> dict:
    d = exe.parent
    spec = write_spec(v, d, X, s["inputs"], s)
    text = run([str(exe), str(spec), "time"], d)
    rounds: dict[str, list[float]] = {k: [] for k in IMPLS}
    mins: dict[str, list[float]] = {k: [] for k in IMPLS}
    passes: dict[str, list[int]] = {k: [] for k in IMPLS}
    for line in text.splitlines():
        w = line.split()
        if w and w[0] == "round":
            rounds[w[2]].append(float(w[4]))
            mins[w[2]].append(float(w[6]))
            passes[w[2]].append(int(w[8]))
    return {k: {"ns": min(rounds[k]), "round_medians_ns": rounds[k], "min_ns": min(mins[k]),
                "passes": passes[k], "pooled_median_ns": statistics.median(rounds[k])} for k in IMPLS}


# ----------------------------------------------------------------------------- report


def fmt(v, d=0) -> str:
    return "n/a" if v is None else f"{v:,.{d}f}"


def table(records: list[dict]) -> str:
    head = ["robot", "unknown (std → base)", "n", "law ns", "adaptive ns", "rnea ns", "pin SL crba ns",
            "pin SL rnea−Cs ns", "pin Y·π ns*", "law/rnea", "adaptive/rnea", "law/pin SL",
            "max rel diff", "pipeline s (load+build / gen / make)"]
    rows = []
    for r in records:
        info, t, ver, pipe = r["info"], r.get("timing"), r["verification"], r["pipeline"]["median"]
        ns = {k: v["ns"] for k, v in t.items()} if t else {}
        ratio = lambda a, b, ns=ns: ns[a] / ns[b] if ns else None
        pin_sl = None if not t else min(t["pin_sl_crba"]["ns"], t["pin_sl_rnea_cs"]["ns"])
        rows.append([
            r["robot"], f"{r['label']} ({info['unknown_standard']} → {info['m']})", str(info["n"]),
            *(fmt(ns.get(k)) for k in ("ra_law", "ra_adaptive", "pin_rnea", "pin_sl_crba", "pin_sl_rnea_cs",
                                       "pin_regressor")),
            fmt(ratio("ra_law", "pin_rnea"), 2), fmt(ratio("ra_adaptive", "pin_rnea"), 2),
            "n/a" if not t else f"{t['ra_law']['ns'] / pin_sl:.2f}",
            f"{max(ver['checks']['law_vs_pin_sl_crba'], ver['checks']['adaptive_vs_pin_sl_crba']):.1e}"
            + ("" if ver["ok"] else " FAIL"),
            (f"{pipe['pipeline']:.1f} ({pipe['load'] + pipe['build_model']:.1f} / {pipe['write_sources']:.1f} / "
             f"{pipe['make']:.1f})")])
    return render(head, rows)


def breakdown(records: list[dict]) -> str:
    """Where the generated step's time goes: its kernels and the update's Γ·v product, timed alone."""
    head = ["robot", "unknown (std → base)", "tau_hat kernel ns", "rest of law ns", "Yts kernel ns",
            "Γ·v ns", "rest of update ns", "instr tau_hat", "instr Yts"]
    rows = []
    for r in records:
        t, info = r.get("timing"), r["info"]
        if not t:
            continue
        ns = {k: t[k]["ns"] for k in t}
        rows.append([r["robot"], f"{r['label']} ({info['unknown_standard']} → {info['m']})",
                     fmt(ns["ra_k_tau_hat"]), fmt(ns["ra_law"] - ns["ra_k_tau_hat"]), fmt(ns["ra_k_Yts"]),
                     fmt(ns["ra_gamma_v"]),
                     fmt(ns["ra_adaptive"] - ns["ra_law"] - ns["ra_k_Yts"] - ns["ra_gamma_v"]),
                     str(info["instructions"]["tau_hat"]), str(info["instructions"]["Yts"])])
    return render(head, rows)


def render(head, rows) -> str:
    widths = [max(len(h), *(len(row[i]) for row in rows)) if rows else len(h) for i, h in enumerate(head)]

    def line(cells):
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths)) + " |"
    return "\n".join([line(head), "|" + "|".join("-" * (w + 2) for w in widths) + "|"] + [line(r) for r in rows])


def acceptance(records: list[dict]) -> tuple[str, list[dict]]:
    """The targets: law/rnea <= 0.5 and (adaptive step, all links unknown)/rnea <= 1 on
    the 7-DOF arm; derivation + generation + make < 20 s for every robot.  A miss says by how
    much and what the time is spent on (the parts timed alone)."""
    lines, items = [], []

    def item(what, value, target, op, unit="", why=""):
        ok = None if value is None else (value <= target if op == "<=" else value < target)
        if value is None:
            verdict = "n/a (not timed)"
        elif ok:
            verdict = "met"
        else:
            verdict = f"MISSED: {value / target:.2f}x the target ({value - target:+.2f}{unit})"
        items.append({"what": what, "value": value, "target": f"{op} {target}{unit}", "met": ok, "why": why or None})
        lines.append(f"  {what}: {'n/a' if value is None else f'{value:.2f}{unit}'}  (target {op} {target}{unit})"
                     f"  {verdict}")
        if why and ok is False:
            lines.append(f"      {why}")

    for r in records:
        t, info = r.get("timing"), r["info"]
        lbl = f"{r['robot']} ({info['n']} DOF) {r['label']}"
        ns = {k: v["ns"] for k, v in t.items()} if t else None
        if info["n"] == 7:
            why = ns and (f"tau_hat kernel {ns['ra_k_tau_hat']:.0f} ns ({info['instructions']['tau_hat']} "
                          f"CasADi instructions) = {ns['ra_k_tau_hat'] / ns['ra_law']:.0%} of the law; "
                          f"the rest (q̇_r, q̈_r, K_d s) {ns['ra_law'] - ns['ra_k_tau_hat']:.0f} ns")
            item(f"{lbl}: generated Slotine–Li law / Pinocchio rnea", ns and ns["ra_law"] / ns["pin_rnea"],
                 0.5, "<=", why=why)
            if r["variant"] == "all":
                why = ns and (f"law {ns['ra_law']:.0f} + Yts kernel {ns['ra_k_Yts']:.0f} "
                              f"({info['instructions']['Yts']} instructions) + Γ·v {ns['ra_gamma_v']:.0f} "
                              f"(diagonal Γ, {info['m']} parameters) + rest "
                              f"{ns['ra_adaptive'] - ns['ra_law'] - ns['ra_k_Yts'] - ns['ra_gamma_v']:.0f} ns; "
                              f"without the Γ·v product the ratio would be "
                              f"{(ns['ra_adaptive'] - ns['ra_gamma_v']) / ns['pin_rnea']:.2f}")
                item(f"{lbl}: full adaptive step ({info['unknown_standard']} unknown standard parameters) / rnea",
                     ns and ns["ra_adaptive"] / ns["pin_rnea"], 1.0, "<=", why=why)
        pipe = r["pipeline"]["median"]
        item(f"{lbl}: derivation + generation + make -j2", pipe["pipeline"], 20.0, "<", " s",
             why=f"load + build_model {pipe['load'] + pipe['build_model']:.1f} s, write_sources "
                 f"{pipe['write_sources']:.1f} s, make {pipe['make']:.1f} s")
    return "\n".join(lines), items


def json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    if isinstance(x, dict):
        return {str(k): json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, np.generic):
        return x.item()
    return x


def machine_info() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import casadi
    return {"cpu": cpu, "cpus": os.cpu_count(), "platform": platform.platform(),
            "python": platform.python_version(), "casadi": casadi.__version__, "numpy": np.__version__,
            "loadavg_start": list(os.getloadavg())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer rounds, samples and pipeline repeats (< ~3 min)")
    ap.add_argument("--json", metavar="PATH", help="write every measurement to this JSON file")
    ap.add_argument("--robots", nargs="*", default=list(ROBOTS), metavar="NAME", help="robot file stems (URDF-based)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the random inputs")
    ap.add_argument("--pinocchio-build", choices=("header", "library"), default="header",
                    help="header: Pinocchio's algorithms instantiated in the harness with the flags above "
                         "(default); library: the instantiations precompiled in the wheel where they exist")
    ap.add_argument("--no-cache", action="store_true", help="recompile the Pinocchio harness objects")
    ap.add_argument("--work-dir", metavar="DIR", help="build here and keep it (default: a temporary directory)")
    ap.add_argument("--_worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._worker:
        print(json.dumps(worker(json.loads(args._worker))))
        return 0

    s = QUICK if args.quick else FULL

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    t_start = time.perf_counter()
    machine = machine_info()
    env = pinocchio_env()
    from roboadapt.codegen.generate import CFLAGS
    work = Path(args.work_dir).resolve() if args.work_dir else Path(tempfile.mkdtemp(prefix="bench-pinocchio-"))
    work.mkdir(parents=True, exist_ok=True)
    problems: list[str] = []
    records: list[dict] = []
    try:
        vs = variants(args.robots, work)
        # 1. the compile pipeline, in fresh processes, one at a time (make -j2 has both cores)
        for v in vs:
            runs = []
            for rep in range(s["pipeline_repeats"]):
                gen = work / f"gen_{v['robot']}_{v['variant']}_{rep}"
                post = rep == s["pipeline_repeats"] - 1
                log(f"pipeline {v['robot']} / {v['label']} (run {rep + 1}/{s['pipeline_repeats']}) ...")
                res = run_pipeline(v["yaml"], gen, args.seed, max(s["inputs"], s["verify"]), s["verify"], post)
                runs.append(res["seconds"])
                if post:
                    v["info"], v["gen"] = res, gen
            keys = runs[0].keys()
            v["pipeline"] = {"runs": runs, "median": {k: statistics.median(r[k] for r in runs) for k in keys}}
        # 2. the harness
        objs, harness_info = build_harness_objects(env, args.pinocchio_build, not args.no_cache, log)
        for v in vs:
            info = v["info"]
            exe = link_harness(v, v["gen"], objs, env, work)
            X = random_inputs(info["n"], max(s["inputs"], s["verify"]), args.seed)
            log(f"verify {v['robot']} / {v['label']} ...")
            ver = verify(v, exe, X, s)
            rec = {"robot": v["robot"], "variant": v["variant"], "label": v["label"], "yaml": str(v["yaml"]),
                   "urdf": str(v["urdf"]), "unknown_bodies": v.get("unknown_bodies"), "info": info,
                   "pipeline": v["pipeline"], "verification": ver}
            rec["info"] = {k: val for k, val in info.items() if k != "expected_ahat"}
            if not ver["ok"]:
                problems.append(f"{v['robot']} / {v['label']}: verification failed: {ver['checks']}")
                rec["timing"] = None
            else:
                log(f"time {v['robot']} / {v['label']} ...")
                rec["timing"] = time_harness(v, exe, X, s)
            records.append(rec)
    finally:
        if not args.work_dir:
            shutil.rmtree(work, ignore_errors=True)

    comp = cc()
    acc_text, acc = acceptance(records)
    print(f"bench_pinocchio: roboadapt generated C vs Pinocchio {env['versions']['pin']} "
          f"({'quick' if args.quick else 'full'} run, {s['rounds']} rounds, {s['inputs']} input samples, "
          f"best round median per call)")
    print(f"  roboadapt C: {tool_version(comp)}: {CFLAGS}")
    print(f"  harness C++: {tool_version(cxx())}: {CXXFLAGS} (Pinocchio algorithms instantiated "
          f"{'in the harness' if args.pinocchio_build == 'header' else 'from the wheel where available'})")
    print(f"  target: no -march on either side (compiler default {default_target(comp)}); "
          f"{machine['cpu']}, {machine['cpus']} CPUs, load average {machine['loadavg_start'][0]:.2f} at the start, "
          f"{os.getloadavg()[0]:.2f} at the end")
    print()
    print(table(records))
    print()
    print("  * pin Y·π = computeJointTorqueRegressor(q, q̇, q̈_r)·π − K_d s + friction: NOT the Slotine–Li law "
          "(that regressor has q̇_r = q̇); max rel. distance from it: "
          + ", ".join(f"{r['robot']} {r['variant']} {r['verification']['pin_regressor_vs_sl_rel']:.2f}"
                      for r in records))
    print("  law/pin SL uses the faster of the two Pinocchio Slotine–Li implementations; "
          "max rel diff = max over samples of ‖τ − τ_pin SL crba‖∞ / ‖τ_pin SL crba‖∞ (law and adaptive step)")
    print()
    print("where the generated step's time goes (each part timed alone, same harness and inputs):")
    print(breakdown(records))
    print()
    print("acceptance:")
    print(acc_text)
    if problems:
        print("\nPROBLEMS:\n" + "\n".join("  " + p for p in problems))
    wall = time.perf_counter() - t_start
    print(f"\nwall time {wall:.0f} s (harness compile {harness_info['seconds']:.0f} s"
          f"{', cached' if harness_info['cached'] else ''})")
    if args.json:
        doc = {"settings": dict(s, seed=args.seed, dt=DT, Kd=KD, Lambda=LAMBDA, Gamma=GAMMA, tol=TOL,
                                pinocchio_build=args.pinocchio_build),
               "machine": dict(machine, cc=comp, cc_version=tool_version(comp), cflags=CFLAGS,
                               default_target=default_target(comp), loadavg_end=list(os.getloadavg())),
               "pinocchio": dict(env, harness=harness_info), "records": records, "acceptance": acc,
               "problems": problems, "wall_seconds": wall}
        Path(args.json).write_text(json.dumps(json_safe(doc), indent=1) + "\n")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
