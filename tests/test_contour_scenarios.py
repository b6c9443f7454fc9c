"""`roboadapt simulate` on the contour scenarios (runtime/contour_scenario.py, thesis §8.4.3).

Truth: the normal force MuJoCo measures is compared with eq. 8-32's prediction within the soft
contact's own per-sample bound (runtime/mujoco_contour.py ``normal_bound``), the metrics with the
log they summarize, and the two engines with each other."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from roboadapt.runtime import contour_scenario as cs
from roboadapt.runtime import mechanism_scenario as ms
from roboadapt.runtime.cli import main

try:  # rootdir on sys.path (python -m pytest)
    from tests import helpers
except ImportError:  # pragma: no cover
    import helpers

ROOT = Path(__file__).resolve().parents[1]
SCN = ROOT / "robots" / "scenarios" / "mechanisms"
#: the planar contour scenarios (a plane in space, elbow_plane_force, is tested in test_contour_plane.py)
FORCE = [p for p in sorted(SCN.glob("*_force.yaml")) if not p.stem.startswith("elbow_plane")]


def _doc(name):
    d = yaml.safe_load((SCN / f"{name}.yaml").read_text())
    d["mechanism"] = str((SCN / d["mechanism"]).resolve())
    return d


_write = helpers.write_doc


def test_both_bundled_contour_scenarios_exist():
    assert sorted(p.stem for p in FORCE) == ["two_link_circle_force", "two_link_line_force"]


@pytest.mark.parametrize("path", FORCE, ids=lambda p: p.stem)
def test_simulate_bundled_contour_scenarios(tmp_path, capsys, path):
    d = yaml.safe_load(path.read_text())
    d["mechanism"] = str((path.parent / d["mechanism"]).resolve())
    d["duration"], d["tail"] = 0.6, 0.2
    p = _write(tmp_path, d, path.name)
    js, lg, pl = tmp_path / "m.json", tmp_path / "l.npz", tmp_path / "p.png"
    code = main(["--quiet", "simulate", str(p), "--json", str(js), "--log", str(lg), "--plot", str(pl)])
    out = capsys.readouterr().out
    assert code == 0, out
    m, log = json.loads(js.read_text()), np.load(lg)
    assert pl.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "with force specification" in out and "error x̃" in out and "normal force from" in out
    assert "peak |τ|" in out and "contact losses after it" in out
    # the metrics are the log's
    e = np.abs(log["sigma_err"])
    assert m["x_err_peak"] == pytest.approx(e.max()) and m["x_err_final"] == pytest.approx(e[-1])
    assert np.allclose(m["tau_peak"], np.abs(log["tau"]).max(axis=0))
    assert len(log["t"]) == round(0.6 * d["rate"])
    w = log["t"] >= m["force_window_start"] - 1e-12
    # the plant's force is eq. 8-32's prediction within the soft contact's per-sample bound (the
    # controller's model is the plant's: exact computed torque, or the adaptive law with the sensor)
    if d["law"] == "computed-torque":
        assert np.all(np.abs(log["rn"][w] - log["rn_theory"][w]) <= log["force_bound"][w] + 1e-3)
    assert m["contact_losses_after_first"] <= 1 and m["contact_fraction"] == 1.0
    if path.stem == "two_link_circle_force":       # 1 cm approach, impact, then r_n = eq. 8-32
        assert m["first_contact_time"] > 0.02 and m["rn_minus_theory_max"] < 1e-3
        # the disturbance shifts r_n away from ε by eq. 8-32's amount (d_y − M21/M11 d_x ≠ 0)
        assert m["rn_minus_eps_mean"] > 0.5
    else:                                          # adaptive + §8.3.2 sensor on the line: r_n → ε
        assert m["first_contact_time"] == 0.0 and m["contact_losses_after_first"] == 0
        assert m["rn_minus_eps_tail_max"] < 0.2 * m["eps_mean"]


@pytest.mark.parametrize("name", ["two_link_circle_force", "two_link_line_force"])
def test_engine_c_agrees_with_python(name):
    """The generated C controller in the MuJoCo loop gives the Python reference's torques (closed loop:
    the circle through the impact with disturbances; the line with the adaptive law and the sensor)."""
    runs = {}
    for eng in ("python", "c"):
        scn = ms.load(SCN / f"{name}.yaml", overrides={"duration": 0.3, "engine": eng})
        assert isinstance(scn, cs.ContourScenario)
        runs[eng] = cs.run(scn)
    a, b = runs["python"], runs["c"]
    assert np.max(np.abs(a.tau - b.tau)) < 1e-9 * max(1.0, np.abs(a.tau).max())
    assert np.max(np.abs(a.rn - b.rn)) < 1e-6
    assert b.metrics["engine"] == "c" and not b.metrics.get("c_rejected")


BAD = [
    ("law", "pd", "law: Input should be"),
    ("gains.K1", -1, "gains.K1: must be positive"),
    ("gains.Lambda", 3, "gains.Lambda: not used by law computed-torque"),
    ("contour.epsilon", 2.0, "contour: give exactly one of epsilon"),
    ("contour.k0", -1, "contour.k0: must be non-negative"),
    ("contour.bogus", 1, "contour.bogus: unknown key"),
    ("contour.D_x", 50.0, "contour.epsilon0: below the contact guarantee"),
    ("plant.parameters", {"m_link9": 1.0}, "plant.parameters.m_link9: not a parameter"),
    ("plant.disturbance", [1.0], "plant.disturbance: expected 2 values"),
    ("plant.parameters", {"m_link2": -1.0}, "plant.parameters.m_link2: body link2: the mass must be positive"),
    ("plant.parameters", {"Izz_link2": 0.2}, "plant.parameters.Izz_link2: body link2: the inertia about the centre"),
    ("plant.parameters", {"fv_q1": -0.1}, "plant.parameters.fv_q1: a friction coefficient must be non-negative"),
    ("contour", 5, "contour: Input should be a valid dictionary"),
    ("gains.K1", float("inf"), "gains.K1: not a finite number"),
    ("trajectory.amplitude", 9.0, None),      # the circle's range is a full turn: allowed
    ("initial_gap", -0.1, "initial_gap: must be between 0 and 0.1 m"),
    ("friction", 0.2, "friction: a curved wall with friction is not supported"),
    ("duration", 0.0, "duration: must be positive"),
    ("rate", 0, "rate: must be positive"),
    ("engine", "fortran", "engine: Input should be"),
    ("trajectory.waypoints", [0, 1], "trajectory.waypoints: not used by a trajectory of type sinusoid"),
]


def _set(d, key, value):
    node = d
    parts = key.split(".")
    for k in parts[:-1]:
        node = node.setdefault(k, {})
    node[parts[-1]] = value
    return d


@pytest.mark.parametrize("key, value, expected", [b for b in BAD if b[2]], ids=lambda v: str(v)[:30])
def test_bad_contour_scenarios_are_named(tmp_path, capsys, key, value, expected):
    p = _write(tmp_path, _set(_doc("two_link_circle_force"), key, value))
    out = tmp_path / "m.json"
    code = main(["--quiet", "simulate", str(p), "--json", str(out), "--plot", str(tmp_path / "p.png")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert not out.exists() and not (tmp_path / "p.png").exists()
    lines = [ln[len("error: "):] for ln in err.splitlines() if ln.startswith("error: ")]
    assert any(ln.startswith(expected) for ln in lines), lines


def test_line_range_is_enforced(tmp_path, capsys):
    p = _write(tmp_path, _set(_doc("two_link_line_force"), "trajectory.amplitude", 0.8))
    assert main(["--quiet", "simulate", str(p)]) == 2
    assert "trajectory: σ_d (s) leaves the coordinate range [-0.5, 0.5]" in capsys.readouterr().err


def test_cli_engine_c(tmp_path, capsys):
    d = _doc("two_link_line_force")
    d["duration"] = 0.1
    p = _write(tmp_path, d)
    js = tmp_path / "m.json"
    assert main(["--quiet", "simulate", str(p), "--engine", "c", "--json", str(js)]) == 0
    assert "(c), against MuJoCo" in capsys.readouterr().out and json.loads(js.read_text())["engine"] == "c"
