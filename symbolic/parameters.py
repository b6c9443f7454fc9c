"""Standard (barycentric) inertial parameters and friction coefficients.

The dynamics are linear in the *standard parameters* of each rigid body
(thesis §2.2C): mass m, first moments m·c (3) and the inertia tensor about the
body-frame origin I_o = I_c + m(cᵀc·E − c cᵀ) (6) — ten in space; for a planar
robot only (m, m·cx, m·cy, Izz_o) enter the dynamics, four per body.  Friction
adds f_v and f_c per coordinate.  Each standard parameter is kept as a SymPy
expression in the physical quantities of the description (for readable base
parameters) with its nominal value, and is *unknown* when it depends on a
declared parameter or its body says ``unknown: true``.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from . import expressions as ex
from .description import BodyData, Robot
from .kinematics import SYMPY_FUNCS, sympy_constants

SPATIAL = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
PLANAR = ("m", "mx", "my", "Izz")


@dataclass
class StandardParameter:
    name: str            # e.g. "mx_link2", C-identifier friendly
    owner: str           # body or coordinate name
    kind: str            # one of SPATIAL, or "fv"/"fc"
    expr: sp.Expr        # in physical symbols (declared parameters / per-body unknowns)
    nominal: float
    unknown: bool


def _body_standard(body: BodyData, env, planar: bool):
    m = ex.evaluate(body.mass, env, SYMPY_FUNCS, sp.Rational)
    c = sp.Matrix([ex.evaluate(v, env, SYMPY_FUNCS, sp.Rational) for v in body.com])
    Ic = sp.Matrix(3, 3, lambda i, j: ex.evaluate(body.inertia[i][j], env, SYMPY_FUNCS, sp.Rational))
    Io = Ic + m * ((c.T * c)[0, 0] * sp.eye(3) - c * c.T)
    vals = {"m": m, "mx": m * c[0], "my": m * c[1], "mz": m * c[2],
            "Ixx": Io[0, 0], "Ixy": Io[0, 1], "Ixz": Io[0, 2],
            "Iyy": Io[1, 1], "Iyz": Io[1, 2], "Izz": Io[2, 2]}
    return {k: sp.expand(vals[k]) for k in (PLANAR if planar else SPATIAL)}


def standard_parameters(robot: Robot) -> list[StandardParameter]:
    """All standard parameters: bodies in tree order, then friction per coordinate."""
    consts = sympy_constants(robot)
    psyms = {k: sp.Symbol(k) for k in robot.parameters}
    env = {**consts, **psyms}
    nominal = {psyms[k]: sp.Float(p.nominal, 17) for k, p in robot.parameters.items()}
    out: list[StandardParameter] = []
    for body in robot.bodies:
        for kind, expr in _body_standard(body, env, robot.planar).items():
            nom = float(expr.subs(nominal))
            name = f"{kind}_{body.name}"
            if body.unknown:
                out.append(StandardParameter(name, body.name, kind, sp.Symbol(name), nom, True))
            else:
                out.append(StandardParameter(name, body.name, kind, expr, nom, bool(expr.free_symbols)))
    for coord in robot.coordinates:
        for kind, node in (("fv", coord.viscous), ("fc", coord.coulomb)):
            expr = sp.expand(ex.evaluate(node, env, SYMPY_FUNCS, sp.Rational))
            out.append(StandardParameter(f"{kind}_{coord.name}", coord.name, kind, expr,
                                         float(expr.subs(nominal)), bool(expr.free_symbols)))
    return out

