"""Self-check of the two independent dynamics oracles in ``tests/oracle``.

The numpy Newton-Euler oracle and the Pinocchio-built model must agree to
1e-10 on random serial and tree robots, and both must reproduce the textbook
closed-form dynamics of a planar two-link arm.
"""

from functools import partial

import numpy as np
import pinocchio as pin
import pytest

try:  # rootdir on sys.path (python -m pytest)
    from tests import helpers
except ImportError:  # pragma: no cover
    import helpers

try:  # rootdir on sys.path (python -m pytest, or tests/ is a package)
    from tests.oracle import newton_euler as ne
    from tests.oracle import pinocchio_model as pm
except ImportError:  # pragma: no cover - plain `pytest` with rootdir-less sys.path
    from oracle import newton_euler as ne
    from oracle import pinocchio_model as pm

TOL = 1e-10


assert_close = partial(helpers.assert_close, tol=TOL)


def to_pin(x, pos):
    """spec-ordered vector -> Pinocchio velocity ordering (see pm.spec_to_model_index)."""
    out = np.empty(len(pos))
    out[pos] = x
    return out


# --------------------------------------------------------------------------
# random robots
# --------------------------------------------------------------------------
def random_rotation(rng):
    qv = rng.normal(size=4)
    qv /= np.linalg.norm(qv)
    w, x, y, z = qv
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def random_inertia(rng, mass):
    # principal second moments of a mass distribution a, b, c > 0 give principal
    # inertias (b+c, a+c, a+b): positive definite and strictly triangle-satisfying
    a, b, c = mass * rng.uniform(0.002, 0.05, size=3)
    principal = np.array([b + c, a + c, a + b])
    R = random_rotation(rng)
    inertia = R @ np.diag(principal) @ R.T
    inertia = 0.5 * (inertia + inertia.T)
    ev = np.linalg.eigvalsh(inertia)
    assert ev.min() > 0
    assert ev[0] + ev[1] > ev[2] and ev[0] + ev[2] > ev[1] and ev[1] + ev[2] > ev[0]
    return inertia


def random_axis(rng):
    u = rng.uniform()
    if u < 0.15:  # exercise Pinocchio's aligned joint types (+x/+y/+z)
        e = np.zeros(3)
        e[rng.integers(3)] = 1.0
        return e
    if u < 0.25:  # negative coordinate axis -> unaligned joint type
        e = np.zeros(3)
        e[rng.integers(3)] = -1.0
        return e
    a = rng.normal(size=3)
    return a / np.linalg.norm(a)


def random_spec(seed, n, tree):
    rng = np.random.default_rng(seed)
    joints = []
    for i in range(n):
        parent = int(rng.integers(-1, i)) if (tree and i > 0) else i - 1
        mass = float(rng.uniform(0.3, 4.0))
        joints.append(
            {
                "parent": parent,
                "xyz": rng.uniform(-0.5, 0.5, size=3).tolist(),
                "rpy": rng.uniform(-np.pi, np.pi, size=3).tolist(),
                "axis": random_axis(rng).tolist(),
                "type": "revolute" if rng.uniform() < 0.65 else "prismatic",
                "mass": mass,
                "com": rng.uniform(-0.25, 0.25, size=3).tolist(),
                "inertia": random_inertia(rng, mass).tolist(),
            }
        )
    u = rng.uniform()
    if u < 0.15:
        gravity = [0.0, 0.0, 0.0]
    elif u < 0.4:
        gravity = [0.0, 0.0, -9.81]
    else:
        d = rng.normal(size=3)
        gravity = (9.81 * d / np.linalg.norm(d)).tolist()
    return {"gravity": gravity, "joints": joints}


def random_state(rng, n):
    return (
        rng.uniform(-np.pi, np.pi, size=n),
        rng.uniform(-2.0, 2.0, size=n),
        rng.uniform(-3.0, 3.0, size=n),
    )


CASES = [(seed, n, tree) for seed, (n, tree) in enumerate(
    [(n, False) for n in range(1, 8)] + [(n, True) for n in range(2, 8)] + [(7, False), (7, True), (5, True)]
)]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"seed{c[0]}-n{c[1]}-{'tree' if c[2] else 'serial'}")
def robot(request):
    seed, n, tree = request.param
    spec = random_spec(1000 + seed, n, tree)
    model = pm.build_model(spec)
    rng = np.random.default_rng(5000 + seed)
    states = [random_state(rng, n) for _ in range(2)]
    return spec, model, states


# --------------------------------------------------------------------------
# newton_euler vs pinocchio on random robots
# --------------------------------------------------------------------------
def test_forward_kinematics(robot):
    spec, model, states = robot
    for q, _, _ in states:
        for (R1, p1), (R2, p2) in zip(ne.forward_kinematics(spec, q), pm.forward_kinematics(model, q)):
            assert_close(R1, R2, what="R")
            assert_close(p1, p2, what="p")
            assert_close(R1.T @ R1, np.eye(3), what="orthonormal")


def test_rnea_mass_gravity_coriolis(robot):
    spec, model, states = robot
    for q, qd, qdd in states:
        assert_close(ne.rnea(spec, q, qd, qdd), pm.rnea(model, q, qd, qdd), what="rnea")
        H = ne.mass_matrix(spec, q)
        Hp = pm.mass_matrix(model, q)
        assert_close(H, Hp, what="H")
        assert_close(H, H.T, what="H symmetric")
        assert np.linalg.eigvalsh(0.5 * (H + H.T)).min() > 0
        g = ne.gravity_torque(spec, q)
        assert_close(g, pm.gravity_torque(model, q), what="g")
        cqd = ne.coriolis_vector(spec, q, qd)
        assert_close(cqd, pm.coriolis_matrix(model, q, qd) @ qd, what="C qd (pin C)")
        data = model.createData()
        pos = pm.spec_to_model_index(model)
        nle = pin.nonLinearEffects(model, data, to_pin(q, pos), to_pin(qd, pos))[pos]
        assert_close(cqd + g, nle, what="C qd + g")
        # H qdd + C qd + g == rnea
        assert_close(H @ qdd + cqd + g, pm.rnea(model, q, qd, qdd), what="decomposition")


def test_mass_matrix_partials_vs_pinocchio_rnea_derivatives(robot):
    """Complex-step dH/dq_k checked against Pinocchio's analytic RNEA derivatives:
    with zero gravity and zero velocity, d(H(q) a)/dq_k = dH/dq_k a."""
    spec, model, states = robot
    model0 = pm.build_model(dict(spec, gravity=[0.0, 0.0, 0.0]))
    data0 = model0.createData()
    n = model.nv
    pos = pm.spec_to_model_index(model0)
    for q, qd, qdd in states:
        D = ne.mass_matrix_partials(spec, q)
        dtau_dq, _, _ = pin.computeRNEADerivatives(model0, data0, to_pin(q, pos), np.zeros(n), to_pin(qdd, pos))
        dtau_dq = dtau_dq[np.ix_(pos, pos)]
        assert_close(np.einsum("kij,j->ik", D, qdd), dtau_dq, what="dH/dq a")
        assert_close(ne.mass_matrix_dot(spec, q, qd), np.einsum("kij,k->ij", D, qd), what="Hdot")


def test_christoffel_coriolis(robot):
    spec, model, states = robot
    for q, qd, _ in states:
        C = ne.christoffel_coriolis_matrix(spec, q, qd)
        Cp = pm.coriolis_matrix(model, q, qd)
        assert_close(C, Cp, what="Christoffel C vs pin")
        assert_close(C @ qd, ne.coriolis_vector(spec, q, qd), what="C qd")
        Hdot = ne.mass_matrix_dot(spec, q, qd)
        N = Hdot - 2 * C
        assert_close(N, -N.T, what="Hdot - 2C skew (numpy C)")
        Np = Hdot - 2 * Cp
        assert_close(Np, -Np.T, what="Hdot - 2C skew (pin C)")
        # Christoffel C is linear in qd and Hdot = C + C^T
        assert_close(Hdot, C + C.T, what="Hdot = C + C^T")


def test_slotine_li(robot):
    spec, model, states = robot
    rng = np.random.default_rng(7)
    n = model.nv
    for q, qd, qdd in states:
        qd_r = rng.uniform(-2, 2, size=n)
        qdd_r = rng.uniform(-3, 3, size=n)
        tau = ne.slotine_li_torque(spec, q, qd, qd_r, qdd_r)
        ref = (
            pm.mass_matrix(model, q) @ qdd_r
            + pm.coriolis_matrix(model, q, qd) @ qd_r
            + pm.gravity_torque(model, q)
        )
        assert_close(tau, ref, what="slotine-li")
        assert_close(ne.slotine_li_torque(spec, q, qd, qd, qdd), pm.rnea(model, q, qd, qdd), what="slotine-li reduces to rnea")


def test_regressor(robot):
    spec, model, states = robot
    pi = pm.dynamic_parameters(model)
    assert pi.shape == (10 * model.nv,)
    for q, qd, qdd in states:
        Y = pm.regressor(model, q, qd, qdd)
        assert Y.shape == (model.nv, 10 * model.nv)
        assert_close(Y @ pi, ne.rnea(spec, q, qd, qdd), what="Y pi == rnea (numpy)")
        assert_close(Y @ pi, pm.rnea(model, q, qd, qdd), what="Y pi == rnea (pin)")


def test_dynamic_parameter_ordering(robot):
    """[m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about the joint origin."""
    spec, model, _ = robot
    pi = pm.dynamic_parameters(model).reshape(-1, 10)
    for i, js in enumerate(spec["joints"]):
        m = js["mass"]
        c = np.asarray(js["com"])
        Io = np.asarray(js["inertia"]) + m * (c @ c * np.eye(3) - np.outer(c, c))
        expected = [m, *(m * c), Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]]
        assert_close(pi[i], np.array(expected), tol=1e-12, what=f"params body {i}")
        jid = int(pm.spec_to_model_index(model)[i]) + 1
        assert model.names[jid] == f"joint_{i}"
        assert_close(pi[i], model.inertias[jid].toDynamicParameters(), tol=0.0, what="stacking")


def test_joint_types_used():
    """The generator exercises aligned and unaligned Pinocchio joint types."""
    names = set()
    for seed, n, tree in CASES:
        model = pm.build_model(random_spec(1000 + seed, n, tree))
        names |= {model.joints[j].shortname() for j in range(1, model.njoints)}
    assert {"JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"} <= names
    assert names & {"JointModelRX", "JointModelRY", "JointModelRZ"}
    assert names & {"JointModelPX", "JointModelPY", "JointModelPZ"}


def test_non_depth_first_tree_ordering():
    """Topological but non-depth-first spec order (parents [-1, -1, 0, 1, 0]):
    build_model reorders depth-first so that Pinocchio's CRBA is valid, and the
    wrappers map back to spec order."""
    spec = random_spec(4242, 5, False)
    for j, par in zip(spec["joints"], [-1, -1, 0, 1, 0]):
        j["parent"] = par
    model = pm.build_model(spec)
    pos = pm.spec_to_model_index(model)
    assert list(pos) == [0, 3, 1, 4, 2]
    assert [model.names[int(k) + 1] for k in pos] == [f"joint_{i}" for i in range(5)]
    rng = np.random.default_rng(1)
    q, qd, qdd = random_state(rng, 5)
    H = ne.mass_matrix(spec, q)
    assert_close(pm.mass_matrix(model, q), H, what="H")
    assert abs(H[0, 2]) > 1e-3 and abs(H[1, 3]) > 1e-3  # ancestor couplings present
    assert_close(H[0, 1], 0.0, what="separate branches decouple")
    assert_close(pm.coriolis_matrix(model, q, qd), ne.christoffel_coriolis_matrix(spec, q, qd), what="C")
    assert_close(pm.rnea(model, q, qd, qdd), ne.rnea(spec, q, qd, qdd), what="rnea")
    # a depth-first spec keeps the identity mapping
    model_dfs = pm.build_model(random_spec(1010, 5, False))
    assert list(pm.spec_to_model_index(model_dfs)) == list(range(5))


def test_rnea_complex_step_consistency():
    """rnea is analytic: complex-step d tau/d qd_k equals the Pinocchio derivative."""
    spec = random_spec(77, 5, True)
    model = pm.build_model(spec)
    data = model.createData()
    rng = np.random.default_rng(77)
    q, qd, qdd = random_state(rng, 5)
    pos = pm.spec_to_model_index(model)
    _, dtau_dv, _ = pin.computeRNEADerivatives(model, data, to_pin(q, pos), to_pin(qd, pos), to_pin(qdd, pos))
    dtau_dv = dtau_dv[np.ix_(pos, pos)]
    h = 1e-30
    for k in range(5):
        qdc = qd.astype(complex)
        qdc[k] += 1j * h
        col = ne.rnea(spec, q, qdc, qdd).imag / h
        assert_close(col, dtau_dv[:, k], what="dtau/dqd")


# --------------------------------------------------------------------------
# hand-derived planar two-link arm
# --------------------------------------------------------------------------
def two_link_spec(m1, m2, l1, lc1, lc2, I1, I2, g):
    def inertia(Izz):
        return [[0.3 * Izz + 0.01, 0.0, 0.0], [0.0, 0.7 * Izz + 0.02, 0.0], [0.0, 0.0, Izz]]

    return {
        "gravity": [0.0, -g, 0.0],
        "joints": [
            {"parent": -1, "xyz": [0.0, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
             "type": "revolute", "mass": m1, "com": [lc1, 0.0, 0.0], "inertia": inertia(I1)},
            {"parent": 0, "xyz": [l1, 0.0, 0.0], "rpy": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
             "type": "revolute", "mass": m2, "com": [lc2, 0.0, 0.0], "inertia": inertia(I2)},
        ],
    }


@pytest.mark.parametrize("seed", range(5))
def test_planar_two_link_closed_form(seed):
    rng = np.random.default_rng(seed)
    m1, m2 = rng.uniform(0.5, 3.0, size=2)
    l1 = rng.uniform(0.3, 1.2)
    lc1, lc2 = rng.uniform(0.1, 0.6, size=2)
    I1, I2 = rng.uniform(0.01, 0.2, size=2)
    g = 9.81
    spec = two_link_spec(m1, m2, l1, lc1, lc2, I1, I2, g)
    model = pm.build_model(spec)
    q1, q2 = rng.uniform(-np.pi, np.pi, size=2)
    qd1, qd2 = rng.uniform(-2, 2, size=2)
    q = np.array([q1, q2])
    qd = np.array([qd1, qd2])
    qdd = rng.uniform(-3, 3, size=2)

    # textbook closed forms
    H11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(q2)) + I2
    H12 = m2 * l1 * lc2 * np.cos(q2) + m2 * lc2**2 + I2
    H22 = m2 * lc2**2 + I2
    H = np.array([[H11, H12], [H12, H22]])
    h = m2 * l1 * lc2 * np.sin(q2)
    C = np.array([[-h * qd2, -h * (qd1 + qd2)], [h * qd1, 0.0]])
    g1 = m1 * lc1 * g * np.cos(q1) + m2 * g * (lc2 * np.cos(q1 + q2) + l1 * np.cos(q1))
    g2 = m2 * lc2 * g * np.cos(q1 + q2)
    gv = np.array([g1, g2])
    tau = H @ qdd + C @ qd + gv

    assert_close(ne.mass_matrix(spec, q), H, what="numpy H")
    assert_close(ne.christoffel_coriolis_matrix(spec, q, qd), C, what="numpy C")
    assert_close(ne.gravity_torque(spec, q), gv, what="numpy g")
    assert_close(ne.coriolis_vector(spec, q, qd), C @ qd, what="numpy C qd")
    assert_close(ne.rnea(spec, q, qd, qdd), tau, what="numpy rnea")

    assert_close(pm.mass_matrix(model, q), H, what="pin H")
    assert_close(pm.coriolis_matrix(model, q, qd), C, what="pin C")
    assert_close(pm.gravity_torque(model, q), gv, what="pin g")
    assert_close(pm.rnea(model, q, qd, qdd), tau, what="pin rnea")
    Y = pm.regressor(model, q, qd, qdd)
    assert_close(Y @ pm.dynamic_parameters(model), tau, what="pin regressor")

    # end-effector position of the elbow from forward kinematics
    R2, p2 = ne.forward_kinematics(spec, q)[1]
    assert_close(p2, [l1 * np.cos(q1), l1 * np.sin(q1), 0.0], what="elbow position")
    assert_close(R2[:2, 0], [np.cos(q1 + q2), np.sin(q1 + q2)], what="link-2 direction")
