"""Scenario files: validation before anything is compiled, the simulate CLI, non-idealities."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roboadapt.runtime import scenario
from roboadapt.runtime.simulate import run
from roboadapt.symbolic.description import DescriptionError

try:  # rootdir on sys.path (python -m pytest)
    from tests import helpers
except ImportError:  # pragma: no cover
    import helpers

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = str(ROOT / "robots" / "fourbar_arm.yaml")
BASE = {"robot": FOURBAR, "law": "slotine-li", "adaptation": "gradient",
        "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03}, "duration": 0.5}


write = helpers.write_doc


def with_(path, value, doc=None):
    return helpers.with_value(path, value, doc or BASE)


BAD = [
    (with_(("law",), "sliding-mode"), "law", "unknown control law"),
    (with_(("adaptation",), "composite-xyz"), "adaptation", "unknown adaptation"),
    (with_(("law",), "pd"), "adaptation", "needs a Slotine"),
    (with_(("gains", "Kd"), -3), "gains.Kd", "not positive definite"),
    (with_(("gains", "Kd"), [[3, 1], [0, 3]]), "gains.Kd", "not symmetric"),
    (with_(("gains", "Kd"), [[1, 2], [2, 1]]), "gains.Kd", "not positive definite"),
    (with_(("gains", "Lambda"), 0), "gains.Lambda", "not positive definite"),
    (with_(("gains", "Lambda"), [1, 2, 3]), "gains.Lambda", "expected 2 diagonal entries"),
    (with_(("gains", "Gamma"), -0.03), "gains.Gamma", "not positive definite"),
    (with_(("gains", "Gamma"), None), "gains.Gamma", "required"),
    (with_(("gains", "Kd"), None), "gains.Kd", "required"),
    (with_(("adaptation",), "composite-cg"), "gains.lambda_f", "filter bandwidth"),
    (with_(("gains", "lambda_f"), -30, with_(("adaptation",), "composite-cg")), "gains.lambda_f", "must be positive"),
    (with_(("gains", "lambda_f"), 0, with_(("adaptation",), "composite-cg")), "gains.lambda_f", "must be positive"),
    (with_(("gains", "k0"), 0, with_(("gains", "lambda_f"), 30, with_(("adaptation",), "composite-bgf"))),
     "gains.k0", "must be positive"),
    (with_(("rates", "controller_hz"), 0), "rates.controller_hz", "must be positive"),
    (with_(("rates", "controller_hz"), -200), "rates.controller_hz", "must be positive"),
    (with_(("rates", "plant_substeps"), 0), "rates.plant_substeps", "at least 1"),
    (with_(("duration",), 0), "duration", "must be positive"),
    (with_(("gains", "deadzone"), [-0.1, 0]), "gains.deadzone", "non-negative"),
    (with_(("trajectory",), {"type": "expression", "q": ["sin(t)", "__import__('os')"]}), "trajectory.q[1]",
     "invalid expression"),
    (with_(("trajectory",), {"type": "expression", "q": ["sin(t)"]}), "trajectory.q", "expected 2"),
    (with_(("plant", "payload"), {"body": "nowhere", "mass": 1, "inertia": 0.01}), "plant.payload.body", "unknown body"),
    (with_(("surprise",), 1), "surprise", "unknown key"),
    (with_(("gains", "Kdd"), 1), "gains.Kdd", "unknown key"),
    (with_(("initial_estimates",), [0, 0, 0]), "initial_estimates", "expected 4 values"),
    (with_(("plant", "coulomb"), -0.3), "plant.coulomb", "non-negative"),
    (with_(("plant", "viscous"), [0.1, -0.5]), "plant.viscous", "non-negative"),
    (with_(("plant", "viscous"), [0.1, 0.1, 0.1]), "plant.viscous", "expected a scalar or 2 values"),
    (with_(("plant", "saturation"), [-9, 9]), "plant.saturation", "must be positive"),
    (with_(("plant", "saturation"), [9]), "plant.saturation", "expected 2 torque limits"),
    (with_(("sensors", "encoder_bits_per_pi"), -12), "sensors.encoder_bits_per_pi", "must be positive"),
    (with_(("plant", "payload"), {"body": "link2", "mass": -1, "inertia": 0.01}), "plant.payload.mass",
     "must be positive"),
    (with_(("plant", "payload"), {"body": "link2", "mass": 1, "inertia": -0.01}), "plant.payload.inertia",
     "must be positive"),
    (with_(("gains", "Gamma"), 1.0, with_(("gains", "k0"), 0.5, with_(("gains", "lambda0"), 4, with_(
        ("gains", "lambda_f"), 30, with_(("adaptation",), "composite-bgf"))))), "gains.Gamma", "‖P0‖ <= k0"),
    (with_(("gains", "lambda0"), 400, with_(("gains", "k0"), 0.03, with_(
        ("gains", "lambda_f"), 30, with_(("adaptation",), "composite-bgf")))), "gains.lambda0", "lambda0 · dt < 1"),
]

BGF = with_(("gains", "k0"), 0.03, with_(("gains", "lambda0"), 4, with_(("gains", "lambda_f"), 30,
                                                                        with_(("adaptation",), "composite-bgf"))))
BAD += [
    (with_(("rates", "controller_hz"), 0, BGF), "rates.controller_hz", "must be positive"),
    (with_(("gains", "Gamma"), [[0.01, 0], [0]], BGF), "gains.Gamma", "rows of different lengths"),
    (with_(("gains", "Kd"), [[3, 0], [0]]), "gains.Kd", "rows of different lengths"),
    (with_(("plant", "coulomb"), [[0.1], [0.1, 0.2]]), "plant.coulomb", "expected a scalar or 2 values"),
]

SPATIAL_BAD_PAYLOAD = {"robot": str(ROOT / "robots" / "spatial_elbow.yaml"), "law": "pd",
                       "gains": {"Kp": 30, "Kd": 3},
                       "plant": {"payload": {"body": "link3", "mass": 1.0,
                                             "inertia": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.05]]}}}


@pytest.mark.parametrize("doc,path,reason", BAD, ids=[f"{p}:{r}" for _, p, r in BAD])
def test_bad_scenarios_rejected(doc, path, reason, tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("ROBOADAPT_CACHE", str(cache))
    p = write(tmp_path, doc)
    with pytest.raises(DescriptionError) as err:
        scn = scenario.load(p)
        from roboadapt.runtime.simulate import controller_config
        from roboadapt.symbolic.model import build_model
        controller_config(scn, build_model(scn.robot))
    assert any(pp == path and reason in r for pp, r in err.value.problems), err.value.problems


def test_a_plant_without_its_load_and_a_planar_3x3_payload_inertia_are_valid(tmp_path):
    """Zero parameters mean the body is absent (no load); a planar robot's 3x3 payload inertia
    may carry only Izz, as in a planar description."""
    from roboadapt.runtime.simulate import plant_parameters
    from roboadapt.symbolic.model import build_model
    doc = with_(("plant", "parameters"), {k: 0.0 for k in ("m_load", "mx_load", "my_load", "Izz_load")})
    doc = with_(("plant", "payload"), {"body": "link2", "mass": 0.2, "inertia": [[0, 0, 0], [0, 0, 0], [0, 0, 1e-3]]},
                doc)
    scn = scenario.load(write(tmp_path, doc))
    plant_parameters(build_model(scn.robot), scn)


def test_spatial_payload_inertia_checked_like_a_description(tmp_path):
    """A 3x3 payload inertia that violates the triangle inequality is rejected, as in a robot file."""
    with pytest.raises(DescriptionError) as err:
        scenario.load(write(tmp_path, SPATIAL_BAD_PAYLOAD))
    assert ("plant.payload.inertia", "violates the triangle inequality (principal moments: I1 + I2 >= I3)") \
        in err.value.problems


@pytest.mark.parametrize("parameters,reason", [({"m_load": -0.3}, "mass -0.3 is not positive"),
                                               ({"Izz_load": -0.01}, "centre of mass is not positive"),
                                               ({"fv_q1": -0.1}, "non-negative")])
def test_true_plant_parameters_must_be_physical(parameters, reason, tmp_path):
    """plant.parameters (standard-parameter names) that make the plant unphysical are rejected."""
    from roboadapt.runtime.simulate import plant_parameters
    from roboadapt.symbolic.model import build_model
    scn = scenario.load(write(tmp_path, with_(("plant", "parameters"), parameters)))
    with pytest.raises(DescriptionError) as err:
        plant_parameters(build_model(scn.robot), scn)
    assert any(p.startswith("plant") and reason in r for p, r in err.value.problems), err.value.problems


@pytest.mark.parametrize("doc,path,reason", BAD[:4] + BAD[11:12] + BAD[15:16], ids=lambda x: str(x)[:20])
def test_cli_rejects_before_compiling(doc, path, reason, tmp_path):
    p = write(tmp_path, doc)
    env = {**os.environ, "ROBOADAPT_CACHE": str(tmp_path / "cache"), "TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir()
    r = subprocess.run([sys.executable, "-m", "roboadapt.runtime.cli", "simulate", str(p), "--json", str(tmp_path / "m.json")],
                       capture_output=True, text=True, cwd=ROOT, env=env)
    assert r.returncode == 2, r.stderr
    assert f"error: {path}: " in r.stderr and reason in r.stderr
    assert not (tmp_path / "cache").exists() and not any((tmp_path / "tmp").iterdir())  # nothing generated or compiled
    assert not (tmp_path / "m.json").exists()


def test_simulate_cli_outputs(tmp_path):
    p = write(tmp_path, with_(("duration",), 1.0))
    r = subprocess.run([sys.executable, "-m", "roboadapt.runtime.cli", "simulate", str(p), "--json", str(tmp_path / "m.json"),
                        "--log", str(tmp_path / "log.npz"), "--plot", str(tmp_path / "f.png")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    for key in ("peak_error_deg", "rms_error_deg", "final_error_deg", "peak_torque", "final_a_hat",
                "param_error_norm", "a_true"):
        assert key in m
    assert len(m["peak_error_deg"]) == 2 and len(m["final_a_hat"]) == 4
    log = np.load(tmp_path / "log.npz")
    assert log["q"].shape == (200, 2) and log["a_hat"].shape == (200, 4)
    assert (tmp_path / "f.png").stat().st_size > 10_000


def _metrics(tmp_path, doc, name):
    return run(scenario.load(write(tmp_path, doc, name))).metrics


def test_saturation_limits_the_delivered_torque(tmp_path):
    doc = with_(("plant", "saturation"), [0.5, 0.5], with_(("duration",), 1.0))
    res = run(scenario.load(write(tmp_path, doc)))
    assert np.abs(res.log["tau"]).max() > 0.5          # the controller asks for more
    from roboadapt.runtime.binding import Plant  # noqa: F401  (the plant clamps internally)
    free = _metrics(tmp_path, with_(("duration",), 1.0), "free.yaml")
    assert max(res.metrics["peak_abs_error_deg"]) > max(free["peak_abs_error_deg"])


def test_encoder_quantization_and_delay_change_the_run(tmp_path):
    ideal = _metrics(tmp_path, with_(("duration",), 1.0), "i.yaml")
    q = with_(("sensors",), {"encoder_bits_per_pi": 12, "velocity_noise": 0.01, "tachometer_poles": 4,
                             "tachometer_cutoff_hz": 50}, with_(("duration",), 1.0))
    noisy = _metrics(tmp_path, q, "n.yaml")
    assert noisy["rms_error_deg"] != ideal["rms_error_deg"]
    assert max(noisy["rms_error_deg"]) < 5 * max(ideal["rms_error_deg"]) + 0.5   # still stable
    delayed = _metrics(tmp_path, with_(("plant", "delay_samples"), 1, with_(("duration",), 1.0)), "d.yaml")
    assert delayed["rms_error_deg"] != ideal["rms_error_deg"]
    # (with k_d = 3 the 4-pole tachometer filter and a one-sample delay together leave too little
    #  phase margin: the thesis experiments of ch. 5 use lower gains)


def test_extra_payload_changes_true_parameters(tmp_path):
    doc = with_(("plant", "payload"), {"body": "link2", "xyz": [0.3, -0.17, 0], "mass": 1.0, "inertia": 0.002},
                with_(("duration",), 0.2))
    m = _metrics(tmp_path, doc, "p.yaml")
    # a1 grows by l1^2 * 1 kg, a2 by the payload's inertia about the elbow
    assert m["a_true"][0] == pytest.approx(0.15 + 0.37 ** 2, abs=1e-12)
    assert m["a_true"][1] == pytest.approx(0.04 + 0.002 + 0.3 ** 2 + 0.17 ** 2, abs=1e-12)
