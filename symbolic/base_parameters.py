"""Minimal (base) parameter set of the unknown part of the dynamics (thesis §2.2C).

Given the regressor columns Y_j of the unknown standard parameters π_U (in a
fixed, readable order: bodies in tree order; within a body Izz, Iyy, Ixx, Ixy,
Ixz, Iyz, mx, my, mz, m; then friction), the base parameters are found by
Gauss–Jordan elimination *over the rationals* of the coefficient matrix of the
exact normal forms (:mod:`roboadapt.symbolic.trigpoly`) of those columns: the pivot
columns B are independent, and every other column is an exact rational
combination Y_j = Σ_r K_rj Y_{B_r}.  Hence

    Y_U π_U = Y_B a,    a_r = π_{B_r} + Σ_j K_rj π_j,

a minimal set (rank = |B|) with each a_r a readable expression.  Because the
elimination is exact, the reduction is proved, not sampled.  When the regressor
leaves the exact fragment, the same elimination is done in floating point on
the regressor stacked at random states (rank by SVD) and marked "sampled".
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from fractions import Fraction

import casadi as ca

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix
from sympy import QQ

from .trigpoly import Budget, NotExact, TrigRing, _env_float, normal_forms

#: seconds for the exact elimination's normal forms (ROBOADAPT_CHECK_BASE_SECONDS); past it, or
#: past the size and memory limits of :class:`~roboadapt.symbolic.trigpoly.Budget`, the numeric method
EXACT_BUDGET = 30.0

KIND_ORDER = ("Izz", "Iyy", "Ixx", "Ixy", "Ixz", "Iyz", "mx", "my", "mz", "m", "fv", "fc")


@dataclass
class BaseParameters:
    unknown: list[int]            # indices of the unknown standard parameters, in selection order
    pivots: list[int]             # positions (into ``unknown``) of the independent columns
    K: list[list[Fraction]]       # a = K π_U  (rows: base parameters)
    names: list[str]
    expressions: list[sp.Expr]
    nominal: np.ndarray
    method: str                   # "exact" or "sampled"
    numeric_rank: int
    Minv: list | None = None      # adapted = reference set: Y_a = Y_B·M⁻¹ (None: identity)
    automatic: "BaseParameters | None" = None  # the automatic set, when a reference set is adapted

    @property
    def m(self) -> int:
        return len(self.pivots)

    def Minv_array(self) -> np.ndarray:
        if self.Minv is None:
            return np.eye(self.m)
        return np.array([[float(x) for x in row] for row in self.Minv])

    def K_array(self) -> np.ndarray:
        return np.array([[float(x) for x in row] for row in self.K]) if self.K else np.zeros((0, len(self.unknown)))


def selection_order(params, unknown: list[int], body_order: list[str]) -> list[int]:
    rank = {b: i for i, b in enumerate(body_order)}
    return sorted(unknown, key=lambda i: (params[i].kind in ("fv", "fc"),
                                          rank.get(params[i].owner, len(rank)),
                                          KIND_ORDER.index(params[i].kind)))


def exact_budget_seconds() -> float:
    return _env_float("ROBOADAPT_CHECK_BASE_SECONDS", EXACT_BUDGET)


def _exact_columns(fn: ca.Function, Ysx: ca.SX, angle_inputs, constant_inputs, seconds: float | None = None):
    tr = TrigRing(fn, angle_inputs, constant_inputs)
    seconds = exact_budget_seconds() if seconds is None else seconds
    (polys,) = normal_forms(fn, tr, Budget.from_env(time.monotonic() + seconds))
    rows, cols = Ysx.sparsity().get_triplet()
    keys: dict = {}
    entries: dict = {}
    for p, r, c in zip(polys, rows, cols):
        for monom, coeff in p.terms():
            k = keys.setdefault((r, monom), len(keys))
            entries[(k, c)] = coeff
    return keys, entries


def find_base_parameters(params, unknown: list[int], Y_U: ca.SX, inputs: list[ca.SX],
                         input_names: list[str], angle_inputs: dict, constant_inputs: dict,
                         sampler, exact: bool = True, seconds: float | None = None) -> BaseParameters:
    """Base parameters of the columns ``Y_U`` (ordered as ``unknown``).

    ``seconds``: time budget of the exact elimination (default ROBOADAPT_CHECK_BASE_SECONDS or
    30 s); past it (or past the size/memory limits) the numeric method is used, marked sampled."""
    nU = len(unknown)
    fn = ca.Function("YU", inputs, [Y_U], input_names, ["Y"])
    # numeric rank at random states (cross-check)
    stack = np.vstack([np.array(fn(*sampler())) for _ in range(12)]) if nU else np.zeros((0, 0))
    if nU:
        sv = np.linalg.svd(stack, compute_uv=False)
        numeric_rank = int(np.sum(sv > sv[0] * 1e-10)) if sv.size and sv[0] > 0 else 0
    else:
        numeric_rank = 0
    method = "exact"
    try:
        if not exact:
            raise NotExact("exact elimination not attempted (above four coordinates, or constant angles "
                           "with irrational cosine)")
        try:
            keys, entries = _exact_columns(fn, Y_U, angle_inputs, constant_inputs, seconds)
        except MemoryError:
            raise NotExact("out of memory in the exact elimination") from None
        mat = [[QQ(0)] * nU for _ in range(len(keys))]
        for (k, c), v in entries.items():
            mat[k][c] = v
        if keys:
            R, piv = DomainMatrix(mat, (len(keys), nU), QQ).rref()
            R = R.to_Matrix()
        else:
            R, piv = sp.zeros(0, nU), ()
        pivots = list(piv)
        K = [[Fraction(int(sp.fraction(R[r, j])[0]), int(sp.fraction(R[r, j])[1])) for j in range(nU)]
             for r in range(len(pivots))]
    except NotExact:
        method = "sampled"
        pivots, K = _numeric_reduction(stack)
    names = [f"a{r + 1}" for r in range(len(pivots))]
    exprs = []
    for row in K:
        e = sum((sp.Rational(x.numerator, x.denominator) * params[unknown[j]].expr
                 for j, x in enumerate(row) if x != 0), sp.Integer(0))
        exprs.append(sp.expand(e))
    nominal = np.array([sum(float(x) * params[unknown[j]].nominal for j, x in enumerate(row)) for row in K])
    return BaseParameters(list(unknown), pivots, K, names, exprs, nominal, method, numeric_rank)


def _numeric_reduction(stack: np.ndarray):
    """Greedy in-order column selection and least-squares dependency coefficients."""
    nU = stack.shape[1]
    scale = np.linalg.norm(stack) or 1.0
    pivots: list[int] = []
    for j in range(nU):
        trial = stack[:, pivots + [j]]
        if np.linalg.matrix_rank(trial, tol=1e-9 * scale) > len(pivots):
            pivots.append(j)
    B = stack[:, pivots]
    coef, *_ = np.linalg.lstsq(B, stack, rcond=None)
    K = [[Fraction(float(x)).limit_denominator(10**12) for x in row] for row in coef]
    return pivots, K


@functools.lru_cache(maxsize=4096)
def format_expression(expr: sp.Expr, digits: int = 10) -> str:
    """Short, readable text of a base-parameter expression (memoized: the logs and metrics of
    every simulation print the same few expressions, and SymPy's printer costs ~0.5 ms each)."""
    expr = expr.xreplace({n: sp.Float(float(n), digits) for n in expr.atoms(sp.Rational)
                          if not n.is_Integer})
    return sp.sstr(expr, full_prec=False)


def reference_map(robot, params, base: BaseParameters):
    """Exact M with r = M a for the description's ``reference_parameters`` r.

    Both sides are expanded as polynomials in the physical symbols; M solves the
    linear system on their coefficients over the rationals.  Returns
    (M as a SymPy Matrix or None if r is not a function of a, invertible?).
    """
    from . import expressions as ex
    from .kinematics import SYMPY_FUNCS, sympy_constants

    env = {**sympy_constants(robot), **{k: sp.Symbol(k) for k in robot.parameters}}
    std = {p.name: p.expr for p in params}
    refs = [sp.expand(ex.evaluate(node, {**env, **std}, SYMPY_FUNCS, sp.Rational))
            for node in robot.reference.values()]
    a = list(base.expressions)
    symbols = sorted(set().union(*(e.free_symbols for e in refs + a)), key=str)
    if not symbols:
        return None, False
    polys_a = [sp.Poly(e, *symbols) for e in a]
    polys_r = [sp.Poly(e, *symbols) for e in refs]
    monoms = sorted(set().union(*(set(p.as_dict()) for p in polys_a + polys_r)))
    A = sp.Matrix([[p.as_dict().get(mn, 0) for mn in monoms] for p in polys_a])
    R = sp.Matrix([[p.as_dict().get(mn, 0) for mn in monoms] for p in polys_r])
    try:
        sol, params_free = A.T.gauss_jordan_solve(R.T)
    except ValueError:
        return None, False
    M = sol.T.subs({t: 0 for t in params_free})
    invertible = M.shape[0] == M.shape[1] and M.det() != 0
    return M, invertible


def adopt_reference(robot, params, base: BaseParameters) -> BaseParameters:
    """Adapt the description's reference parameters r = M a instead of a (M exact, invertible).

    Then a_r = (M K) π_U and the regressor columns are Y_B M⁻¹, so gains and
    estimates mean what they mean in the publication the reference set comes from.
    Returns ``base`` unchanged when there is no reference set or M is not invertible
    (the check reports that).
    """
    from . import expressions as ex
    from .kinematics import SYMPY_FUNCS, sympy_constants

    if not robot.reference:
        return base
    M, invertible = reference_map(robot, params, base)
    if M is None or not invertible:
        return base
    if not all(x.is_Rational for x in M):
        # K and M⁻¹ are kept as exact rationals (Fractions); an irrational map (e.g. a centre of
        # mass written with atan2 of constants) cannot be stored so -- and int() would silently
        # truncate it -- so the automatic base set is kept; `check` still reports the map
        return base
    Minv = M.inv()
    frac = lambda x: Fraction(int(sp.fraction(x)[0]), int(sp.fraction(x)[1]))  # noqa: E731
    Kb = sp.Matrix([[sp.Rational(x.numerator, x.denominator) for x in row] for row in base.K])
    K = M * Kb
    env = {**sympy_constants(robot), **{k: sp.Symbol(k) for k in robot.parameters},
           **{p.name: p.expr for p in params}}
    exprs = [sp.expand(ex.evaluate(node, env, SYMPY_FUNCS, sp.Rational)) for node in robot.reference.values()]
    nominal = np.array([[float(x) for x in M.row(i)] for i in range(M.shape[0])]) @ base.nominal
    return BaseParameters(base.unknown, base.pivots, [[frac(K[i, j]) for j in range(K.shape[1])] for i in range(K.shape[0])],
                          list(robot.reference), exprs, nominal, base.method, base.numeric_rank,
                          [[frac(Minv[i, j]) for j in range(Minv.shape[1])] for i in range(Minv.shape[0])], base)
