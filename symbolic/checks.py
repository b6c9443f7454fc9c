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
  leaves the exact fragment or a budget runs out (the report says so).
* *not decided* (``holds`` is None, ``method`` "not decided") — a budget ran out before even the
  scalable or sampled method could run.  Such a check is never reported as holding.

**Budgets** (:class:`CheckBudgets`; each overridable by an environment variable, see
``docs/check-budgets.md``): time per exact check, for all exact checks together and for the
whole report; the size of a polynomial, of all live polynomials, and the process's resident
memory, tested *inside* each product of a normal form (:class:`roboadapt.symbolic.trigpoly.Budget`);
the number of free symbols of the by-construction lemmas, and the predicted instruction count of
the symbolic Lagrangian definition that the large-robot checks compare against.  On a robot
with ≤ 4 coordinates, the first exact check that runs out of budget switches the remaining
ones to the scalable proofs of the large-robot path (structural / by construction), the rest to
sampling.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from fractions import Fraction

import casadi as ca
import numpy as np

from . import christoffel, regressors
from .base_parameters import format_expression
from .interval import prove_positive
from .model import Model
from .trigpoly import (DEFAULT_MAX_LIVE_TERMS, DEFAULT_MAX_RSS_MB, DEFAULT_MAX_TERMS, Budget, BudgetExceeded,
                       NotExact, TrigRing, _env_float, normal_forms, rss_mb, sparse_normal_forms)

NOT_DECIDED = "not decided"


@dataclass
class CheckResult:
    """One check.  ``holds`` is True, False, or None for *not decided* (a budget ran out before
    any method could decide it; ``method`` is then "not decided" and ``detail`` says why)."""
    name: str
    holds: bool | None
    method: str
    detail: str = ""
    seconds: float = 0.0
    data: dict = field(default_factory=dict)

    @property
    def decided(self) -> bool:
        return self.holds is not None

    @property
    def verdict(self) -> str:
        """The word a report prints: "holds", "FAILS" or "NOT DECIDED"."""
        return "NOT DECIDED" if self.holds is None else "holds" if self.holds else "FAILS"

    def as_dict(self):
        """JSON record: ``holds`` is true, false or null (not decided); ``method`` is "exact",
        "sampled" or "not decided"; ``method_detail`` says how (e.g. "interval branch-and-bound",
        "structural", "by construction")."""
        kind = ("exact" if self.method.startswith("exact") else
                NOT_DECIDED if self.holds is None or self.method == NOT_DECIDED else "sampled")
        how = self.method[len(kind):].strip(" ()") if self.method.startswith(kind) else self.method
        if kind == NOT_DECIDED:
            how = None
        return {"name": self.name, "holds": self.holds, "method": kind, "method_detail": how or None,
                "detail": self.detail, "seconds": round(self.seconds, 3), **self.data}


def not_decided(name: str, why: str, seconds: float = 0.0) -> CheckResult:
    return CheckResult(name, None, NOT_DECIDED, why, seconds)


#: time budgets of the exact normal forms (seconds): per check, and for all exact checks of a
#: report.  A check that runs out falls back to a scalable proof or to sampling and says so;
#: the bundled robots need a few seconds in all.
EXACT_BUDGET_PER_CHECK = 20.0
EXACT_BUDGET_TOTAL = 60.0
#: the whole report (every stage, sampled ones included); past it, the checks not yet run are
#: reported as not decided
TOTAL_BUDGET = 900.0
#: free symbols of the by-construction lemmas (n²(n+1)/2 for n coordinates: 63,750 at n = 50)
MAX_LEMMA_SYMBOLS = 150_000
#: predicted CasADi instructions of the symbolic Lagrangian definition H, ∂H/∂q (≈ n² × the size
#: of T); above it the large-robot checks compare against the definition through
#: automatic differentiation of T instead, sampled (≈ 7.6 M at 20 links)
MAX_GRAPH_NODES = 20_000_000
#: resident memory that ``newton_euler_equals_lagrangian`` needs per CasADi instruction of T when
#: it evaluates the definition by automatic differentiation of T (the graphs of H q̈_r, C q̇_r by
#: nested directional derivatives, and the comparison Function, ≈ 25 instructions per instruction
#: of T).  Measured peak growth of that stage on the bench chains: 1.94-2.06 KiB per instruction of
#: T at 30, 40 and 60 links, 1.98 KiB at 200 links; 2100 bytes keeps the prediction a little above.
AD_STAGE_BYTES_PER_T_INSTRUCTION = 2100


@dataclass
class CheckBudgets:
    """Every limit of one ``check`` (see the module docstring).  :meth:`from_env` reads the
    environment: ROBOADAPT_CHECK_SECONDS_PER_CHECK, ROBOADAPT_CHECK_EXACT_SECONDS,
    ROBOADAPT_CHECK_SECONDS, ROBOADAPT_CHECK_MAX_TERMS, ROBOADAPT_CHECK_MAX_LIVE_TERMS,
    ROBOADAPT_CHECK_MAX_RSS_MB, ROBOADAPT_CHECK_MAX_LEMMA_SYMBOLS, ROBOADAPT_CHECK_MAX_GRAPH_NODES."""
    per_check: float = EXACT_BUDGET_PER_CHECK
    exact_total: float = EXACT_BUDGET_TOTAL
    total: float = TOTAL_BUDGET
    max_terms: int = DEFAULT_MAX_TERMS
    max_live_terms: int = DEFAULT_MAX_LIVE_TERMS
    max_rss_mb: float = DEFAULT_MAX_RSS_MB
    max_lemma_symbols: int = MAX_LEMMA_SYMBOLS
    max_graph_nodes: int = MAX_GRAPH_NODES

    @classmethod
    def from_env(cls, **overrides) -> "CheckBudgets":
        env = {"per_check": "ROBOADAPT_CHECK_SECONDS_PER_CHECK", "exact_total": "ROBOADAPT_CHECK_EXACT_SECONDS",
               "total": "ROBOADAPT_CHECK_SECONDS", "max_terms": "ROBOADAPT_CHECK_MAX_TERMS",
               "max_live_terms": "ROBOADAPT_CHECK_MAX_LIVE_TERMS", "max_rss_mb": "ROBOADAPT_CHECK_MAX_RSS_MB",
               "max_lemma_symbols": "ROBOADAPT_CHECK_MAX_LEMMA_SYMBOLS",
               "max_graph_nodes": "ROBOADAPT_CHECK_MAX_GRAPH_NODES"}
        base = cls()
        vals = {}
        for key, var in env.items():
            default = getattr(base, key)
            v = _env_float(var, float(default))
            vals[key] = int(v) if isinstance(default, int) else v
        vals.update(overrides)
        return cls(**vals)

    def ring(self, deadline: float | None) -> Budget:
        return Budget(deadline, self.max_terms, self.max_live_terms, self.max_rss_mb)


class _Checker:
    def __init__(self, model: Model, samples: int = 20, seed: int = 1, budgets: CheckBudgets | None = None):
        self.m = model
        self.budgets = budgets or CheckBudgets.from_env()
        now = time.monotonic()
        self.deadline = now + self.budgets.exact_total          # all exact checks
        self.total_deadline = now + self.budgets.total          # the whole report
        self.exhausted: str | None = None    # why the ring budget ran out (then: scalable proofs)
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

    def ring_budget(self) -> Budget:
        return self.budgets.ring(min(self.deadline, self.total_deadline, time.monotonic() + self.budgets.per_check))

    def stage_budget(self) -> Budget:
        """For the scalable proofs: bounded by the report's deadline and the size/memory limits
        (not by the ring's time budget, which is what sent them here)."""
        return self.budgets.ring(self.total_deadline)

    def out_of_budget(self) -> str | None:
        """Why no further stage may start (the whole report's time or memory), or None."""
        if time.monotonic() > self.total_deadline:
            return f"not attempted: the report's time budget of {self.budgets.total:g} s (ROBOADAPT_CHECK_SECONDS) was spent"
        if rss_mb() > self.budgets.max_rss_mb:
            return (f"not attempted: the process holds {rss_mb():.0f} MB, past the memory budget of "
                    f"{self.budgets.max_rss_mb:.0f} MB (ROBOADAPT_CHECK_MAX_RSS_MB)")
        return None

    def exact_or_sampled(self, name, inputs, in_names, exprs, with_K=False, scalable=None) -> CheckResult:
        """The ring normal form of ``exprs`` (zero: holds); past the ring budget, ``scalable(why)``
        if given (the proof that does not grow with the robot's expressions), else sampled.  Once
        one check has run out of the ring budget, later checks with a scalable proof skip the ring."""
        stop = self.out_of_budget()
        if stop:
            return not_decided(name, stop)
        if self.exhausted and scalable is not None:
            return scalable(f"ring normal forms skipped: an earlier check ran out of its budget ({self.exhausted})")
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
            if self.exhausted:
                raise BudgetExceeded(f"ring normal forms skipped: an earlier check ran out of its budget "
                                     f"({self.exhausted})", "skipped")
            tr = TrigRing(fn, {"q": True}, consts, circle_inputs={"kappa": circles})
            (polys,) = normal_forms(fn, tr, self.ring_budget())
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
        except BudgetExceeded as err:
            if err.limit != "skipped":
                self.exhausted = str(err)
            if scalable is not None:
                return scalable(str(err))
            return self.sampled(name, fn, f"{err}; decided numerically")
        except NotExact as err:
            return self.sampled(name, fn, f"not in the exact fragment ({err})")
        except MemoryError:
            self.exhausted = "out of memory in the ring normal form"
            if scalable is not None:
                return scalable(self.exhausted)
            return self.sampled(name, fn, f"{self.exhausted}; decided numerically")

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


def check_model(model: Model, pd_boxes: int = 200_000, budgets: CheckBudgets | None = None,
                progress=None) -> list[CheckResult]:
    """Run every check; see the module docstring for the methods and the budgets.

    ``budgets``: the limits (default :meth:`CheckBudgets.from_env`).  No check past a budget is
    reported as holding unless a scalable or sampled method decided it (and says so).
    ``progress(result)``, if given, is called as each check finishes (the CLI's progress lines)."""
    budgets = budgets or CheckBudgets.from_env()
    if not model.lagrangian:
        return check_large_model(model, budgets=budgets, progress=progress)
    m, ck = model, _Checker(model, budgets=budgets)
    q, qd, qdd, qdr, qddr, lam, pi = m.q, m.qd, m.qdd, m.qdr, m.qddr, m.lam, m.pi
    H, C, g, F = m.H, m.C, m.g, m.F
    out: list[CheckResult] = _Reporting(progress)
    scal = _Scalable(m, ck)

    def timed(fn, name):
        t = time.perf_counter()
        stop = ck.out_of_budget()
        try:
            r = not_decided(name, stop) if stop else fn()
        except MemoryError:
            r = not_decided(name, "ran out of memory")
        r.seconds = time.perf_counter() - t
        out.append(r)

    timed(lambda: ck.exact_or_sampled("H_symmetric", [q, pi], ["q", "pi"], [H - H.T], scalable=scal.h_symmetric),
          "H_symmetric")
    Hdot = christoffel.inertia_rate(H, q, qd)
    N = Hdot - 2 * C
    timed(lambda: ck.exact_or_sampled("Hdot_minus_2C_skew_symmetric", [q, qd, pi], ["q", "qd", "pi"], [N + N.T],
                                      scalable=scal.skew), "Hdot_minus_2C_skew_symmetric")

    # C q̇ is the Lagrangian Coriolis/centripetal vector b = Ḣq̇ − ∂T/∂q (eq. 2-2, 2-3)
    b = ca.mtimes(Hdot, qd) - ca.gradient(0.5 * ca.dot(qd, ca.mtimes(H, qd)), q)
    timed(lambda: ck.exact_or_sampled("C_qd_equals_b", [q, qd, pi], ["q", "qd", "pi"], [ca.mtimes(C, qd) - b],
                                      scalable=scal.c_qd), "C_qd_equals_b")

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
            f"linear_parametrization_{nm}", ins + [pi], names + ["pi"], [lhs - expr], with_K=True,
            scalable=lambda why, expr=expr, nm=nm: scal.linear(f"linear_parametrization_{nm}", expr, why)),
            f"linear_parametrization_{nm}")

    # Y1 = d/dt Yp + Yb (the filtered-regressor identity, eq. 6-5/6-6)
    Yp = regressors.regressor(regressors.momentum_torque(H, qd), pi)
    Yb = regressors.regressor(regressors.transposed_coriolis_torque(C, g, F, qd), pi)
    Y1 = regressors.regressor(regressors.slotine_li_torque(H, C, g, F, qd, qdd), pi)
    Ypdot = ca.jtimes(Yp, q, qd) + ca.jtimes(Yp, qd, qdd)
    timed(lambda: ck.exact_or_sampled("Y1_equals_dYp_dt_plus_Yb", [q, qd, qdd], ["q", "qd", "qdd"],
                                      [Y1 - Ypdot - Yb]), "Y1_equals_dYp_dt_plus_Yb")

    # the recursive Newton–Euler form used by the generated code equals the Lagrangian definition
    if m.rnea is not None:
        lag = regressors.slotine_li_torque(H, C, g, F, qdr, qddr)
        timed(lambda: ck.exact_or_sampled("newton_euler_equals_lagrangian", [q, qd, qdr, qddr, pi],
                                          ["q", "qd", "qdr", "qddr", "pi"], [m.rnea - lag]),
              "newton_euler_equals_lagrangian")

    for name, resid in m.loop_residuals():
        timed(lambda name=name, resid=resid: ck.exact_or_sampled(f"loop_closure_{name}", [q], ["q"], [resid]),
              f"loop_closure_{name}")

    timed(lambda: _positive_definite(m, ck, pd_boxes), "H_positive_definite")
    timed(lambda: _base_check(m), "base_parameters")
    if m.robot.reference:
        timed(lambda: _reference_check(m), "reference_parameters_map")
    return out


class _Scalable:
    """The large-robot proofs, for a ≤ 4-coordinate model whose ring normal forms ran out of
    budget.  This model's H is the Lagrangian H = ∂²T/∂q̇² and its C is eq. 2-4 of that H
    (:func:`roboadapt.symbolic.model.build_model`), so the by-construction lemmas apply to the
    evaluated forms themselves; the link is also compared numerically (a model whose C was
    replaced fails it)."""

    def __init__(self, m: Model, ck: _Checker):
        self.m, self.ck = m, ck
        self._sym = None

    def _symmetric(self) -> bool:
        if self._sym is None:
            n, H = self.m.n, self.m.H
            self._sym = all(ca.is_equal(H[i, j], H[j, i], 1000) for i in range(n) for j in range(i + 1, n))
        return self._sym

    def h_symmetric(self, why: str) -> CheckResult:
        if self._symmetric():
            return CheckResult("H_symmetric", True, "exact (structural)",
                               f"{why}; scalable proof: H = ∂²T/∂q̇² is CasADi's symmetric Hessian, H_ij and H_ji "
                               "are the same expression graph")
        fn = ca.Function("H_symmetric", [self.m.q, self.m.pi, self.m.kappa], [ca.vec(self.m.H - self.m.H.T)],
                         ["q", "pi", "kappa"], ["r"])
        return self.ck.sampled("H_symmetric", fn, f"{why}; H is not structurally symmetric")

    def _link(self):
        """Max |C − eq. 2-4 of H| of the model at random states (the lemmas' premise)."""
        m = self.m
        C2 = christoffel.coriolis_matrix(m.H, m.q, m.qd)
        f = ca.Function("link", [m.q, m.qd, m.pi], [m.numeric(m.C - C2)])
        rng = np.random.default_rng(11)
        return max(float(np.abs(np.array(f(rng.uniform(-np.pi, np.pi, m.n), rng.normal(size=m.n),
                                             m.pi_nominal * rng.uniform(0.5, 1.5, m.pi_nominal.size)))).max())
                   for _ in range(self.ck.samples))

    def _lemma(self, name: str, which: str, why: str) -> CheckResult:
        ok, detail = _lemma_proof(self.m.n, which, self.ck.budgets, self.ck.stage_budget())
        if ok is None:
            return not_decided(name, f"{why}; the scalable proof did not finish either: {detail}")
        link = self._link()
        if not (self._symmetric() and link < 1e-9):
            fn_in = [self.m.q, self.m.qd, self.m.pi, self.m.kappa]
            Hdot = christoffel.inertia_rate(self.m.H, self.m.q, self.m.qd)
            if which == "skew":
                N = Hdot - 2 * self.m.C
                e = N + N.T
            else:
                e = ca.mtimes(self.m.C, self.m.qd) - ca.mtimes(Hdot, self.m.qd) + ca.gradient(
                    0.5 * ca.dot(self.m.qd, ca.mtimes(self.m.H, self.m.qd)), self.m.q)
            fn = ca.Function(name, fn_in, [ca.vec(e)], ["q", "qd", "pi", "kappa"], ["r"])
            return self.ck.sampled(name, fn, f"{why}; the model's C is not eq. 2-4 of a symmetric H "
                                             f"(max difference {link:.2e}), so the lemma does not apply")
        what = "(Ḣ−2C) + (Ḣ−2C)ᵀ ≡ 0" if which == "skew" else "C q̇ ≡ Ḣ q̇ − ∂T/∂q"
        return CheckResult(name, ok, "exact (by construction)",
                           f"{why}; scalable proof: {what} for every symmetric H, with ∂H_ij/∂q_k as free symbols "
                           f"({detail}); this model's H is structurally symmetric and its C is eq. 2-4 of it "
                           f"(as built; numerically max |C − eq. 2-4| = {link:.1e} at {self.ck.samples} states)")

    def skew(self, why: str) -> CheckResult:
        return self._lemma("Hdot_minus_2C_skew_symmetric", "skew", why)

    def c_qd(self, why: str) -> CheckResult:
        return self._lemma("C_qd_equals_b", "cqd", why)

    def linear(self, name: str, expr, why: str) -> CheckResult:
        ok, note = _structurally_linear(expr, self.m.pi)
        return CheckResult(name, ok, "exact (structural)",
                           f"{why}; scalable proof: the torque form is linear in π ({note}), so Y = ∂τ/∂π "
                           "reproduces it exactly; the base-parameter map a = K π_U is decided under "
                           "base_parameters")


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
        budget = ck.ring_budget()
        (polys,) = normal_forms(fn, tr, budget)
        pd_deadline = min(ck.total_deadline, time.monotonic() + ck.budgets.per_check)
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
            verdict, boxes = prove_positive(terms, kinds, lo, hi, max_boxes, pd_deadline)
            used += boxes
            if verdict == "disproved":
                return CheckResult("H_positive_definite", False, "exact (interval branch-and-bound)",
                                   f"leading minor {k + 1} is not positive somewhere in {domain}")
            if verdict == "undecided":
                raise NotExact(f"branch-and-bound budget ({max_boxes:,} boxes or {ck.budgets.per_check:g} s) "
                               f"spent on minor {k + 1}")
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


def _lemma_proof(n: int, which: str, budgets: CheckBudgets, budget: Budget) -> tuple[bool | None, str]:
    """The by-construction lemmas for every symmetric H of size n: "skew" (Ḣ−2C) + (Ḣ−2C)ᵀ ≡ 0,
    "cqd" C q̇ ≡ Ḣ q̇ − ∂T/∂q, with C built by eq. 2-4 (the code's own
    :func:`~roboadapt.symbolic.christoffel.coriolis_from_derivatives`) from free symmetric
    ∂H/∂q_k.  The n²(n+1)/2 symbols are bounded by ``budgets.max_lemma_symbols`` *before* anything
    is built, and the replay (sparse, :func:`~roboadapt.symbolic.trigpoly.sparse_normal_forms`) by
    ``budget``.  Returns (True/False, detail), or (None, why) when a budget ran out."""
    count = n * n * (n + 1) // 2
    if count > budgets.max_lemma_symbols:
        return None, (f"the lemma needs {count:,} free symbols, past the limit of {budgets.max_lemma_symbols:,} "
                      "(ROBOADAPT_CHECK_MAX_LEMMA_SYMBOLS)")
    try:
        budget.check()
        D, w = _lemma_symbols(n)
        C = christoffel.coriolis_from_derivatives(D, w)
        Hdot = sum((D[k] * w[k] for k in range(n)), ca.SX.zeros(n, n))
        Dsyms = ca.vertcat(*[ca.vertcat(*[D[k][i, j] for i in range(n) for j in range(i, n)]) for k in range(n)])
        if which == "skew":
            N = Hdot - 2 * C
            expr = N + N.T
        else:
            expr = ca.mtimes(C, w) - (ca.mtimes(Hdot, w) - ca.vertcat(*[0.5 * ca.dot(w, ca.mtimes(D[i], w))
                                                                         for i in range(n)]))
        budget.check()
        fn = ca.Function(which, [Dsyms, w], [ca.vec(expr)], ["D", "w"], ["r"])
        (polys,) = sparse_normal_forms(fn, budget)
    except BudgetExceeded as err:
        return None, str(err)
    except MemoryError:
        return None, "ran out of memory while building the lemma"
    bad = sum(bool(p) for p in polys)
    return bad == 0, (f"{Dsyms.numel()} free symbols: {len(polys) - bad} of {len(polys)} element(s) reduce to the "
                      "zero polynomial")


def _structurally_linear(expr, pi) -> tuple[bool, str]:
    """τ(π) linear, structurally: no element depends non-linearly on π (CasADi's dependency
    analysis of order 2) and τ(0) is structurally zero."""
    nonlin = int(sum(ca.which_depends(ca.vec(expr), pi, 2, True)))
    at_zero = ca.substitute(expr, pi, ca.SX.zeros(pi.shape))
    zero_const = all(at_zero[i].is_zero() for i in range(at_zero.numel()))
    return nonlin == 0 and zero_const, (f"non-linear in π: {nonlin} element(s), "
                                         f"τ(0) {'0' if zero_const else '≠ 0'}")


def _instructions(expr, *args) -> int:
    return ca.Function("size", list(args), [expr]).n_instructions()


def check_large_model(m: Model, samples: int = 20, seed: int = 5,
                      budgets: CheckBudgets | None = None, progress=None) -> list[CheckResult]:
    """Checks for robots too large for the ring normal forms of their full dynamics.

    * H symmetric — exact, structurally: H = ∂²T/∂q̇² is built by CasADi's symmetric Hessian
      construction, so H_ij and H_ji are the same expression graph.
    * Ḣ − 2C skew and C q̇ = b — exact, by construction: C is eq. 2-4 applied to ∂H/∂q
      (:func:`roboadapt.symbolic.christoffel.coriolis_from_derivatives`), and both identities hold for
      *every* symmetric H — proved in the polynomial ring with the ∂H_ij/∂q_k as free
      (symmetric) symbols, so the proof does not grow with the robot's expressions.
    * τ = Y π (each torque form) — exact, structurally: no element of τ depends non-linearly on
      π and τ(π = 0) is structurally zero, so τ is linear in π and Y = ∂τ/∂π reproduces it.
    * the model's own H, C, g and Slotine–Li torque (the Newton–Euler forms that the generated
      C and the simulated plant evaluate) equal the Lagrangian definition above, and the
      model's own (Ḣ − 2C) + (Ḣ − 2C)ᵀ vanishes; Y₁ = Ẏ_p + Y_b, the base-parameter
      reduction, H > 0 — sampled (at random states and random parameters, to 1e-12 relative;
      the report says so).  The exact items are proofs about the *definition* (H = ∂²T/∂q̇²
      of this robot's energies, C by eq. 2-4 of it); the link from the definition to the
      evaluated forms is the sampled item, as the normal forms of a 6–7-DOF robot's full
      dynamics are too large to build here (the Panda's H alone has ~70,000 terms).

    **Budgets.**  When the symbolic definition (H, and ∂H/∂q for C) would exceed
    ``budgets.max_graph_nodes`` instructions (predicted as n² × the size of T, before it is
    built), it is not built: the definition is then evaluated by automatic differentiation of
    T and G (H v = ∂(∂T/∂q̇)/∂q̇ · v, and C q̇_r by eq. 2-4 written with directional
    derivatives), whose size grows like T's, and H symmetric, Ḣ − 2C skew and C q̇ = b are
    sampled on the model's own forms (labelled so).  That evaluation's graphs cannot be
    interrupted while CasADi builds them, so their memory is predicted first (the current RSS plus
    ``AD_STAGE_BYTES_PER_T_INSTRUCTION`` × the size of T); past ``budgets.max_rss_mb`` the graphs
    are not built and ``newton_euler_equals_lagrangian`` is *not decided*.  When the lemma's n²(n+1)/2 symbols exceed
    ``budgets.max_lemma_symbols``, the same sampled checks stand in for it.  Past the report's
    time or memory budget, the remaining stages are *not decided*.
    """
    from . import lagrangian as lag
    from .model import _pi_by_body

    budgets = budgets or CheckBudgets.from_env()
    ck = _Checker(m, samples, seed, budgets)
    rng = np.random.default_rng(seed)
    out: list[CheckResult] = _Reporting(progress)
    n, q, qd, qdr, qddr, qdd, pi = m.n, m.q, m.qd, m.qdr, m.qddr, m.qdd, m.pi

    def stage(name, fn):
        """Run one stage under the report's budgets: not started past them, not decided on MemoryError."""
        t0 = time.perf_counter()
        stop = ck.out_of_budget()
        if stop:
            res = not_decided(name, stop)
        else:
            try:
                res = fn()
            except MemoryError:
                res = not_decided(name, "ran out of memory")
            except BudgetExceeded as err:
                res = not_decided(name, str(err))
        res.seconds = time.perf_counter() - t0
        if os.environ.get("ROBOADAPT_CHECK_TRACE"):
            import sys
            print(f"check: {name}: {res.verdict} [{res.method}] {res.seconds:.1f} s, RSS {rss_mb():.0f} MB",
                  file=sys.stderr, flush=True)
        out.append(res)
        return res

    def draws(count):
        """Random (q, q̇, q̇_r, q̈_r, π) while the stage budget lasts (at least 3 draws)."""
        end = min(time.monotonic() + budgets.per_check, ck.total_deadline)
        for k in range(count):
            if k >= 3 and time.monotonic() > end:
                return
            yield ([rng.uniform(-np.pi, np.pi, n)] + [rng.normal(size=n) for _ in range(3)]
                   + [m.pi_nominal * rng.uniform(0.5, 1.5, m.pi_nominal.size)])

    by_body, _, _ = _pi_by_body(m.robot, m.params, pi)
    T, G = lag.energies(m.robot, m.kin, qd, by_body)
    g = lag.gravity_vector(G, q)
    size_T = _instructions(T, q, qd, pi, m.kappa)
    predicted = n * n * size_T
    symbolic = predicted <= budgets.max_graph_nodes
    H = lag.inertia_matrix(T, qd) if symbolic else None
    sym = symbolic and all(ca.is_equal(H[i, j], H[j, i], 1000) for i in range(n) for j in range(i + 1, n))
    too_big = (f"the symbolic Lagrangian H, ∂H/∂q would have ~{predicted:,} instructions, past the limit of "
               f"{budgets.max_graph_nodes:,} (ROBOADAPT_CHECK_MAX_GRAPH_NODES)")
    lemma_ok = {}

    # the model's own H, C and Ḣ (what the generated code and the plant evaluate)
    Hdot_m = ca.jtimes(m.H, q, qd)
    N_m = Hdot_m - 2 * m.C
    p_T = ca.gradient(T, qd)                      # ∂T/∂q̇ = H q̇

    kv = m.kappa_values

    def numeric_fn(name, ins, outs):
        """A Function of ``ins`` with the kinematic constants as a further input (given their values
        at call time), so that shared subgraphs are not copied once per output by substitution."""
        return ca.Function(name, list(ins) + [m.kappa], list(outs))

    def model_sampled(name, exprs_scale, why):
        f = numeric_fn(name, [q, qd, qdr, qddr, pi], exprs_scale)
        worst, used = 0.0, 0
        for x in draws(samples):
            r, sc = (np.array(v) for v in f(*x, kv))
            worst = max(worst, float(np.abs(r).max(initial=0.0) / max(1.0, np.abs(sc).max(initial=0.0))))
            used += 1
        return CheckResult(name, worst < 1e-12, "sampled",
                           f"{why}; the model's own forms, max relative residual {worst:.1e} at {used} random states "
                           "and parameters (tolerance 1e-12)")

    def h_symmetric():
        if symbolic:
            return CheckResult("H_symmetric", sym, "exact (structural)" if sym else "sampled",
                               "the definition H = ∂²T/∂q̇² of this robot's kinetic energy: H_ij and H_ji are the "
                               "same expression graph (the model's evaluated H is compared with it under "
                               "newton_euler_equals_lagrangian)" if sym else "not structurally symmetric")
        return model_sampled("H_symmetric", [ca.vec(m.H - m.H.T), ca.vec(m.H)], too_big)

    stage("H_symmetric", h_symmetric)

    def lemma(name, which, what):
        def run():
            if symbolic:
                ok, detail = _lemma_proof(n, which, budgets, ck.stage_budget())
                if ok is not None:
                    lemma_ok[which] = ok
                    return CheckResult(name, ok and sym, "exact (by construction)",
                                       "C = eq. 2-4 of ∂H/∂q of the symmetric H above (the definition; the evaluated "
                                       "Newton–Euler C is compared with it under newton_euler_equals_lagrangian); "
                                       f"{what} for every symmetric H with ∂H_ij/∂q_k as {detail}")
                why = f"by-construction proof not possible: {detail}"
            else:
                why = too_big
            if which == "skew":
                return model_sampled(name, [ca.vec(N_m + N_m.T), ca.vec(Hdot_m)], why)
            b = ca.mtimes(Hdot_m, qd) - ca.gradient(0.5 * ca.dot(qd, ca.mtimes(m.H, qd)), q)
            return model_sampled(name, [ca.mtimes(m.C, qd) - b, b], why)
        stage(name, run)

    lemma("Hdot_minus_2C_skew_symmetric", "skew", "(Ḣ−2C) + (Ḣ−2C)ᵀ ≡ 0")
    lemma("C_qd_equals_b", "cqd", "C q̇ ≡ Ḣ q̇ − ∂T/∂q (eq. 2-2/2-3)")

    forms = m.torque_forms()

    def linear():
        lin_ok, notes = True, []
        for key, expr in forms.items():
            ok, note = _structurally_linear(expr, pi)
            lin_ok &= ok
            notes.append(f"{key}: {note}")
        return CheckResult("linear_parametrization_Y", lin_ok, "exact (structural)",
                           "every torque form (Y, Y_m, Y₁, Y_p, Y_b) is linear in π, so Y = ∂τ/∂π reproduces it "
                           "exactly (" + "; ".join(notes) + ")")

    stage("linear_parametrization_Y", linear)

    def newton_euler():
        if symbolic:
            C_L = christoffel.coriolis_matrix(H, q, qd)
            lag_tau = regressors.slotine_li_torque(H, C_L, g, m.F, qdr, qddr)
            pairs = [(m.rnea, lag_tau), (m.H, H), (m.C, C_L), (m.g, g)]
            how = "against the Lagrangian definition above"
        else:
            # CasADi cannot be interrupted while it builds these graphs: predict the memory first
            now, need = rss_mb(), size_T * AD_STAGE_BYTES_PER_T_INSTRUCTION / 2**20
            if now + need > budgets.max_rss_mb:
                return not_decided("newton_euler_equals_lagrangian",
                                   f"not attempted: the definition by automatic differentiation of T ({size_T:,} "
                                   f"instructions) would need ~{need:,.0f} MB on top of the {now:,.0f} MB held, past "
                                   f"the memory budget of {budgets.max_rss_mb:,.0f} MB (ROBOADAPT_CHECK_MAX_RSS_MB)")
            # the definition by automatic differentiation of T: H v = ∂(∂T/∂q̇)/∂q̇ · v, and eq. 2-4
            # as C q̇_r = ½[Ḣ q̇_r + ∂(H q̇)/∂q · q̇_r − ∂(q̇ᵀ H q̇_r)/∂q]
            Hv = lambda v: ca.jtimes(p_T, qd, v)  # noqa: E731
            Hqdr = Hv(qdr)
            Cqdr = 0.5 * (ca.jtimes(Hqdr, q, qd) + ca.jtimes(p_T, q, qdr) - ca.gradient(ca.dot(qd, Hqdr), q))
            lag_tau = Hv(qddr) + Cqdr + g + m.F
            pairs = [(m.rnea, lag_tau), (ca.mtimes(m.H, qddr), Hv(qddr)),
                     (ca.mtimes(m.C, qdr), Cqdr), (m.g, g)]
            how = ("against the Lagrangian definition evaluated by automatic differentiation of T and G "
                   f"({too_big}): H as H q̈_r, C as C q̇_r")
        f = numeric_fn("cmp", [q, qd, qdr, qddr, pi],
                       [e for pair in pairs for e in pair] + [ca.vec(N_m + N_m.T), ca.vec(Hdot_m)])
        worst = dict.fromkeys(("tau", "H", "C", "g", "skew"), 0.0)
        used = 0
        for x in draws(samples):
            v = [np.array(e) for e in f(*x, kv)]
            for k, (a, b) in zip(("tau", "H", "C", "g"), (v[0:2], v[2:4], v[4:6], v[6:8])):
                worst[k] = max(worst[k], float(np.abs(a - b).max(initial=0.0) / max(1.0, np.abs(b).max(initial=0.0))))
            worst["skew"] = max(worst["skew"], float(np.abs(v[8]).max(initial=0.0) / max(1.0, np.abs(v[9]).max(initial=0.0))))
            used += 1
        ok = all(w < 1e-12 for w in worst.values())
        return CheckResult("newton_euler_equals_lagrangian", ok, "sampled",
                           "the model's own forms (Newton–Euler; what the generated code and the plant evaluate) "
                           f"{how}, max relative difference at "
                           f"{used} random states and parameters: τ {worst['tau']:.1e}, H {worst['H']:.1e}, "
                           f"C {worst['C']:.1e}, g {worst['g']:.1e}; the model's own (Ḣ − 2C) + (Ḣ − 2C)ᵀ "
                           f"{worst['skew']:.1e} (tolerance 1e-12)")

    stage("newton_euler_equals_lagrangian", newton_euler)

    def y1():
        # every form is linear in π (above), so Y₁ = Ẏ_p + Y_b iff τ₁(π) = d/dt τ_p(π) + τ_b(π) for all π
        tp = forms["p"]
        resid = forms["1"] - ca.jtimes(tp, q, qd) - ca.jtimes(tp, qd, qdd) - forms["b"]
        f = numeric_fn("y1", [q, qd, qdd, pi], [resid, forms["1"]])
        worst, used = 0.0, 0
        for x in draws(samples):
            r, sc = (np.array(v) for v in f(x[0], x[1], x[2], x[4], kv))
            worst = max(worst, float(np.abs(r).max(initial=0.0) / max(1.0, np.abs(sc).max(initial=0.0))))
            used += 1
        return CheckResult("Y1_equals_dYp_dt_plus_Yb", worst < 1e-12, "sampled",
                           f"max relative |(Y₁ − Ẏ_p − Y_b) π| = {worst:.2e} at {used} random states and parameters "
                           "(the forms are linear in π, so this is the matrix identity)")

    stage("Y1_equals_dYp_dt_plus_Yb", y1)

    def positive():
        if symbolic or m.h_times is None:
            Hf = m.function("plant_H")
        else:   # H column by column from the recursive pass H q̈_r (no symbolic n × n matrix)
            hf = numeric_fn("h", [q, qddr, pi], [m.h_times]).map(n)
            eye = np.eye(n)
            Hf = lambda qq, pp: hf(qq, eye, pp, kv)  # noqa: E731
        lo = np.array([c.limits[0] if c.limits else -np.pi for c in m.robot.coordinates])
        hi = np.array([c.limits[1] if c.limits else np.pi for c in m.robot.coordinates])
        end = min(time.monotonic() + budgets.per_check, ck.total_deadline)
        mins, used = np.inf, 0
        while used < 2000 and (used < 20 or time.monotonic() < end):
            mins = min(mins, float(np.linalg.eigvalsh(np.array(Hf(rng.uniform(lo, hi), m.pi_nominal)))[0]))
            used += 1
        return CheckResult("H_positive_definite", mins > 0, "sampled",
                           f"min eigenvalue {mins:.3g} at {used} random states within the joint limits, nominal "
                           "parameters")

    stage("H_positive_definite", positive)
    stage("base_parameters", lambda: _base_check(m))
    if m.robot.reference:
        stage("reference_parameters_map", lambda: _reference_check(m))
    return out
