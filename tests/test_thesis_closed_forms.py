"""The symbolic model against closed forms typed in by hand from the thesis.

W. Li, *Adaptive Control of Robot Motion*, MIT 1990 (text in
``/work/shared/thesis``):

* the four-bar semi-direct-drive arm of §3.4.1-3.4.2 (eq. 3-19, 3-20, the C
  matrix of §3.4.1, eq. 3-21), ``robots/fourbar_arm.yaml``;
* the two-link arm with gravity of §2.2D (eq. 2-10), ``robots/two_link_gravity.yaml``;
* the one-link robot of §2.4 (eq. 2-11), ``robots/one_link.yaml``;
* first-principles identities of the regressors (eq. 3-4, §3.6A, eq. 6-4 to 6-6)
  on every ``robots/*.yaml``.

Nothing here is computed by the project code except the quantities under test;
the closed forms, the parameter maps and the standard-parameter vectors are
written out by hand from the YAML numbers.
"""
from __future__ import annotations

import zlib
from functools import partial, lru_cache
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

try:  # rootdir on sys.path (python -m pytest)
    from tests import helpers
except ImportError:  # pragma: no cover
    import helpers

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
TOL = 1e-12
N_STATES = 20


@lru_cache(maxsize=None)
def model_of(name: str):
    return build_model(load(ROBOTS / f"{name}.yaml"))


assert_close = partial(helpers.assert_close, tol=TOL)
ev, vec = helpers.ev, helpers.vec






def pi_from(model, values: dict) -> np.ndarray:
    """Full standard-parameter vector from a {name: value} dict (missing names -> 0)."""
    names = [p.name for p in model.params]
    unknown_names = set(values) - set(names)
    assert not unknown_names, f"not standard parameters of {model.robot.name}: {unknown_names}"
    return np.array([float(values.get(n, 0.0)) for n in names])


def a_of(model, pi):
    """Model base parameters of a standard-parameter vector: a = K pi[unknown]."""
    return model.base.K_array() @ np.asarray(pi)[model.base.unknown]


def random_state(rng, n):
    return (rng.uniform(-np.pi, np.pi, n), rng.uniform(-2, 2, n),
            rng.uniform(-2, 2, n), rng.uniform(-3, 3, n))


# =============================================================================
# 1. The four-bar arm (thesis §3.4.1, eq. 3-19 to 3-21)
# =============================================================================
L1 = 0.37      # inner link length (YAML constant l1)
RA = 0.06      # crank radius (YAML constant r_a)
LOAD_AT = np.array([0.3, -0.17])   # payload origin in link2's frame (YAML payloads[0].origin)

#: physical parameters of robots/fourbar_arm.yaml, typed in by hand:
#: name -> (mass, com in body frame (x, y), inertia about the com)
FOURBAR_NOMINAL = {
    "link1": (0.9, (0.12, 0.0), 0.0231396),
    "crank": (0.3, (0.0, 0.0), 0.0065184),
    "link2": (0.6, (0.04, -0.056), 0.006),
    "coupler": (0.1, (0.18, 0.002), 0.00114),
    "load": (0.2, (0.0, 0.0), 0.0005),
}


def fourbar_thesis_a(phys: dict) -> np.ndarray:
    """Eq. 3-20 adapted to the geometry of ``robots/fourbar_arm.yaml``.

    Derivation (absolute angles q1, q2; e(t) = (cos t, sin t), e'(t) = (-sin t, cos t)):

    * link1 turns about the base with angle q1:            T = 1/2 J1 q1'^2,
      J1 = link1 inertia about the base (= I_c + m |c|^2).
    * crank turns about the base with angle q2 + pi:       T = 1/2 Jb q2'^2,
      Jb = crank inertia about the base.  Its first moment does not enter (it
      rotates about a fixed pivot in the horizontal plane).
    * link2 (+ load, rigidly fixed to it) has its frame at the elbow
      p_e = l1 e(q1), angle q2.  With m2 its mass, (X2, Y2) = m2 * com its first
      moment about the elbow in link2's axes and J2 its inertia about the elbow,
      T = 1/2 m2 l1^2 q1'^2 + 1/2 J2 q2'^2 + m2 v_e . (w x R(q2) c)
        = ... + l1 q1' q2' (X2 c21 - Y2 s21).
    * coupler: frame at the crank pin p_a = -r_a e(q2), angle
      (q2 + pi) + (q1 - q2 - pi) = q1 (parallel to link1: the parallelogram).
      With ma, (Xa, Ya) its first moment about the crank pin, Ja its inertia
      about the crank pin, v_a = -r_a q2' e'(q2), and
      e'(q2) . R(q1)(-Ya, Xa) = c21 Xa + s21 Ya, so
      T = 1/2 ma r_a^2 q2'^2 + 1/2 Ja q1'^2 - r_a q1' q2' (c21 Xa + s21 Ya).

    Summing, H = [[a1, a3 c21 + a4 s21], [a3 c21 + a4 s21, a2]] (eq. 3-19) with

        a1 = J1 + Ja + m2 l1^2
        a2 = J2 + Jb + ma r_a^2
        a3 = l1 X2 - r_a Xa
        a4 = -l1 Y2 - r_a Ya

    In the thesis' notation (eq. 3-20c,d), X2 = m2 h2 cos(delta) and
    -Y2 = m2 h2 sin(delta), i.e. delta is measured clockwise from link 2's axis
    (the YAML's link2 and load have negative y first moments); the thesis drops
    the coupler's first moment from a4 (m_a h_a r_a only appears in a3, i.e. it
    takes the coupler's centre of mass on its axis).  Here the coupler's
    Ya = 0.1 * 0.002 is kept: -r_a Ya = -1.2e-5.
    """
    m1, c1, i1 = phys["link1"]
    mb, cb, ib = phys["crank"]
    m_2, c_2, i_2 = phys["link2"]
    ma, ca_, ia = phys["coupler"]
    ml, cl, il = phys["load"]
    c1, cb, c_2, ca_, cl = map(np.asarray, (c1, cb, c_2, ca_, cl))
    J1 = i1 + m1 * c1 @ c1
    Jb = ib + mb * cb @ cb
    Ja = ia + ma * ca_ @ ca_
    Xa, Ya = ma * ca_
    # link2 + load about the elbow, in link2's axes
    cl2 = LOAD_AT + cl                      # load's centre of mass in link2's frame
    m2 = m_2 + ml
    X2, Y2 = m_2 * c_2 + ml * cl2
    J2 = i_2 + m_2 * c_2 @ c_2 + il + ml * cl2 @ cl2
    return np.array([
        J1 + Ja + m2 * L1**2,
        J2 + Jb + ma * RA**2,
        L1 * X2 - RA * Xa,
        -L1 * Y2 - RA * Ya,
    ])


def fourbar_pi(model, phys: dict) -> np.ndarray:
    """Standard parameters (m, m cx, m cy, Izz about the body-frame origin) by hand."""
    vals = {}
    for body, (m, c, izz_c) in phys.items():
        cx, cy = c
        vals.update({f"m_{body}": m, f"mx_{body}": m * cx, f"my_{body}": m * cy,
                     f"Izz_{body}": izz_c + m * (cx * cx + cy * cy)})
    return pi_from(model, vals)


def random_fourbar_phys(rng) -> dict:
    return {b: (rng.uniform(0.05, 1.5), tuple(rng.uniform(-0.25, 0.25, 2)), rng.uniform(1e-4, 0.03))
            for b in FOURBAR_NOMINAL}


def fourbar_H(q, a):
    a1, a2, a3, a4 = a
    c21, s21 = np.cos(q[1] - q[0]), np.sin(q[1] - q[0])
    h12 = a3 * c21 + a4 * s21
    return np.array([[a1, h12], [h12, a2]])


def fourbar_C(q, qd, a):
    """C of §3.4.1 (the Christoffel form; typed as printed, no typo found)."""
    _, _, a3, a4 = a
    c21, s21 = np.cos(q[1] - q[0]), np.sin(q[1] - q[0])
    return np.array([[0.0, (a4 * c21 - a3 * s21) * qd[1]],
                     [(a3 * s21 - a4 * c21) * qd[0], 0.0]])


def fourbar_Y(q, qd, qdr, qddr):
    """Y of eq. 3-21 (columns a1..a4; typed as printed, no typo found)."""
    c21, s21 = np.cos(q[1] - q[0]), np.sin(q[1] - q[0])
    Y = np.zeros((2, 4))
    Y[0, 0] = qddr[0]
    Y[0, 2] = c21 * qddr[1] - s21 * qd[1] * qdr[1]
    Y[0, 3] = s21 * qddr[1] + c21 * qd[1] * qdr[1]
    Y[1, 1] = qddr[1]
    Y[1, 2] = c21 * qddr[0] + s21 * qdr[0] * qd[0]
    Y[1, 3] = s21 * qddr[0] - c21 * qdr[0] * qd[0]
    return Y


#: derived map a_thesis = T_FOURBAR a_model.  The description declares eq. 3-20 as its
#: reference_parameters, which the model adapts, so the adapted a *is* the thesis a: T = I.
#: The automatic base set (model.base.automatic) is normalised on the pivot standard
#: parameters Izz_link1, Izz_crank, mx_link2, my_link2 (coefficient 1), so
#: a3_auto = X2 - (r_a/l1) Xa = a3/l1 and a4_auto = Y2 + (r_a/l1) Ya = -a4/l1:
#: a_thesis = T_AUTO a_auto, T_AUTO = diag(1, 1, l1, -l1)  (test_fourbar_automatic_base_map).
T_FOURBAR = np.eye(4)
T_AUTO = np.diag([1.0, 1.0, L1, -L1])


def test_fourbar_automatic_base_map():
    """The automatic base set relates to eq. 3-20 by T_AUTO = diag(1, 1, l1, -l1)."""
    model = model_of("fourbar_arm")
    auto = model.base.automatic
    assert auto is not None
    expected = np.array([0.15, 0.04, 0.03, 0.025])
    assert_close(T_AUTO @ auto.nominal, expected, what="T_AUTO a_auto(nominal)")
    rng = np.random.default_rng(5)
    for _ in range(5):
        pi = model.pi_nominal * rng.uniform(0.5, 1.5, model.pi_nominal.size)
        a_auto = auto.K_array() @ pi[auto.unknown]
        assert_close(T_AUTO @ a_auto, a_of(model, pi), what="thesis a = T_AUTO a_auto at random pi")


def test_fourbar_nominal_thesis_parameters():
    """(a) eq. 3-20 (adapted) at the YAML values gives the §3.4.1 values, and so
    does the model's nominal base-parameter vector through the derived map."""
    expected = np.array([0.15, 0.04, 0.03, 0.025])
    assert_close(fourbar_thesis_a(FOURBAR_NOMINAL), expected, what="eq. 3-20 at the YAML values")
    model = model_of("fourbar_arm")
    assert model.m == 4
    assert_close(fourbar_pi(model, FOURBAR_NOMINAL), model.pi_nominal, what="hand pi vs model pi_nominal")
    assert_close(T_FOURBAR @ model.base.nominal, expected, what="T a_model(nominal)")
    assert_close(T_FOURBAR @ a_of(model, model.pi_nominal), expected, what="T K pi_nominal")


def test_fourbar_H_C_closed_forms():
    """(b) H of eq. 3-19 and C of §3.4.1 at random states and random physical parameters."""
    model = model_of("fourbar_arm")
    rng = np.random.default_rng(31)
    for k in range(N_STATES):
        phys = FOURBAR_NOMINAL if k == 0 else random_fourbar_phys(rng)
        pi = fourbar_pi(model, phys)
        a = fourbar_thesis_a(phys)
        q, qd, _, _ = random_state(rng, 2)
        (H,) = ev(model, "H", q, pi)
        (C,) = ev(model, "C", q, qd, pi)
        (g,) = ev(model, "g", q, pi)
        (F,) = ev(model, "F", qd, pi)
        assert_close(H, fourbar_H(q, a), what=f"H (sample {k})")
        assert_close(C, fourbar_C(q, qd, a), what=f"C (sample {k})")
        assert_close(g, np.zeros((2, 1)), what="g (horizontal plane)")
        assert_close(F, np.zeros((2, 1)), what="F (no friction)")
        # eq. 3-19 itself: H qdd + C qd = tau
        qdd = rng.uniform(-3, 3, 2)
        a1, a2, a3, a4 = a
        c21, s21 = np.cos(q[1] - q[0]), np.sin(q[1] - q[0])
        tau = np.array([
            a1 * qdd[0] + (a3 * c21 + a4 * s21) * qdd[1] - (a3 * s21 - a4 * c21) * qd[1] ** 2,
            (a3 * c21 + a4 * s21) * qdd[0] + a2 * qdd[1] + (a3 * s21 - a4 * c21) * qd[0] ** 2,
        ])
        assert_close(H @ qdd + C @ qd, tau, what=f"eq. 3-19 (sample {k})")


def test_fourbar_regressor_and_base_parameter_map():
    """(c) Y of eq. 3-21 and the map between the model's base parameters and the thesis' a.

    Least squares on stacked samples solves Y_thesis T = Y_model for T; by the
    derivation in :func:`fourbar_thesis_a` T = diag(1, 1, l1, -l1) exactly (no
    column permutation: the model's a1..a4 are in the thesis' order), i.e.

        a1_thesis = a1_model,  a2_thesis = a2_model,
        a3_thesis = l1 a3_model,  a4_thesis = -l1 a4_model.
    """
    model = model_of("fourbar_arm")
    rng = np.random.default_rng(32)
    Ym_rows, Yt_rows = [], []
    for _ in range(40):
        q, qd, qdr, qddr = random_state(rng, 2)
        Ym, tau0 = ev(model, "Y", q, qd, qdr, qddr)
        assert_close(tau0, np.zeros((2, 1)), what="tau0 (all inertial parameters unknown, no friction)")
        Yt = fourbar_Y(q, qd, qdr, qddr)
        Ym_rows.append(Ym)
        Yt_rows.append(Yt)
        # Y a + tau0 = Y_thesis a_thesis at the nominal values
        assert_close(Ym @ model.base.nominal + vec(tau0), Yt @ np.array([0.15, 0.04, 0.03, 0.025]),
                     what="Y a + tau0 vs Y_thesis a_thesis")
    Ym_all, Yt_all = np.vstack(Ym_rows), np.vstack(Yt_rows)
    T, *_ = np.linalg.lstsq(Yt_all, Ym_all, rcond=None)
    assert_close(Yt_all @ T, Ym_all, what="Y_model spanned by Y_thesis")
    assert_close(T, T_FOURBAR, what="fitted map T")
    assert abs(np.linalg.det(T)) > 1e-3
    # the same map relates the parameter vectors at random physical parameters
    for _ in range(10):
        phys = random_fourbar_phys(rng)
        pi = fourbar_pi(model, phys)
        a_model = a_of(model, pi)
        assert_close(T_FOURBAR @ a_model, fourbar_thesis_a(phys), what="a_thesis = T a_model")
        q, qd, qdr, qddr = random_state(rng, 2)
        (H,) = ev(model, "H", q, pi)
        (C,) = ev(model, "C", q, qd, pi)
        Ym, tau0 = ev(model, "Y", q, qd, qdr, qddr)
        lhs = H @ qddr + C @ qdr
        assert_close(Ym @ a_model + vec(tau0), lhs, what="Y a(pi) = H qddr + C qdr")
        assert_close(fourbar_Y(q, qd, qdr, qddr) @ fourbar_thesis_a(phys), lhs, what="Y_thesis a_thesis")


# =============================================================================
# 2. The two-link arm with gravity (thesis §2.2D, eq. 2-10)
# =============================================================================
TL_L1, TL_LC1, TL_LC2, GRAV = 1.0, 0.5, 0.5, 9.81
TL_NOMINAL = (1.0, 1.0, 0.0833333333333, 0.0833333333333)   # m1, m2, I1, I2 of the YAML


def two_link_pi(model, m1, m2, I1, I2):
    """Standard parameters by hand: (m, m lc, 0, I + m lc^2) per link, no friction."""
    return pi_from(model, {
        "m_link1": m1, "mx_link1": m1 * TL_LC1, "my_link1": 0.0, "Izz_link1": I1 + m1 * TL_LC1**2,
        "m_link2": m2, "mx_link2": m2 * TL_LC2, "my_link2": 0.0, "Izz_link2": I2 + m2 * TL_LC2**2,
    })


def two_link_closed_form(q, qd, m1, m2, I1, I2):
    l1, lc1, lc2, g = TL_L1, TL_LC1, TL_LC2, GRAV
    q1, q2 = q
    H11 = m1 * lc1**2 + I1 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(q2)) + I2
    H22 = m2 * lc2**2 + I2
    H12 = m2 * l1 * lc2 * np.cos(q2) + m2 * lc2**2 + I2
    h = m2 * l1 * lc2 * np.sin(q2)
    H = np.array([[H11, H12], [H12, H22]])
    C = np.array([[-h * qd[1], -h * qd[0] - h * qd[1]], [h * qd[0], 0.0]])
    gv = np.array([m1 * lc1 * g * np.cos(q1) + m2 * g * (lc2 * np.cos(q1 + q2) + l1 * np.cos(q1)),
                   m2 * lc2 * g * np.cos(q1 + q2)])
    return H, C, gv


def test_two_link_eq_2_10():
    """H, h, C and g of eq. 2-10 at random states and random (m1, m2, I1, I2)."""
    model = model_of("two_link_gravity")
    rng = np.random.default_rng(21)
    for k in range(N_STATES):
        phys = TL_NOMINAL if k == 0 else tuple(rng.uniform([0.1, 0.1, 0.001, 0.001], [10, 10, 1, 1]))
        pi = two_link_pi(model, *phys)
        if k == 0:
            assert_close(pi, model.pi_nominal, what="hand pi vs model pi_nominal")
        q, qd, qdr, qddr = random_state(rng, 2)
        H, C, gv = two_link_closed_form(q, qd, *phys)
        assert_close(ev(model, "H", q, pi)[0], H, what=f"H (sample {k})")
        assert_close(ev(model, "C", q, qd, pi)[0], C, what=f"C (sample {k})")
        assert_close(vec(ev(model, "g", q, pi)[0]), gv, what=f"g (sample {k})")
        assert_close(vec(ev(model, "F", qd, pi)[0]), np.zeros(2), what="F")
        # the regressor at these parameters
        Y, tau0 = ev(model, "Y", q, qd, qdr, qddr)
        assert_close(Y @ a_of(model, pi) + vec(tau0), H @ qddr + C @ qdr + gv, tol=1e-11,
                     what=f"Y a(pi) + tau0 (sample {k})")


#: derived: with v = (a3 + l1^2 a1, a2, a4, m1 lc1 + m2 l1) (thesis a of §2.2D),
#: the model's base parameters are a_model = P v with the permutation P below:
#: a_model = (a3 + l1^2 a1, m1 lc1 + m2 l1, a4, a2).
# The description declares v as its reference_parameters, which the model adapts: a = v (P = I).
# The automatic base set is the permutation TL_P_AUTO v.
TL_P = np.eye(4)
TL_P_AUTO = np.array([[1.0, 0, 0, 0],
                      [0, 0, 0, 1],
                      [0, 0, 1, 0],
                      [0, 1, 0, 0]])


def test_two_link_base_parameters():
    """Four base parameters, an invertible linear function of
    v = (a3 + l1^2 a1, a2, a4, m1 lc1 + m2 l1) with the thesis' a1 = m2, a2 = m2 lc2,
    a3 = I1 + m1 lc1^2, a4 = I2 + m2 lc2^2.

    The thesis' four parameters do not parametrize all of eq. 2-10: g1 contains
    m1 lc1 g cos q1, which is none of a1..a4 (nor a combination of them), so with
    gravity the minimal set needs m1 lc1 + m2 l1 instead of a1 = m2 alone; and
    a1 and a3 only ever enter as a3 + l1^2 a1 (H11), so they are not separately
    identifiable.  The count stays four.
    """
    model = model_of("two_link_gravity")
    assert model.m == 4
    rng = np.random.default_rng(22)
    A, V = [], []
    for k in range(30):
        m1, m2, I1, I2 = TL_NOMINAL if k == 0 else rng.uniform([0.1, 0.1, 0.001, 0.001], [10, 10, 1, 1])
        a1, a2, a3, a4 = m2, m2 * TL_LC2, I1 + m1 * TL_LC1**2, I2 + m2 * TL_LC2**2
        v = np.array([a3 + TL_L1**2 * a1, a2, a4, m1 * TL_LC1 + m2 * TL_L1])
        A.append(a_of(model, two_link_pi(model, m1, m2, I1, I2)))
        V.append(v)
        if k == 0:
            assert_close(model.base.nominal, A[-1], what="base.nominal vs K pi_nominal")
    A, V = np.array(A), np.array(V)
    M, *_ = np.linalg.lstsq(V, A, rcond=None)     # A = V M  <=>  a_model = M^T v
    M = M.T
    assert_close(V @ M.T, A, tol=1e-11, what="a_model linear in v")
    assert abs(np.linalg.det(M)) > 1e-6, "map is not invertible"
    assert_close(M, TL_P, tol=1e-10, what="derived map a_model = P v")
    # and exactly, on the model's readable base-parameter expressions
    m1, m2, I1, I2 = sp.symbols("m1 m2 I1 I2")
    l1, lc1, lc2 = sp.Integer(1), sp.Rational(1, 2), sp.Rational(1, 2)
    v = sp.Matrix([I1 + m1 * lc1**2 + l1**2 * m2, m2 * lc2, I2 + m2 * lc2**2, m1 * lc1 + m2 * l1])
    expected = sp.Matrix(TL_P.astype(int).tolist()) * v
    for k, (e, x) in enumerate(zip(model.base.expressions, expected)):
        assert sp.expand(e - x) == 0, f"a{k + 1}: {e} != {x}"
    expected = sp.Matrix(TL_P_AUTO.astype(int).tolist()) * v
    for k, (e, x) in enumerate(zip(model.base.automatic.expressions, expected)):
        assert sp.expand(e - x) == 0, f"automatic a{k + 1}: {e} != {x}"


# =============================================================================
# 3. The one-link robot (thesis §2.4, eq. 2-11)
# =============================================================================
def test_one_link_eq_2_11():
    """m q'' = tau with m = Izz_c + m_link c^2 (0.0208333333333 + 1.0 * 0.25^2); C = 0, g = 0."""
    model = model_of("one_link")
    rng = np.random.default_rng(11)
    m_eq = 0.0208333333333 + 1.0 * 0.25**2
    assert model.m == 1
    assert_close(model.base.nominal, [m_eq], what="base parameter = eq. 2-11 m")
    for k in range(N_STATES):
        if k == 0:
            mass, c, izz, pi = 1.0, 0.25, 0.0208333333333, model.pi_nominal
            mm = m_eq
        else:
            mass, c, izz = rng.uniform(0.1, 5), rng.uniform(-0.5, 0.5), rng.uniform(1e-3, 0.1)
            pi = pi_from(model, {"m_link": mass, "mx_link": mass * c, "Izz_link": izz + mass * c * c})
            mm = izz + mass * c * c
        q, qd, qdr, qddr = random_state(rng, 1)
        assert_close(ev(model, "H", q, pi)[0], [[mm]], what="H")
        assert_close(ev(model, "C", q, qd, pi)[0], [[0.0]], what="C")
        assert_close(ev(model, "g", q, pi)[0], [[0.0]], what="g")
        Y, tau0 = ev(model, "Y", q, qd, qdr, qddr)
        assert_close(Y, [qddr], what="Y = qddr")
        assert_close(Y @ a_of(model, pi) + vec(tau0), mm * qddr, what="Y a")


# =============================================================================
# 4. Regressor identities from first principles, every robot
# =============================================================================
ALL_ROBOTS = sorted(p.stem for p in ROBOTS.glob("*.yaml"))


def dynamics(model, q, qd, pi):
    (H,) = ev(model, "H", q, pi)
    (C,) = ev(model, "C", q, qd, pi)
    return H, C, vec(ev(model, "g", q, pi)[0]), vec(ev(model, "F", qd, pi)[0])


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_regressor_identities(name):
    """At pi_nominal and random states:
    Y a + tau0 = H qddr + C qdr + g + F;  Ym a + tau0 = the same with qddr - lam (qd - qdr);
    Y1 a + tau0 = H qdd + C qd + g + F."""
    model = model_of(name)
    pi, a = model.pi_nominal, model.base.nominal
    n = model.n
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    assert_close(a_of(model, pi), a, what="base.nominal = K pi_nominal[unknown]")
    for k in range(N_STATES):
        q, qd, qdr, qddr = random_state(rng, n)
        qdd = rng.uniform(-3, 3, n)
        lam = rng.uniform(0.5, 20)
        H, C, g, F = dynamics(model, q, qd, pi)
        scale = 1 + np.max(np.abs(H))
        Y, tau0 = ev(model, "Y", q, qd, qdr, qddr)
        assert Y.shape == (n, model.m)
        assert_close(Y @ a + vec(tau0), H @ qddr + C @ qdr + g + F, tol=TOL * scale, what=f"{name}: Y")
        Ym, tau0m = ev(model, "Ym", q, qd, qdr, qddr, lam)
        ref = H @ (qddr - lam * (qd - qdr)) + C @ qdr + g + F
        assert_close(Ym @ a + vec(tau0m), ref, tol=TOL * scale * (1 + lam), what=f"{name}: Ym")
        Y1, tau01 = ev(model, "Y1", q, qd, qdd)
        assert_close(Y1 @ a + vec(tau01), H @ qdd + C @ qd + g + F, tol=TOL * scale, what=f"{name}: Y1")


def _trajectory(rng, n):
    q0, A = rng.uniform(-np.pi, np.pi, n), rng.uniform(0.3, 1.5, n)
    w, ph = rng.uniform(0.5, 3.0, n), rng.uniform(-np.pi, np.pi, n)
    q = lambda t: q0 + A * np.sin(w * t + ph)                  # noqa: E731
    qd = lambda t: A * w * np.cos(w * t + ph)                  # noqa: E731
    qdd = lambda t: -A * w * w * np.sin(w * t + ph)            # noqa: E731
    return q, qd, qdd


@pytest.mark.parametrize("name", ALL_ROBOTS)
def test_momentum_regressor_identity(name):
    """d/dt(Yp a + p0) + Yb a + b0 = Y1 a + tau0 along trajectories (eq. 6-5),
    with the time derivative by a 4th-order central difference; also separately
    for the unknown part (a) and for the known part (p0, b0, tau0), and
    Yp a + p0 = H qd, Yb a + b0 = -C^T qd + g + F."""
    model = model_of(name)
    a, pi, n = model.base.nominal, model.pi_nominal, model.n
    rng = np.random.default_rng(zlib.crc32(name.encode()) + 1)
    h = 1e-4
    for _ in range(8):
        q, qd, qdd = _trajectory(rng, n)
        t = rng.uniform(0, 5)

        def Yp_at(s):
            Yp, p0 = ev(model, "Yp", q(s), qd(s))
            return Yp, vec(p0)

        (Ypm2, p0m2), (Ypm1, p0m1), (Ypp1, p0p1), (Ypp2, p0p2) = (Yp_at(t + k * h) for k in (-2, -1, 1, 2))
        dYp = (-Ypp2 + 8 * Ypp1 - 8 * Ypm1 + Ypm2) / (12 * h)
        dp0 = (-p0p2 + 8 * p0p1 - 8 * p0m1 + p0m2) / (12 * h)
        Yb, b0 = ev(model, "Yb", q(t), qd(t))
        Y1, tau0 = ev(model, "Y1", q(t), qd(t), qdd(t))
        b0, tau0 = vec(b0), vec(tau0)
        assert_close(dYp @ a + Yb @ a, Y1 @ a, tol=1e-6, what=f"{name}: d/dt(Yp a) + Yb a = Y1 a")
        assert_close(dp0 + b0, tau0, tol=1e-6, what=f"{name}: d/dt p0 + b0 = tau0")
        H, C, g, F = dynamics(model, q(t), qd(t), pi)
        Yp, p0 = Yp_at(t)
        assert_close(Yp @ a + p0, H @ qd(t), tol=TOL * 10, what=f"{name}: Yp")
        assert_close(Yb @ a + b0, -C.T @ qd(t) + g + F, tol=TOL * 10, what=f"{name}: Yb")
