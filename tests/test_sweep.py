"""``roboadapt sweep`` (runtime/sweep.py) on real dask.distributed clusters: a local 2-worker
cluster, and once a scheduler and a worker started as separate processes on 127.0.0.1.
Rows are checked against a direct run of the same point scenario (runtime.simulate.run)."""
from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pytest.importorskip("distributed")

from roboadapt.runtime import scenario as scenario_mod  # noqa: E402
from roboadapt.runtime.simulate import run  # noqa: E402
from roboadapt.runtime.sweep import load_sweep, point_document, points, run_sweep, sweep_main  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "robots" / "scenarios" / "fourbar_slotine_li.yaml"


def _sweep_file(tmp_path, body: str, name="s") -> Path:
    p = tmp_path / f"{name}.yaml"
    p.write_text(f"name: {name}\nbase: {BASE}\nset: {{duration: 0.4}}\n" + body)
    return p


GRID = """axes:
  - {path: gains.Gamma, values: [0.01, 0.1]}
  - {path: gains.Lambda, values: [5, 10]}
"""


@pytest.fixture(scope="module")
def grid_table(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    sw = load_sweep(_sweep_file(tmp, GRID))
    table = run_sweep(sw, tmp / "out.parquet", workers=2, progress=False, log=lambda s: None)
    return sw, table, tmp


def test_grid_rows_match_direct_runs(grid_table):
    sw, table, _ = grid_table
    assert len(table) == 4 and set(table["status"]) == {"ok"}
    assert sorted(zip(table["gains.Gamma"], table["gains.Lambda"])) == [(0.01, 5), (0.01, 10), (0.1, 5), (0.1, 10)]
    for pt in points(sw)[::3]:
        scn = scenario_mod.from_document(point_document(sw, pt["sets"]), sw.base_path)
        m = run(scn).metrics
        row = table[table["point"] == pt["point"]].iloc[0]
        for j in range(2):
            assert row[f"peak_error_deg[{j}]"] == pytest.approx(m["peak_error_deg"][j], rel=1e-9, abs=1e-12)
        assert row["final_param_error_norm"] == pytest.approx(m["final_param_error_norm"], rel=1e-9)


def test_resume_runs_nothing_twice(grid_table, tmp_path):
    sw, table, tmp = grid_table
    messages = []
    again = run_sweep(sw, tmp / "out.parquet", workers=2, resume=True, progress=False, log=messages.append)
    assert "0 to run" in messages[0]
    assert list(again["point"]) == list(table["point"])


def test_a_diverging_point_is_a_row(tmp_path):
    sw = load_sweep(_sweep_file(tmp_path, "axes:\n  - {path: gains.Gamma, values: [0.03, 1.0e+6]}\n"))
    table = run_sweep(sw, tmp_path / "d.parquet", workers=2, progress=False, log=lambda s: None)
    by = dict(zip(table["gains.Gamma"], table["status"]))
    assert by[0.03] == "ok" and by[1.0e6] == "diverged"
    bad = table[table["gains.Gamma"] == 1.0e6].iloc[0]
    assert bad["reason"] and 0 < bad["diverged_at"] <= 0.4


def test_invalid_point_rejected_before_scheduling(tmp_path, capsys):
    f = _sweep_file(tmp_path, "axes:\n  - {path: gains.Kd, values: [3, -1]}\n")
    out = tmp_path / "never.parquet"
    assert sweep_main([str(f), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "points[1] (gains.Kd=-1)" in err and "gains.Kd" in err
    assert not out.exists()


@pytest.mark.parametrize("body,where", [
    ("axes: []\n", "axes"),
    ("axes:\n  - {path: gains.Gamma, uniform: [0, 1]}\n", "samples"),
    ("axes:\n  - {path: 'gains..x', values: [1]}\n", "axes[0].path"),
    ("axes:\n  - {path: gains.Gamma, values: [1]}\nbogus: 1\n", "bogus"),
    ("axes:\n  - {path: gains.Gamma, values: [1.0e6]}\n", "axes[0].values"),
    ("axes:\n  - {path: gains.Gamma, values: [1]}\nmetrics: [peak_eror_deg]\n", "metrics[0]"),
    ("axes:\n  - {path: 0, name: x, values: [1]}\n", "axes[0]"),
    ("axes:\n  - {path: gains.Gamma, linspace: [0, 1, 100000000000]}\n", "axes"),
    ("axes:\n  - {path: gains.lower, values: [[0, 0]]}\n", "points[0]"),
    ("axes:\n  - {name: m, uniform: [0, 1]}\nsamples: 2\nderive: {gains.Gamma: 'm +'}\n", "derive.gains.Gamma"),
])
def test_bad_sweep_files(tmp_path, capsys, body, where):
    assert sweep_main([str(_sweep_file(tmp_path, body)), "--out", str(tmp_path / "x.parquet")]) == 2
    assert f"error: {where}" in capsys.readouterr().err


def test_random_points_are_reproducible_and_derived(tmp_path):
    body = """axes:
  - {name: g, path: gains.Gamma, loguniform: [0.01, 0.1]}
  - {name: k, uniform: [1, 2]}
samples: 3
seed: 4
derive: {gains.Kd: 2*k}
"""
    a, b = (points(load_sweep(_sweep_file(tmp_path, body))) for _ in range(2))
    assert [p["point"] for p in a] == [p["point"] for p in b] and len(a) == 3
    for p in a:
        assert 0.01 <= p["sets"]["gains.Gamma"] <= 0.1
        assert p["sets"]["gains.Kd"] == pytest.approx(2 * p["values"]["k"])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_separate_scheduler_and_worker_give_identical_rows(grid_table, tmp_path):
    sw, table, _ = grid_table
    port = _free_port()
    bindir = Path(sys.executable).parent
    sched = subprocess.Popen([str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                              "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        time.sleep(2)
        worker = subprocess.Popen([str(bindir / "dask"), "worker", f"tcp://127.0.0.1:{port}", "--nthreads", "1",
                                   "--nworkers", "1", "--no-dashboard"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        from distributed import Client
        with Client(f"tcp://127.0.0.1:{port}", timeout=30) as c:
            c.wait_for_workers(1, timeout=60)
        remote = run_sweep(sw, tmp_path / "r.parquet", scheduler=f"tcp://127.0.0.1:{port}", progress=False,
                           log=lambda s: None)
    finally:
        for p in (worker, sched):
            if p is not None:
                p.terminate()
                p.wait(timeout=30)
    cols = [c for c in table.columns if c != "wall_s"]
    pd.testing.assert_frame_equal(remote[cols].reset_index(drop=True), table[cols].reset_index(drop=True))
    assert np.all(remote["wall_s"] > 0)


def test_resume_runs_only_what_is_missing_or_changed(tmp_path):
    """A partial table: --resume runs the missing point only; editing what the points run (here
    `set`) changes their ids, so nothing stale is reused."""
    f = _sweep_file(tmp_path, "axes:\n  - {path: gains.Gamma, values: [0.01, 0.03, 0.1]}\n")
    sw = load_sweep(f)
    out = tmp_path / "r.parquet"
    full = run_sweep(sw, out, workers=1, progress=False, log=lambda s: None)
    full.iloc[:2].to_parquet(out, index=False)            # as if interrupted after two points
    said = []
    again = run_sweep(sw, out, workers=1, resume=True, progress=False, log=said.append)
    assert "1 to run" in said[0] and list(again["point"]) == list(full["point"])
    f.write_text(f.read_text().replace("duration: 0.4", "duration: 0.3"))
    said = []
    run_sweep(load_sweep(f), out, workers=1, resume=True, progress=False, log=said.append)
    assert "0 already done, 3 to run" in said[0]


def test_worker_cache_follows_the_robot_file(tmp_path):
    """A long-lived worker keeps models by the content of the robot's files, not their path."""
    from roboadapt.runtime.sweep import run_point
    import yaml
    robot = tmp_path / "arm.yaml"
    text = (ROOT / "robots" / "two_link_gravity.yaml").read_text()
    robot.write_text(text)
    doc = yaml.safe_load(BASE.read_text())
    doc.update(robot="arm.yaml", duration=0.3, law="pd", adaptation="none", gains={"Kp": 30, "Kd": 3},
               trajectory={"type": "sinusoid", "offset": [0.2, 0.2], "amplitude": [0.5, 0.5], "omega": [2, 3]})
    base = tmp_path / "base.yaml"
    first = run_point(str(base), doc, ("peak_error_deg",), "python")
    robot.write_text(text.replace("m1: {nominal: 1.0", "m1: {nominal: 5.0"))
    second = run_point(str(base), doc, ("peak_error_deg",), "python")
    assert first["status"] == second["status"] == "ok"
    assert first["peak_error_deg[0]"] != second["peak_error_deg[0]"]


def test_outputs_checked_before_any_work(tmp_path, capsys):
    f = _sweep_file(tmp_path, GRID)
    (tmp_path / "adir").mkdir()
    assert sweep_main([str(f), "--out", str(tmp_path / "adir"), "--quiet"]) == 2
    assert "--out" in capsys.readouterr().err
