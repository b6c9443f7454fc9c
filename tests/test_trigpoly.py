"""The exact normal-form engine: true identities reduce to 0, false ones do not."""
import casadi as ca
import numpy as np
import pytest

from roboadapt.symbolic.trigpoly import NotExact, function_normal_forms


def nf(expr, q, *others, angles=True):
    ins = [q, *others]
    fn = ca.Function("f", ins, [expr], ["q"] + [f"x{i}" for i in range(len(others))], ["r"])
    _, (polys,) = function_normal_forms(fn, {"q": angles})
    return polys


q = ca.SX.sym("q", 3)


@pytest.mark.parametrize("expr", [
    ca.cos(2 * q[0]) - (ca.cos(q[0]) ** 2 - ca.sin(q[0]) ** 2),
    ca.sin(q[0] + q[1]) - (ca.sin(q[0]) * ca.cos(q[1]) + ca.cos(q[0]) * ca.sin(q[1])),
    ca.cos(3 * q[2]) - (4 * ca.cos(q[2]) ** 3 - 3 * ca.cos(q[2])),
    ca.cos(q[1] - q[0]) * ca.cos(q[0]) - ca.sin(q[1] - q[0]) * ca.sin(q[0]) - ca.cos(q[1]),
    (ca.sin(q[0]) ** 2) * ca.cos(q[1]) - ca.cos(q[1]) + ca.cos(q[0]) ** 2 * ca.cos(q[1]),
    ca.sin(-2 * q[0] + q[2]) - (ca.sin(q[2]) * ca.cos(2 * q[0]) - ca.cos(q[2]) * ca.sin(2 * q[0])),
])
def test_identities(expr):
    # numerically zero (sanity of the test itself) and exactly zero in the ring
    assert abs(float(ca.Function("v", [q], [expr])(np.array([0.3, -1.1, 2.0])))) < 1e-13
    assert all(p == 0 for p in nf(ca.vec(expr), q))


def test_float_rounding_is_not_identity():
    # 0.1 * 3 != 0.3 in binary floating point: the engine must see the difference, not hide it
    x = ca.SX.sym("x")
    fn = ca.Function("f", [q, x], [0.1 * x * 3 - 0.3 * x], ["q", "x"], ["r"])
    _, (polys,) = function_normal_forms(fn, {"q": True})
    assert polys[0] != 0


@pytest.mark.parametrize("expr", [
    ca.cos(q[0]) ** 2 - ca.sin(q[0]) ** 2 - 1,
    ca.sin(q[0] + q[1]) - ca.sin(q[0]) - ca.sin(q[1]),
    ca.cos(q[0]) * ca.cos(q[1]) - ca.cos(q[0] + q[1]),
    ca.cos(q[0]) + 1e-15,
])
def test_non_identities(expr):
    polys = nf(ca.vec(expr), q)
    assert any(p != 0 for p in polys)


def test_sign_is_a_free_variable():
    qd = ca.SX.sym("qd", 2)
    fn = ca.Function("f", [q, qd], [ca.vertcat(ca.sign(qd[0]) * 2 - 2 * ca.sign(qd[0]),
                                               ca.sign(qd[0]) - ca.sign(qd[1]))], ["q", "qd"], ["r"])
    _, (polys,) = function_normal_forms(fn, {"q": True})
    assert polys[0] == 0 and polys[1] != 0


@pytest.mark.parametrize("expr", [ca.sqrt(q[0]), ca.tan(q[0]), ca.cos(0.5 * q[0]), ca.cos(q[0] * q[1]),
                                  1 / ca.cos(q[0])])
def test_outside_fragment_raises(expr):
    with pytest.raises(NotExact):
        nf(ca.vec(expr), q)


def test_constant_inputs_are_exact():
    from fractions import Fraction
    k = ca.SX.sym("kappa", 2)
    x = ca.SX.sym("x")
    # l1^2 computed from the symbol equals the exact square of 37/100
    fn = ca.Function("f", [q, x, k], [k[0] * k[0] * x - k[1] * x], ["q", "x", "kappa"], ["r"])
    from roboadapt.symbolic.trigpoly import TrigRing, normal_forms
    tr = TrigRing(fn, {"q": True}, {"kappa": [Fraction(37, 100), Fraction(1369, 10000)]})
    assert normal_forms(fn, tr)[0][0] == 0
