"""Every scenario value is validated before any work (values used to be checked only at run time, or
not at all); bounded work; from_scenario cycles; the ctypes layer asserts lengths."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from roboadapt.runtime import scenario
from roboadapt.symbolic.description import DescriptionError

try:  # rootdir on sys.path (python -m pytest)
    from tests import helpers
except ImportError:  # pragma: no cover
    import helpers

ROOT = Path(__file__).resolve().parents[1]
FOURBAR = str(ROOT / "robots" / "fourbar_arm.yaml")
BASE = {"robot": FOURBAR, "law": "slotine-li", "adaptation": "gradient",
        "gains": {"Kd": 3, "Lambda": 10, "Gamma": 0.03}, "duration": 0.5}
NAN, INF = float("nan"), float("inf")


write = helpers.write_doc


def with_(path, value, doc=None):
    return helpers.with_value(path, value, doc or BASE)


def problems_of(tmp_path, doc, with_model=False, **kw):
    p = write(tmp_path, doc)
    with pytest.raises(DescriptionError) as err:
        scn = scenario.load(p, **kw)
        if with_model:                       # values whose length is m (known with the model)
            from roboadapt.runtime.simulate import controller_config, plant_parameters
            from roboadapt.symbolic.model import build_model
            model = build_model(scn.robot)
            controller_config(scn, model)
            plant_parameters(model, scn)
    return err.value.problems


def has(problems, path, reason):
    return any(p == path and reason in r for p, r in problems)


# (document, path, reason): each was accepted (or crashed, or was ignored) before
REJECTED = [
    # the out-of-bounds read: a 1-value initial state for a 2-DOF robot
    (with_(("initial_state",), {"q": [0.0]}), "initial_state.q", "expected 2 values"),
    (with_(("initial_state",), {"qd": [0.0, 0.0, 0.0]}), "initial_state.qd", "expected 2 values"),
    (with_(("initial_state",), {"q": [0.0, 0.0], "qdd": [0, 0]}), "initial_state.qdd", "unknown key"),
    (with_(("initial_state",), {"q": [NAN, 0.0]}), "initial_state.q[0]", "not a finite number"),
    (with_(("initial_state",), {"qd": [0.0, INF]}), "initial_state.qd[1]", "not a finite number"),
    (with_(("sensors",), {"velocity_noise": NAN}), "sensors.velocity_noise", "not a finite number"),
    (with_(("sensors",), {"velocity_noise": INF}), "sensors.velocity_noise", "not a finite number"),
    (with_(("sensors",), {"tachometer_cutoff_hz": 0}), "sensors.tachometer_cutoff_hz", "must be positive"),
    (with_(("sensors",), {"tachometer_poles": 100000}), "sensors.tachometer_poles", "between 0 and"),
    (with_(("sensors",), {"encoder_bits_per_pi": 2000}), "sensors.encoder_bits_per_pi", "at most"),
    (with_(("gains", "stiction"), INF), "gains.stiction", "not a finite number"),
    (with_(("gains", "stiction"), [0.1, 0.1, 0.1]), "gains.stiction", "expected a scalar or 2 values"),
    (with_(("gains", "deadzone"), NAN), "gains.deadzone", "not a finite number"),
    (with_(("gains", "deadzone"), [0.01]), "gains.deadzone", "expected a scalar or 2 values"),
    (with_(("gains", "Kd"), [3, INF]), "gains.Kd[1]", "not a finite number"),
    (with_(("gains", "lambda_f"), -1), "gains.lambda_f", "must be non-negative"),
    (with_(("plant", "actuator_bandwidth"), NAN), "plant.actuator_bandwidth", "not a finite number"),
    (with_(("plant", "actuator_bandwidth"), INF), "plant.actuator_bandwidth", "not a finite number"),
    (with_(("plant", "parameters"), {"m_load": NAN}), "plant.parameters.m_load", "not a finite number"),
    (with_(("plant", "payload"), {"body": "link2", "xyz": [0.3, 0], "mass": 1, "inertia": 0.01}),
     "plant.payload.xyz", "expected 3 values"),
    (with_(("plant", "payload"), {"body": "link2", "mass": 1, "com": [0.1], "inertia": 0.01}),
     "plant.payload.com", "expected 3 values"),
    (with_(("duration",), INF), "duration", "not a finite number"),
    (with_(("rates", "controller_hz"), NAN), "rates.controller_hz", "not a finite number"),
    # trajectory vectors: lengths (no broadcasting of a length-1 list), finiteness, unused keys
    (with_(("trajectory",), {"type": "sinusoid", "offset": [0.5]}), "trajectory.offset", "expected 2 values"),
    (with_(("trajectory",), {"type": "sinusoid", "amplitude": [1, 1, 1]}), "trajectory.amplitude", "expected 2"),
    (with_(("trajectory",), {"type": "sinusoid", "omega": ["1e400", 1]}), "trajectory.omega[0]", "invalid number"),
    (with_(("trajectory",), {"type": "sinusoid", "omega": ["1/0", 1]}), "trajectory.omega[0]", "invalid number"),
    (with_(("trajectory",), {"type": "sinusoid", "q": ["t", "t"]}), "trajectory.q", "not used by a trajectory"),
    (with_(("trajectory",), {"type": "point-to-point", "waypoints": [[0, NAN], [1, 1]]}),
     "trajectory.waypoints[0][1]", "not a finite number"),
    (with_(("trajectory",), {"type": "point-to-point", "waypoints": [[0, 0], [1]]}),
     "trajectory.waypoints[1]", "expected 2 values"),
    (with_(("trajectory",), {"type": "point-to-point", "waypoints": [[0, 0], [1, 1]], "rest_time": -1}),
     "trajectory.rest_time", "non-negative"),
    (with_(("trajectory",), {"type": "point-to-point", "waypoints": [[0, 0], [1, 1]], "omega": [1, 1]}),
     "trajectory.omega", "not used by a trajectory"),
    # trajectory expressions evaluated over [0, duration] before compiling
    (with_(("trajectory",), {"type": "expression", "q": ["1/t", "0"]}), "trajectory.q[0]", "not finite"),
    (with_(("trajectory",), {"type": "expression", "q": ["0", "log(t)"]}), "trajectory.q[1]", "not finite"),
    (with_(("trajectory",), {"type": "expression", "q": ["sqrt(t)", "0"]}), "trajectory.q[0]", "not finite"),
    (with_(("trajectory",), {"type": "expression", "q": ["sqrt(0.25 - t)", "0"]}), "trajectory.q[0]", "t = 0.25"),
    (with_(("trajectory",), {"type": "expression", "q": ["exp(2000*t)", "0"]}), "trajectory.q[0]", "not finite"),
    # bounded work
    (with_(("duration",), 1e9), "duration", "limits.max_samples"),
    (with_(("rates", "controller_hz"), 1e9), "duration", "limits.max_samples"),
    (with_(("rates", "plant_substeps"), 1_000_000_000), "rates.plant_substeps", "limits.max_substeps"),
    (with_(("plant", "delay_samples"), 1e9), "plant.delay_samples", "limits.max_delay_samples"),
    (with_(("limits",), {"max_samples": 10}), "duration", "--allow-long"),
    (with_(("limits",), {"max_sample": 10}), "limits.max_sample", "unknown key"),
    (with_(("log_every",), 0), "log_every", "at least 1"),
    (with_(("duration",), 0.001), "duration", "shorter than one controller sample"),
    (with_(("seed",), -1), "seed", "non-negative"),
]


@pytest.mark.parametrize("doc,path,reason", REJECTED, ids=[f"{p}:{r}" for _, p, r in REJECTED])
def test_rejected_before_any_work(doc, path, reason, tmp_path):
    problems = problems_of(tmp_path, doc)
    assert has(problems, path, reason), problems


# values whose length is the number m of adapted parameters (the four-bar has m = 4)
REJECTED_WITH_MODEL = [
    (with_(("gains", "lower"), [0, 0, 0]), "gains.lower", "need 4 values"),
    (with_(("gains", "upper"), [1, 1, 1, 1, 1]), "gains.upper", "need 4 values"),
    (with_(("gains", "lower"), [0, 0, 0, NAN]), "gains.lower[3]", "not a finite number"),
    (with_(("gains", "upper"), [1, 1, INF, 1]), "gains.upper[2]", "not a finite number"),
    (with_(("gains", "upper"), [1, 1, -1, 1], with_(("gains", "lower"), [0, 0, 0, 0])), "gains.lower", "(a3)"),
]


@pytest.mark.parametrize("doc,path,reason", REJECTED_WITH_MODEL, ids=[f"{p}:{r}" for _, p, r in REJECTED_WITH_MODEL])
def test_m_sized_values_rejected_before_compiling(doc, path, reason, tmp_path):
    assert has(problems_of(tmp_path, doc, with_model=True), path, reason)


def test_valid_documents_still_load(tmp_path):
    """The checks do not refuse what is fine: a singularity outside the run's span, null bounds
    (unbounded), scalar dead zone, a raised limit, and allow_long."""
    from roboadapt.runtime.simulate import controller_config
    from roboadapt.symbolic.model import build_model
    ok = [with_(("trajectory",), {"type": "expression", "q": ["1/(t - 5)", "log(t + 1)"]}),
          with_(("gains", "lower"), [None, 0, None, None], with_(("gains", "deadzone"), 0.01)),
          with_(("limits",), {"max_samples": 10_000_000}, with_(("duration",), 20_000.0)),
          with_(("initial_state",), {"q": [0.1, 0.2]})]
    model = None
    for i, doc in enumerate(ok):
        scn = scenario.load(write(tmp_path, doc, f"ok{i}.yaml"))
        model = model or build_model(scn.robot)
        cfg, _ = controller_config(scn, model)
    assert cfg is not None
    scn = scenario.load(write(tmp_path, with_(("duration",), 1e9), "long.yaml"), allow_long=True)
    assert scn.doc.duration == 1e9
    # an unbounded lower bound reaches the C config as a huge negative number, not -inf
    scn = scenario.load(write(tmp_path, ok[1], "b.yaml"))
    cfg, _ = controller_config(scn, model)
    assert cfg["a_min"][0] == -1e300 and cfg["a_min"][1] == 0 and np.all(np.isfinite(cfg["a_max"]))


def test_limit_message_names_the_limit_and_the_override(tmp_path):
    problems = problems_of(tmp_path, with_(("duration",), 1e9))
    reason = dict(problems)["duration"]
    assert "2e+11 controller samples" in reason and "limits.max_samples = 2000000" in reason
    assert "--allow-long" in reason


@pytest.mark.parametrize("length", [2, 3])
def test_from_scenario_cycles_of_any_length_are_refused(tmp_path, length):
    names = [f"c{i}.yaml" for i in range(length)]
    for i, name in enumerate(names):
        write(tmp_path, with_(("initial_estimates",), {"from_scenario": names[(i + 1) % length]}), name)
    with pytest.raises(DescriptionError) as err:
        scenario.load(tmp_path / names[0])
    text = "; ".join(f"{p}: {r}" for p, r in err.value.problems)
    assert "cycle of from_scenario: " + " -> ".join(names + [names[0]]) in text, text


def test_from_scenario_chain_is_validated_and_bounded(tmp_path):
    write(tmp_path, with_(("gains", "Kd"), -1), "bad_first.yaml")
    problems = problems_of(tmp_path, with_(("initial_estimates",), {"from_scenario": "bad_first.yaml"}))
    assert has(problems, "initial_estimates.from_scenario (bad_first.yaml): gains.Kd", "not positive definite")
    depth = scenario.MAX_FROM_SCENARIO_DEPTH + 2
    write(tmp_path, BASE, "d0.yaml")
    for i in range(1, depth):
        write(tmp_path, with_(("initial_estimates",), {"from_scenario": f"d{i - 1}.yaml"}), f"d{i}.yaml")
    with pytest.raises(DescriptionError) as err:
        scenario.load(tmp_path / f"d{depth - 1}.yaml")
    assert any("a chain of more than" in r for _, r in err.value.problems)
    other = with_(("robot",), str(ROOT / "robots" / "two_link_gravity.yaml"),
                  with_(("initial_estimates",), {"from_scenario": "d0.yaml"}))
    problems = problems_of(tmp_path, other)
    assert has(problems, "initial_estimates.from_scenario", "its estimates are not this robot's")


def test_expression_singularity_inside_the_span_only_is_refused(tmp_path):
    """1/(t - c) is refused when c lies on the grid of the run's span, accepted when c > duration."""
    inside = with_(("trajectory",), {"type": "expression", "q": ["1/(t - 0.25)", "0"]})
    assert has(problems_of(tmp_path, inside), "trajectory.q[0]", "t = 0.25")
    scenario.load(write(tmp_path, with_(("duration",), 0.2, inside), "short.yaml"))


def test_cli_rejects_nan_and_1_over_t_before_compiling(tmp_path):
    env = {**os.environ, "ROBOADAPT_CACHE": str(tmp_path / "cache"), "TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir()
    for doc, path in [(with_(("trajectory",), {"type": "expression", "q": ["1/t", "0"]}), "trajectory.q[0]"),
                      (with_(("initial_state",), {"q": [0.0]}), "initial_state.q")]:
        p = write(tmp_path, doc)
        r = subprocess.run([sys.executable, "-m", "roboadapt.runtime.cli", "simulate", str(p), "--json",
                            str(tmp_path / "m.json")], capture_output=True, text=True, cwd=ROOT, env=env)
        assert r.returncode == 2 and f"error: {path}: " in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
        assert not (tmp_path / "cache").exists() and not any((tmp_path / "tmp").iterdir())
        assert not (tmp_path / "m.json").exists()


# ----------------------------------------------------------------------------- the ctypes layer

@pytest.fixture(scope="module")
def fourbar_lib(tmp_path_factory):
    from roboadapt.runtime.simulate import compiled_library
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.model import build_model
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROBOADAPT_CACHE", str(tmp_path_factory.mktemp("cache")))
        model = build_model(load(FOURBAR))
        yield model, compiled_library(model, "slotine-li", "gradient")


def test_plant_init_asserts_lengths(fourbar_lib):
    """The plant's init read q0[1] outside a 1-element array; now the binding refuses it."""
    from roboadapt.runtime.binding import Plant
    model, lib = fourbar_lib
    n = model.n
    Plant(lib, model.robot.name, n, model.pi_nominal, q0=np.zeros(n), qd0=np.zeros(n))
    for kw in ({"q0": [0.0]}, {"qd0": [0.0, 0.0, 0.0]}, {"viscous": [0.1]}, {"coulomb": np.zeros((2, 1))},
               {"tau_max": [9.0]}):
        with pytest.raises(ValueError, match="expected 2 values"):
            Plant(lib, model.robot.name, n, model.pi_nominal, **kw)
    p = Plant(lib, model.robot.name, n, model.pi_nominal)
    with pytest.raises(ValueError, match="plant torque: expected 2 values"):
        p.advance([1.0], 0.001, 1)
    with pytest.raises(ValueError, match="expected 2 values"):
        p.accel([0.0], [0.0, 0.0], [0.0, 0.0])


def test_controller_step_and_init_assert_lengths(fourbar_lib):
    from roboadapt.codegen.laws import c_name
    from roboadapt.runtime.binding import Controller
    model, lib = fourbar_lib
    cfg = {"dt": 0.005, "Kd": 3 * np.eye(2), "Lambda": 10 * np.eye(2), "Gamma": 0.03 * np.eye(4)}
    prefix = c_name(model.robot.name, "slotine-li", "gradient")
    with pytest.raises(ValueError, match="initial estimates a0: expected 4 values"):
        Controller(lib, prefix, cfg, a0=[0.0, 0.0])
    c = Controller(lib, prefix, cfg, a0=np.zeros(4))
    z = np.zeros(2)
    c.step(0.0, z, z, z, z, z)
    with pytest.raises(ValueError, match="qdd_d: expected 2 values"):
        c.step(0.0, z, z, z, z, [0.0])
    with pytest.raises(ValueError, match="q: expected 2 values"):
        c.step(0.0, [0.0], z, z, z, z)


def test_cli_allow_long_lifts_the_caps(tmp_path):
    p = write(tmp_path, with_(("limits",), {"max_samples": 10}, with_(("duration",), 0.1)))
    cmd = [sys.executable, "-m", "roboadapt.runtime.cli", "simulate", str(p), "--quiet"]
    env = {**os.environ, "ROBOADAPT_CACHE": str(tmp_path / "cache")}
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)
    assert r.returncode == 2 and "error: duration: " in r.stderr and "limits.max_samples = 10" in r.stderr
    r = subprocess.run(cmd + ["--allow-long"], capture_output=True, text=True, cwd=ROOT, env=env)
    assert r.returncode == 0, r.stderr
