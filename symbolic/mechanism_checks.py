"""``roboadapt check MECHANISM.yaml``: the structural properties of an integrated mechanism.

=====================================  ======================================================  =========
check                                  what                                                    method
=====================================  ======================================================  =========
``degrees_of_freedom``                 Grübler–Kutzbach count = number of coordinates θ         exact (counting)
``closure_scan``                       every robot reaches its constraint over the θ range,     sampled
                                       Φ_q non-singular (Z defined), no branch jump
``Z_solves_closure_<robot>``           Φ_q Z̃ + d Φ_θ ≡ 0, i.e. Z = ∂q/∂θ (eq. 8-2)                 exact
``M_symmetric``                        Z̃ᵀHZ̃ symmetric for every robot (and M_e)                  exact
``Mdot_minus_2C_skew_symmetric``       d⁴[(Ṁᵢ − 2C_θ,ᵢ) + (…)ᵀ] ≡ 0 for every robot term         exact
``C_thetad_equals_b``                  d⁴[C_θθ̇ − Ṁθ̇ + ∂T/∂θ] ≡ 0 (C_θθ̇ is the Coriolis vector)    exact
``evaluated_forms_equal_proved``       the evaluated M, C_θ (Z = Z̃/d, Ż by AD) = the scaled     sampled
                                       forms / dᵏ, at random (q, θ)
``linear_parametrization_Y``, ``_Y1``  Mθ̈_r + C_θθ̇_r + g_θ + F_θ and F are linear in π          exact (structural)
``base_parameters``                    rank and map a = K π_U on the constraint manifold       exact if the
                                       (exact elimination off the manifold, when its rank      exact rank
                                       equals the numeric rank on the manifold)                 matches
``linear_parametrization_Y_base``      Y a + tau0 = the torque form, at manifold points         sampled
``M_positive_definite``                min eigenvalue of M over the θ scan, nominal π           sampled
=====================================  ======================================================  =========

Exact identities are decided in the ring of :mod:`roboadapt.symbolic.trigpoly` with the robot's
joints qᵢ and the angle coordinates as angles, the plain coordinates, θ̇ and πᵢ as free
variables, and the exact kinematic constants; each identity is first multiplied by a power of
dᵢ = det Φᵢ,q so that it is a polynomial (:mod:`roboadapt.symbolic.integrated` explains what
this proves).  A ring normal form that exceeds its time budget falls back to sampling, and says so.
"""
from __future__ import annotations

import json
import sys
import time

import casadi as ca
import numpy as np

from . import checks as _checks
from .checks import CheckResult
from .description import DescriptionError
from .integrated import IntegratedModel, build_integrated, manifold_samples
from .mechanism import Mechanism, is_mechanism_document, load  # noqa: F401  (re-exported for the CLI)
from .trigpoly import NotExact, TrigRing, normal_forms

#: exact budget for one mechanism's ring normal forms (seconds), all checks together, and per check
EXACT_BUDGET_MECHANISM = 45.0
EXACT_BUDGET_PER_CHECK = getattr(_checks, "EXACT_BUDGET_PER_CHECK", 20.0)


class _Ring:
    """Exact or sampled decision of "expr ≡ 0" for one robot term of an integrated model."""

    def __init__(self, im: IntegratedModel, samples: int = 20, seed: int = 1):
        self.im = im
        self.deadline = time.monotonic() + EXACT_BUDGET_MECHANISM
        self.samples = samples
        self.rng = np.random.default_rng(seed)
        self.ang = [co.angle for co in im.mech.coordinates]

    def inputs(self, t):
        im = self.im
        tha = ca.vertcat(*[s for s, a in zip(im.th_list, self.ang) if a]) if any(self.ang) else ca.SX(0, 1)
        thp = ca.vertcat(*[s for s, a in zip(im.th_list, self.ang) if not a]) if not all(self.ang) else ca.SX(0, 1)
        ins = [t.model.q, tha, thp, im.thd, t.model.pi, im.pi_env, t.model.kappa, im.table.vector]
        names = ["q", "tha", "thp", "thd", "pi", "pie", "kappa", "kappam"]
        return ins, names

    def zero(self, name: str, t, exprs) -> CheckResult:
        ins, names = self.inputs(t)
        fn = ca.Function(name, ins, [ca.vertcat(*[ca.vec(e) for e in exprs])], names, ["r"])
        circles = {"kappa": t.model.kin.constants.circles, "kappam": self.im.table.circles}
        t0 = time.perf_counter()
        try:
            tr = TrigRing(fn, {"q": True, "tha": True},
                          {"kappa": t.model.kin.constants.exact, "kappam": self.im.table.exact},
                          sign_inputs=("thd",), circle_inputs=circles)
            (polys,) = normal_forms(fn, tr, min(self.deadline, time.monotonic() + EXACT_BUDGET_PER_CHECK))
            bad = [i for i, p in enumerate(polys) if p != 0]
            if bad and (circles["kappa"] or circles["kappam"]):
                return self.sampled(name, t, fn, "not an identity for every value of the constant angles with "
                                                 "irrational cosine or sine, so decided numerically")
            if bad:
                return CheckResult(name, False, "exact", f"{len(bad)} of {len(polys)} element(s) do not reduce to "
                                                         f"zero, e.g. {str(polys[bad[0]])[:160]}",
                                   time.perf_counter() - t0)
            nterms = sum(len(p.terms()) for p in polys)
            return CheckResult(name, True, "exact", f"{len(polys)} element(s) reduce to the zero polynomial "
                                                    f"(robot {t.name!r}, {len(tr.names)} ring variables)",
                               time.perf_counter() - t0, data={"terms": nterms})
        except NotExact as err:
            return self.sampled(name, t, fn, f"{err}; decided numerically" if "budget" in str(err)
                                else f"not in the exact fragment ({err})")

    def sampled(self, name, t, fn, why) -> CheckResult:
        im = self.im
        worst = 0.0
        for _ in range(self.samples):
            args = []
            for i in range(fn.n_in()):
                nm = fn.name_in(i)
                if nm == "kappa":
                    args.append(t.model.kappa_values)
                elif nm == "kappam":
                    args.append(im.table.values)
                elif nm in ("q", "tha"):
                    args.append(self.rng.uniform(-np.pi, np.pi, fn.nnz_in(i)))
                else:
                    args.append(self.rng.normal(size=fn.nnz_in(i)))
            worst = max(worst, float(np.max(np.abs(np.array(fn(*args))), initial=0.0)))
        return CheckResult(name, worst < 1e-9, "sampled",
                           f"{why}; max |residual| {worst:.2e} at {self.samples} random states")


def _scaled_forms(im: IntegratedModel, t):
    """Polynomial (denominator-free) forms of one robot term: see integrated.py.

    D̃f = d·ḟ = ∂f/∂q (Z̃θ̇) + d ∂f/∂θ θ̇;  d⁴Ṁᵢ = d D̃N − 2N D̃d  (N = Z̃ᵀHZ̃);
    d⁴C_θ,ᵢ = Z̃ᵀH(d D̃Z̃ − Z̃ D̃d) + d Z̃ᵀ C(q, Z̃θ̇) Z̃."""
    m = t.model
    q, th, thd, Zn, d = m.q, im.theta, im.thd, t.Zn, t.d

    def Dt(f, w):
        return ca.jtimes(f, q, ca.mtimes(Zn, w)) + d * ca.jtimes(f, th, w)
    H = m.H
    N = ca.mtimes([Zn.T, H, Zn])
    Ct = ca.substitute(m.C, m.qd, ca.mtimes(Zn, thd))
    Dd = Dt(d, thd)
    Mdot4 = d * Dt(N, thd) - 2 * N * Dd
    C4 = ca.mtimes([Zn.T, H, d * Dt(Zn, thd) - Zn * Dd]) + d * ca.mtimes([Zn.T, Ct, Zn])
    return N, Mdot4, C4


def skew_lemma(n: int, n1: int, coriolis=None) -> tuple[bool, str]:
    """The factorization's skew property for *every* robot, in free symbols (a ring proof).

    Z, Ż (n×n₁) free; H, Ḣ symmetric free; S skew free and C := ½(Ḣ − S), which is every C with
    Ḣ − 2C skew (eq. 2-8).  With Ṁ = ŻᵀHZ + ZᵀḢZ + ZᵀHŻ (the product rule) and
    C_θ = ZᵀHŻ + ZᵀCZ:  (Ṁ − 2C_θ) + (Ṁ − 2C_θ)ᵀ ≡ 0.  ``coriolis(Z, Ż, H, C)`` replaces the
    factorization (for tests: a wrong one must fail)."""
    def sym(name, rows, cols):
        return ca.SX.sym(name, rows, cols)

    def symmetric(name):
        A = ca.SX.zeros(n, n)
        for i in range(n):
            for j in range(i, n):
                A[i, j] = A[j, i] = ca.SX.sym(f"{name}{i}{j}")
        return A
    Z, Zd = sym("Z", n, n1), sym("Zd", n, n1)
    H, Hd = symmetric("H"), symmetric("Hd")
    S = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(i + 1, n):
            x = ca.SX.sym(f"S{i}{j}")
            S[i, j], S[j, i] = x, -x
    C = 0.5 * (Hd - S)
    Mdot = ca.mtimes([Zd.T, H, Z]) + ca.mtimes([Z.T, Hd, Z]) + ca.mtimes([Z.T, H, Zd])
    Ct = (coriolis or (lambda Z, Zd, H, C: ca.mtimes([Z.T, H, Zd]) + ca.mtimes([Z.T, C, Z])))(Z, Zd, H, C)
    P = Mdot - 2 * Ct
    free = ca.symvar(ca.vertcat(ca.vec(Z), ca.vec(Zd), ca.vec(H), ca.vec(Hd), ca.vec(S)))
    fn = ca.Function("lemma", [ca.vertcat(*free)], [ca.vec(P + P.T)], ["x"], ["r"])
    (polys,) = normal_forms(fn, TrigRing(fn, {}, {}))
    bad = sum(p != 0 for p in polys)
    return bad == 0, f"{len(polys) - bad} of {len(polys)} element(s) reduce to the zero polynomial in {len(free)} free symbols"


def robot_skew(model) -> tuple[bool, str]:
    """The robot's own Ḣ − 2C skew (eq. 2-8), exactly in the ring (the lemma's premise)."""
    from .christoffel import inertia_rate

    N = inertia_rate(model.H, model.q, model.qd) - 2 * model.C
    fn = ca.Function("skew", [model.q, model.qd, model.pi, model.kappa], [ca.vec(N + N.T)],
                     ["q", "qd", "pi", "kappa"], ["r"])
    try:
        tr = TrigRing(fn, {"q": True}, {"kappa": model.kin.constants.exact},
                      circle_inputs={"kappa": model.kin.constants.circles})
        (polys,) = normal_forms(fn, tr, time.monotonic() + EXACT_BUDGET_PER_CHECK)
    except NotExact as err:
        return False, f"not decided exactly ({err})"
    return all(p == 0 for p in polys), "Ḣ − 2C + (Ḣ − 2C)ᵀ reduces to the zero polynomial"


def check_mechanism(mech: Mechanism, im: IntegratedModel | None = None) -> list[CheckResult]:
    """Every check of the module table, in order."""
    out: list[CheckResult] = []
    t0 = time.perf_counter()
    im = im or build_integrated(mech)
    ok = mech.dof == mech.n1
    out.append(CheckResult("degrees_of_freedom", ok, "exact (counting)",
                           f"Grübler–Kutzbach ({'planar' if mech.planar else 'spatial; a point contact on a plane is 1 equation'}): "
                           f"{mech.dof_statement()}; coordinates: "
                           + ", ".join(f"{co.name} (of {mech.constraints[co.constraint].name}, range "
                                       f"[{co.range[0]:.4g}, {co.range[1]:.4g}])" for co in mech.coordinates)))
    scanned = [k for k in mech.samples if isinstance(k, tuple)]
    branches = "; ".join(f"{rob}: q = ({', '.join(f'{x:.3f}' for x in mech.samples[(rob, co)][0])}) at {co} = "
                         f"{mech.samples[co][0]:.4g}" for rob, co in scanned)
    planes = [k for k in mech.samples if isinstance(k, str) and k.startswith("plane:")]
    if planes:      # a plane contact: a 2-D grid of (σ1, σ2)
        branches = "; ".join(f"{k[6:]}: q = ({', '.join(f'{x:.3f}' for x in mech.samples[k][1][0])}) at "
                             f"(σ1, σ2) = ({mech.samples[k][0][0][0]:.4g}, {mech.samples[k][0][0][1]:.4g})"
                             for k in planes)
        out.append(CheckResult("closure_scan", True, "sampled",
                               f"{len(planes)} plane contact closure(s) solved by Newton continuation on a serpentine "
                               f"grid of {len(mech.samples[planes[0]][0])} (σ1, σ2) points of the declared box: "
                               "reachable within the joint limits, Φ_q non-singular (Z defined), no branch jump; "
                               f"assembly branch {branches}", time.perf_counter() - t0))
    else:
        out.append(CheckResult("closure_scan", True, "sampled",
                               f"{len(scanned)} robot closure(s) solved by Newton continuation at "
                               f"{len(next(iter(mech.samples.values())))} θ per coordinate: reachable within the joint "
                               f"limits, Φ_q non-singular (Z defined), no branch jump; assembly branch {branches}",
                               time.perf_counter() - t0))
    ring = _Ring(im)
    scaled = {}
    for t in im.terms:
        Pq = ca.jacobian(t.phi, t.model.q)
        Pt = ca.jacobian(t.phi, im.theta)
        r = ring.zero(f"Z_solves_closure_{t.name}", t, [ca.mtimes(Pq, t.Zn) + t.d * Pt])
        out.append(r)
        scaled[t.name] = _scaled_forms(im, t)

    def per_term(name, make, what):
        t1 = time.perf_counter()
        rs = [ring.zero(name, t, make(t)) for t in im.terms]
        exact = all(r.method == "exact" for r in rs)
        res = CheckResult(name, all(r.holds for r in rs), "exact" if exact else "sampled",
                          f"{what}: " + "; ".join(r.detail for r in rs), time.perf_counter() - t1,
                          data={"per_robot": [r.as_dict() for r in rs]})
        out.append(res)
        return res

    per_term("M_symmetric", lambda t: [scaled[t.name][0] - scaled[t.name][0].T],
             "Z̃ᵀHZ̃ − (Z̃ᵀHZ̃)ᵀ ≡ 0 per robot (M_e is diagonal)")

    def skew(t):
        _, Md4, C4 = scaled[t.name]
        P = Md4 - 2 * C4
        return [P + P.T]
    res = per_term("Mdot_minus_2C_skew_symmetric", skew,
                   "d⁴[(Ṁᵢ − 2C_θ,ᵢ) + (Ṁᵢ − 2C_θ,ᵢ)ᵀ] ≡ 0 per robot term (M_e constant, C_e = 0)"
                   + (" — one coordinate: C_θ = ½Ṁ, eq. 8-16" if im.n1 == 1 else ""))
    if res.holds and res.method != "exact":
        # the concrete normal form was out of reach: prove the factorization's property for every
        # robot (free symbols) and the premise Ḣᵢ − 2Cᵢ skew on each robot, as for large robots
        t1 = time.perf_counter()
        lemma_ok, lemma = skew_lemma(max(t.model.n for t in im.terms), im.n1)
        prem = [(t.name, *robot_skew(t.model)) for t in im.terms]
        if lemma_ok and all(ok for _, ok, _ in prem):
            res.method = "exact (by construction)"
            res.detail = ("for the definition C_θ = Σ(ZᵀHŻ + ZᵀCZ), Ṁ by the product rule: (Ṁ − 2C_θ) + (…)ᵀ ≡ 0 for "
                          f"every Z, Ż, symmetric H, Ḣ and C with Ḣ − 2C skew ({lemma}); premise Ḣᵢ − 2Cᵢ skew: "
                          + "; ".join(f"{nm}: {why}" for nm, _, why in prem)
                          + f"; the concrete form was checked numerically: {res.detail}")
            res.seconds += time.perf_counter() - t1

    def coriolis(t):
        m = t.model
        N, Md4, C4 = scaled[t.name]
        thd, d, Zn = im.thd, t.d, t.Zn
        grads = []
        for k in range(im.n1):
            e = ca.DM.zeros(im.n1, 1)
            e[k] = 1
            Dk = lambda f: ca.jtimes(f, m.q, ca.mtimes(Zn, e)) + d * ca.jtimes(f, im.theta, e)  # noqa: E731
            DkM4 = d * Dk(N) - 2 * N * Dk(d)
            grads.append(0.5 * ca.mtimes([thd.T, DkM4, thd]))
        return [ca.mtimes(C4, thd) - ca.mtimes(Md4, thd) + ca.vertcat(*grads)]
    per_term("C_thetad_equals_b", coriolis, "d⁴[C_θθ̇ − Ṁθ̇ + ∂T/∂θ] ≡ 0 per robot term, T = ½θ̇ᵀMθ̇ with "
                                            "∂/∂θ along the closure (C_θ θ̇ is the Lagrangian Coriolis vector)")

    # evaluated forms against the scaled (proved) forms
    t1 = time.perf_counter()
    worst = 0.0
    rng = np.random.default_rng(7)
    for t in im.terms:
        N, Md4, C4 = scaled[t.name]
        Mi = ca.mtimes([t.Z.T, t.model.H, t.Z])
        Ci = ca.mtimes([t.Z.T, t.model.H, t.Zdot]) + ca.mtimes(
            [t.Z.T, ca.substitute(t.model.C, t.model.qd, ca.mtimes(t.Z, im.thd)), t.Z])
        d = t.d
        res = [Mi - N / d ** 2, Ci - C4 / d ** 4, ca.jtimes(Mi, t.model.q, ca.mtimes(t.Z, im.thd))
               + ca.jtimes(Mi, im.theta, im.thd) - Md4 / d ** 4]
        f = ca.Function("cmp", [t.model.q, im.theta, im.thd, t.model.pi, t.model.kappa, im.table.vector],
                        [ca.vertcat(*[ca.vec(r) for r in res]), ca.vertcat(ca.vec(Mi), ca.vec(Ci))])
        for _ in range(20):
            r, ref = f(rng.uniform(-np.pi, np.pi, t.model.n), rng.uniform(-np.pi, np.pi, im.n1),
                       rng.normal(size=im.n1), t.model.pi_nominal * rng.uniform(0.5, 1.5, t.model.pi_nominal.size),
                       t.model.kappa_values, im.table.values)
            worst = max(worst, float(np.abs(np.array(r)).max() / max(1.0, float(np.abs(np.array(ref)).max()))))
    out.append(CheckResult("evaluated_forms_equal_proved", worst < 1e-9, "sampled",
                           "the evaluated M, C_θ, Ṁ (Z = Z̃/d, Ż by automatic differentiation; what later code "
                           f"generation evaluates) against the proved scaled forms: max relative difference {worst:.1e} "
                           "at 20 random (q, θ, θ̇, π) per robot", time.perf_counter() - t1))

    # linearity in π, structurally
    t1 = time.perf_counter()
    notes, lin_ok = [], True
    for key, expr in (("Y", im.slotine_li(im.thdr, im.thddr)), ("Y1", im.slotine_li(im.thd, im.thdd))):
        J = ca.jacobian(expr, im.pi)
        second = ca.jacobian(ca.vec(J), im.pi).nnz()
        at0 = ca.substitute(expr, im.pi, ca.SX.zeros(im.pi.shape))
        zero0 = all(at0[i].is_zero() for i in range(at0.numel()))
        ok = second == 0 and zero0
        lin_ok &= ok
        out.append(CheckResult(f"linear_parametrization_{key}", ok, "exact (structural)",
                               ("Mθ̈_r + C_θθ̇_r + g_θ + F_θ" if key == "Y" else "F = Mθ̈ + C_θθ̇ + g_θ + F_θ (eq. 8-6)")
                               + f" is linear in the {im.pi.numel()} stacked standard parameters (robots' and "
                               f"environment's): ∂²/∂π² has {second} structural nonzeros, value at π = 0 "
                               f"{'structurally 0' if zero0 else 'not 0'}; so Y = ∂(…)/∂π reproduces it exactly",
                               time.perf_counter() - t1))
    # base parameters on the manifold
    t1 = time.perf_counter()
    b = im.base
    nU = len(im.unknown)
    how = ("exact elimination over ℚ of the columns (scaled by dᵢ⁴) for free (q, θ), whose rank equals the "
           "numeric rank on the constraint manifold" if b.get("method") == "exact"
           else f"numeric on the constraint manifold ({b.get('why_sampled') or 'no exact reduction'})")
    out.append(CheckResult("base_parameters", b["rank"] == b.get("numeric_rank", b["rank"]) and b["residual"] < 1e-9,
                           b.get("method", "sampled"),
                           f"{b['rank']} base parameter(s) from {nU} unknown standard parameter(s): {how}; rank on "
                           f"the manifold (SVD at 80 random manifold states) = {b.get('numeric_rank')}; "
                           f"|Y_U − Y_B K| / |Y_U| = {b['residual']:.1e} there",
                           time.perf_counter() - t1,
                           data={"base_parameters": [{"name": n, "expression": e, "nominal": float(v)} for n, e, v in
                                                     zip(b["names"], b["expressions"], b["nominal"])],
                                 "unknown_standard_parameters": [im.param_names[i] for i in im.unknown]}))
    t1 = time.perf_counter()
    fY, fY1 = im.function("Y"), im.function("Y1")
    lhs = ca.Function("lhs", [im.q, im.theta, im.thd, im.thdr, im.thddr, im.pi],
                      [im.numeric(im.slotine_li(im.thdr, im.thddr))])
    U = im.unknown
    worst = 0.0
    rng = np.random.default_rng(11)
    for q, th in manifold_samples(im, 10, seed=5):
        pi = im.pi_nominal.copy()
        pi[U] = pi[U] * rng.uniform(0.5, 1.5, len(U)) if U else pi[U]
        a = b["K"] @ pi[U] if U else np.zeros(0)
        v = [rng.normal(size=im.n1) for _ in range(3)]
        Y, tau0 = fY(q, th, *v)
        ref = np.array(lhs(q, th, *v, pi)).ravel()
        got = (np.array(Y) @ a if U else 0) + np.array(tau0).ravel()
        worst = max(worst, float(np.abs(got - ref).max() / max(1.0, np.abs(ref).max())))
        Y1, t01 = fY1(q, th, v[0], v[2])
        assert np.array(Y1).shape == np.array(Y).shape
    out.append(CheckResult("linear_parametrization_Y_base", worst < 1e-9, "sampled",
                           f"Y(q, θ, θ̇, θ̇_r, θ̈_r) a + tau0 against the torque form at 10 random manifold states and "
                           f"random unknown parameters: max relative difference {worst:.1e}", time.perf_counter() - t1))
    # M > 0 over the scan
    t1 = time.perf_counter()
    fM = im.function("M")
    mins = np.inf
    grids = [mech.samples[co.name] for co in mech.coordinates]
    count = 0
    if im.n1 == 1:
        for idx in range(0, len(grids[0]), 4):
            th = np.array([grids[0][idx]])
            qs = np.concatenate([mech.samples[(pr.name, mech.coordinates[0].name)][idx] for pr in mech.robots])
            mins = min(mins, float(np.linalg.eigvalsh(np.array(fM(qs, th, im.pi_nominal)))[0]))
            count += 1
    else:
        for q, th in manifold_samples(im, 200, seed=9):
            mins = min(mins, float(np.linalg.eigvalsh(np.array(fM(q, th, im.pi_nominal)))[0]))
            count += 1
    out.append(CheckResult("M_positive_definite", bool(mins > 0), "sampled",
                           f"min eigenvalue of M {mins:.4g} at {count} points of the θ range on the manifold, nominal "
                           "parameters (M = M_e + Σ ZᵢᵀHᵢZᵢ with Hᵢ > 0 and Zᵢ ≠ 0 wherever Z is defined)",
                           time.perf_counter() - t1))
    return out


def check_main(path: str, as_json: bool) -> int:
    """``roboadapt check MECHANISM.yaml [--json]``: print the report, return the exit code
    (0 every check holds, 1 one fails, 2 the document is rejected, 3 internal error)."""
    t0 = time.perf_counter()
    try:
        mech = load(path)
        im = build_integrated(mech)
    except DescriptionError as err:
        for p, reason in err.problems:
            print(f"error: {p}: {reason}" if p else f"error: {reason}", file=sys.stderr)
        return 2
    except RuntimeError as err:       # a closure that the validation scan solved but sampling did not
        print(f"error: {err}", file=sys.stderr)
        return 3
    except Exception as err:          # noqa: BLE001  (exit 3: one line, never a traceback)
        print(f"internal error: {type(err).__name__}: {err}", file=sys.stderr)
        return 3
    t_build = time.perf_counter() - t0
    try:
        results = check_mechanism(mech, im)
    except Exception as err:          # noqa: BLE001
        print(f"internal error: {type(err).__name__}: {err}", file=sys.stderr)
        return 3
    ok = all(r.holds for r in results)
    b = im.base
    if as_json:
        doc = {"mechanism": mech.name, "dof": mech.dof, "coordinates": [co.name for co in mech.coordinates],
               "robots": [pr.name for pr in mech.robots], "all_hold": ok, "derivation_seconds": round(t_build, 3),
               "standard_parameters": [{"name": n, "nominal": float(v), "unknown": i in set(im.unknown)}
                                       for i, (n, v) in enumerate(zip(im.param_names, im.pi_nominal))],
               "checks": [r.as_dict() for r in results]}
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0 if ok else 1
    print(f"{mech.name}: {mech.title}".rstrip(": "))
    print(f"  {mech.n1} generalized coordinate(s) ({', '.join(co.name for co in mech.coordinates)}), robots "
          f"{', '.join(pr.name for pr in mech.robots)}; {im.pi.numel()} standard parameters, {len(im.unknown)} "
          f"unknown; derived in {t_build:.2f} s")
    print()
    width = max(len(r.name) for r in results)
    for r in results:
        print(f"  {'holds' if r.holds else 'FAILS'}  {r.name:<{width}}  [{r.method}]  {r.detail}")
    print()
    print(f"  base parameters a ({b['rank']}, {b.get('method', 'sampled')}; a = K pi_U):")
    for n, e, v in zip(b["names"], b["expressions"], b["nominal"]):
        print(f"    {n} = {e}    (nominal {v:.6g})")
    print()
    print("all checks hold" if ok else "SOME CHECKS FAIL")
    return 0 if ok else 1
