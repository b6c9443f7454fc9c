"""Serial arms written with Denavit-Hartenberg rows against the independent oracles.

``robots/planar_3link.yaml`` (modified DH) and ``robots/spatial_elbow.yaml``
(standard DH, with a payload) are transcribed BY HAND into the neutral oracle
spec of :mod:`tests.oracle.newton_euler` (URDF-like joints: body frame i =
parent frame . Trans(xyz) . Rot(rpy) . Rot(axis, q_i)); the symbolic model's
H, C qd, g, the Slotine-Li torque, the full Christoffel matrix C and the
regressor are compared with the numpy Newton-Euler oracle and with Pinocchio.
"""
from __future__ import annotations

from functools import partial, lru_cache
from pathlib import Path

import numpy as np
import pytest

from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

try:  # rootdir on sys.path (python -m pytest)
    from tests import helpers
except ImportError:  # pragma: no cover
    import helpers

try:  # rootdir on sys.path (python -m pytest)
    from tests.oracle import newton_euler as ne
    from tests.oracle import pinocchio_model as pm
except ImportError:  # pragma: no cover
    from oracle import newton_euler as ne
    from oracle import pinocchio_model as pm

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
TOL = 1e-10
N_STATES = 20


assert_close = partial(helpers.assert_close, tol=TOL)
ev, vec = helpers.ev, helpers.vec






def Rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def parallel_axis(m, c, Ic, point):
    """Inertia about ``point`` of a body of mass m, com c, inertia Ic about its com."""
    d = np.asarray(c, float) - np.asarray(point, float)
    return np.asarray(Ic, float) + m * (d @ d * np.eye(3) - np.outer(d, d))


def joint(parent, xyz, rpy, mass, com, inertia):
    return {"parent": parent, "xyz": list(xyz), "rpy": list(rpy), "axis": [0.0, 0.0, 1.0],
            "type": "revolute", "mass": float(mass), "com": list(map(float, com)),
            "inertia": np.asarray(inertia, float).tolist()}


# -----------------------------------------------------------------------------
# planar_3link: modified DH, T_i = Rx(alpha) Tx(a) Rz(theta) Tz(d) with alpha = d = 0,
# i.e. T_i = Tx(a_i) Rz(q_i): the oracle joint i sits at (a_i, 0, 0) of the parent
# frame, turns about z, and the DH frame i IS the oracle body frame (no re-expression).
# -----------------------------------------------------------------------------
def planar_3link_physical():
    """(mass, com (x, y), Izz about the com) per link, from the YAML."""
    return [(2.0, (0.25, 0.0), 0.045), (1.5, (0.2, 0.01), 0.022), (0.8, (0.15, 0.0), 0.006)]


A_PLANAR = (0.0, 0.5, 0.4)   # modified-DH a of each row: 0, l1, l2


def planar_3link_spec(phys):
    joints = []
    for i, ((m, (cx, cy), izz), a) in enumerate(zip(phys, A_PLANAR)):
        # Ixx, Iyy do not enter a planar arm with parallel z axes; any valid values do
        inertia = np.diag([0.6 * izz, 0.5 * izz, izz])
        joints.append(joint(i - 1, (a, 0.0, 0.0), (0.0, 0.0, 0.0), m, (cx, cy, 0.0), inertia))
    return {"gravity": [0.0, -9.81, 0.0], "joints": joints}


def planar_3link_pi(model, phys, fc3=0.0, fv3=0.0):
    vals = {}
    for i, (m, (cx, cy), izz) in enumerate(phys, start=1):
        b = f"link{i}"
        vals.update({f"m_{b}": m, f"mx_{b}": m * cx, f"my_{b}": m * cy,
                     f"Izz_{b}": izz + m * (cx * cx + cy * cy)})
    vals.update({"fv_q3": fv3, "fc_q3": fc3})
    names = [p.name for p in model.params]
    assert set(vals) <= set(names)
    return np.array([vals.get(n, 0.0) for n in names])


# -----------------------------------------------------------------------------
# spatial_elbow: standard DH, T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), body i's
# frame = DH frame i (at the distal joint).  Joint i turns about z of DH frame i-1,
# so the oracle's body frame for joint i is O_i = DH_{i-1} . Rz(q_i), and
#     DH_i = O_i . M_i,  M_i = Tz(d_i) Tx(a_i) Rx(alpha_i) = (R = Rx(alpha_i), p = (a_i, 0, d_i)),
#     O_{i+1} = O_i . M_i . Rz(q_{i+1}).
# Hence oracle joint i+1 has xyz = (a_i, 0, d_i), rpy = (alpha_i, 0, 0) in O_i, and
# body i's inertial data must be re-expressed in O_i: com_O = p + R com, I_O = R I R^T.
#   row 1: theta q1, d d1 = 0.3, a 0,        alpha pi/2
#   row 2: theta q2, d 0,        a a2 = 0.4, alpha 0
#   row 3: theta q3, d 0,        a a3 = 0.35, alpha 0
# -----------------------------------------------------------------------------
SPATIAL_DH = [(0.3, 0.0, np.pi / 2), (0.0, 0.4, 0.0), (0.0, 0.35, 0.0)]   # (d, a, alpha)


def spatial_elbow_physical():
    """(mass, com, inertia about the com) in each DH frame, from the YAML; the tool
    (a payload fixed to the forearm, origin at the forearm frame origin, no rotation)
    listed separately."""
    base_link = (3.0, [0.0, -0.1, 0.0], np.diag([0.02, 0.015, 0.02]))
    upper_arm = (2.0, [-0.2, 0.0, 0.01], np.array([[0.004, 0.001, 0], [0.001, 0.03, 0], [0, 0, 0.03]]))
    forearm = (1.2, [-0.17, 0.0, 0.0], np.diag([0.002, 0.014, 0.014]))
    tool = (0.5, [0.03, 0.0, 0.0], np.diag([0.0005, 0.0005, 0.0005]))
    return [base_link, upper_arm, forearm, tool]


def merge(b1, b2):
    """One rigid body from two (same frame): total mass, combined com, inertia about it."""
    (m1, c1, I1), (m2, c2, I2) = b1, b2
    c1, c2 = np.asarray(c1, float), np.asarray(c2, float)
    m = m1 + m2
    c = (m1 * c1 + m2 * c2) / m
    return m, c, parallel_axis(m1, c1, I1, c) + parallel_axis(m2, c2, I2, c)


def spatial_elbow_spec(phys):
    base_link, upper_arm, forearm, tool = phys
    bodies = [base_link, upper_arm, merge(forearm, tool)]
    joints = []
    prev_xyz, prev_rpy = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)   # joint 1: O_1 = base . Rz(q1)
    for i, ((m, c, I), (d, a, alpha)) in enumerate(zip(bodies, SPATIAL_DH)):
        R, p = Rx(alpha), np.array([a, 0.0, d])             # M_i = DH_i seen from O_i
        com_O = p + R @ np.asarray(c, float)
        I_O = R @ I @ R.T
        joints.append(joint(i - 1, prev_xyz, prev_rpy, m, com_O, I_O))
        prev_xyz, prev_rpy = (a, 0.0, d), (alpha, 0.0, 0.0)
    return {"gravity": [0.0, 0.0, -9.81], "joints": joints}


def spatial_standard(m, c, Ic):
    """m, m c, inertia about the body-frame origin (body axes), by the parallel-axis theorem."""
    Io = parallel_axis(m, c, Ic, np.zeros(3))
    c = np.asarray(c, float)
    return {"m": m, "mx": m * c[0], "my": m * c[1], "mz": m * c[2], "Ixx": Io[0, 0], "Ixy": Io[0, 1],
            "Ixz": Io[0, 2], "Iyy": Io[1, 1], "Iyz": Io[1, 2], "Izz": Io[2, 2]}


def spatial_elbow_pi(model, phys, fv=(0.0, 0.0, 0.0)):
    vals = {}
    for body, data in zip(("base_link", "upper_arm", "forearm", "tool"), phys):
        vals.update({f"{k}_{body}": v for k, v in spatial_standard(*data).items()})
    vals.update({f"fv_q{i + 1}": f for i, f in enumerate(fv)})
    names = [p.name for p in model.params]
    assert set(vals) <= set(names)
    return np.array([vals.get(n, 0.0) for n in names])


# -----------------------------------------------------------------------------
# random physical parameters (for a second, non-nominal comparison)
# -----------------------------------------------------------------------------
def random_rotation(rng):
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.diag(R))


def random_inertia(rng, m):
    a, b, c = m * rng.uniform(0.002, 0.05, 3)
    Rt = random_rotation(rng)
    I = Rt @ np.diag([b + c, a + c, a + b]) @ Rt.T
    return 0.5 * (I + I.T)


def random_planar_phys(rng):
    return [(rng.uniform(0.2, 4), tuple(rng.uniform(-0.3, 0.3, 2)), rng.uniform(1e-3, 0.1)) for _ in range(3)]


def random_spatial_phys(rng):
    out = []
    for _ in range(4):
        m = rng.uniform(0.2, 4)
        out.append((m, rng.uniform(-0.3, 0.3, 3), random_inertia(rng, m)))
    return out


# -----------------------------------------------------------------------------
# cases
# -----------------------------------------------------------------------------
@lru_cache(maxsize=None)
def model_of(name):
    return build_model(load(ROBOTS / f"{name}.yaml"))


#: YAML friction, typed in by hand: (fv, fc) per coordinate at nominal
FRICTION = {
    "planar_3link": (np.array([0.0, 0.0, 0.05]), np.array([0.0, 0.0, 0.3])),
    "spatial_elbow": (np.array([0.1, 0.1, 0.05]), np.zeros(3)),
}


def case(name, which):
    model = model_of(name)
    if name == "planar_3link":
        phys = planar_3link_physical() if which == "nominal" else random_planar_phys(np.random.default_rng(3))
        spec = planar_3link_spec(phys)
        pi0 = planar_3link_pi(model, phys)
        pi_f = planar_3link_pi(model, phys, fc3=0.3, fv3=0.05)
    else:
        phys = spatial_elbow_physical() if which == "nominal" else random_spatial_phys(np.random.default_rng(4))
        spec = spatial_elbow_spec(phys)
        pi0 = spatial_elbow_pi(model, phys)
        pi_f = spatial_elbow_pi(model, phys, fv=(0.1, 0.1, 0.05))
    return model, spec, pi0, pi_f


CASES = [(r, w) for r in ("planar_3link", "spatial_elbow") for w in ("nominal", "random")]


@pytest.mark.parametrize("name", ["planar_3link", "spatial_elbow"])
def test_hand_pi_is_model_nominal(name):
    """The hand-built standard parameters (with the YAML friction) are the model's pi_nominal."""
    model, _, pi0, pi_f = case(name, "nominal")
    assert_close(pi_f, model.pi_nominal, tol=1e-12, what="pi_nominal")
    fv_idx = [i for i, p in enumerate(model.params) if p.kind in ("fv", "fc")]
    assert_close(pi0[fv_idx], np.zeros(len(fv_idx)), tol=0, what="friction zeroed")


@pytest.mark.parametrize("name,which", CASES, ids=[f"{r}-{w}" for r, w in CASES])
def test_dynamics_vs_oracles(name, which):
    model, spec, pi0, pi_f = case(name, which)
    pin_model = pm.build_model(spec)
    n = model.n
    rng = np.random.default_rng(100 + CASES.index((name, which)))
    for k in range(N_STATES):
        q = rng.uniform(-np.pi, np.pi, n)
        qd, qdr = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
        qdd, qddr = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
        (H,) = ev(model, "H", q, pi0)
        (C,) = ev(model, "C", q, qd, pi0)
        g = vec(ev(model, "g", q, pi0)[0])
        what = f"{name}/{which} state {k}"

        H_ne = ne.mass_matrix(spec, q)
        assert_close(H, H_ne, what=f"H vs newton_euler ({what})")
        assert_close(H, pm.mass_matrix(pin_model, q), what=f"H vs pinocchio ({what})")

        assert_close(C @ qd, ne.coriolis_vector(spec, q, qd), what=f"C qd vs newton_euler ({what})")
        C_pin = pm.coriolis_matrix(pin_model, q, qd)
        assert_close(C @ qd, C_pin @ qd, what=f"C qd vs pinocchio ({what})")
        assert_close(C, C_pin, what=f"Christoffel C vs pin.computeCoriolisMatrix ({what})")
        assert_close(C, ne.christoffel_coriolis_matrix(spec, q, qd), what=f"C vs numpy Christoffel ({what})")

        assert_close(g, ne.gravity_torque(spec, q), what=f"g vs newton_euler ({what})")
        assert_close(g, pm.gravity_torque(pin_model, q), what=f"g vs pinocchio ({what})")

        sl = H @ qddr + C @ qdr + g
        assert_close(sl, ne.slotine_li_torque(spec, q, qd, qdr, qddr), what=f"H qddr + C qdr + g vs ne ({what})")
        sl_pin = pm.mass_matrix(pin_model, q) @ qddr + C_pin @ qdr + pm.gravity_torque(pin_model, q)
        assert_close(sl, sl_pin, what=f"H qddr + C qdr + g vs pinocchio ({what})")
        assert_close(H @ qdd + C @ qd + g, pm.rnea(pin_model, q, qd, qdd), what=f"inverse dynamics vs pin.rnea ({what})")
        assert_close(H @ qdd + C @ qd + g, ne.rnea(spec, q, qd, qdd), what=f"inverse dynamics vs ne.rnea ({what})")

        # with the YAML friction: the model's F and, at nominal, the regressor Y a + tau0
        fv, fc = FRICTION[name]
        friction = fv * qd + fc * np.sign(qd)
        assert_close(vec(ev(model, "F", qd, pi_f)[0]), friction, what=f"F ({what})")
        (Hf,) = ev(model, "H", q, pi_f)
        (Cf,) = ev(model, "C", q, qd, pi_f)
        tau_f = Hf @ qddr + Cf @ qdr + vec(ev(model, "g", q, pi_f)[0]) + vec(ev(model, "F", qd, pi_f)[0])
        assert_close(tau_f, sl_pin + friction, what=f"slotine-li + friction vs pinocchio ({what})")
        a = model.base.K_array() @ pi_f[model.base.unknown]
        if which == "nominal":
            assert_close(a, model.base.nominal, tol=1e-12, what="base nominal")
        Y, tau0 = ev(model, "Y", q, qd, qdr, qddr)
        assert_close(Y @ a + vec(tau0), sl_pin + friction, what=f"Y a + tau0 vs pinocchio + friction ({what})")


def test_spatial_elbow_spec_numbers():
    """The re-expressed inertial data, worked out by hand:
    base_link in O_1 = DH_0 . Rz(q1): Rx(pi/2) maps y -> z, so com (0, -0.1, 0) + (0, 0, d1)
    -> (0, 0, 0.2) and diag(0.02, 0.015, 0.02) -> diag(0.02, 0.02, 0.015);
    forearm + tool: m = 1.7, com x = (1.2 (-0.17) + 0.5 (0.03)) / 1.7 = -0.189/1.7 in DH_3,
    + a3 = 0.35 in O_3; Iyy = Izz = 0.014 + 0.0005 + (1.2 * 0.5 / 1.7) 0.2^2, Ixx = 0.0025."""
    spec = spatial_elbow_spec(spatial_elbow_physical())
    j0, j1, j2 = spec["joints"]
    assert_close(j0["com"], [0, 0, 0.2], tol=1e-15)
    assert_close(j0["inertia"], np.diag([0.02, 0.02, 0.015]), tol=1e-15)
    assert_close(j1["xyz"], [0, 0, 0.3], tol=0)
    assert_close(j1["rpy"], [np.pi / 2, 0, 0], tol=0)
    assert_close(j1["com"], [0.2, 0, 0.01], tol=1e-15)
    assert_close(j2["xyz"], [0.4, 0, 0], tol=0)
    assert j2["mass"] == pytest.approx(1.7, abs=1e-15)
    assert_close(j2["com"], [0.35 - 0.189 / 1.7, 0, 0], tol=1e-15)
    iyy = 0.014 + 0.0005 + 1.2 * 0.5 / 1.7 * 0.2**2
    assert_close(j2["inertia"], np.diag([0.0025, iyy, iyy]), tol=1e-15)
