"""No silent surprises in the runtime: every plant.parameters name takes effect or is rejected;
prismatic coordinates in m and N everywhere; plots say what they draw; the log carries names
and units and stays bounded in memory."""
import copy
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from roboadapt.runtime import scenario
from roboadapt.runtime.simulate import run
from roboadapt.symbolic.description import DescriptionError

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = str(ROOT / "robots" / "fourbar_arm.yaml")

# a revolute joint and a prismatic slider carrying a payload whose mass is a declared parameter
SLIDER_ROBOT = """
name: rp_slider
planar: true
coordinates:
  - {name: q1, type: revolute, limits: [-pi, pi], torque_limit: 20}
  - {name: d2, type: prismatic, limits: [0, 1], torque_limit: 50}
parameters:
  m_pl: {nominal: 1.0, lower: 0, upper: 5}
  k_unused: {nominal: 0.3}
bodies:
  - {name: link1, parent: base, joint: {type: revolute, axis: [0, 0, 1], position: q1},
     mass: 1.0, com: [0.2, 0], inertia: 0.02}
  - {name: slider, parent: link1, joint: {type: prismatic, axis: [1, 0, 0], position: d2},
     mass: 0.5, com: [0, 0], inertia: 0.01}
payloads:
  - {name: pl, body: slider, origin: {xyz: [0.1, 0, 0]}, mass: m_pl, com: [0, 0], inertia: 0.001}
"""
SLIDER_SCN = {"robot": "rp_slider.yaml", "law": "slotine-li", "adaptation": "gradient",
              "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.1},
              "trajectory": {"type": "sinusoid", "offset": [0, 0.3], "amplitude": [0.5, 0.1], "omega": [2, 3]},
              "duration": 0.5}


def _setup(tmp_path, doc, name="s.yaml"):
    (tmp_path / "rp_slider.yaml").write_text(SLIDER_ROBOT)
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    return p


def _with(doc, **kw):
    d = copy.deepcopy(doc)
    for k, v in kw.items():
        cur = d
        parts = k.split("__")
        for part in parts[:-1]:
            cur = cur.setdefault(part, {})
        cur[parts[-1]] = v
    return d


@pytest.fixture(scope="module", autouse=True)
def _cache(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBOADAPT_CACHE", str(tmp_path_factory.mktemp("cache")))
        yield


# ----------------------------------------------------------------------------- plant.parameters

def test_declared_payload_mass_takes_effect(tmp_path):
    """m_pl (a declared parameter, the payload's mass, and also the payload's standard-parameter
    name) set to 2.5 in the plant: a = (m_pl) by the description, so the true a is 2.5, and the
    plant is heavier (the slider's force changes)."""
    nominal = run(scenario.load(_setup(tmp_path, SLIDER_SCN, "n.yaml")))
    heavy = run(scenario.load(_setup(tmp_path, _with(SLIDER_SCN, plant__parameters={"m_pl": 2.5}), "h.yaml")))
    assert nominal.metrics["base_parameter_expressions"] == ["m_pl"]
    assert nominal.metrics["a_true"] == [1.0] and heavy.metrics["a_true"] == [2.5]
    assert not np.allclose(heavy.log["q"], nominal.log["q"])


def test_plant_parameter_names_that_would_have_no_effect_are_rejected(tmp_path):
    from roboadapt.runtime.simulate import plant_parameters
    from roboadapt.symbolic.model import build_model
    for params, path, reason in [({"k_unused": 1.0}, "plant.parameters.k_unused", "no effect"),
                                 ({"m_nothing": 1.0}, "plant.parameters.m_nothing", "neither a standard")]:
        scn = scenario.load(_setup(tmp_path, _with(SLIDER_SCN, plant__parameters=params)))
        with pytest.raises(DescriptionError) as err:
            plant_parameters(build_model(scn.robot), scn)
        assert any(p == path and reason in r for p, r in err.value.problems), err.value.problems


def test_ambiguous_declared_name_is_rejected(tmp_path):
    """A declared parameter named like another body's standard parameter (m_slider as the payload's
    mass) is refused, by the description or by the scenario, never applied to the wrong body."""
    from roboadapt.runtime.simulate import plant_parameters
    from roboadapt.symbolic.model import build_model
    robot = SLIDER_ROBOT.replace("m_pl: {nominal", "m_slider: {nominal").replace("mass: m_pl", "mass: m_slider")
    (tmp_path / "amb.yaml").write_text(robot)
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(_with(SLIDER_SCN, robot="amb.yaml", plant__parameters={"m_slider": 2.0})))
    with pytest.raises(DescriptionError) as err:
        scn = scenario.load(p)
        plant_parameters(build_model(scn.robot), scn)
    assert any("m_slider" in p + r for p, r in err.value.problems), err.value.problems


# ----------------------------------------------------------------------------- units

def test_prismatic_coordinates_in_metres_and_newtons(tmp_path):
    p = _setup(tmp_path, SLIDER_SCN)
    out = tmp_path / "out"
    out.mkdir()
    r = subprocess.run([sys.executable, "-m", "roboadapt.runtime.cli", "simulate", str(p), "--json",
                        str(out / "m.json"), "--log", str(out / "log.npz"), "--plot", str(out / "f.png")],
                       capture_output=True, text=True, cwd=ROOT, env=os.environ)
    assert r.returncode == 0, r.stderr
    lines = {ln.split(":")[0].strip(): ln for ln in r.stdout.splitlines() if ln.strip().startswith(("q1:", "d2:"))}
    assert " deg" in lines["q1"] and "N m" in lines["q1"]
    assert " deg" not in lines["d2"] and " m," in lines["d2"] and "peak force" in lines["d2"] \
        and lines["d2"].rstrip().endswith(" N")
    m = json.loads((out / "m.json").read_text())
    assert m["joint_units"] == ["deg", "m"] and m["effort_units"] == ["N m", "N"]
    assert m["peak_error_deg"][1] is None and m["peak_error_m"][0] is None
    log = np.load(out / "log.npz")                       # no pickle needed for the metadata
    # the metres value is the logged error itself, not converted to degrees
    err = log["q"][:, 1] - log["q_d"][:, 1]
    assert m["peak_abs_error_m"][1] == pytest.approx(np.abs(err).max(), rel=1e-12)
    assert m["peak_abs_error_deg"][0] == pytest.approx(np.degrees(np.abs(log["q"][:, 0] - log["q_d"][:, 0])).max(),
                                                       rel=1e-12)
    assert list(log["joint_names"]) == ["q1", "d2"] and list(log["joint_units"]) == ["rad", "m"]
    assert list(log["effort_units"]) == ["N m", "N"]
    assert list(log["parameter_names"]) == ["a1"] and list(log["parameter_expressions"]) == ["m_pl"]
    units = dict(map(tuple, log["units"]))
    assert units["t"] == "s" and "N" in units["tau"]


def test_plot_panels_units_colours_legends(tmp_path):
    from roboadapt.runtime.plot import figure
    doc = _with(SLIDER_SCN, plant__saturation=[0.3, 50.0], duration=0.5)   # q1 saturates, d2 does not
    res = run(scenario.load(_setup(tmp_path, doc)))
    fig = figure(res.log, res.metrics)
    axes = fig.axes
    labels = [ax.get_ylabel() for ax in axes]
    assert labels[:4] == ["position error (deg)", "joint torque (N·m)", "position error (mm)", "joint force (N)"]
    torque_legend = [t.get_text() for t in axes[1].get_legend().get_texts()]
    force_legend = [t.get_text() for t in axes[3].get_legend().get_texts()]
    assert "q1 delivered" in torque_legend and "d2 delivered" not in force_legend   # only where it differs
    est = axes[4]
    texts = [t.get_text() for t in est.get_legend().get_texts()]
    assert "a1 = m_pl" in texts and any("true" in t for t in texts)
    assert any(t.get_text() == "true a1" for t in est.texts)
    fig.canvas.draw()
    for ax in axes:                                      # every legend right of its axes, off the data
        leg = ax.get_legend()
        assert leg.get_window_extent().x0 >= ax.get_window_extent().x1
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_ideal_plant_draws_no_delivered_torque_and_estimates_have_distinct_colours(tmp_path):
    from roboadapt.runtime.plot import figure
    p = tmp_path / "f.yaml"
    p.write_text(yaml.safe_dump({"robot": FOURBAR, "law": "slotine-li", "adaptation": "gradient",
                                 "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03}, "duration": 0.5}))
    res = run(scenario.load(p))
    fig = figure(res.log, res.metrics)
    assert not any("delivered" in t.get_text() for t in fig.axes[1].get_legend().get_texts())
    est = fig.axes[-1]
    lines = [ln for ln in est.get_lines() if ln.get_linestyle() == "-"]
    assert len(lines) == 4 and len({tuple(ln.get_color()) for ln in lines}) == 4
    labels = [ln.get_label() for ln in lines]
    assert labels[0].startswith("a1 = Izz_coupler + Izz_link1") and labels[3].startswith("a4 = 0.0629*m_load")
    err_lines = fig.axes[0].get_lines()
    assert len({tuple(np.atleast_1d(ln.get_color())) for ln in err_lines}) == 2
    import matplotlib.pyplot as plt
    plt.close(fig)


# ----------------------------------------------------------------------------- bounded log

def test_log_decimation_keeps_metrics_of_every_sample(tmp_path):
    base = {"robot": FOURBAR, "law": "slotine-li", "adaptation": "gradient",
            "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03}, "duration": 1.0}
    full = run(scenario.load(_write(tmp_path, base, "full.yaml")))
    small = run(scenario.load(_write(tmp_path, _with(base, limits={"max_log_rows": 50}), "small.yaml")))
    assert len(full.log["t"]) == 200 and full.metrics["log_every"] == 1
    assert small.metrics["log_every"] == 4 and len(small.log["t"]) <= 51
    assert small.log["t"][-1] == full.log["t"][-1]                     # the last sample is always kept
    np.testing.assert_array_equal(small.log["q"], full.log["q"][np.r_[0:200:4, 199]])
    for key in ("peak_error_deg", "peak_abs_error_deg", "rms_error_deg", "final_error_deg", "peak_torque",
                "final_a_hat"):
        assert small.metrics[key] == pytest.approx(full.metrics[key], rel=1e-12, abs=1e-15), key
    every = run(scenario.load(_write(tmp_path, _with(base, log_every=10), "every.yaml")))
    assert len(every.log["t"]) == 21 and every.metrics["log_every"] == 10


def test_default_log_is_bounded(tmp_path):
    """A long run at the default cap keeps at most max_log_rows + 1 rows (not duration x rate)."""
    doc = {"robot": FOURBAR, "law": "pd", "gains": {"Kp": 30, "Kd": 3}, "duration": 600.0,
           "rates": {"controller_hz": 1000, "plant_substeps": 1}}
    scn = scenario.load(_write(tmp_path, doc, "long.yaml"))
    assert scn.log_every == 6                       # 600,000 samples into at most 100,000 rows
    doc["limits"] = {"max_log_rows": 1000}
    assert scenario.load(_write(tmp_path, doc, "long2.yaml")).log_every == 600


def _write(tmp_path, doc, name):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    return p
