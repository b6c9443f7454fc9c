"""Scaling of ``roboadapt check``: N-link spatial chains, a 4-DOF arm cut from a URDF, Tiago.

Run: ``python bench/bench_check_scaling.py [--rounds R] [--only NAME ...]``.  Each case runs in
a fresh subprocess (so peak RSS is that case's alone) and reports the best wall time of the
rounds, the peak RSS (``resource.getrusage(RUSAGE_CHILDREN)``), the load average, and how
each check was decided (exact / by construction / structural / sampled / NOT DECIDED).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def chain_yaml(n: int, name: str | None = None) -> str:
    """A spatial N-link serial chain in standard DH: twists alternate 0 / ±π/2 (rational
    cosines), every link has its own mass, an off-axis centre of mass and a full inertia, and
    the last link is unknown (ten standard parameters), so the base-parameter map is non-trivial.
    """
    name = name or f"chain{n}"
    lines = [f"name: {name}", f"title: spatial {n}-link chain (generated)", "gravity: [0, 0, -9.81]",
             "coordinates:"]
    for i in range(1, n + 1):
        lines.append(f"  - {{name: q{i}, type: revolute, limits: [-pi, pi], torque_limit: 50}}")
    lines.append("bodies:")
    for i in range(1, n + 1):
        alpha = ("0", "pi/2", "-pi/2")[i % 3]
        parent = "base" if i == 1 else f"link{i - 1}"
        a = 0.2 + 0.01 * (i % 5)
        lines += [f"  - name: link{i}", f"    parent: {parent}",
                  f"    dh: {{convention: standard, theta: q{i}, d: {0.05 * (i % 2):.2f}, a: {a:.2f}, alpha: {alpha}}}",
                  f"    mass: {1.0 + 0.1 * (i % 4):.1f}",
                  f"    com: [{-a / 2:.3f}, 0.01, 0.02]",
                  "    inertia: {ixx: 0.01, iyy: 0.02, izz: 0.02, ixy: 0.001}"]
        if i == n:
            lines.append("    unknown: true")
    return "\n".join(lines) + "\n"


URDF_CUTS = {
    # 4-DOF arms cut from the example-robot-data URDFs with `tip:` (real 4-DOF arms)
    "ur5_4dof": """name: ur5_4dof
urdf:
  package: example-robot-data
  path: robots/ur_description/urdf/ur5_robot.urdf
  tip: wrist_1_link
payloads:
  - {name: load, body: wrist_1_link, origin: {xyz: [0, 0.1, 0]}, mass: 2.0, com: [0.0, 0.03, 0.0],
     inertia: {ixx: 0.005, iyy: 0.004, izz: 0.005}, unknown: true}
""",
    "panda_4dof": """name: panda_4dof
urdf:
  package: example-robot-data
  path: robots/panda_description/urdf/panda.urdf
  tip: panda_link4
unknown_bodies: [panda_link4]
""",
    # the whole Tiago (48 coordinates: base wheels and casters, torso, arm, head, gripper)
    "tiago_48dof": """name: tiago
urdf:
  package: example-robot-data
  path: robots/tiago_description/robots/tiago.urdf
""",
}

CASES = ["ur5_4dof", "panda_4dof", "chain20", "chain50", "chain200", "tiago_48dof"]


def case_text(name: str) -> str:
    if name.startswith("chain"):
        return chain_yaml(int(name[5:]))
    return URDF_CUTS[name]


def _child(name: str) -> None:
    """Run one case in this (fresh) process and print a JSON summary on the last line."""
    from roboadapt.symbolic.checks import check_model
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.model import build_model

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"{name}.yaml"
        path.write_text(case_text(name))
        t0 = time.perf_counter()
        robot = load(path)
        model = build_model(robot)
        t_build = time.perf_counter() - t0
        results = check_model(model)
        t_all = time.perf_counter() - t0
    methods: dict = {}
    for r in results:
        key = "NOT DECIDED" if r.holds is None else r.method
        methods[key] = methods.get(key, 0) + 1
    print(json.dumps({
        "case": name, "dof": robot.n, "build_s": round(t_build, 2), "total_s": round(t_all, 2),
        "base_method": model.base.method, "methods": methods,
        "verdicts": {r.name: [r.verdict, r.method] for r in results},
        "not_decided": {r.name: r.detail for r in results if r.holds is None},
        "all_hold": all(r.holds is True for r in results),
        "any_fails": any(r.holds is False for r in results),
    }))


def run_case(name: str, mem_ceiling_gb: float = 12.0) -> dict:
    """One round: a fresh interpreter; wall time and peak RSS of that child (os.wait4)."""
    def limit():
        cap = int(mem_ceiling_gb * 2**30)   # a safety net for the shared machine, far above the budgets
        resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        p = subprocess.Popen([sys.executable, __file__, "--child", name], stdout=out, stderr=err,
                             preexec_fn=limit, cwd=ROOT)
        _, status, usage = os.wait4(p.pid, 0)
        p.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - t0
        out.seek(0)
        err.seek(0)
        lines = out.read().strip().splitlines()
        tail = err.read().strip().splitlines()[-3:]
    rec = json.loads(lines[-1]) if p.returncode == 0 and lines else {"case": name, "error": tail}
    rec.update(wall_s=round(wall, 2), peak_rss_mb=round(usage.ru_maxrss / 1024), exit=p.returncode)
    return rec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--only", nargs="*", default=None, help=f"cases among {CASES}")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--json", help="also write the records to this file")
    args = ap.parse_args(argv)
    if args.child:
        _child(args.child)
        return 0
    records = []
    for name in args.only or CASES:
        rounds = [run_case(name) for _ in range(args.rounds)]
        best = min(rounds, key=lambda r: r["wall_s"])
        best["rounds_wall_s"] = [r["wall_s"] for r in rounds]
        best["peak_rss_mb_max"] = max(r["peak_rss_mb"] for r in rounds)
        best["loadavg"] = [round(x, 2) for x in os.getloadavg()]
        records.append(best)
        print(f"{name:>12}  dof {best.get('dof', '?'):>3}  best {best['wall_s']:7.1f} s of {best['rounds_wall_s']}  "
              f"peak RSS {best['peak_rss_mb_max']:6d} MB  exit {best['exit']}  load {best['loadavg']}  "
              f"methods {best.get('methods', best.get('error'))}", flush=True)
        if best.get("not_decided"):
            for k, v in best["not_decided"].items():
                print(f"{'':>14}NOT DECIDED {k}: {v}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
