"""Wall time of the whole ``roboadapt reproduce`` (target: under 2 minutes on 2 cores).

    python bench/bench_reproduce.py              # best of 2 rounds, figures included
    python bench/bench_reproduce.py --rounds 3 --json out.json

Each round runs the command as a user does (``roboadapt reproduce --out TMP``, a fresh process,
the build cache warm after the first round) into a temporary folder, and records its wall time,
the CPU time of the process and its children, and the load average (1 min) before and after.
The best round is reported; on a shared machine the load average says how much of the time was
others' work.  The per-engine counts of the runs and the largest halving change come from the
round's metrics.json.  Nothing is written into the repository; exit status 0.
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


def one_round(workers: int | None) -> dict:
    with tempfile.TemporaryDirectory(prefix="roboadapt-bench-reproduce-") as tmp:
        cmd = [sys.executable, "-m", "roboadapt", "--quiet", "reproduce", "--out", tmp]
        if workers:
            cmd += ["--workers", str(workers)]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        load1 = os.getloadavg()[0]
        if p.returncode != 0:
            raise SystemExit(f"reproduce failed ({p.returncode}): {p.stderr.strip()[-500:]}")
        runs = json.loads((Path(tmp) / "metrics.json").read_text())["runs"]
    engines: dict = {}
    for m in runs.values():
        e = m["engine"]
        d = engines.setdefault(e["engine"], {"runs": 0, "largest_halving_change": 0.0})
        d["runs"] += 1
        if e["halving_change"] is not None:
            d["largest_halving_change"] = max(d["largest_halving_change"], e["halving_change"])
    return {"wall_s": wall, "cpu_s": (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime),
            "load_average_start": load0, "load_average_end": load1, "engines": engines}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=None, help="reproduce's --workers (default: one per core)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    rounds = []
    for k in range(args.rounds):
        r = one_round(args.workers)
        rounds.append(r)
        print(f"round {k + 1}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, load average "
              f"{r['load_average_start']:.2f} → {r['load_average_end']:.2f}", flush=True)
    best = min(rounds, key=lambda r: r["wall_s"])
    print(f"best of {len(rounds)}: {best['wall_s']:.1f} s wall on {os.cpu_count()} cores (target < 120 s); "
          + ", ".join(f"{v['runs']} {k} runs (largest halving change {100 * v['largest_halving_change']:.2g} %)"
                      for k, v in sorted(best["engines"].items())))
    if args.json:
        args.json.write_text(json.dumps({"cores": os.cpu_count(), "rounds": rounds, "best": best}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
