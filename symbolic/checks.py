"""Exact structural checks of a model, as reported by ``roboadapt check``.

Each check returns a :class:`CheckResult` with ``holds`` and ``method``:

* ``"exact"`` — decided in the ring of trigonometric polynomials modulo
  cᵢ² + sᵢ² − 1 (:mod:`roboadapt.symbolic.trigpoly`): the normal form of the difference
  of the two sides is the zero polynomial.  Kinematic constants, the exact
  base-parameter map K and nominal parameter values enter as exact rationals.
* ``"exact (interval branch-and-bound)"`` — for H > 0: every leading principal
  minor of H at the nominal parameters is bounded below by a positive number
  on every box of a cover of the joint-limit box, with outward-rounded interval
  arithmetic (:mod:`roboadapt.symbolic.interval`).  This is the 2-DOF argument of thesis
  §2.2D (H₁₁ > 0 and det H > 0) made mechanical for any n.
* ``"sampled"`` — evaluated at random states only, used when the expression
  leaves the exact fragment (the report says so).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np

from . import christoffel, regressors
from .base_parameters import format_expression
from .interval import prove_positive
from .model import Model
from .trigpoly import NotExact, TrigRing, normal_forms


@dataclass
class CheckResult:
    name: str
    holds: bool
    method: str
    detail: str = ""
    seconds: float = 0.0
    data: dict = field(default_factory=dict)

    def as_dict(self):
        """JSON record: ``method`` is "exact" or "sampled"; ``method_detail`` says how (e.g.
        "interval branch-and-bound", "structural", "by construction")."""
        kind = "exact" if self.method.startswith("exact") else "sampled"
        how = self.method[len(kind):].strip(" ()") if self.method.startswith(kind) else self.method
        return {"name": self.name, "holds": self.holds, "method": kind, "method_detail": how or None,
                "detail": self.detail, "seconds": round(self.seconds, 3), **self.data}


#: time budgets of the exact normal forms (seconds): per check, and for the whole report.  A
#: check that runs out falls back to sampling and says so; the bundled robots need a few
#: seconds in all.
EXACT_BUDGET_PER_CHECK = 20.0
EXACT_BUDGET_TOTAL = 60.0


class _Checker:
    def __init__(self, model: Model, samples: int = 20, seed: int = 1):
        self.m = model
        self.deadline = time.monotonic() + EXACT_BUDGET_TOTAL
        self.rng = np.random.default_rng(seed)
        self.samples = samples
        n = model.n
        # exact base map as a symbolic input ("Kmat") so that β = K π_U is exact
        self.Ksym = ca.SX.sym("Kmat", max(model.base.m, 1), max(len(model.base.unknown), 1))
        self.beta = (ca.mtimes(self.Ksym[:model.base.m, :len(model.base.unknown)],
                               model.pi[model.base.unknown]) if model.base.m else ca.SX.zeros(0, 1))
        self.K_exact = [x for col in zip(*model.base.K) for x in col] if model.base.m else [Fraction(0)]
        # reference parametrization: regressor columns Y_B M⁻¹ with M⁻¹ exact
        mb = max(model.base.m, 1)
        self.Minv_sym = ca.SX.sym("Minv", mb, mb)
        Minv = model.base.Minv or [[Fraction(int(i == j)) for j in range(mb)] for i in range(mb)]
        self.Minv_exact = [x for col in zip(*Minv) for x in col]
        self.n = n

    def exact_or_sampled(self, name, inputs, in_names, exprs, with_K=False) -> CheckResult:
        extra_in, extra_names, consts = [], [], {"kappa": self.m.kin.constants.exact}
        if with_K:
            extra_in, extra_names = [self.Ksym, self.Minv_sym], ["Kmat", "Minv"]
            consts["Kmat"] = self.K_exact
            consts["Minv"] = self.Minv_exact
        fn = ca.Function(name, list(inputs) + [self.m.kappa] + extra_in,
                         [ca.vertcat(*[ca.vec(e) for e in exprs])],
                         list(in_names) + ["kappa"] + extra_names, ["r"])
        circles = self.m.kin.constants.circles
        try:
            tr = TrigRing(fn, {"q": True}, consts, circle_inputs={"kappa": circles})
            (polys,) = normal_forms(fn, tr, min(self.deadline, time.monotonic() + EXACT_BUDGET_PER_CHECK))
            bad = [i for i, p in enumerate(polys) if p != 0]
            if bad and circles:
                # proved false only for *some* constant angle; decide this robot's numerically
                return self.sampled(name, fn, f"not an identity for every value of the {len(circles)} constant "
                                              "angle(s) with irrational cosine or sine, so decided numerically")
            if bad:
                return CheckResult(name, False, "exact",
                                   f"{len(bad)} of {len(polys)} element(s) do not reduce to zero, e.g. "
                                   f"{str(polys[bad[0]])[:160]}")
            return CheckResult(name, True, "exact", f"{len(polys)} element(s) reduce to the zero polynomial"
                               + (f" (with the {len(circles)} constant angle(s) of irrational cosine or sine as "
                                  "free points of the unit circle)" if circles else ""))
        except NotExact as err:
            why = (f"{err}; decided numerically" if "time budget" in str(err)
                   else f"not in the exact fragment ({err})")
            return self.sampled(name, fn, why)

    def sampled(self, name, fn: ca.Function, why: str) -> CheckResult:
        worst = 0.0
        for _ in range(self.samples):
            args = []
            for i in range(fn.n_in()):
                nm = fn.name_in(i)
                if nm == "kappa":
                    args.append(self.m.kappa_values)
                elif nm == "Kmat":
                    args.append(np.array(self.K_exact, dtype=float).reshape(fn.size_in(i), order="F"))
                elif nm == "Minv":
                    args.append(np.array(self.Minv_exact, dtype=float).reshape(fn.size_in(i), order="F"))
                elif nm == "q":
                    args.append(self.rng.uniform(-np.pi, np.pi, fn.nnz_in(i)))
                else:
                    args.append(self.rng.normal(size=fn.nnz_in(i)))
            worst = max(worst, float(np.max(np.abs(np.array(fn(*args))), initial=0.0)))
        return CheckResult(name, worst < 1e-9, "sampled", f"{why}; max |residual| {worst:.2e} at {self.samples} random states")


class _Reporting(list):
    """A result list that calls ``progress(result)`` as each result is appended."""

    def __init__(self, progress):
        super().__init__()
        self._progress = progress

    def append(self, r):
        super().append(r)
        if self._progress is not None:
            self._progress(r)


def check_model(model: Model, pd_boxes: int = 200_000, progress=None) -> list[CheckResult]:
    """Run every check; see the module docstring for the methods.

    ``progress(result)``, if given, is called as each check finishes (the CLI's progress lines)."""
    if not model.lagrangian:
        return check_large_model(model, progress=progress)
    m, ck = model, _Checker(model)
    q, qd, qdd, qdr, qddr, lam, pi = m.q, m.qd, m.qdd, m.qdr, m.qddr, m.lam, m.pi
    H, C, g, F = m.H, m.C, m.g, m.F
    out: list[CheckResult] = _Reporting(progress)

    def timed(fn):
        t = time.perf_counter()
        r = fn()
        r.seconds = time.perf_counter() - t
        out.append(r)

    timed(lambda: ck.exact_or_sampled("H_symmetric", [q, pi], ["q", "pi"], [H - H.T]))
    Hdot = christoffel.inertia_rate(H, q, qd)
    N = Hdot - 2 * C
    timed(lambda: ck.exact_or_sampled("Hdot_minus_2C_skew_symmetric", [q, qd, pi], ["q", "qd", "pi"], [N + N.T]))

    # C q̇ is the Lagrangian Coriolis/centripetal vector b = Ḣq̇ − ∂T/∂q (eq. 2-2, 2-3)
    b = ca.mtimes(Hdot, qd) - ca.gradient(0.5 * ca.dot(qd, ca.mtimes(H, qd)), q)
    timed(lambda: ck.exact_or_sampled("C_qd_equals_b", [q, qd, pi], ["q", "qd", "pi"], [ca.mtimes(C, qd) - b]))

    # linear parametrizations: Y_a (K π_U) + Y_known π_K ≡ torque expression, for every regressor
    known = m.known
    s = qd - qdr
    cases = {
        "Y": ([q, qd, qdr, qddr], ["q", "qd", "qdr", "qddr"], regressors.slotine_li_torque(H, C, g, F, qdr, qddr)),
        "Ym": ([q, qd, qdr, qddr, lam], ["q", "qd", "qdr", "qddr", "lam"],
               regressors.slotine_li_torque(H, C, g, F, qdr, qddr - lam * s)),
        "Y1": ([q, qd, qdd], ["q", "qd", "qdd"], regressors.slotine_li_torque(H, C, g, F, qd, qdd)),
        "Yp": ([q, qd], ["q", "qd"], regressors.momentum_torque(H, qd)),
        "Yb": ([q, qd], ["q", "qd"], regressors.transposed_coriolis_torque(C, g, F, qd)),
    }
    for nm, (ins, names, expr) in cases.items():
        Ystd = regressors.regressor(expr, pi)
        Ya = Ystd[:, [m.base.unknown[j] for j in m.base.pivots]] if m.base.m else ca.SX.zeros(m.n, 0)
        if m.base.m:
            Ya = ca.mtimes(Ya, ck.Minv_sym[:m.base.m, :m.base.m])
        lhs = (ca.mtimes(Ya, ck.beta) if m.base.m else 0) + (ca.mtimes(Ystd[:, known], pi[known]) if known else 0)
        timed(lambda ins=ins, names=names, lhs=lhs, expr=expr, nm=nm: ck.exact_or_sampled(
            f"linear_parametrization_{nm}", ins + [pi], names + ["pi"], [lhs - expr], with_K=True))

    # Y1 = d/dt Yp + Yb (the filtered-regressor identity, eq. 6-5/6-6)
    Yp = regressors.regressor(regressors.momentum_torque(H, qd), pi)
    Yb = regressors.regressor(regressors.transposed_coriolis_torque(C, g, F, qd), pi)
    Y1 = regressors.regressor(regressors.slotine_li_torque(H, C, g, F, qd, qdd), pi)
    Ypdot = ca.jtimes(Yp, q, qd) + ca.jtimes(Yp, qd, qdd)
    timed(lambda: ck.exact_or_sampled("Y1_equals_dYp_dt_plus_Yb", [q, qd, qdd], ["q", "qd", "qdd"],
                                      [Y1 - Ypdot - Yb]))

    # the recursive Newton–Euler form used by the generated code equals the Lagrangian definition
    if m.rnea is not None:
        lag = regressors.slotine_li_torque(H, C, g, F, qdr, qddr)
        timed(lambda: ck.exact_or_sampled("newton_euler_equals_lagrangian", [q, qd, qdr, qddr, pi],
                                          ["q", "qd", "qdr", "qddr", "pi"], [m.rnea - lag]))

    for name, resid in m.loop_residuals():
        timed(lambda name=name, resid=resid: ck.exact_or_sampled(f"loop_closure_{name}", [q], ["q"], [resid]))

    timed(lambda: _positive_definite(m, ck, pd_boxes))
    timed(lambda: _base_check(m))
    if m.robot.reference:
        timed(lambda: _reference_check(m))
    return out


def _reference_check(m: Model) -> CheckResult:
    """The description's reference parameters r are r = M a with M exact and invertible."""
    from .base_parameters import reference_map

    auto = m.base.automatic or m.base
    M, invertible = reference_map(m.robot, m.params, auto)
    names = list(m.robot.reference)
    if M is None:
        return CheckResult("reference_parameters_map", False, "exact",
                           f"({', '.join(names)}) is not a linear function of the base parameters")
    rows = []
    for i, nm in enumerate(names):
        terms = [f"{format_expression(M[i, j])}*{auto.names[j]}" for j in range(M.shape[1]) if M[i, j] != 0]
        rows.append(f"ref.{nm} = {' + '.join(terms) or '0'}")
    nominal = [float(sum(float(M[i, j]) * auto.nominal[j] for j in range(M.shape[1]))) for i in range(len(names))]
    adopted = "; adapted parameters a = the reference set" if m.base.automatic is not None else ""
    return CheckResult("reference_parameters_map", invertible, "exact",
                       ("invertible" if invertible else "NOT invertible") + ": " + "; ".join(rows) + adopted,
                       data={"map": [[str(x) for x in M.row(i)] for i in range(M.shape[0])],
                             "reference_nominal": dict(zip(names, nominal))})


def _positive_definite(m: Model, ck: _Checker, max_boxes: int) -> CheckResult:
    """H(q) > 0 over the joint limits at the nominal parameters (§2.2A)."""
    n = m.n
    Hn = ca.substitute(m.H, m.pi, ca.DM(m.pi_nominal))
    minors = [ca.det(Hn[:k, :k]) for k in range(1, n + 1)]
    lo = np.array([c.limits[0] if c.limits else -np.pi for c in m.robot.coordinates])
    hi = np.array([c.limits[1] if c.limits else np.pi for c in m.robot.coordinates])
    fn = ca.Function("minors", [m.q, m.kappa], [ca.vertcat(*minors)], ["q", "kappa"], ["d"])
    domain = "joint limits" if all(c.limits for c in m.robot.coordinates) else "q in [-pi, pi] (no limits given)"
    prismatic_unbounded = any(c.type == "prismatic" and not c.limits for c in m.robot.coordinates)
    try:
        if prismatic_unbounded:
            raise NotExact("a prismatic coordinate has no limits")
        if m.kin.constants.circles:
            raise NotExact("constant angles with irrational cosine or sine")
        tr = TrigRing(fn, {"q": True}, {"kappa": m.kin.constants.exact})
        (polys,) = normal_forms(fn, tr, min(ck.deadline, time.monotonic() + EXACT_BUDGET_PER_CHECK))
        kinds = []
        for nm in tr.names:
            if nm.startswith("s_q"):
                kinds.append(("s", int(nm[3:])))
            elif nm.startswith("c_q"):
                kinds.append(("c", int(nm[3:])))
            elif nm.startswith("q"):
                kinds.append(("x", int(nm[1:])))
            else:
                kinds.append(("const", 0.0))
        used = 0
        for k, p in enumerate(polys):
            terms = [(mon, Fraction(int(c.numerator), int(c.denominator))) for mon, c in p.terms()]
            verdict, boxes = prove_positive(terms, kinds, lo, hi, max_boxes)
            used += boxes
            if verdict == "disproved":
                return CheckResult("H_positive_definite", False, "exact (interval branch-and-bound)",
                                   f"leading minor {k + 1} is not positive somewhere in {domain}")
            if verdict == "undecided":
                raise NotExact(f"branch-and-bound budget spent on minor {k + 1}")
        return CheckResult("H_positive_definite", True, "exact (interval branch-and-bound)",
                           f"all {n} leading principal minors > 0 on {domain}, nominal parameters; {used} boxes")
    except NotExact as err:
        rng = np.random.default_rng(3)
        Hf = ca.Function("Hn", [m.q], [m.numeric(Hn)])
        worst = np.inf
        for _ in range(2000):
            x = rng.uniform(lo, hi) if not prismatic_unbounded else rng.uniform(-1, 1, n)
            worst = min(worst, float(np.linalg.eigvalsh(np.array(Hf(x)))[0]))
        return CheckResult("H_positive_definite", worst > 0, "sampled",
                           f"{err}; min eigenvalue {worst:.3g} at 2000 random states in {domain}")


def _base_check(m: Model) -> CheckResult:
    b = m.base
    mapping = []
    for name, expr, nom in zip(b.names, b.expressions, b.nominal):
        mapping.append({"name": name, "expression": format_expression(expr), "nominal": float(nom)})
    agree = b.numeric_rank == b.m
    return CheckResult(
        "base_parameters", agree, b.method,
        f"{b.m} base parameter(s) from {len(b.unknown)} unknown standard parameter(s); "
        f"rank {'by exact elimination over Q' if b.method == 'exact' else 'numeric'} = {b.m}, "
        f"numeric rank at random states = {b.numeric_rank}",
        data={"rank": b.m, "unknown_standard_parameters": [m.params[i].name for i in b.unknown],
              "base_parameters": mapping,
              "map_K": [[str(x) if x.denominator < 10**6 else f"{float(x):.12g}" for x in row] for row in b.K]})


# ----------------------------------------------------------------------------- large robots

def _lemma_symbols(n: int):
    """Free symbols D[k] = ∂H/∂q_k, each symmetric, and q̇ (for the structural lemmas)."""
    qd = ca.SX.sym("qd", n)
    D = []
    for k in range(n):
        Dk = ca.SX.zeros(n, n)
        for i in range(n):
            for j in range(i, n):
                x = ca.SX.sym(f"D{k}_{i}_{j}")
                Dk[i, j] = x
                Dk[j, i] = x
        D.append(Dk)
    return D, qd


def _zero_polynomials(name: str, inputs, names, exprs) -> tuple[bool, str]:
    fn = ca.Function(name, list(inputs), [ca.vertcat(*[ca.vec(e) for e in exprs])], list(names), ["r"])
    tr = TrigRing(fn, {}, {})
    (polys,) = normal_forms(fn, tr)
    bad = sum(p != 0 for p in polys)
    return bad == 0, f"{len(polys) - bad} of {len(polys)} element(s) reduce to the zero polynomial"


def check_large_model(m: Model, samples: int = 20, seed: int = 5, progress=None) -> list[CheckResult]:
    """Checks for robots too large for the ring normal forms of their full dynamics.

    * H symmetric — exact, structurally: H = ∂²T/∂q̇² is built by CasADi's symmetric Hessian
      construction, so H_ij and H_ji are the same expression graph.
    * Ḣ − 2C skew and C q̇ = b — exact, by construction: C is eq. 2-4 applied to ∂H/∂q
      (:func:`roboadapt.symbolic.christoffel.coriolis_from_derivatives`), and both identities hold for
      *every* symmetric H — proved in the polynomial ring with the ∂H_ij/∂q_k as free
      (symmetric) symbols, so the proof does not grow with the robot's expressions.
    * τ = Y π (each torque form) — exact, structurally: ∂²τ/∂π² is structurally zero and
      τ(π = 0) is structurally zero, so τ is linear in π and Y = ∂τ/∂π reproduces it.
    * the model's own H, C, g and Slotine–Li torque (the Newton–Euler forms that the generated
      C and the simulated plant evaluate) equal the Lagrangian definition above, and the
      model's own (Ḣ − 2C) + (Ḣ − 2C)ᵀ vanishes; Y₁ = Ẏ_p + Y_b, the base-parameter
      reduction, H > 0 — sampled (at random states and random parameters, to 1e-12 relative;
      the report says so).  The exact items are proofs about the *definition* (H = ∂²T/∂q̇²
      of this robot's energies, C by eq. 2-4 of it); the link from the definition to the
      evaluated forms is the sampled item, as the normal forms of a 6–7-DOF robot's full
      dynamics are too large to build here (the Panda's H alone has ~70,000 terms).
    """
    from . import christoffel, lagrangian as lag
    from .model import _pi_by_body

    rng = np.random.default_rng(seed)
    out: list[CheckResult] = _Reporting(progress)
    n, q, qd, qdr, qddr, qdd, pi = m.n, m.q, m.qd, m.qdr, m.qddr, m.qdd, m.pi
    t0 = time.perf_counter()
    by_body, _, _ = _pi_by_body(m.robot, m.params, pi)
    T, G = lag.energies(m.robot, m.kin, qd, by_body)
    H = lag.inertia_matrix(T, qd)
    g = lag.gravity_vector(G, q)
    sym = all(ca.is_equal(H[i, j], H[j, i], 1000) for i in range(n) for j in range(i + 1, n))
    out.append(CheckResult("H_symmetric", sym, "exact (structural)" if sym else "sampled",
                           "the definition H = ∂²T/∂q̇² of this robot's kinetic energy: H_ij and H_ji are the same "
                           "expression graph (the model's evaluated H is compared with it under "
                           "newton_euler_equals_lagrangian)" if sym
                           else "not structurally symmetric", time.perf_counter() - t0))

    t0 = time.perf_counter()
    D, w = _lemma_symbols(n)
    C = christoffel.coriolis_from_derivatives(D, w)
    Hdot = sum((D[k] * w[k] for k in range(n)), ca.SX.zeros(n, n))
    N = Hdot - 2 * C
    Dsyms = ca.vertcat(*[ca.vertcat(*[D[k][i, j] for i in range(n) for j in range(i, n)]) for k in range(n)])
    ok, detail = _zero_polynomials("skew", [Dsyms, w], ["D", "w"], [N + N.T])
    out.append(CheckResult("Hdot_minus_2C_skew_symmetric", ok and sym, "exact (by construction)",
                           "C = eq. 2-4 of ∂H/∂q of the symmetric H above (the definition; the evaluated "
                           "Newton–Euler C is compared with it under newton_euler_equals_lagrangian); "
                           "(Ḣ−2C) + (Ḣ−2C)ᵀ ≡ 0 for every "
                           f"symmetric H with ∂H_ij/∂q_k as {Dsyms.numel()} free symbols: {detail}",
                           time.perf_counter() - t0))
    t0 = time.perf_counter()
    b = ca.mtimes(Hdot, w) - ca.vertcat(*[0.5 * ca.dot(w, ca.mtimes(D[i], w)) for i in range(n)])
    ok, detail = _zero_polynomials("cqd", [Dsyms, w], ["D", "w"], [ca.mtimes(C, w) - b])
    out.append(CheckResult("C_qd_equals_b", ok and sym, "exact (by construction)",
                           f"C q̇ ≡ Ḣ q̇ − ∂T/∂q for every symmetric H (eq. 2-2/2-3): {detail}",
                           time.perf_counter() - t0))

    # linearity in π, structurally
    t0 = time.perf_counter()
    forms = m.torque_forms()
    lin_ok, notes = True, []
    for key, expr in forms.items():
        J = ca.jacobian(expr, pi)
        second = ca.jacobian(ca.vec(J), pi).nnz()
        at_zero = ca.substitute(expr, pi, ca.SX.zeros(pi.shape))
        zero_const = all(at_zero[i].is_zero() for i in range(at_zero.numel()))
        lin_ok &= second == 0 and zero_const
        notes.append(f"{key}: ∂²/∂π² nnz {second}, τ(0) {'0' if zero_const else '≠ 0'}")
    out.append(CheckResult("linear_parametrization_Y", lin_ok, "exact (structural)",
                           "every torque form (Y, Y_m, Y₁, Y_p, Y_b) is linear in π, so Y = ∂τ/∂π reproduces it "
                           "exactly (" + "; ".join(notes) + ")", time.perf_counter() - t0))

    # sampled: the model's own forms (what the generated C and the plant evaluate) against the
    # definition above, and the model's own Ḣ − 2C directly
    t0 = time.perf_counter()
    C_L = christoffel.coriolis_matrix(H, q, qd)
    lag_tau = regressors.slotine_li_torque(H, C_L, g, m.F, qdr, qddr)
    Hdot_m = ca.jtimes(m.H, q, qd)
    N_m = Hdot_m - 2 * m.C
    f = ca.Function("cmp", [q, qd, qdr, qddr, pi],
                    [m.numeric(e) for e in (m.rnea, lag_tau, m.H, H, m.C, C_L, m.g, g, N_m + N_m.T, Hdot_m)])
    worst = dict.fromkeys(("tau", "H", "C", "g", "skew"), 0.0)
    for _ in range(samples):
        x = [rng.uniform(-np.pi, np.pi, n)] + [rng.normal(size=n) for _ in range(3)]
        p = m.pi_nominal * rng.uniform(0.5, 1.5, m.pi_nominal.size)
        v = [np.array(e) for e in f(*x, p)]
        for k, (a, b) in zip(("tau", "H", "C", "g"), (v[0:2], v[2:4], v[4:6], v[6:8])):
            worst[k] = max(worst[k], float(np.abs(a - b).max() / max(1.0, np.abs(b).max())))
        worst["skew"] = max(worst["skew"], float(np.abs(v[8]).max() / max(1.0, np.abs(v[9]).max())))
    ok = all(w < 1e-12 for w in worst.values())
    out.append(CheckResult("newton_euler_equals_lagrangian", ok, "sampled",
                           "the model's own forms (Newton–Euler; what the generated code and the plant evaluate) "
                           "against the Lagrangian definition above, max relative difference at "
                           f"{samples} random states and parameters: τ {worst['tau']:.1e}, H {worst['H']:.1e}, "
                           f"C {worst['C']:.1e}, g {worst['g']:.1e}; the model's own (Ḣ − 2C) + (Ḣ − 2C)ᵀ "
                           f"{worst['skew']:.1e} (tolerance 1e-12)", time.perf_counter() - t0))

    t0 = time.perf_counter()
    Yp, Yb, Y1 = (ca.jacobian(forms[k], pi) for k in ("p", "b", "1"))
    Ypdot = ca.jtimes(Yp, q, qd) + ca.jtimes(Yp, qd, qdd)
    f = ca.Function("y1", [q, qd, qdd], [m.numeric(Y1 - Ypdot - Yb)])
    worst = max(float(np.abs(np.array(f(rng.uniform(-np.pi, np.pi, n), rng.normal(size=n), rng.normal(size=n)))).max())
                for _ in range(samples))
    out.append(CheckResult("Y1_equals_dYp_dt_plus_Yb", worst < 1e-9, "sampled",
                           f"max |Y₁ − Ẏ_p − Y_b| = {worst:.2e} at {samples} random states", time.perf_counter() - t0))

    t0 = time.perf_counter()
    Hf = m.function("plant_H")
    lo = np.array([c.limits[0] if c.limits else -np.pi for c in m.robot.coordinates])
    hi = np.array([c.limits[1] if c.limits else np.pi for c in m.robot.coordinates])
    mins = min(float(np.linalg.eigvalsh(np.array(Hf(rng.uniform(lo, hi), m.pi_nominal)))[0]) for _ in range(2000))
    out.append(CheckResult("H_positive_definite", mins > 0, "sampled",
                           f"min eigenvalue {mins:.3g} at 2000 random states within the joint limits, nominal "
                           "parameters", time.perf_counter() - t0))
    t0 = time.perf_counter()
    res = _base_check(m)
    res.seconds = time.perf_counter() - t0
    out.append(res)
    if m.robot.reference:
        out.append(_reference_check(m))
    return out
