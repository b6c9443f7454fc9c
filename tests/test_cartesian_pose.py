"""Position-and-orientation tasks (UR5, 6 DOF, variant A): the orientation error over large rotations,
the geometric Jacobian against finite differences, the generated C against Python, and a 150°
initial orientation error driven to zero on the joint-space plant."""
from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from roboadapt.runtime.cartesian_control import (CompiledCartesian, ReferenceCartesian, build_library, closed_loop,
                                                 default_config)
from roboadapt.symbolic.cartesian import CartesianModel, TaskError, orientation_error, parse_task
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

ROOT = Path(__file__).resolve().parents[1]
Q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.3])


def _rod(u, th):
    u = np.asarray(u, dtype=float) / np.linalg.norm(u)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


@pytest.fixture(scope="module")
def cm():
    r = load(ROOT / "robots" / "ur5.yaml")
    return CartesianModel(build_model(r), parse_task(r, "load:pose"))


def test_orientation_error_is_the_quaternion_vector_up_to_180_degrees():
    """e_o(Rot(u, θ)) = sin(θ/2)u for θ ∈ [0, π) (Rodrigues' formula here, independent of the
    Shepperd branches), ±sin(π/2)u at exactly 180°; |e_o| grows monotonically with θ."""
    R = ca.SX.sym("R", 3, 3)
    f = ca.Function("e", [R], [orientation_error(R)])
    rng = np.random.default_rng(0)
    for th in (0.0, 1e-9, 0.3, 1.5, 2.5, 3.0, np.pi - 1e-6, np.pi):
        for _ in range(30):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            e = np.array(f(_rod(u, th))).ravel()
            exp = np.sin(th / 2) * u
            err = min(np.linalg.norm(e - exp), np.linalg.norm(e + exp)) if th == np.pi else np.linalg.norm(e - exp)
            assert err < 1e-12, (th, e, exp)
    mags = [np.linalg.norm(np.array(f(_rod([1, 2, 3], th)))) for th in np.linspace(0, np.pi, 50)]
    assert np.all(np.diff(mags) > 0)


def test_geometric_jacobian_against_finite_differences(cm):
    kin = cm.kinematics()
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(10):
        q, qd = rng.uniform(-2, 2, 6), rng.normal(size=6)
        x, J, _ = (np.array(v) for v in kin(q, qd))
        xp, xm = (np.array(kin(q + s * h * qd, qd)[0]).ravel() for s in (1, -1))
        W = (xp[3:].reshape(3, 3) - xm[3:].reshape(3, 3)) / (2 * h) @ x.ravel()[3:].reshape(3, 3).T
        assert np.allclose((J @ qd)[:3], (xp[:3] - xm[:3]) / (2 * h), atol=1e-7)
        assert np.allclose((J @ qd)[3:], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-7)


def test_pose_task_refuses_the_ring_proofs_but_not_variant_B(cm):
    """Variant B in twist form needs only a square J (tests/test_cartesian_anyn.py); the ring proofs
    need coordinates x and are refused for a pose task."""
    with pytest.raises(TaskError, match="orientation has none"):
        cm.dynamics()
    assert cm.law("b").n_in() == 11
    with pytest.raises(TaskError, match="spatial robot"):
        parse_task(load(ROOT / "robots" / "two_link_gravity.yaml"), "link2:1,0:pose")


def test_pose_C_matches_python_and_large_rotation_converges(cm):
    lib = build_library(cm, laws=("cartesian-a",))
    m = cm.model
    cfg = default_config(cm, "cartesian-a", lam=3.0, kd=10.0, gamma=0.5, mu0=0.02, w_min=0.005)
    rng = np.random.default_rng(2)
    py, c = ReferenceCartesian(cm, "cartesian-a", cfg, m.base.nominal), CompiledCartesian(lib, cm, "cartesian-a", cfg,
                                                                                          m.base.nominal)
    kin = cm.kinematics()
    for _ in range(20):
        q, qd = rng.uniform(-2, 2, 6), rng.normal(size=6)
        x = np.array(kin(q, qd)[0]).ravel()
        Rd = x[3:].reshape(3, 3) @ _rod(rng.normal(size=3), rng.uniform(0, 3.1))
        xd = np.concatenate([x[:3] + rng.normal(scale=0.05, size=3), Rd.ravel()])
        vd, ad = rng.normal(size=6), rng.normal(size=6)
        tp, tc = py.step(q, qd, xd, vd, ad), c.step(q, qd, xd, vd, ad)
        assert c.status == py.status
        assert np.allclose(tc, tp, rtol=1e-12, atol=1e-12) and np.allclose(c.a, py.a, rtol=1e-12, atol=1e-12)
    # hold the initial position, turn the tool by 150° about (1, 1, 0): the error decays to zero
    x0 = np.array(kin(Q0, np.zeros(6))[0]).ravel()
    Rd = x0[3:].reshape(3, 3) @ _rod([1.0, 1.0, 0.0], np.deg2rad(150))
    traj = lambda t: (np.concatenate([x0[:3], Rd.ravel()]), np.zeros(6), np.zeros(6))  # noqa: E731
    pi = m.pi_nominal.copy()
    pi[[p.name for p in m.params].index("m_load")] = 3.0
    ctl = CompiledCartesian(lib, cm, "cartesian-a", cfg, m.base.nominal)
    log = closed_loop(cm, ctl, traj, pi, 4.0, 1e-3, q0=Q0, every=50)
    angle = 2 * np.degrees(np.arcsin(np.minimum(1, np.linalg.norm(log.x_err[:, 3:], axis=1))))
    assert angle[0] > 149 and angle[-1] < 1.0
    assert np.linalg.norm(log.x_err[-1, :3]) < 2e-3 and np.all(log.status >= 0)
