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

from . import christoffel, friction, newton_euler, regressors
from . import lagrangian as lagrangian_mod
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
    rnea: ca.SX | None = None     # H q̈_r + C q̇_r + g + F by one Newton–Euler pass (None: relations not affine)
    lagrangian: bool = True       # H, C, g are the Lagrangian definitions (else: from the recursive pass)
    h_times: ca.SX | None = None  # H(q, π) q̈_r by the recursive pass (no velocity, gravity, friction)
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
    def pi_of(self, a: ca.SX) -> ca.SX:
        """Standard parameters whose base projection is a: known ones at nominal, the unknown
        base parameters placed on their pivot columns (a = K π_U holds since K[:, pivots] = I)."""
        known = np.array(self.pi_nominal)
        known[self.base.unknown] = 0.0
        if not self.base.m:
            return ca.DM(known)
        E = np.zeros((len(self.params), self.base.m))
        for r, j in enumerate(self.base.pivots):
            E[self.base.unknown[j], r] = 1.0
        return ca.DM(known) + ca.mtimes(ca.DM(E @ self.base.Minv_array()), a)

    def torque_forms(self) -> dict:
        """The torques the laws need, each linear in π: recursive where possible, else Lagrangian."""
        H, C, g, F, s = self.H, self.C, self.g, self.F, self.qd - self.qdr
        sub = ca.substitute
        if self.rnea is not None:
            r = self.rnea
            lhs_1 = sub(sub(r, self.qdr, self.qd), self.qddr, self.qdd)
            w = ca.SX.sym("w", self.n)
            Hw = sub(self.h_times, self.qddr, w)
            hdot_qd = sub(ca.jtimes(Hw, self.q, self.qd), w, self.qd)          # Ḣ q̇
            c_qd = sub(sub(r, self.qdr, self.qd), self.qddr, ca.SX.zeros(self.n, 1))   # C q̇ + g + F
            return {"r": r, "m": sub(r, self.qddr, self.qddr - self.lam * s), "1": lhs_1,
                    "p": sub(self.h_times, self.qddr, self.qd), "b": c_qd - hdot_qd}
        return {"r": regressors.slotine_li_torque(H, C, g, F, self.qdr, self.qddr),
                "m": regressors.slotine_li_torque(H, C, g, F, self.qdr, self.qddr - self.lam * s),
                "1": regressors.slotine_li_torque(H, C, g, F, self.qd, self.qdd),
                "p": regressors.momentum_torque(H, self.qd),
                "b": regressors.transposed_coriolis_torque(C, g, F, self.qd)}

    def expressions(self) -> dict:
        """Symbolic (kappa still symbolic) expressions of every named function.

        ``tau_hat`` (τ at the estimates, τ = Y â + tau0) and ``Yts`` (Yᵀs, one reverse-mode
        derivative) are what the generated control laws call; the dense regressors are
        for the prediction-error filters and for analysis.
        """
        H, C, g, F = self.H, self.C, self.g, self.F
        tf = self.torque_forms()
        a, sv = ca.SX.sym("a", self.m), ca.SX.sym("s", self.n)
        pi_hat = self.pi_of(a)
        tau_hat = ca.substitute(tf["r"], self.pi, pi_hat)
        tau_hat_m = ca.substitute(tf["m"], self.pi, pi_hat)
        grad = (lambda e: ca.gradient(ca.dot(sv, e), a)) if self.m else (lambda e: ca.SX.zeros(0, 1))
        q4 = [self.q, self.qd, self.qdr, self.qddr]
        n4 = ["q", "qd", "qdr", "qddr"]
        return {
            "H": ([self.q, self.pi], ["q", "pi"], [H], ["H"]),
            "C": ([self.q, self.qd, self.pi], ["q", "qd", "pi"], [C], ["C"]),
            "g": ([self.q, self.pi], ["q", "pi"], [g], ["g"]),
            "F": ([self.qd, self.pi], ["qd", "pi"], [F], ["F"]),
            "Y": (q4, n4, list(self.split(tf["r"])), ["Y", "tau0"]),
            "Ym": (q4 + [self.lam], n4 + ["lam"], list(self.split(tf["m"])), ["Ym", "tau0"]),
            "Y1": ([self.q, self.qd, self.qdd], ["q", "qd", "qdd"], list(self.split(tf["1"])), ["Y1", "tau0"]),
            "Yp": ([self.q, self.qd], ["q", "qd"], list(self.split(tf["p"])), ["Yp", "p0"]),
            "Yb": ([self.q, self.qd], ["q", "qd"], list(self.split(tf["b"])), ["Yb", "b0"]),
            "tau_hat": (q4 + [a], n4 + ["a"], [tau_hat], ["tau"]),
            "Yts": (q4 + [sv], n4 + ["s"], [grad(tau_hat)], ["Yts"]),
            "tau_hat_m": (q4 + [self.lam, a], n4 + ["lam", "a"], [tau_hat_m], ["tau"]),
            "Ymts": (q4 + [self.lam, sv], n4 + ["lam", "s"], [grad(tau_hat_m)], ["Ymts"]),
            "plant_H": ([self.q, self.pi], ["q", "pi"],
                        [ca.jacobian(self.h_times, self.qddr) if self.h_times is not None else H], ["H"]),
            "plant_bias": ([self.q, self.qd, self.pi], ["q", "qd", "pi"],
                           [ca.substitute(ca.substitute(tf["r"], self.qdr, self.qd), self.qddr,
                                          ca.SX.zeros(self.n, 1))], ["bias"]),
        }

    def function(self, name: str) -> ca.Function:
        """Numeric CasADi function (kinematic constants substituted)."""
        if name not in self._fcache:
            if "_expr" not in self._fcache:
                self._fcache["_expr"] = self.expressions()
            ins, in_names, outs, out_names = self._fcache["_expr"][name]
            self._fcache[name] = ca.Function(f"{self.robot.name}_{name}", ins,
                                             [self.numeric(o) for o in outs], in_names, out_names)
        return self._fcache[name]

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


#: robots with more coordinates than this skip the Lagrangian construction (its H, ∂H/∂q grow
#: like n³); their H, C, g come from the Newton–Euler pass, proven equal to the Lagrangian
#: definition on every robot small enough to build both (see ``newton_euler_equals_lagrangian``)
LAGRANGIAN_MAX_DOF = 4


def build_model(robot: Robot, seed: int = 0, lagrangian: bool | None = None,
                base_seconds: float | None = None) -> Model:
    """Derive the full symbolic model of a validated robot description.

    ``lagrangian``: build T, H = ∂²T/∂q̇², C (eq. 2-4), g = ∂G/∂q (default: when n ≤
    LAGRANGIAN_MAX_DOF, or when a joint relation is not affine).  ``base_seconds``: the time
    budget of the exact base-parameter elimination (default ROBOADAPT_CHECK_BASE_SECONDS, 30 s).
    """
    n = robot.n
    sym = lambda nm: ca.SX.sym(nm, n)  # noqa: E731
    q, qd, qdd, qdr, qddr = sym("q"), sym("qd"), sym("qdd"), sym("qdr"), sym("qddr")
    lam = ca.SX.sym("lam")
    params = standard_parameters(robot)
    pi = ca.SX.sym("pi", len(params))
    table = ConstantTable()
    kin = forward_kinematics(robot, q, table)
    by_body, fv, fc = _pi_by_body(robot, params, pi)
    F = friction.friction_torque(qd, fv, fc)
    try:
        steps = newton_euler.body_steps(robot, q, table)
        gvec = ca.vertcat(*[table.get(float(x)) for x in robot.gravity])
        rnea = newton_euler.slotine_li_torque(robot, steps, qd, qdr, qddr, by_body, gvec) + F
    except newton_euler.NotAffine:
        rnea = None
    if lagrangian is None:
        lagrangian = n <= LAGRANGIAN_MAX_DOF or rnea is None
    if lagrangian:
        T, G = lagrangian_mod.energies(robot, kin, qd, by_body)
        H = lagrangian_mod.inertia_matrix(T, qd)
        g = lagrangian_mod.gravity_vector(G, q)
        C = christoffel.coriolis_matrix(H, q, qd)
    else:   # from the recursive pass: H = ∂(H q̈_r)/∂q̈_r, C = ∂(C q̇_r)/∂q̇_r, g
        # (one symbolic pass and one Jacobian each, built inside CasADi: n passes written out in
        # Python would cost O(n²) Python-level operations, an hour at 200 links)
        T = G = None
        zero = ca.SX.zeros(n, 1)
        rn = newton_euler.slotine_li_torque
        H = ca.jacobian(rn(robot, steps, zero, zero, qddr, by_body, ca.SX.zeros(3, 1)), qddr)
        g = rn(robot, steps, zero, zero, zero, by_body, gvec)
        C = ca.jacobian(rn(robot, steps, qd, qdr, zero, by_body, ca.SX.zeros(3, 1)), qdr)
    loops = []
    for lp in robot.loops:
        pa = point_position(kin, robot, lp.body_a, lp.point_a)
        pb = point_position(kin, robot, lp.body_b, lp.point_b)
        loops.append((lp.name, pa - pb))
    kappa = table.vector  # after every constant has been registered

    # base parameters of the unknown columns of the Slotine–Li regressor
    lhs = rnea if rnea is not None else regressors.slotine_li_torque(H, C, g, F, qdr, qddr)
    unknown = selection_order(params, [i for i, p in enumerate(params) if p.unknown],
                              [b.name for b in robot.bodies])
    # only the unknown columns (the full n × |π| Jacobian is quadratic in n for a chain)
    YU = regressors.regressor(lhs, pi[unknown]) if unknown else ca.SX.zeros(n, 0)
    rng = np.random.default_rng(seed)
    kv = table.values

    def sampler():
        return [rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n), kv]

    base = find_base_parameters(params, unknown, YU, [q, qd, qdr, qddr, kappa],
                                ["q", "qd", "qdr", "qddr", "kappa"], {"q": True},
                                {"kappa": table.exact}, sampler, exact=lagrangian and not table.circles,
                                seconds=base_seconds)
    base = adopt_reference(robot, params, base)
    h_times = None
    if rnea is not None:
        zero = ca.SX.zeros(n, 1)
        h_times = newton_euler.slotine_li_torque(robot, steps, zero, zero, qddr, by_body, ca.SX.zeros(3, 1))
    return Model(robot, params, kin, q, qd, qdd, qdr, qddr, lam, pi, kappa, T, G, H, C, g, F, base, loops,
                 rnea, lagrangian, h_times)
