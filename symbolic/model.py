"""The symbolic model of a robot: dynamics, parameters and regressors in one place.

``build_model(robot)`` runs the pipeline description → kinematics → energies →
H, C (eq. 2-4), g, friction → standard parameters → base parameters →
regressors, and exposes CasADi functions with fixed, documented signatures:

=================  ==========================================  =====================================
name               inputs                                      outputs
=================  ==========================================  =====================================
``H``              q, pi                                       H (n×n)
``C``              q, qd, pi                                   C (n×n), eq. 2-4
``g``              q, pi                                       g (n)
``F``              qd, pi                                      friction torque (n)
``Y``              q, qd, qdr, qddr                            Y (n×m), known part tau0 (n); eq. 3-4
``Ym``             q, qd, qdr, qddr, lam                       Y_m, tau0 (§3.6A, K_d = λĤ)
``Y1``             q, qd, qdd                                  Y_1, tau0 (eq. 6-4)
``Yp``             q, qd                                       Y_p, p0 with H q̇ = Y_p a + p0
``Yb``             q, qd                                       Y_b, b0 with −Cᵀq̇ + g + F = Y_b a + b0
=================  ==========================================  =====================================

``pi`` is the full standard-parameter vector (:attr:`Model.params`), ``a`` the
unknown base parameters (:attr:`Model.base`), and each regressor's second
output is the contribution of the *known* parameters at their nominal values,
so that e.g. H q̈_r + C q̇_r + g + F = Y a + tau0.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import christoffel, friction, lagrangian, regressors
from .base_parameters import BaseParameters, adopt_reference, find_base_parameters, selection_order
from .description import Robot
from .kinematics import ConstantTable, Kinematics, forward_kinematics, point_position
from .parameters import StandardParameter, standard_parameters


@dataclass
class Model:
    robot: Robot
    params: list[StandardParameter]
    kin: Kinematics
    q: ca.SX
    qd: ca.SX
    qdd: ca.SX
    qdr: ca.SX
    qddr: ca.SX
    lam: ca.SX
    pi: ca.SX
    kappa: ca.SX
    T: ca.SX
    G: ca.SX
    H: ca.SX
    C: ca.SX
    g: ca.SX
    F: ca.SX
    base: BaseParameters
    loops: list
    _fcache: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def m(self) -> int:
        return self.base.m

    @property
    def pi_nominal(self) -> np.ndarray:
        return np.array([p.nominal for p in self.params])

    @property
    def kappa_values(self) -> list[float]:
        return self.kin.constants.values

    @property
    def unknown(self) -> list[int]:
        return self.base.unknown

    @property
    def known(self) -> list[int]:
        u = set(self.base.unknown)
        return [i for i in range(len(self.params)) if i not in u]

    @property
    def angle_inputs(self) -> dict:
        return {"q": True}

    # ---------------------------------------------------------------- splitting
    def split(self, expr: ca.SX):
        """(Y_a, tau0): expr(π) = Y_a a + tau0 with known parameters at nominal."""
        Ystd = regressors.regressor(expr, self.pi)
        U = self.base.unknown
        Ya = Ystd[:, [U[j] for j in self.base.pivots]] if self.base.m else ca.SX.zeros(expr.shape[0], 0)
        if self.base.Minv is not None:
            Ya = ca.mtimes(Ya, ca.DM(self.base.Minv_array()))
        known = self.known
        tau0 = ca.mtimes(Ystd[:, known], ca.DM(self.pi_nominal[known])) if known else ca.SX.zeros(expr.shape[0], 1)
        return Ya, tau0

    def numeric(self, expr):
        """Replace the kinematic-constant symbols by their values."""
        if self.kappa.numel() == 0:
            return expr
        return ca.substitute(expr, self.kappa, ca.DM(self.kappa_values))

    # ---------------------------------------------------------------- expressions
    def expressions(self) -> dict:
        """Symbolic (kappa still symbolic) expressions of every named function."""
        H, C, g, F = self.H, self.C, self.g, self.F
        lhs_r = regressors.slotine_li_torque(H, C, g, F, self.qdr, self.qddr)
        s = self.qd - self.qdr
        lhs_m = regressors.slotine_li_torque(H, C, g, F, self.qdr, self.qddr - self.lam * s)
        lhs_1 = regressors.slotine_li_torque(H, C, g, F, self.qd, self.qdd)
        return {
            "H": ([self.q, self.pi], ["q", "pi"], [H], ["H"]),
            "C": ([self.q, self.qd, self.pi], ["q", "qd", "pi"], [C], ["C"]),
            "g": ([self.q, self.pi], ["q", "pi"], [g], ["g"]),
            "F": ([self.qd, self.pi], ["qd", "pi"], [F], ["F"]),
            "Y": ([self.q, self.qd, self.qdr, self.qddr], ["q", "qd", "qdr", "qddr"],
                  list(self.split(lhs_r)), ["Y", "tau0"]),
            "Ym": ([self.q, self.qd, self.qdr, self.qddr, self.lam], ["q", "qd", "qdr", "qddr", "lam"],
                   list(self.split(lhs_m)), ["Ym", "tau0"]),
            "Y1": ([self.q, self.qd, self.qdd], ["q", "qd", "qdd"], list(self.split(lhs_1)), ["Y1", "tau0"]),
            "Yp": ([self.q, self.qd], ["q", "qd"], list(self.split(regressors.momentum_torque(H, self.qd))),
                   ["Yp", "p0"]),
            "Yb": ([self.q, self.qd], ["q", "qd"],
                   list(self.split(regressors.transposed_coriolis_torque(C, g, F, self.qd))), ["Yb", "b0"]),
        }

    def function(self, name: str) -> ca.Function:
        """Numeric CasADi function (kinematic constants substituted)."""
        if name not in self._fcache:
            ins, in_names, outs, out_names = self.expressions()[name]
            self._fcache[name] = ca.Function(f"{self.robot.name}_{name}", ins,
                                             [self.numeric(o) for o in outs], in_names, out_names)
        return self._fcache[name]

    def symbolic_function(self, name: str, ins, in_names, outs, out_names) -> ca.Function:
        """Function with the kinematic constants as an extra input ``kappa`` (for the exact checker)."""
        return ca.Function(name, list(ins) + [self.kappa], list(outs), list(in_names) + ["kappa"], out_names)

    def loop_residuals(self):
        """Per loop constraint: (name, world position of point a minus point b), which must vanish."""
        return self.loops


def _pi_by_body(robot: Robot, params, pi: ca.SX):
    by = {b.name: {} for b in robot.bodies}
    fv, fc = ca.SX.zeros(robot.n, 1), ca.SX.zeros(robot.n, 1)
    coord_index = {c: i for i, c in enumerate(robot.coordinate_names)}
    for i, p in enumerate(params):
        if p.kind == "fv":
            fv[coord_index[p.owner]] = pi[i]
        elif p.kind == "fc":
            fc[coord_index[p.owner]] = pi[i]
        else:
            by[p.owner][p.kind] = pi[i]
    return by, fv, fc


def build_model(robot: Robot, seed: int = 0) -> Model:
    """Derive the full symbolic model of a validated robot description."""
    n = robot.n
    sym = lambda nm: ca.SX.sym(nm, n)  # noqa: E731
    q, qd, qdd, qdr, qddr = sym("q"), sym("qd"), sym("qdd"), sym("qdr"), sym("qddr")
    lam = ca.SX.sym("lam")
    params = standard_parameters(robot)
    pi = ca.SX.sym("pi", len(params))
    table = ConstantTable()
    kin = forward_kinematics(robot, q, table)
    by_body, fv, fc = _pi_by_body(robot, params, pi)
    T, G = lagrangian.energies(robot, kin, qd, by_body)
    H = lagrangian.inertia_matrix(T, qd)
    g = lagrangian.gravity_vector(G, q)
    C = christoffel.coriolis_matrix(H, q, qd)
    F = friction.friction_torque(qd, fv, fc)
    loops = []
    for lp in robot.loops:
        pa = point_position(kin, robot, lp.body_a, lp.point_a)
        pb = point_position(kin, robot, lp.body_b, lp.point_b)
        loops.append((lp.name, pa - pb))
    kappa = table.vector  # after every constant has been registered

    # base parameters of the unknown columns of the Slotine–Li regressor
    lhs = regressors.slotine_li_torque(H, C, g, F, qdr, qddr)
    unknown = selection_order(params, [i for i, p in enumerate(params) if p.unknown],
                              [b.name for b in robot.bodies])
    Ystd = regressors.regressor(lhs, pi)
    YU = Ystd[:, unknown] if unknown else ca.SX.zeros(n, 0)
    rng = np.random.default_rng(seed)
    kv = table.values

    def sampler():
        return [rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n), kv]

    base = find_base_parameters(params, unknown, YU, [q, qd, qdr, qddr, kappa],
                                ["q", "qd", "qdr", "qddr", "kappa"], {"q": True},
                                {"kappa": table.exact}, sampler)
    base = adopt_reference(robot, params, base)
    return Model(robot, params, kin, q, qd, qdd, qdr, qddr, lam, pi, kappa, T, G, H, C, g, F, base, loops)
