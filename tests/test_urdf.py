"""URDF import (``symbolic/urdf.py``) against Pinocchio's own URDF parser.

For each robot the chain is URDF -> :func:`roboadapt.symbolic.urdf.expand_urdf` -> our
description dict -> :func:`roboadapt.symbolic.description.validate`, and then

* forward kinematics: every kept link frame (bodies *and* merged links), from
  our own :mod:`roboadapt.symbolic.kinematics` on the validated robot, against
  ``pinocchio.framesForwardKinematics`` of the model Pinocchio builds from the
  same file;
* dynamics: the expanded description is converted (here, by hand-written code)
  into the neutral spec of the numpy Newton-Euler oracle
  (:mod:`tests.oracle.newton_euler`), whose inverse dynamics, mass matrix and
  gravity are compared with ``pinocchio.rnea`` / ``crba`` /
  ``computeGeneralizedGravity`` at 10 random states, to 1e-10.  A mimic body
  gets its own oracle joint at q_full = J q + c (J, c read from its position
  expression); the reduced dynamics are then Jᵀ τ(q_full, J q̇, J q̈) and
  Jᵀ H J, which is exact for affine mimic relations.

Robots: the Franka Panda (finger joints locked at 0, hand merged into link 7;
Pinocchio reduces its model with ``buildReducedModel``), the UR5 (both from
example-robot-data), the UR5 with its elbow and last wrist joint locked at
non-zero angles (bodies merged through a rotation), and ``tests/data/urdf/small_arm.urdf`` (fixed, mimic,
continuous, prismatic joints, a massless intermediate link, non-identifier
names; Pinocchio builds it with ``mimic=True``).  Coordinates are matched to
Pinocchio joints by name, since Pinocchio orders sibling joints by name while
the import keeps document order.
"""
from __future__ import annotations

import copy
import importlib.metadata as metadata
from functools import partial, lru_cache
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from roboadapt.symbolic import expressions as ex
from roboadapt.symbolic.description import DescriptionError, float_value, validate
from roboadapt.symbolic.kinematics import ConstantTable, forward_kinematics
from roboadapt.symbolic.urdf import DEFAULT_GRAVITY, expand_urdf, import_urdf

try:  # rootdir on sys.path (python -m pytest)
    from tests import helpers
except ImportError:  # pragma: no cover
    import helpers

try:  # rootdir on sys.path (python -m pytest)
    from tests.oracle import newton_euler as ne
except ImportError:  # pragma: no cover
    from oracle import newton_euler as ne

pin = pytest.importorskip("pinocchio")
pytest.importorskip("lxml")     # the URDF import parses with libxml2 (no yourdfpy needed)

HERE = Path(__file__).resolve().parent
DATA = HERE / "data" / "urdf"
SMALL = DATA / "small_arm.urdf"
TOL = 1e-10
N_STATES = 10

try:
    metadata.distribution("example-robot-data")
    HAVE_ERD = True
except metadata.PackageNotFoundError:  # pragma: no cover
    HAVE_ERD = False
needs_erd = pytest.mark.skipif(not HAVE_ERD, reason="example-robot-data is not installed")

PANDA = {"package": "example-robot-data", "path": "robots/panda_description/urdf/panda.urdf",
         "lock": {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}}
UR5 = {"package": "example-robot-data", "path": "robots/ur_description/urdf/ur5_robot.urdf"}
# locked mid-chain at non-zero angles: the forearm merges into the upper arm through a rotation
UR5_LOCKS = {"elbow_joint": -1.1, "wrist_3_joint": 0.7}


assert_close = partial(helpers.assert_close, tol=TOL)


# ----------------------------------------------------------------------------- our side


@lru_cache(maxsize=None)
def _imported(key: str):
    spec = {"panda": PANDA, "ur5": UR5, "ur5_locked": {**UR5, "lock": UR5_LOCKS},
            "small": {"file": "small_arm.urdf"}}[key]
    res = import_urdf({"urdf": copy.deepcopy(spec)}, DATA)
    return res, validate(copy.deepcopy(res.description))


def oracle_spec(desc: dict):
    """Our expanded description -> (oracle spec, J, c) with q_full = J q + c.

    Every body of an expanded URDF description is a URDF-style joint (origin,
    axis, position), so each one becomes one oracle joint; its position, an
    affine expression in the coordinates, gives its row of J and c.
    """
    assert not desc.get("payloads"), "the converter handles bodies only"
    names = [c["name"] for c in desc["coordinates"]]
    n = len(names)
    index = {b["name"]: i for i, b in enumerate(desc["bodies"])}
    joints, J, c0 = [], np.zeros((len(desc["bodies"]), n)), np.zeros(len(desc["bodies"]))
    rng = np.random.default_rng(1)
    for i, b in enumerate(desc["bodies"]):
        jt = b["joint"]
        node = ex.parse(jt["position"], names)

        def pos(q, node=node):
            return float_value(node, dict(zip(names, q)))

        c0[i] = pos(np.zeros(n))
        J[i] = [pos(e) - c0[i] for e in np.eye(n)]
        qr = rng.normal(size=n)
        assert abs(pos(qr) - (J[i] @ qr + c0[i])) < 1e-12, "position is not affine"
        I = b["inertia"]
        joints.append({
            "parent": -1 if b["parent"] == "base" else index[b["parent"]],
            "xyz": jt["origin"]["xyz"], "rpy": jt["origin"]["rpy"], "axis": jt["axis"],
            "type": jt["type"], "mass": b["mass"], "com": b["com"],
            "inertia": [[I["ixx"], I["ixy"], I["ixz"]], [I["ixy"], I["iyy"], I["iyz"]],
                        [I["ixz"], I["iyz"], I["izz"]]],
        })
    return {"gravity": desc["gravity"], "joints": joints}, J, c0


def oracle_dynamics(desc, q, qd, qdd):
    spec, J, c = oracle_spec(desc)
    qf = J @ q + c
    tau = J.T @ ne.rnea(spec, qf, J @ qd, J @ qdd)
    H = J.T @ ne.mass_matrix(spec, qf) @ J
    g = J.T @ ne.gravity_torque(spec, qf)
    return tau, H, g


def our_fk(robot):
    """CasADi function q -> world (R, p) of every body, from symbolic.kinematics."""
    q = ca.SX.sym("q", robot.n)
    table = ConstantTable()
    kin = forward_kinematics(robot, q, table)
    names = [b.name for b in robot.bodies if not b.is_payload]
    outs = [x for nm in names for x in (kin.R[nm], kin.p[nm])]
    f = ca.Function("fk", [q, table.vector], outs)

    def fk(qv):
        vals = f(np.asarray(qv, float), np.array(table.values))
        return {nm: (np.array(vals[2 * i]), np.array(vals[2 * i + 1]).reshape(3)) for i, nm in enumerate(names)}
    return fk


# ----------------------------------------------------------------------------- Pinocchio side


def pin_model(key: str):
    res, _ = _imported(key)
    model = pin.buildModelFromUrdf(str(res.urdf_path), mimic=(key == "small"))
    if key == "panda":
        ids = [model.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    if key == "ur5_locked":
        ids = [model.getJointId(n) for n in UR5_LOCKS]
        q_ref = pin.neutral(model)
        for n, v in UR5_LOCKS.items():
            q_ref[model.joints[model.getJointId(n)].idx_q] = v
        model = pin.buildReducedModel(model, ids, q_ref)
    return model


class PinState:
    """Maps our coordinate vector to Pinocchio's q / v (by joint name)."""

    def __init__(self, model, res):
        self.model = model
        self.entries = []
        for k, c in enumerate(res.description["coordinates"]):
            jid = model.getJointId(res.coordinate_joint[c["name"]])
            assert jid < model.njoints, c["name"]
            jm = model.joints[jid]
            self.entries.append((k, jm.idx_q, jm.nq, jm.idx_v))
        assert len(self.entries) == model.nv

    def q(self, q):
        out = pin.neutral(self.model)
        for k, iq, nq, _ in self.entries:
            out[iq:iq + nq] = [np.cos(q[k]), np.sin(q[k])] if nq == 2 else [q[k]]
        return out

    def v(self, x):
        out = np.zeros(self.model.nv)
        for k, _, _, iv in self.entries:
            out[iv] = x[k]
        return out

    def back(self, x):  # Pinocchio velocity-space vector -> our order
        return np.array([x[iv] for _, _, _, iv in self.entries])

    def back_matrix(self, M):
        idx = [iv for _, _, _, iv in self.entries]
        return np.asarray(M)[np.ix_(idx, idx)]


def random_states(desc, n=N_STATES, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.array([rng.uniform(*c.get("limits", (-np.pi, np.pi))) for c in desc["coordinates"]])
        yield q, rng.normal(size=q.size), rng.normal(size=q.size)


# ----------------------------------------------------------------------------- the comparisons

ROBOTS = [pytest.param("panda", marks=needs_erd), pytest.param("ur5", marks=needs_erd),
          pytest.param("ur5_locked", marks=needs_erd), "small"]
N_COORDS = {"panda": 7, "ur5": 6, "ur5_locked": 4, "small": 5}


@pytest.mark.parametrize("key", ROBOTS)
def test_kinematics_against_pinocchio(key):
    res, robot = _imported(key)
    assert robot.n == N_COORDS[key]
    model = pin_model(key)
    data = model.createData()
    st = PinState(model, res)
    fk = our_fk(robot)
    for q, _, _ in random_states(res.description, seed=1):
        pin.framesForwardKinematics(model, data, st.q(q))
        poses = fk(q)
        for link, (body, T) in res.frames.items():
            Rb, pb = (np.eye(3), np.zeros(3)) if body == "base" else poses[body]
            R, p = Rb @ T[:3, :3], pb + Rb @ T[:3, 3]
            fid = model.getFrameId(link, pin.BODY)
            assert fid < model.nframes, link
            M = data.oMf[fid]
            assert_close(p, M.translation, what=f"{key} {link} origin")
            assert_close(R, M.rotation, what=f"{key} {link} rotation")


@pytest.mark.parametrize("key", ROBOTS)
def test_dynamics_against_pinocchio(key):
    res, _ = _imported(key)
    desc = res.description
    model = pin_model(key)
    data = model.createData()
    st = PinState(model, res)
    assert_close(model.gravity.linear, desc["gravity"], what="gravity")
    for q, qd, qdd in random_states(desc):
        tau, H, g = oracle_dynamics(desc, q, qd, qdd)
        pq = st.q(q)
        tau_p = st.back(pin.rnea(model, data, pq, st.v(qd), st.v(qdd)))
        M = np.array(pin.crba(model, data, pq))
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        g_p = st.back(pin.computeGeneralizedGravity(model, data, pq))
        assert_close(tau, tau_p, what=f"{key} rnea")
        assert_close(H, st.back_matrix(M), what=f"{key} mass matrix")
        assert_close(g, g_p, what=f"{key} gravity")


@pytest.mark.parametrize("key", ROBOTS)
def test_symbolic_model_against_pinocchio(key):
    """Our own dynamics (symbolic/model.py) of the imported robot: H, C q̇ + g, g and F."""
    from roboadapt.symbolic.model import build_model

    res, robot = _imported(key)
    model = build_model(robot)
    pin_m = pin_model(key)
    data = pin_m.createData()
    st = PinState(pin_m, res)
    pi0 = model.pi_nominal
    for q, qd, _ in random_states(res.description, n=3, seed=2):
        pq = st.q(q)
        H = np.array(model.function("H")(q, pi0))
        C = np.array(model.function("C")(q, qd, pi0))
        g = np.array(model.function("g")(q, pi0)).reshape(-1)
        F = np.array(model.function("F")(qd, pi0)).reshape(-1)
        M = np.array(pin.crba(pin_m, data, pq))
        assert_close(H, st.back_matrix(np.triu(M) + np.triu(M, 1).T), what=f"{key} H")
        assert_close(C @ qd + g, st.back(pin.rnea(pin_m, data, pq, st.v(qd), np.zeros(pin_m.nv))),
                     what=f"{key} C qd + g")
        assert_close(g, st.back(pin.computeGeneralizedGravity(pin_m, data, pq)), what=f"{key} g")
        fric = [c.get("friction", {"viscous": 0.0, "coulomb": 0.0}) for c in res.description["coordinates"]]
        assert_close(F, [f["viscous"] * v + f["coulomb"] * np.sign(v) for f, v in zip(fric, qd)],
                     what=f"{key} friction (URDF <dynamics>)")


def test_rpy_round_trip_including_gimbal_lock():
    from roboadapt.symbolic.urdf import _matrix_rpy

    rng = np.random.default_rng(5)
    mats = [ne.rpy_to_matrix(rng.uniform(-4, 4, 3)) @ ne.rpy_to_matrix(rng.uniform(-4, 4, 3)) for _ in range(200)]
    for pitch in (np.pi / 2, -np.pi / 2, np.pi / 2 - 1e-10, -np.pi / 2 + 1e-8):
        mats += [ne.rpy_to_matrix([r, pitch, y]) for r, y in rng.uniform(-4, 4, (50, 2))]
    for R in mats:
        assert_close(ne.rpy_to_matrix(_matrix_rpy(R)), R, tol=1e-15)
    assert _matrix_rpy(np.eye(3)) == [0.0, 0.0, 0.0]


# ----------------------------------------------------------------------------- what the import produced


@needs_erd
def test_panda_structure():
    res, robot = _imported("panda")
    d = res.description
    assert d["name"] == "panda" and d["gravity"] == DEFAULT_GRAVITY
    assert [c["name"] for c in d["coordinates"]] == [f"panda_joint{i}" for i in range(1, 8)]
    assert [b["name"] for b in d["bodies"]] == [f"panda_link{i}" for i in range(1, 8)]
    c1 = d["coordinates"][0]
    assert c1["limits"] == [-2.8973, 2.8973] and c1["torque_limit"] == 87.0
    assert c1["friction"] == {"viscous": 0.003, "coulomb": 0.0}   # <dynamics damping="0.003">
    # link 7 carries link 8 (massless), the hand and both fingers (locked at 0)
    link7 = d["bodies"][-1]
    assert link7["mass"] == pytest.approx(0.735522 + 0.73 + 2 * 0.015, abs=1e-15)
    for ln in ("panda_link8", "panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger"):
        assert res.frames[ln][0] == "panda_link7"
    assert res.frames["panda_link0"][0] == "base"
    # unmerged links keep the URDF numbers exactly
    link2 = d["bodies"][1]
    assert link2["joint"]["origin"] == {"xyz": [0.0, 0.0, 0.0], "rpy": [-1.5707963267948966, 0.0, 0.0]}
    assert link2["mass"] == 0.646926 and link2["com"] == [-0.003141, -0.02872, 0.003495]
    assert link2["inertia"] == {"ixx": 0.007962, "iyy": 0.02811, "izz": 0.025995,
                                "ixy": -0.003925, "ixz": 0.010254, "iyz": 0.000704}
    for v in _leaves(d):
        assert type(v) in (float, str, bool), v


def _leaves(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _leaves(v)
    elif isinstance(x, list):
        for v in x:
            yield from _leaves(v)
    else:
        yield x


@needs_erd
def test_panda_locking_the_mimicked_finger_locks_its_mimic():
    spec = copy.deepcopy(PANDA)
    spec["lock"] = {"panda_finger_joint1": 0.0}
    one = expand_urdf({"urdf": spec}, Path("."))
    assert one == _imported("panda")[0].description


@needs_erd
def test_panda_tip_drops_hand_and_fingers():
    spec = {k: v for k, v in PANDA.items() if k != "lock"}
    res = import_urdf({"urdf": {**spec, "tip": "panda_link8"}}, Path("."))
    d = res.description
    assert len(d["coordinates"]) == 7 and d["bodies"][-1]["mass"] == 0.735522
    assert "panda_hand" not in res.frames and "panda_link8" in res.frames
    validate(d)


@needs_erd
def test_ur5_root_below_the_shoulder_against_pinocchio():
    res = import_urdf({"urdf": {**UR5, "root": "upper_arm_link", "tip": "tool0"}}, Path("."))
    robot = validate(res.description)
    assert robot.coordinate_names == ["elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    model = pin.buildModelFromUrdf(str(res.urdf_path))
    data = model.createData()
    fk = our_fk(robot)
    rng = np.random.default_rng(3)
    root = model.getFrameId("upper_arm_link", pin.BODY)
    for _ in range(5):
        qp = rng.uniform(-3, 3, model.nq)
        q = np.array([qp[model.joints[model.getJointId(n)].idx_q] for n in robot.coordinate_names])
        pin.framesForwardKinematics(model, data, qp)
        poses = fk(q)
        for link, (body, T) in res.frames.items():
            Rb, pb = (np.eye(3), np.zeros(3)) if body == "base" else poses[body]
            rel = data.oMf[root].actInv(data.oMf[model.getFrameId(link, pin.BODY)])
            assert_close(pb + Rb @ T[:3, 3], rel.translation, what=link)
            assert_close(Rb @ T[:3, :3], rel.rotation, what=link)


def test_small_arm_structure():
    res, robot = _imported("small")
    d = res.description
    assert d["name"] == "small_arm"
    assert [c["name"] for c in d["coordinates"]] == ["turret", "shoulder", "slide", "wrist_roll", "finger_a"]
    turret, shoulder, slide = d["coordinates"][:3]
    assert "limits" not in turret and turret["torque_limit"] == 20.0           # continuous
    assert turret["friction"] == {"viscous": 0.05, "coulomb": 0.1}
    assert slide["type"] == "prismatic" and slide["limits"] == [0.0, 0.2]
    bodies = {b["name"]: b for b in d["bodies"]}
    assert list(bodies) == ["turret_link", "upper_arm", "carriage", "hand_1", "finger_a_link", "finger_b_link"]
    assert bodies["finger_b_link"]["joint"]["position"] == "-2.0*finger_a + 0.1"    # mimic
    assert bodies["upper_arm"]["mass"] == pytest.approx(1.2 + 0.2, abs=1e-15)      # sensor merged
    assert bodies["upper_arm"]["parent"] == "turret_link"                          # through the flange
    assert res.frames["flange"][0] == "turret_link" and res.frames["tool"][0] == "hand_1"
    assert res.frames["base_link"][0] == "base" and res.frames["world"][0] == "base"
    assert res.dropped == ["indicator_link"]                                       # massless mimic leaf
    np.testing.assert_allclose(bodies["upper_arm"]["joint"]["axis"], [0, 0.6, 0.8], rtol=0, atol=1e-16)


def test_small_arm_mimic_hand_derived():
    """finger_b at q is finger_a's frame construction with angle -2 q_a + 0.1 (independent of Pinocchio)."""
    res, robot = _imported("small")
    fk = our_fk(robot)
    q = np.array([0.3, -0.4, 0.1, 0.7, 0.25])
    hand_R, hand_p = fk(q)["hand_1"]
    Rb, pb = fk(q)["finger_b_link"]
    ang = -2.0 * 0.25 + 0.1
    Rz = ne.rpy_to_matrix([0, 0, np.pi])
    Ry = np.array([[np.cos(ang), 0, np.sin(ang)], [0, 1, 0], [-np.sin(ang), 0, np.cos(ang)]])
    assert_close(Rb, hand_R @ Rz @ Ry, tol=1e-12)
    assert_close(pb, hand_p + hand_R @ np.array([-0.01, 0, 0.06]), tol=1e-12)


# ----------------------------------------------------------------------------- user additions


@needs_erd
def test_user_additions_are_merged():
    doc = {
        "name": "my_panda", "title": "Panda with a tool",
        "urdf": copy.deepcopy(PANDA),
        "gravity": [0, 0, -9.8],
        "parameters": {"m_tool": {"nominal": 0.5, "lower": 0, "upper": 2}, "fv1": {"nominal": 0.2}},
        "coordinates_extra": {"panda_joint1": {"friction": {"viscous": "fv1", "coulomb": 0.1},
                                               "torque_limit": 80}},
        "unknown_bodies": ["panda_link6", "panda_hand"],
        "payloads": [{"name": "tool", "body": "panda_hand", "origin": {"xyz": [0, 0, 0.1]},
                      "mass": "m_tool", "com": [0, 0, 0], "inertia": {"ixx": 1e-3, "iyy": 1e-3, "izz": 1e-3}}],
    }
    before = copy.deepcopy(doc)
    d = expand_urdf(doc, Path("."))
    assert doc == before                      # the input is not modified
    assert "urdf" not in d and "coordinates_extra" not in d and "unknown_bodies" not in d
    assert d["name"] == "my_panda" and d["title"] == "Panda with a tool" and d["gravity"] == [0, 0, -9.8]
    c1 = d["coordinates"][0]
    assert c1["friction"] == {"viscous": "fv1", "coulomb": 0.1} and c1["torque_limit"] == 80
    unknown = {b["name"] for b in d["bodies"] if b.get("unknown")}
    assert unknown == {"panda_link6", "panda_link7"}      # panda_hand was merged into link 7
    (tool,) = d["payloads"]
    assert tool["body"] == "panda_link7"
    robot = validate(d)
    # the payload sits 0.1 m along the hand's z axis
    res, _ = _imported("panda")
    model = pin_model("panda")
    data = model.createData()
    st = PinState(model, res)
    q = np.array([0.1, -0.3, 0.2, -1.5, 0.3, 1.2, -0.4])
    pin.framesForwardKinematics(model, data, st.q(q))
    hand = data.oMf[model.getFrameId("panda_hand", pin.BODY)]
    Rb, pb = our_fk(robot)(q)["panda_link7"]
    R0 = ne.rpy_to_matrix(tool["origin"]["rpy"])
    assert_close(pb + Rb @ np.array(tool["origin"]["xyz"]), hand.translation + hand.rotation @ [0, 0, 0.1])
    assert_close(Rb @ R0, hand.rotation)


def test_without_urdf_key_the_document_is_returned_unchanged():
    doc = {"name": "x", "coordinates": [], "bodies": []}
    assert expand_urdf(doc, Path(".")) is doc


def test_user_names_are_not_reused(tmp_path):
    doc = {"urdf": {"file": str(SMALL)}, "constants": {"turret": 1.0}, "parameters": {"hand_1": {"nominal": 1}}}
    d = expand_urdf(doc, tmp_path)
    assert d["coordinates"][0]["name"] == "turret_2"
    assert "hand_1_2" in [b["name"] for b in d["bodies"]]
    validate(d)


# ----------------------------------------------------------------------------- bad input


def _problem(doc, base=DATA):
    with pytest.raises(DescriptionError) as err:
        expand_urdf(doc, base)
    assert isinstance(err.value, ValueError)
    return str(err.value)


def test_unknown_key_in_urdf():
    assert _problem({"urdf": {"file": "small_arm.urdf", "bogus": 1}}).startswith("urdf.bogus: unknown key")


def test_missing_file():
    msg = _problem({"urdf": {"file": "no_such_robot.urdf"}})
    assert msg.startswith("urdf.file: no such file") and "no_such_robot.urdf" in msg


def test_unknown_package():
    msg = _problem({"urdf": {"package": "no-such-distribution-xyz", "path": "a.urdf"}})
    assert msg.startswith("urdf.package: no installed distribution 'no-such-distribution-xyz'")


@needs_erd
def test_missing_file_in_package():
    msg = _problem({"urdf": {"package": "example-robot-data", "path": "robots/none.urdf"}})
    assert msg.startswith("urdf.path: no such file")


@pytest.mark.parametrize("doc, start", [
    ({"urdf": "small_arm.urdf"}, "urdf: expected a mapping"),
    ({"urdf": {}}, "urdf: missing 'file'"),
    ({"urdf": {"path": "small_arm.urdf"}}, "urdf.path: only allowed with 'package'"),
    ({"urdf": {"file": "small_arm.urdf", "root": "nowhere"}}, "urdf.root: no link 'nowhere'"),
    ({"urdf": {"file": "small_arm.urdf", "tip": "nowhere"}}, "urdf.tip: no link 'nowhere'"),
    ({"urdf": {"file": "small_arm.urdf", "root": "upper_arm", "tip": "turret_link"}},
     "urdf.tip: link 'turret_link' is not below the root link 'upper_arm'"),
    ({"urdf": {"file": "small_arm.urdf", "lock": {"nothing": 0}}}, "urdf.lock.nothing: no joint 'nothing'"),
    ({"urdf": {"file": "small_arm.urdf", "lock": {"mount": 0}}}, "urdf.lock.mount: joint 'mount' is fixed"),
    ({"urdf": {"file": "small_arm.urdf", "lock": {"slide": True}}}, "urdf.lock.slide: expected a finite number"),
    ({"urdf": {"file": "small_arm.urdf"}, "coordinates": []}, "coordinates: not allowed together with 'urdf'"),
    ({"urdf": {"file": "small_arm.urdf"}, "coordinates_extra": {"nothing": {}}},
     "coordinates_extra.nothing: no joint of that name"),
    ({"urdf": {"file": "small_arm.urdf"}, "coordinates_extra": {"finger_b": {}}},
     "coordinates_extra.finger_b: not a coordinate"),
    ({"urdf": {"file": "small_arm.urdf"}, "coordinates_extra": {"slide": {"viscous": 1}}},
     "coordinates_extra.slide.viscous: unknown key"),
    ({"urdf": {"file": "small_arm.urdf"}, "unknown_bodies": ["base_link"]},
     "unknown_bodies[0]: 'base_link' is fixed to the base"),
    ({"urdf": {"file": "small_arm.urdf"}, "unknown_bodies": ["indicator_link"]},
     "unknown_bodies[0]: 'indicator_link': dropped (massless)"),
])
def test_bad_urdf_documents(doc, start):
    assert _problem(doc).startswith(start)


def test_mimic_of_a_locked_joint_is_fixed():
    d = expand_urdf({"urdf": {"file": "small_arm.urdf", "lock": {"finger_a": 0.2}}}, DATA)
    assert "finger_a" not in [c["name"] for c in d["coordinates"]]
    assert [b["name"] for b in d["bodies"]][-1] == "hand_1"   # both fingers merged into the hand
    validate(d)


def _write(tmp_path, body: str) -> Path:
    p = tmp_path / "r.urdf"
    p.write_text(f'<robot name="r"><link name="a"/>{body}</robot>')
    return p


_INERTIAL = '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>'


@pytest.mark.parametrize("body, start", [
    # a massless link moved by a joint, carrying another moving link
    ('<joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint><link name="b"/>'
     f'<joint name="j2" type="continuous"><parent link="b"/><child link="c"/></joint><link name="c">{_INERTIAL}</link>',
     "urdf: link 'b' (moved by joint 'j1') has no mass but carries moving links"),
    # a coordinate that moves only a massless link
    (f'<joint name="j1" type="continuous"><parent link="a"/><child link="b"/></joint><link name="b">{_INERTIAL}</link>'
     '<joint name="j2" type="continuous"><parent link="b"/><child link="c"/></joint><link name="c"/>',
     "urdf: joint 'j2' moves only massless links"),
    (f'<joint name="j1" type="floating"><parent link="a"/><child link="b"/></joint><link name="b">{_INERTIAL}</link>',
     "urdf: joint 'j1' is of type 'floating', which is not supported"),
    (f'<joint name="j1" type="continuous"><parent link="a"/><child link="b"/><mimic joint="zz"/></joint>'
     f'<link name="b">{_INERTIAL}</link>',
     "urdf: joint 'j1' mimics an undefined joint 'zz'"),
    ('<link name="b"/>', "urdf: the URDF has 2 root links"),
])
def test_bad_urdf_files(tmp_path, body, start):
    p = _write(tmp_path, body)
    assert _problem({"urdf": {"file": str(p)}}, tmp_path).startswith(start)


@pytest.mark.parametrize("text, start", [
    ('<robot name="x"><link name="a"><joint>', "urdf.file: cannot parse"),        # truncated
    ("not xml", "urdf.file: cannot parse"),
    ('<sdf version="1.6"/>', "urdf.file: "),
    ('<robot name="x"><link/></robot>', "urdf.file: cannot parse"),
])
def test_malformed_urdf(tmp_path, text, start):
    (tmp_path / "r.urdf").write_text(text)
    msg = _problem({"urdf": {"file": "r.urdf"}}, tmp_path)
    assert msg.startswith(start) and "r.urdf" in msg


def test_massless_link_in_a_fixed_chain_only_carries_its_frame(tmp_path):
    p = _write(tmp_path,
               '<joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
               '<limit lower="-1" upper="1" effort="3" velocity="1"/></joint>'
               f'<link name="b">{_INERTIAL}</link>'
               '<joint name="f" type="fixed"><parent link="b"/><child link="m"/><origin xyz="0 0 1" rpy="0 0 1"/></joint>'
               '<link name="m"/>'
               '<joint name="j2" type="prismatic"><parent link="m"/><child link="c"/><origin xyz="1 0 0"/>'
               '<limit lower="0" upper="1" effort="3" velocity="1"/></joint>'
               f'<link name="c">{_INERTIAL}</link>')
    d = expand_urdf({"urdf": {"file": "r.urdf"}}, tmp_path)
    (b, c) = d["bodies"]
    assert c["parent"] == "b"
    assert_close(c["joint"]["origin"]["xyz"], [np.cos(1), np.sin(1), 1], tol=1e-15)
    assert_close(c["joint"]["origin"]["rpy"], [0, 0, 1], tol=1e-15)
    assert c["joint"]["axis"] == [1.0, 0.0, 0.0]                 # URDF default axis
    validate(d)
