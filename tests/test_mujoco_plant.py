"""MuJoCo as an independent plant (runtime/mujoco_plant.py): the MJCF built from a
description must have the dynamics our model derives — MuJoCo forms its own mass matrix,
bias forces and, for the four-bar's closed chain, its own constraint forces."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from roboadapt.runtime.binding import Plant  # noqa: E402
from roboadapt.runtime.mujoco_plant import MujocoPlant  # noqa: E402
from roboadapt.runtime.simulate import compiled_library  # noqa: E402
from roboadapt.symbolic.description import DescriptionError, load  # noqa: E402
from roboadapt.symbolic.model import build_model  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _pair(name, **kw):
    """Our generated plant and the MuJoCo plant of one bundled robot, at nominal parameters
    with Coulomb friction removed (MuJoCo's dry friction is a different model, documented in
    runtime/mujoco_plant.py)."""
    robot = load(ROOT / "robots" / f"{name}.yaml")
    model = build_model(robot)
    lib = compiled_library(model, "pd", "none")
    pi = np.array([0.0 if p.kind == "fc" else v for p, v in zip(model.params, model.pi_nominal)])
    ours = Plant(lib, robot.name, robot.n, pi, **{k: v for k, v in kw.items() if k != "timestep"})
    theirs = MujocoPlant(robot, pi, [p.name for p in model.params], **kw)
    return robot, model, ours, theirs


@pytest.mark.parametrize("name", ["one_link", "two_link_gravity", "planar_3link", "spatial_elbow", "panda"])
def test_open_chains_have_our_dynamics(name):
    """Forward dynamics q̈(q, q̇, τ) of MuJoCo's model equal the generated plant's to 1e-12
    (relative), and MuJoCo's mass matrix equals our H(q)."""
    robot, model, ours, theirs = _pair(name)
    rng = np.random.default_rng(7)
    Hf = model.function("H")
    for _ in range(5):
        q, qd, tau = rng.uniform(-1.5, 1.5, robot.n), rng.normal(size=robot.n), rng.normal(size=robot.n)
        a_ours, a_mj = ours.accel(q, qd, tau), theirs.accel(q, qd, tau)
        assert np.abs(a_ours - a_mj).max() <= 1e-12 * max(1.0, np.abs(a_ours).max())
        theirs.set_state(q, qd)
        H = np.array(Hf(q, model.pi_nominal))
        assert np.allclose(theirs.mass_matrix(), H, rtol=0, atol=1e-12 * np.abs(H).max())
    if any(p.kind == "fv" and v > 0 for p, v in zip(model.params, model.pi_nominal)):
        assert "damping" in theirs.xml       # the description's viscous friction is in the MJCF


def test_fourbar_closed_by_a_mujoco_constraint():
    """The four-bar as MuJoCo sees it: four hinges and a pin (connect) equality. Its reduced
    mass matrix is our H exactly; its accelerations, computed with MuJoCo's soft constraint
    forces, agree to the constraint's regularization (impedance d = 0.9999 ⇒ about 1e-3
    relative); over a 1-s run under the same torques, away from the parallelogram's singular
    configurations q2 − q1 ∈ {0, π}, both plants stay within 1e-7 rad and the pin stays closed
    to 1e-8 m."""
    robot, model, ours, theirs = _pair("fourbar_arm")
    rng = np.random.default_rng(8)
    Hf = model.function("H")
    for _ in range(5):
        q1 = rng.uniform(-1.5, 1.5)
        q = np.array([q1, q1 + rng.uniform(0.5, 2.5)])
        qd, tau = rng.normal(size=2), rng.normal(size=2)
        theirs.set_state(q, qd)
        H = np.array(Hf(q, model.pi_nominal))
        assert np.allclose(theirs.mass_matrix(), H, atol=1e-12)
        a_ours, a_mj = ours.accel(q, qd, tau), theirs.accel(q, qd, tau)
        assert np.abs(a_ours - a_mj).max() <= 5e-3 * max(1.0, np.abs(a_ours).max())
    q0 = np.array([0.2, 1.8])
    robot, model, ours, theirs = _pair("fourbar_arm", q0=q0, qd0=np.zeros(2))
    T, nsub = 0.005, 10
    for k in range(200):
        tau = np.array([0.2 * np.sin(3 * k * T), -0.05 * np.cos(5 * k * T)])
        ours.advance(tau, T, nsub)
        theirs.advance(tau, T, nsub)
    assert np.abs(ours.q - theirs.q).max() < 1e-7
    assert np.abs(ours.q - q0).max() > 0.3           # it moved
    assert theirs.constraint_violation < 1e-8


def test_saturation_and_actuator_lag_as_the_generated_plant():
    kw = dict(tau_max=np.array([0.5, 0.5]), actuator_bandwidth=30.0, q0=np.array([0.1, 0.2]),
              qd0=np.zeros(2))
    robot, model, ours, theirs = _pair("two_link_gravity", **kw)
    for _ in range(100):
        ours.advance(np.array([2.0, -0.3]), 0.005, 10)
        theirs.advance(np.array([2.0, -0.3]), 0.005, 10)
    assert np.allclose(ours.tau_delivered, theirs.tau_delivered, atol=1e-9)
    assert abs(theirs.tau_delivered[0] - 0.5) < 1e-6         # saturated, and the lag has settled
    assert np.abs(ours.q - theirs.q).max() < 1e-9


def test_unsupported_joint_relations_are_refused(tmp_path):
    text = (ROOT / "robots" / "two_link_gravity.yaml").read_text()
    assert "position: q2" in text
    bad = tmp_path / "r.yaml"
    bad.write_text(text.replace("position: q2", "position: q2 + q1", 1))
    robot = load(bad)
    model = build_model(robot)
    with pytest.raises(DescriptionError) as err:
        MujocoPlant(robot, model.pi_nominal, [p.name for p in model.params])
    assert any("mujoco" in reason for _, reason in err.value.problems)


def _scenario(tmp_path, base: str, **plant) -> Path:
    import yaml
    doc = yaml.safe_load((ROOT / "robots" / "scenarios" / base).read_text())
    doc["robot"] = str((ROOT / "robots" / "scenarios" / doc["robot"]).resolve())
    doc.setdefault("plant", {}).update(plant)
    p = tmp_path / f"{Path(base).stem}_{'_'.join(plant)}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_closed_loop_on_mujoco_fourbar(tmp_path):
    """The §3.4.4 adaptive loop with MuJoCo's four-bar (pin closed by a constraint) as the plant:
    the same peak errors as on the generated plant to 1 %, the final estimates within 1e-3, and the
    pin held to 1e-5 m. (Near t = 1.4 s the trajectory passes within 0.2° of the parallelogram's
    singular configuration q2 = q1, where MuJoCo's soft constraint gives a brief torque transient;
    the README reports it.)"""
    from roboadapt.runtime import scenario as scenario_mod
    from roboadapt.runtime.simulate import run
    base = "fourbar_slotine_li.yaml"
    ref = run(scenario_mod.load(ROOT / "robots" / "scenarios" / base)).metrics
    mj = run(scenario_mod.load(_scenario(tmp_path, base, engine="mujoco"))).metrics
    assert mj["plant_engine"] == "mujoco" and ref["plant_engine"] == "generated"
    for j in range(2):
        assert mj["peak_error_deg"][j] == pytest.approx(ref["peak_error_deg"][j], rel=0.01)
    assert np.abs(np.array(mj["final_a_hat"]) - ref["final_a_hat"]).max() < 1e-3
    assert mj["constraint_violation_m"] < 1e-5


def test_closed_loop_on_mujoco_open_chain_is_the_generated_one(tmp_path):
    """Two-link arm with gravity, adaptive, actuator lag and saturation: MuJoCo and the generated
    plant give the same closed loop (both RK4 at the same step on the same dynamics) to 1e-8."""
    import yaml
    from roboadapt.runtime import scenario as scenario_mod
    from roboadapt.runtime.simulate import run
    doc = {"name": "two_link_mj", "robot": str(ROOT / "robots" / "two_link_gravity.yaml"), "law": "slotine-li",
           "adaptation": "gradient", "gains": {"Kd": 5, "Lambda": 8, "Gamma": 0.5},
           "trajectory": {"type": "sinusoid", "offset": [0.2, 0.4], "amplitude": [0.5, 0.5], "omega": [2, 3]},
           "plant": {"actuator_bandwidth": 50.0, "saturation": [60.0, 30.0]}, "duration": 2.0}
    runs = {}
    for engine in ("generated", "mujoco"):
        doc["plant"]["engine"] = engine
        p = tmp_path / f"{engine}.yaml"
        p.write_text(yaml.safe_dump(doc))
        runs[engine] = run(scenario_mod.load(p))
    a, b = runs["generated"].log, runs["mujoco"].log
    assert np.abs(a["q"] - b["q"]).max() < 1e-8
    assert np.abs(a["a_hat"] - b["a_hat"]).max() < 1e-8


def test_engine_validated_before_any_work(tmp_path):
    from roboadapt.runtime import scenario as scenario_mod
    bad = _scenario(tmp_path, "fourbar_slotine_li.yaml", engine="mujoco")
    text = bad.read_text().replace("plant_substeps: 10", "plant_substeps: 2")
    assert "plant_substeps: 2" in text
    bad.write_text(text)
    with pytest.raises(DescriptionError) as err:
        scenario_mod.load(bad)
    assert any(p == "rates.plant_substeps" and "mujoco" in r for p, r in err.value.problems)


def test_quaternions_of_every_rotation():
    """_quat (the MJCF body orientations) inverts Rodrigues' rotation, 180° turns included."""
    from roboadapt.runtime.mujoco_plant import _quat, _rot

    def matrix(q):
        w, x, y, z = q
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    rng = np.random.default_rng(0)
    cases = [np.array([[0, -1, 0], [-1, 0, 0], [0, 0, -1.0]]), _rot((0, 1, -1), np.pi)]
    cases += [_rot(rng.normal(size=3), rng.uniform(-np.pi, np.pi)) for _ in range(200)]
    cases += [_rot(a, k * np.pi / 2) for a in [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, -1, 1)] for k in range(5)]
    for R in cases:
        assert np.abs(matrix(_quat(R)) - R).max() < 1e-12


def test_accel_leaves_the_plant_alone_and_resets_are_divergences():
    robot, model, ours, theirs = _pair("two_link_gravity", q0=np.array([0.3, 0.2]), qd0=np.zeros(2),
                                       actuator_bandwidth=30.0)
    theirs.advance(np.array([1.0, -0.5]), 0.005, 10)
    q, tau_d = theirs.q.copy(), theirs.tau_delivered.copy()
    theirs.accel(np.zeros(2), np.zeros(2), np.zeros(2))
    assert np.array_equal(theirs.q, q) and np.array_equal(theirs.tau_delivered, tau_d)
    theirs.set_state(q, np.array([2e10, 0.0]))      # MuJoCo would reset this state and go on
    with pytest.raises(RuntimeError, match="BADQ"):
        theirs.advance(np.zeros(2), 0.005, 10)
