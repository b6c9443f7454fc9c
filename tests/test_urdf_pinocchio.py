"""URDF arms against Pinocchio: H, C (Pinocchio's computeCoriolisMatrix is the
Christoffel C), g, the regressor at q̇_r = q̇, the Slotine–Li torque — and the generated C.

The bundled Panda and UR5 (with their unknown payloads appended to the Pinocchio model at the
same placement) and two arms that are *not* bundled (UR10, xArm7) are compared at random
states to 1e-10 (relative to the largest entry).  For the non-bundled ones the compiled
generated C (plant kernels and the Slotine–Li controller) is compared as well, and, with an
unknown payload at a rotated placement, the adaptive step (τ(â) for random payloads and the
gradient update's Yᵀs, with Y regressed from Pinocchio's torques alone).
"""
import importlib.metadata as md
import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from roboadapt.codegen.generate import write_sources
from roboadapt.codegen.laws import c_name
from roboadapt.runtime.binding import Controller, Plant
from roboadapt.runtime.build import build_shared, load as load_lib
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]


def share(rel):
    d = md.distribution("example-robot-data")
    for f in d.files:
        if str(f).endswith("share/example-robot-data/robots/" + rel):
            return Path(d.locate_file(f))
    raise FileNotFoundError(rel)


def pin_model(urdf, lock=(), payload=None):
    model = pin.buildModelFromUrdf(str(urdf))
    if lock:
        ids = [model.getJointId(j) for j in lock]
        model = pin.buildReducedModel(model, ids, pin.neutral(model))
    if payload is not None:
        frame, xyz, mass, com, inertia = payload
        f = model.frames[model.getFrameId(frame)]
        placement = f.placement * pin.SE3(np.eye(3), np.asarray(xyz, dtype=float))
        model.appendBodyToJoint(f.parentJoint, pin.Inertia(mass, np.asarray(com, dtype=float),
                                                           np.asarray(inertia, dtype=float)), placement)
    return model


def order(model, robot):
    """Index of each of our coordinates in Pinocchio's q (joints sorted differently)."""
    idx = []
    for name in robot.coordinate_names:
        jid = next(i for i, j in enumerate(model.names) if j.replace("-", "_") == name)
        idx.append(model.joints[jid].idx_q)
    return np.array(idx)


def friction(robot, qd):
    fv = np.array([float(c.viscous[1]) if c.viscous[0] == "num" else 0.0 for c in robot.coordinates])
    fc = np.array([float(c.coulomb[1]) if c.coulomb[0] == "num" else 0.0 for c in robot.coordinates])
    return fv * qd + fc * np.sign(qd)


CASES = {
    "panda": (ROOT / "robots" / "panda.yaml", "panda_description/urdf/panda.urdf",
              ("panda_finger_joint1", "panda_finger_joint2"),
              ("panda_hand", [0, 0, 0.1], 1.5, [0.01, 0.0, 0.05], np.diag([0.004, 0.004, 0.002]))),
    "ur5": (ROOT / "robots" / "ur5.yaml", "ur_description/urdf/ur5_robot.urdf", (),
            ("wrist_3_link", [0, 0.1, 0], 2.0, [0.0, 0.03, 0.0], np.diag([0.005, 0.004, 0.005]))),
    "ur10": (None, "ur_description/urdf/ur10_robot.urdf", (), None),
    "xarm7": (None, "xarm_description/urdf/xarm7.urdf", (), None),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request, tmp_path_factory):
    yaml_path, rel, lock, payload = CASES[request.param]
    if yaml_path is None:   # a non-bundled arm: a description written here, links known
        yaml_path = tmp_path_factory.mktemp(request.param) / f"{request.param}.yaml"
        yaml_path.write_text(textwrap.dedent(f"""\
            name: {request.param}
            urdf: {{package: example-robot-data, path: robots/{rel}}}
            unknown_bodies: []
            """))
    robot = load(yaml_path)
    model = build_model(robot)
    pm = pin_model(share(rel), lock, payload)
    return request.param, robot, model, pm, order(pm, robot)


def close(a, b, tol=1e-10):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.abs(a - b).max() <= tol * max(1.0, np.abs(b).max())


def test_dynamics_match_pinocchio(case):
    name, robot, model, pm, idx = case
    data = pm.createData()
    rng = np.random.default_rng(11)
    n = robot.n
    H, C, g, Y1, th = (model.function(k) for k in ("H", "C", "g", "Y1", "tau_hat"))
    pi = model.pi_nominal
    for _ in range(10):
        q, qd, qdr, qddr, qdd = rng.uniform(-2, 2, n), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
        Q, V, VR, AR, A = (np.zeros(pm.nq) for _ in range(5))
        Q[idx], V[idx], VR[idx], AR[idx], A[idx] = q, qd, qdr, qddr, qdd
        Hp = pin.crba(pm, data, Q)
        Hp = np.triu(Hp) + np.triu(Hp, 1).T
        Cp = pin.computeCoriolisMatrix(pm, data, Q, V)
        gp = pin.computeGeneralizedGravity(pm, data, Q)
        sel = np.ix_(idx, idx)
        assert close(np.array(H(q, pi)), Hp[sel]), name
        assert close(np.array(C(q, qd, pi)), Cp[sel]), name
        assert close(np.array(g(q, pi)).ravel(), gp[idx]), name
        # the regressor at q̇_r = q̇ (eq. 6-4) reproduces Pinocchio's inverse dynamics
        Y, t0 = Y1(q, qd, qdd)
        tau = np.array(Y) @ model.base.nominal + np.array(t0).ravel()
        assert close(tau, pin.rnea(pm, data, Q, V, A)[idx] + friction(robot, qd)), name
        # the Slotine–Li torque H q̈_r + C q̇_r + g (+ friction) of the generated kernels
        sl = (Hp @ AR + Cp @ VR + gp)[idx] + friction(robot, qd)
        assert close(np.array(th(q, qd, qdr, qddr, model.base.nominal)).ravel(), sl), name


@pytest.mark.parametrize("arm", ["ur10", "xarm7"])
def test_generated_c_matches_pinocchio_on_unbundled_arm(arm, tmp_path):
    _, rel, lock, payload = CASES[arm]
    yaml_path = tmp_path / f"{arm}.yaml"
    yaml_path.write_text(f"name: {arm}\nurdf: {{package: example-robot-data, path: robots/{rel}}}\n")
    robot = load(yaml_path)
    model = build_model(robot)
    out = tmp_path / "gen"
    write_sources(model, [("slotine-li", "none")], out)
    lib = load_lib(build_shared(out, arm))
    pm = pin_model(share(rel), lock, payload)
    data, idx, n = pm.createData(), order(pm, robot), robot.n
    plant = Plant(lib, arm, n, model.pi_nominal)
    lam = 7.0
    ctrl = Controller(lib, c_name(arm, "slotine-li", "none"),
                      {"dt": 0.001, "Kd": 2.0 * np.eye(n), "Lambda": lam * np.eye(n)}, np.zeros(max(model.m, 1)))
    rng = np.random.default_rng(5)
    for k in range(10):
        q, qd, tau = rng.uniform(-2, 2, n), rng.normal(size=n), rng.normal(size=n) * 5
        Q, V, T = (np.zeros(pm.nq) for _ in range(3))
        Q[idx], V[idx], T[idx] = q, qd, tau - friction(robot, qd)
        assert close(plant.accel(q, qd, tau), pin.aba(pm, data, Q, V, T)[idx], 1e-9)
        # the controller (no unknowns: â is empty, the law is the known-parameter Slotine–Li)
        q_d, qd_d, qdd_d = rng.uniform(-2, 2, n), rng.normal(size=n), rng.normal(size=n)
        tau_c = ctrl.step(k * 0.001, q, qd, q_d, qd_d, qdd_d)
        qdr, qddr = qd_d - lam * (q - q_d), qdd_d - lam * (qd - qd_d)
        VR, AR = np.zeros(pm.nq), np.zeros(pm.nq)
        VR[idx], AR[idx] = qdr, qddr
        Hp = pin.crba(pm, data, Q)
        Hp = np.triu(Hp) + np.triu(Hp, 1).T
        ref = (Hp @ AR + pin.computeCoriolisMatrix(pm, data, Q, V) @ VR
               + pin.computeGeneralizedGravity(pm, data, Q))[idx] + friction(robot, qd) - 2.0 * (qd - qdr)
        assert close(tau_c, ref), (arm, k)


UNBUNDLED_PAYLOAD = {"ur10": "wrist_3_link", "xarm7": "link7"}


def standard_of(mass, com, Ic):
    """Our standard parameters of a body in its own frame: m, m·c, I about the frame origin."""
    c = np.asarray(com, dtype=float)
    Io = Ic + mass * (c @ c * np.eye(3) - np.outer(c, c))
    return {"m": mass, "mx": mass * c[0], "my": mass * c[1], "mz": mass * c[2], "Ixx": Io[0, 0],
            "Ixy": Io[0, 1], "Ixz": Io[0, 2], "Iyy": Io[1, 1], "Iyz": Io[1, 2], "Izz": Io[2, 2]}


def random_body(rng):
    """A physically consistent random payload: m, c, and a rotated diagonal inertia obeying the
    triangle inequality."""
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    d = rng.uniform(0.002, 0.01, 3)
    d[2] = min(d[2], d[0] + d[1] - 1e-4)
    return rng.uniform(0.5, 4.0), rng.uniform(-0.05, 0.05, 3), R @ np.diag(d) @ R.T


@pytest.mark.parametrize("arm", ["ur10", "xarm7"])
def test_generated_adaptive_step_matches_pinocchio_on_unbundled_arm(arm, tmp_path):
    """An unbundled arm with an unknown ten-parameter payload at a rotated, offset placement:
    the generated Slotine–Li τ(â) equals Pinocchio's H q̈_r + C q̇_r + g − K_d s for random
    physical payloads (so every regressor column, at q̇_r ≠ q̇), and one gradient step gives
    â − Δ Γ Yᵀs with Y obtained from Pinocchio alone (by regressing its torque on the payload's
    standard parameters)."""
    _, rel, lock, _ = CASES[arm]
    xyz, rpy = [0.02, -0.03, 0.07], [0.3, -0.2, 0.5]
    yaml_path = tmp_path / f"{arm}.yaml"
    yaml_path.write_text(textwrap.dedent(f"""\
        name: {arm}
        urdf: {{package: example-robot-data, path: robots/{rel}}}
        payloads:
          - name: load
            body: {UNBUNDLED_PAYLOAD[arm]}
            origin: {{xyz: {xyz}, rpy: {rpy}}}
            mass: 1.0
            com: [0.0, 0.0, 0.02]
            inertia: {{ixx: 0.004, iyy: 0.004, izz: 0.003}}
            unknown: true
        """))
    robot = load(yaml_path)
    model = build_model(robot)
    assert model.m == 10
    K = model.base.K_array()
    kinds = [model.params[i].kind for i in model.base.unknown]
    out = tmp_path / "gen"
    write_sources(model, [("slotine-li", "gradient")], out)
    lib = load_lib(build_shared(out, arm))
    n, dt, lam, kd, gamma = robot.n, 0.001, 7.0, 2.0, 0.05
    pm0 = pin_model(share(rel), lock)
    frame = pm0.frames[pm0.getFrameId(UNBUNDLED_PAYLOAD[arm])]
    placement = frame.placement * pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.asarray(xyz, dtype=float))
    idx = order(pm0, robot)
    rng = np.random.default_rng(17)

    def pin_law(body, Q, V, VR, AR):
        pm = pin_model(share(rel), lock)
        pm.appendBodyToJoint(frame.parentJoint, pin.Inertia(body[0], body[1], body[2]), placement)
        data = pm.createData()
        Hp = pin.crba(pm, data, Q)
        Hp = np.triu(Hp) + np.triu(Hp, 1).T
        return (Hp @ AR + pin.computeCoriolisMatrix(pm, data, Q, V) @ VR + pin.computeGeneralizedGravity(pm, data, Q))

    for k in range(3):
        q, qd = rng.uniform(-2, 2, n), rng.normal(size=n)
        q_d, qd_d, qdd_d = rng.uniform(-2, 2, n), rng.normal(size=n), rng.normal(size=n)
        qdr, qddr = qd_d - lam * (q - q_d), qdd_d - lam * (qd - qd_d)
        s = qd - qdr
        Q, V, VR, AR = (np.zeros(pm0.nq) for _ in range(4))
        Q[idx], V[idx], VR[idx], AR[idx] = q, qd, qdr, qddr
        # Pinocchio's torque is affine in the payload's standard parameters: regress Y_U on 14 payloads
        bodies = [random_body(rng) for _ in range(14)]
        PI = np.array([[standard_of(*b)[kd_] for kd_ in kinds] for b in bodies])
        TAU = np.array([pin_law(b, Q, V, VR, AR)[idx] for b in bodies])
        coef, *_ = np.linalg.lstsq(np.hstack([PI, np.ones((len(bodies), 1))]), TAU, rcond=None)
        Y_U = coef[:-1].T                                   # n × 10, in our payload-frame parameters
        Y_B = Y_U @ np.linalg.inv(K)                        # τ = Y_U π_U = Y_B a with a = K π_U
        for body in bodies[:2]:
            a = K @ np.array([standard_of(*body)[kd_] for kd_ in kinds])
            ctrl = Controller(lib, c_name(arm, "slotine-li", "gradient"),
                              {"dt": dt, "Kd": kd * np.eye(n), "Lambda": lam * np.eye(n), "Gamma": gamma * np.eye(10)}, a)
            tau_c = ctrl.step(k * dt, q, qd, q_d, qd_d, qdd_d)
            ref = pin_law(body, Q, V, VR, AR)[idx] + friction(robot, qd) - kd * s
            assert close(tau_c, ref), (arm, k)
            assert np.allclose(ctrl.estimates, a - dt * gamma * (Y_B.T @ s), rtol=0, atol=1e-10 * max(1, np.abs(a).max())), \
                (arm, k, ctrl.estimates - (a - dt * gamma * (Y_B.T @ s)))
