"""Sweep throughput on Dask: points per second on a local cluster of 1 and of 2 workers.

The sweep is the four-bar §3.4.4 adaptive run (3 s at 1 kHz, whole loop in C) over a grid of
Γ × Λ. Each round starts its own local cluster (started before the clock, as a long sweep
amortizes it), submits every point, and waits for the last; the time per round is from the
first submission to the last result. Reported: the best of several rounds per cluster size (the
machine is shared), the ratio 2 workers / 1 worker, and the load average.

    python bench/bench_sweep.py [--points 200] [--rounds 3]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def sweep_file(folder: Path, points: int) -> Path:
    side = max(1, int(round(points ** 0.5)))
    p = folder / "bench_sweep.yaml"
    p.write_text(f"name: bench_sweep\nbase: {ROOT / 'robots' / 'scenarios' / 'thesis' / 's3_4_4_adaptive.yaml'}\n"
                 f"engine: c\naxes:\n  - {{path: gains.Gamma, logspace: [0.01, 0.1, {side}]}}\n"
                 f"  - {{path: gains.Lambda, linspace: [5, 15, {side}]}}\n")
    return p


def one_round(sweep, pts, workers: int) -> float:
    from dask.distributed import Client, LocalCluster, wait

    from roboadapt.runtime.sweep import point_document, run_point

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            Client(cl) as client:
        docs = [point_document(sweep, p["sets"]) for p in pts]
        # warm every worker (model derivation and build, once per worker process)
        wait(client.map(run_point, [str(sweep.base_path)] * workers * 2, docs[:workers * 2],
                        [sweep.metrics] * workers * 2, ["c"] * workers * 2, pure=False))
        t0 = time.perf_counter()
        futs = client.map(run_point, [str(sweep.base_path)] * len(docs), docs, [sweep.metrics] * len(docs),
                          ["c"] * len(docs), pure=False)
        rows = client.gather(futs)
        dt = time.perf_counter() - t0
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        raise SystemExit(f"{len(bad)} points failed: {bad[0]['reason']}")
    return dt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=196)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args(argv)
    from roboadapt.runtime.sweep import load_sweep, points

    with tempfile.TemporaryDirectory() as tmp:
        sweep = load_sweep(sweep_file(Path(tmp), args.points))
        pts = points(sweep)
        best = {}
        for workers in (1, 2):
            times = [one_round(sweep, pts, workers) for _ in range(args.rounds)]
            best[workers] = min(times)
            print(f"{workers} worker(s): {len(pts)} points, best of {args.rounds}: {best[workers]:.2f} s "
                  f"({len(pts) / best[workers]:.1f} points/s); rounds {', '.join(f'{t:.2f}' for t in times)}")
    print(f"throughput 2 workers / 1 worker: {best[1] / best[2]:.2f}x (target >= 1.6x)")
    print(f"load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    return 0


if __name__ == "__main__":
    sys.exit(main())
