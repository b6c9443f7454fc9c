"""Forward kinematics of the body tree, as CasADi SX expressions in q.

Each body's frame is its parent's frame composed with the body's elementary
transforms (see :mod:`roboadapt.symbolic.description`).  Rotation angles that are affine
in the coordinates with integer coefficients, ``θ = Σ nᵢqᵢ + θ₀``, are built as
``cos(Σ nᵢqᵢ)·cos θ₀ − sin(Σ nᵢqᵢ)·sin θ₀`` (and likewise for sin) with
``cos θ₀, sin θ₀`` evaluated exactly by SymPy when they are rational (θ₀ a
multiple of π/2; a decimal within 1e-12 of one, as URDF files write π/2, is
taken as that multiple) — so the graph holds no spurious ``sin(π) ≈ 1.2e-16`` and the
exact checker (:mod:`roboadapt.symbolic.trigpoly`) can work in the polynomial ring of the
cᵢ = cos qᵢ, sᵢ = sin qᵢ.  Any other relation is built as written and is then
checked by sampling only.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import casadi as ca
import numpy as np
import sympy as sp

from . import expressions as ex
from .description import Robot

SYMPY_FUNCS = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "sqrt": sp.sqrt, "exp": sp.exp, "log": sp.log,
    "asin": sp.asin, "acos": sp.acos, "atan": sp.atan, "atan2": sp.atan2, "abs": sp.Abs,
}
CASADI_FUNCS = {
    "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "sqrt": ca.sqrt, "exp": ca.exp, "log": ca.log,
    "asin": ca.asin, "acos": ca.acos, "atan": ca.atan, "atan2": ca.atan2, "abs": ca.fabs,
}


def sympy_constants(robot: Robot) -> dict[str, sp.Expr]:
    """Exact SymPy values of the description's constants (``pi`` stays π)."""
    env: dict[str, sp.Expr] = {"pi": sp.pi}
    for name, node in robot.constants.items():
        env[name] = ex.evaluate(node, env, SYMPY_FUNCS, sp.Rational)
    return env


class ConstantTable:
    """Kinematic constants as SX symbols ``kappa``, one per distinct exact value.

    Keeping lengths, offsets and the gravity vector symbolic means CasADi never
    folds them in floating point; the exact checker substitutes the exact
    rationals (``exact``), numeric functions substitute ``values``.  0 and ±1
    stay literal.
    """

    def __init__(self):
        self.symbols: list[ca.SX] = []
        self.exact: list[Fraction] = []
        self._index: dict[Fraction, int] = {}
        #: (cos, sin) index pairs of constant angles whose cosine and sine are not both rational
        #: (a URDF rpy of 0.3, a DH twist of 0.7, a tilted axis).  Their ``exact`` entries are the
        #: floats' rationals, for which cos² + sin² ≠ 1; the exact checker therefore treats each
        #: pair as a free point (c, s) of the unit circle instead (an identity proved for every
        #: angle holds for this one).
        self.circles: list[tuple[int, int]] = []
        self._circle_index: dict[float, tuple[ca.SX, ca.SX]] = {}

    def get(self, value) -> ca.SX:
        # a float is taken as the decimal it prints as (9.81 -> 981/100)
        v = value if isinstance(value, Fraction) else Fraction(repr(float(value)))
        if v in (0, 1, -1):
            return ca.SX(float(v))
        if v not in self._index:
            self._index[v] = len(self.symbols)
            self.symbols.append(ca.SX.sym(f"kappa_{len(self.symbols)}"))
            self.exact.append(v)
        return self.symbols[self._index[v]]

    def circle(self, theta: float) -> tuple[ca.SX, ca.SX]:
        """(cos θ, sin θ) of a constant angle: exact integers for multiples of π/2 (to 1e-12),
        otherwise a registered circle pair (see ``circles``)."""
        k = round(theta / (np.pi / 2))
        if abs(theta - k * np.pi / 2) < 1e-12:
            c, s = ((1, 0), (0, 1), (-1, 0), (0, -1))[k % 4]
            return ca.SX(float(c)), ca.SX(float(s))
        if -theta in self._circle_index:      # cos(−θ) = cos θ, sin(−θ) = −sin θ: the same circle point
            c, s = self._circle_index[-theta]
            return c, -s
        if theta not in self._circle_index:
            pair = []
            for v in (np.cos(theta), np.sin(theta)):
                pair.append(len(self.symbols))
                self.symbols.append(ca.SX.sym(f"kappa_{len(self.symbols)}"))
                self.exact.append(Fraction(float(v)))
            self.circles.append((pair[0], pair[1]))
            self._circle_index[theta] = (self.symbols[pair[0]], self.symbols[pair[1]])
        return self._circle_index[theta]

    def of_sympy(self, value: sp.Expr) -> ca.SX:
        if value.is_Rational:
            return self.get(Fraction(int(value.p), int(value.q)))
        return self.get(Fraction(float(value)))

    @property
    def vector(self) -> ca.SX:
        return ca.vertcat(*self.symbols) if self.symbols else ca.SX(0, 1)

    @property
    def values(self) -> list[float]:
        return [float(v) for v in self.exact]


@dataclass
class Kinematics:
    """World poses of every body: ``R[name]`` (3x3 SX) and ``p[name]`` (3x1 SX)."""
    q: ca.SX
    R: dict
    p: dict
    exact_trig: bool  # every rotation angle was affine-integer in q
    constants: ConstantTable


class _Builder:
    def __init__(self, robot: Robot, q: ca.SX, table: ConstantTable):
        self.robot = robot
        self.table = table
        self.q = q
        self.qsym = [sp.Symbol(n) for n in robot.coordinate_names]
        self.sym_env = {**sympy_constants(robot), **dict(zip(robot.coordinate_names, self.qsym))}
        self.ca_env = {"pi": float(np.pi), **robot.constant_values,
                       **{n: q[i] for i, n in enumerate(robot.coordinate_names)}}
        self.exact = True

    def const(self, node) -> ca.SX:
        return self.table.of_sympy(ex.evaluate(node, self.sym_env, SYMPY_FUNCS, sp.Rational))

    def cos_sin(self, node):
        """(cos θ, sin θ) of an angle AST as SX, exact-friendly where possible."""
        theta = sp.expand(ex.evaluate(node, self.sym_env, SYMPY_FUNCS, sp.Rational))
        coeffs = [theta.diff(s) for s in self.qsym]
        linear = all(c.is_number for c in coeffs)
        if linear and all(c.is_integer for c in coeffs):
            theta0 = sp.simplify(theta - sum(c * s for c, s in zip(coeffs, self.qsym)))
            if theta0.is_Float:   # a decimal that is a multiple of π/2 to 1e-12 (URDF's 1.5707963267948966)
                k = sp.Integer(round(float(theta0) / (np.pi / 2)))
                if abs(float(theta0) - float(k) * np.pi / 2) < 1e-12:
                    theta0 = k * sp.pi / 2
            if sp.cos(theta0).is_Rational and sp.sin(theta0).is_Rational:
                c0, s0 = self.table.of_sympy(sp.cos(theta0)), self.table.of_sympy(sp.sin(theta0))
            else:
                c0, s0 = self.table.circle(float(theta0))
            lin = sum((int(c) * self.q[i] for i, c in enumerate(coeffs) if c != 0), ca.SX(0))
            cl, sl = ca.cos(lin), ca.sin(lin)
            return cl * c0 - sl * s0, sl * c0 + cl * s0
        self.exact = False
        th = ex.evaluate(node, self.ca_env, CASADI_FUNCS, float)
        return ca.cos(th), ca.sin(th)

    def value(self, node):
        return ex.evaluate(node, self.ca_env, CASADI_FUNCS, float)


def unit_axis(axis, table: ConstantTable | None = None) -> ca.SX:
    """A unit joint axis as SX.  Axes with components in {0, ±1} are literal; any other unit
    axis is written (sin φ cos ψ, sin φ sin ψ, cos φ) with (cos, sin) of the constant angles φ,
    ψ from ``table.circle``, so that |axis|² = 1 holds exactly in the checker's ring."""
    x, y, z = (float(a) for a in axis)
    if all(v in (0.0, 1.0, -1.0) for v in (x, y, z)) or table is None:
        return ca.SX(np.array([[x], [y], [z]]))
    cf, sf = table.circle(float(np.arccos(np.clip(z, -1.0, 1.0))))
    cp, sp_ = table.circle(float(np.arctan2(y, x)))
    return ca.vertcat(sf * cp, sf * sp_, cf)


def rotation(axis, c, s, table: ConstantTable | None = None) -> ca.SX:
    """Rotation by the angle with cosine c, sine s about a unit axis (Rodrigues)."""
    x, y, z = (float(a) for a in axis)
    u = unit_axis(axis, table)
    K = ca.vertcat(ca.horzcat(0, -u[2], u[1]), ca.horzcat(u[2], 0, -u[0]), ca.horzcat(-u[1], u[0], 0))
    if (x, y, z) in ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)):
        # exact axis: write the matrix out to keep the graph small
        i = (x, y, z).index(1.0)
        j, k = (i + 1) % 3, (i + 2) % 3
        R = ca.SX.eye(3)
        R[j, j] = c
        R[k, k] = c
        R[j, k] = -s
        R[k, j] = s
        return R
    return ca.SX.eye(3) + s * K + (1 - c) * ca.mtimes(K, K)


def forward_kinematics(robot: Robot, q: ca.SX, table: ConstantTable) -> Kinematics:
    """World rotation and origin of each body frame (recursively from the base)."""
    b = _Builder(robot, q, table)
    R = {"base": ca.SX.eye(3)}
    p = {"base": ca.SX.zeros(3, 1)}
    for body in robot.bodies:  # topological order
        Rb, pb = R[body.parent], p[body.parent]
        for t in body.transforms:
            if t.kind == "xyz":
                pb = pb + ca.mtimes(Rb, ca.vertcat(*[b.const(v) for v in t.values]))
            elif t.kind == "rpy":
                (cr, sr), (cp, spp), (cy, sy) = (b.cos_sin(v) for v in t.values)
                Rrpy = ca.mtimes(ca.mtimes(rotation((0, 0, 1), cy, sy), rotation((0, 1, 0), cp, spp)),
                                 rotation((1, 0, 0), cr, sr))
                Rb = ca.mtimes(Rb, Rrpy)
            elif t.kind == "rot":
                axis, node = t.values
                c, s = b.cos_sin(node)
                Rb = ca.mtimes(Rb, rotation(axis, c, s, table))
            elif t.kind == "trans":
                axis, node = t.values
                pb = pb + ca.mtimes(Rb, ca.SX(np.array(axis, dtype=float).reshape(3, 1))) * b.value(node)
        R[body.name], p[body.name] = Rb, pb
    return Kinematics(q, R, p, b.exact, table)


def point_position(kin: Kinematics, robot: Robot, body: str, point_nodes) -> ca.SX:
    """World position of a point given in a body frame (constants only)."""
    b = _Builder(robot, kin.q, kin.constants)
    local = ca.vertcat(*[b.const(v) for v in point_nodes])
    return kin.p[body] + ca.mtimes(kin.R[body], local)
