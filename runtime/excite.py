"""Design of persistently exciting trajectories (thesis §4.4, beyond the thesis): ``roboadapt excite``.

**Parametrization.** One period-T finite Fourier series per joint,
q_i(t) = c_i + Σ_{k=1..K} [S_ik sin(kωt) + C_ik cos(kωt)], ω = 2π/T (``type: fourier``). It is
periodic, so one period's excitation repeats, and the sliding-window level of Definition 4.2 over
δ = T is the same at every t₁; its derivatives are exact, smooth and bounded by the K harmonics
(the §4.4C warning about "too complex" trajectories exciting unmodelled dynamics becomes a
bound on the highest frequency Kω, which the user chooses).

**Objective.** The per-unit-time excitation matrix P̄ = (1/T)∫₀ᵀ Y_dᵀY_d dt (§4.3, Y_d =
Y(q_d, q̇_d, q̇_d, q̈_d)) is integrated by the rectangle rule on N equispaced points of the
period, which for a smooth periodic integrand converges faster than any power of 1/N. Neither
λ_min(P̄) nor κ(P̄) is differentiable where eigenvalues cross, and the semidefinite form
"maximise t s.t. P̄ − tI ⪰ 0" needs an SDP solver, not IPOPT. We use the smooth spectral
p-means, exact functions of P̄ computed with matrix products and one inverse:

    λ₋ = (tr P̄⁻ᵖ)^(−1/p) ≤ λ_min ≤ m^(1/p) λ₋,    λ₊ = (tr P̄ᵖ)^(1/p), λ_max ≤ λ₊ ≤ m^(1/p) λ_max.

``--objective min-eig`` (the default) maximises log λ₋: with a scalar adaptation gain Γ = γI,
λ_min(P̄) sets the slowest linearised convergence rate of ã, and a larger excitation level makes
the loop more robust to noise (§4.3). ``--objective cond`` minimises log(λ₊/λ₋), an upper bound
of log κ tight to (2/p)·log m (p = 8: a factor 1.41 for m = 4, 1.78 for m = 10), the §4.3 measure;
but κ does not grow with the size of the motion, so on its own it settles on small slow motions
(on the four-bar arm κ = 1.06 with λ_min 130× below the sinusoid's), which is why it is not the
default. ``--objective logdet`` (D-optimal) maximises log det P̄ for comparison.

**Constraints,** on the same grid (each tightened by ``--margin``, then re-checked on a grid 8×
finer with the numeric trajectory class; where a limit is exceeded between grid points, that kind of limit is
tightened on the grid by the excess and the start re-solved from its result, up to
``REFINE_ATTEMPTS`` times; a design still outside a limit is refused):
position limits of the description (shrunk by ``--position-margin`` on the grid; the check grid
uses the description's limits themselves), ``--max-velocity``,
``--max-acceleration`` (scalars or one per joint; none by default), and the actuators' torque
limits of the description evaluated with the nominal model, τ = Y(q_d, q̇_d, q̇_d, q̈_d)â_nom + τ₀
(the inverse dynamics at nominal parameters, one Newton–Euler pass). ``--rest`` adds
q̇_d(0) = q̈_d(0) = 0 (hence at rest at the end of every period), a linear equality.

**Solver.** CasADi ``nlpsol`` with IPOPT; gradients and Jacobians are exact (algorithmic
differentiation of the same CasADi model the controllers are generated from). The Hessian is
exact up to 6 base parameters and IPOPT's limited-memory approximation above (``--hessian``):
on the spatial elbow (15 parameters) the latter reached a better optimum in a third of the time. Multi-start: ``--starts``
random initial coefficients drawn from ``numpy.random.default_rng(seed)``, each scaled into the
limits; the best verified design wins; the same seed gives the same trajectory.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from .excitation import analyze, load_trajectory
from .trajectories import Fourier

P_NORM = 8
CHECK_REFINE = 8
REFINE_ATTEMPTS = 4


class DesignFailed(Exception):
    """No start gave a trajectory within every limit (exit 1), or the budget ran out (exit 3)."""

    def __init__(self, message: str, budget: bool = False):
        super().__init__(message)
        self.budget = budget

    def __reduce__(self):
        return (DesignFailed, (str(self), self.budget))


def _per_joint(v, n, name):
    if v is None:
        return None
    a = np.asarray(v, dtype=float).ravel()
    if a.size == 1:
        a = np.full(n, float(a[0]))
    if a.size != n or not np.all(a > 0) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected one positive number or {n}")
    return a


def basis(period: float, K: int, ts: np.ndarray):
    """sin(kωt), cos(kωt) and their first and second time derivatives, each (K, N)."""
    w = 2 * math.pi / period
    k = np.arange(1, K + 1)[:, None] * w
    s, c = np.sin(k * ts[None, :]), np.cos(k * ts[None, :])
    return (s, c), (k * c, -k * s), (-k ** 2 * s, -k ** 2 * c)


def limits_of(model, v_max=None, a_max=None, position_margin=0.05):
    """The limits a design must respect: position box, velocity, acceleration, torque (per joint)."""
    n = model.n
    lo = np.array([c.limits[0] if c.limits else -np.inf for c in model.robot.coordinates], dtype=float)
    hi = np.array([c.limits[1] if c.limits else np.inf for c in model.robot.coordinates], dtype=float)
    if np.any(hi - lo <= 2 * position_margin):
        raise ValueError("--position-margin: larger than half a joint's range")
    tau = np.array([c.torque_limit if c.torque_limit else np.inf for c in model.robot.coordinates], dtype=float)
    return {"q_lower": lo, "q_upper": hi, "position_margin": position_margin, "v_max": _per_joint(v_max, n, "--max-velocity"),
            "a_max": _per_joint(a_max, n, "--max-acceleration"), "tau_max": tau}


def _point_function(model):
    """Per grid point: vec(YᵀY) (m²) and the nominal inverse-dynamics torque (n)."""
    n, m = model.n, model.m
    q, qd, qdd = (ca.SX.sym(x, n) for x in ("q", "qd", "qdd"))
    Y, _ = model.function("Y")(q, qd, qd, qdd)
    tau = model.function("tau_hat")(q, qd, qd, qdd, ca.DM(np.asarray(model.base.nominal, dtype=float)))
    return ca.Function("point", [q, qd, qdd], [ca.reshape(ca.mtimes(Y.T, Y), m * m, 1), tau])


def spectral_objective(Pbar, kind: str, p: int = P_NORM):
    """Smooth surrogates (module docstring): 'cond' log(λ₊/λ₋), 'min-eig' −log λ₋, 'logdet' −log det."""
    m = Pbar.shape[0]

    def log_tr_pow(A):
        s = ca.trace(A) / m                           # normalise so the powers stay O(1)
        B = A / s
        for _ in range(int(round(math.log2(p)))):
            B = ca.mtimes(B, B)
        return (ca.log(ca.trace(B)) / p + ca.log(s))  # = (1/p) log tr A^p

    if kind == "logdet":
        return -ca.log(ca.det(Pbar))
    Q = ca.inv(Pbar)
    lminus = -log_tr_pow(Q)                             # log λ₋
    if kind == "min-eig":
        return -lminus
    return log_tr_pow(Pbar) - lminus


def design(model, period: float, harmonics: int, *, grid_points: int | None = None, v_max=None, a_max=None,
           position_margin: float = 0.05, margin: float = 0.02, rest: bool = False, objective: str = "min-eig",
           starts: int = 4, seed: int = 0, hessian: str | None = None, max_iter: int = 300,
           time_limit: float = 600.0, verbose: bool = False) -> dict:
    """Optimise a Fourier trajectory (module docstring). Returns the best verified design."""
    t_start = time.perf_counter()
    n, m, K = model.n, model.m, int(harmonics)
    if m == 0:
        raise ValueError("the robot has no unknown parameters: nothing to excite")
    N = int(grid_points or max(100, 30 * K))
    ts = np.arange(N) * period / N
    (Bs, Bc), (Ds, Dc), (As, Ac) = basis(period, K, ts)
    lim = limits_of(model, v_max, a_max, position_margin)
    x = ca.MX.sym("x", n * (2 * K + 1))
    c = x[:n]
    S = ca.reshape(x[n:n + n * K], n, K)
    C = ca.reshape(x[n + n * K:], n, K)
    q = ca.repmat(c, 1, N) + ca.mtimes(S, ca.DM(Bs)) + ca.mtimes(C, ca.DM(Bc))
    qd = ca.mtimes(S, ca.DM(Ds)) + ca.mtimes(C, ca.DM(Dc))
    qdd = ca.mtimes(S, ca.DM(As)) + ca.mtimes(C, ca.DM(Ac))
    G, tau = _point_function(model).map(N)(q, qd, qdd)
    Pbar = ca.reshape(ca.sum2(G) / N, m, m)
    Pbar = 0.5 * (Pbar + Pbar.T)
    f = spectral_objective(Pbar, objective)
    g, lbg, ubg, kinds = [], [], [], []
    shrink = 1.0 - margin

    def add(expr, lo, hi, kind):
        g.append(ca.vec(expr))
        lbg.append(np.repeat(lo[:, None], N, axis=1).ravel(order="F"))
        ubg.append(np.repeat(hi[:, None], N, axis=1).ravel(order="F"))
        kinds.append(kind)

    finite_q = np.isfinite(lim["q_lower"]) | np.isfinite(lim["q_upper"])
    if finite_q.any():   # tightened by the position margin (the check grid uses the description's limits)
        add(q, lim["q_lower"] + position_margin, lim["q_upper"] - position_margin, "position")
    if lim["v_max"] is not None:
        add(qd, -shrink * lim["v_max"], shrink * lim["v_max"], "velocity")
    if lim["a_max"] is not None:
        add(qdd, -shrink * lim["a_max"], shrink * lim["a_max"], "acceleration")
    if np.isfinite(lim["tau_max"]).any():
        add(tau, -shrink * lim["tau_max"], shrink * lim["tau_max"], "torque")
    if rest:
        k = np.arange(1, K + 1, dtype=float)
        g += [ca.mtimes(S, ca.DM(k)), ca.mtimes(C, ca.DM(k ** 2))]
        lbg += [np.zeros(n), np.zeros(n)]
        ubg += [np.zeros(n), np.zeros(n)]
        kinds += ["rest", "rest"]
    g = ca.vertcat(*g)

    def bounds(fac):
        """The grid bounds with each kind's box shrunk by fac[kind] about its centre."""
        lo, hi = [], []
        for kind, a, b in zip(kinds, lbg, ubg):
            f = fac.get(kind, 1.0)
            with np.errstate(invalid="ignore"):
                mid = np.where(np.isfinite(a) & np.isfinite(b), 0.5 * (a + b), 0.0)
            lo.append(mid + (a - mid) * f)
            hi.append(mid + (b - mid) * f)
        return np.concatenate(lo), np.concatenate(hi)

    hess = hessian or ("exact" if m <= 6 else "limited-memory")
    opts = {"ipopt.print_level": 5 if verbose else 0, "print_time": False, "ipopt.max_iter": max_iter,
            "ipopt.tol": 1e-8, "ipopt.acceptable_tol": 1e-5, "ipopt.hessian_approximation": hess,
            "ipopt.sb": "yes"}
    t_build0 = time.perf_counter()
    solver = ca.nlpsol("excite", "ipopt", {"x": x, "f": f, "g": g}, opts)
    build_s = time.perf_counter() - t_build0
    evalf = ca.Function("ev", [x], [f, g])
    rng = np.random.default_rng(seed)
    runs, best = [], None
    for i in range(starts):
        remaining = time_limit - (time.perf_counter() - t_start)
        if remaining <= 0:
            break
        x0 = _initial_guess(rng, n, K, period, lim, Bs, Bc, Ds, Dc, As, Ac)
        solver_i = solver
        if remaining < time_limit:
            solver_i = ca.nlpsol("excite", "ipopt", {"x": x, "f": f, "g": g},
                                 {**opts, "ipopt.max_cpu_time": float(remaining)})
        t0 = time.perf_counter()
        fac, x_init, iters = {}, x0, 0
        for attempt in range(REFINE_ATTEMPTS):
            sol = solver_i(x0=x_init, lbg=bounds(fac)[0], ubg=bounds(fac)[1])
            st = solver_i.stats()
            iters += st.get("iter_count") or 0
            xs = np.array(sol["x"]).ravel()
            traj = _fourier(xs, n, K, period)
            check = verify(model, traj, period, lim, N * CHECK_REFINE)
            if check["within_limits"] or time.perf_counter() - t_start > time_limit:
                break
            for kind, r in check["ratios"].items():    # a limit exceeded between grid points:
                if r > 1.0:                             # tighten that kind on the grid and re-solve
                    fac[kind] = fac.get(kind, 1.0) * 0.995 / r
            x_init = xs
        f0 = float(evalf(x0)[0])
        run = {"start": i, "status": st.get("return_status"), "iterations": iters, "refinements": attempt,
               "seconds": round(time.perf_counter() - t0, 3), "objective_initial": f0,
               "objective": float(sol["f"]), "within_limits": check["within_limits"],
               "worst_limit_ratio": check["worst_ratio"]}
        runs.append(run)
        if check["within_limits"] and math.isfinite(run["objective"]) and (best is None or run["objective"] < best[0]["objective"]):
            best = (run, xs, check)
    elapsed = time.perf_counter() - t_start
    if best is None:
        budget = elapsed >= time_limit
        raise DesignFailed(("time budget of %g s exhausted" % time_limit) if budget and not runs else
                           "no start gave a trajectory within every limit (worst limit ratios: "
                           + ", ".join(f"{r['worst_limit_ratio']:.3g}" for r in runs) + ")", budget and not runs)
    run, xs, check = best
    traj = _fourier(xs, n, K, period)
    return {"trajectory": traj, "objective_kind": objective, "period": period, "harmonics": K, "grid_points": N,
            "hessian": hess, "seed": seed, "starts": runs, "best_start": run["start"], "verification": check,
            "limits": {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in lim.items()},
            "margin": margin, "rest": rest, "seconds": round(elapsed, 2), "build_seconds": round(build_s, 2)}


def _fourier(xs, n, K, period):
    c = xs[:n]
    S = xs[n:n + n * K].reshape(K, n).T      # CasADi reshape is column-major
    C = xs[n + n * K:].reshape(K, n).T
    return Fourier(period, c, S, C)


def _initial_guess(rng, n, K, period, lim, Bs, Bc, Ds, Dc, As, Ac):
    """Random coefficients, decaying as 1/k, centred in the position box and scaled to half the limits."""
    lo, hi = lim["q_lower"], lim["q_upper"]
    lo, hi = lo + lim["position_margin"], hi - lim["position_margin"]
    mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
    half = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (hi - lo), 1.0)
    k = np.arange(1, K + 1)
    S = rng.normal(size=(n, K)) / k
    C = rng.normal(size=(n, K)) / k
    q, qd, qdd = S @ Bs + C @ Bc, S @ Ds + C @ Dc, S @ As + C @ Ac
    r = np.abs(q).max(axis=1) / (0.5 * half)
    if lim["v_max"] is not None:
        r = np.maximum(r, np.abs(qd).max(axis=1) / (0.5 * lim["v_max"]))
    if lim["a_max"] is not None:
        r = np.maximum(r, np.abs(qdd).max(axis=1) / (0.5 * lim["a_max"]))
    r = np.maximum(r, 1e-12)
    S, C = S / r[:, None], C / r[:, None]
    return np.concatenate([mid, S.T.ravel(), C.T.ravel()])


def verify(model, traj, period: float, lim: dict, points: int) -> dict:
    """Re-evaluate every limit on ``points`` equispaced times of one period, shifted by half a step
    from the optimiser's grid, with the numeric trajectory (``Fourier.__call__``) and the model's
    nominal torque function; ratios are |value| / limit (≤ 1 is within)."""
    ts = (np.arange(points) + 0.5) * period / points
    vals = [traj(float(t)) for t in ts]
    q, qd, qdd = (np.array([v[i] for v in vals]) for i in range(3))
    fn = model.function("tau_hat").map(points)
    tau = np.array(fn(q.T, qd.T, qd.T, qdd.T, np.repeat(np.asarray(model.base.nominal, float)[:, None], points, 1))).T
    out = {}
    lo, hi = lim["q_lower"], lim["q_upper"]
    with np.errstate(invalid="ignore", divide="ignore"):
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        out["position"] = float(np.nanmax(np.where(np.isfinite(half), np.abs(q - mid) / half, 0.0)))
        out["velocity"] = float(np.max(np.abs(qd) / lim["v_max"])) if lim["v_max"] is not None else 0.0
        out["acceleration"] = float(np.max(np.abs(qdd) / lim["a_max"])) if lim["a_max"] is not None else 0.0
        out["torque"] = float(np.max(np.where(np.isfinite(lim["tau_max"]), np.abs(tau) / lim["tau_max"], 0.0)))
    worst = max(out.values())
    return {"ratios": out, "worst_ratio": worst, "within_limits": bool(worst <= 1.0), "points": points,
            "peak_torque": np.abs(tau).max(axis=0).tolist(), "peak_velocity": np.abs(qd).max(axis=0).tolist(),
            "peak_acceleration": np.abs(qdd).max(axis=0).tolist(),
            "q_range": [q.min(axis=0).tolist(), q.max(axis=0).tolist()]}


def trajectory_yaml(res: dict, robot_name: str, summary: dict) -> str:
    """The design as a file with a ``trajectory:`` block (paste it into any scenario) and a duration."""
    tr = res["trajectory"]
    r = lambda v: "[" + ", ".join(repr(float(x)) for x in v) + "]"  # noqa: E731
    lines = [f"# designed by roboadapt excite for {robot_name}: objective {res['objective_kind']}, "
             f"{res['harmonics']} harmonics, period {res['period']:g} s, seed {res['seed']}, "
             f"best of {len(res['starts'])} starts",
             f"# condition number of P over one period: {summary['condition_number']:.6g} (raw), "
             f"{summary['condition_number_scaled']:.6g} (unit-diagonal column scaling)",
             f"# worst |value|/limit on a {res['verification']['points']}-point check grid: "
             + ", ".join(f"{k} {v:.4f}" for k, v in res["verification"]["ratios"].items()),
             f"duration: {res['period']!r}",
             "trajectory:",
             "  type: fourier",
             f"  period: {res['period']!r}",
             f"  offset: {r(tr.c)}",
             "  sin:"] + [f"  - {r(row)}" for row in tr.S] + ["  cos:"] + [f"  - {r(row)}" for row in tr.C]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ command
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="roboadapt excite",
                                description="design a persistently exciting Fourier trajectory (thesis §4.4)")
    p.add_argument("robot", help="robot description (YAML)")
    p.add_argument("--out", required=True, help="write the trajectory YAML here")
    p.add_argument("--period", type=float, default=6.0, help="period T of the series, s (default 6)")
    p.add_argument("--harmonics", type=int, default=4, help="harmonics K per joint (default 4)")
    p.add_argument("--objective", choices=("min-eig", "cond", "logdet"), default="min-eig",
                   help="min-eig (default): maximise a smooth lower bound of λ_min; cond: minimise a smooth "
                   "upper bound of κ; logdet: maximise log det")
    p.add_argument("--max-velocity", help="rad/s (m/s): one number or one per joint, comma-separated")
    p.add_argument("--max-acceleration", help="rad/s² (m/s²): one number or one per joint, comma-separated")
    p.add_argument("--position-margin", type=float, default=0.05, help="keep this far inside the position limits")
    p.add_argument("--margin", type=float, default=0.02,
                   help="relative tightening of velocity, acceleration and torque limits on the grid")
    p.add_argument("--rest", action="store_true", help="start and end (every period) at rest")
    p.add_argument("--grid", type=int, help="grid points per period (default max(100, 30 K))")
    p.add_argument("--starts", type=int, default=4, help="multi-start count (default 4)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hessian", choices=("exact", "limited-memory"))
    p.add_argument("--max-iter", type=int, default=300)
    p.add_argument("--time-limit", type=float, default=600.0, help="budget in s for all starts (exit 3 past it)")
    p.add_argument("--compare", action="append", default=[],
                   help="a scenario or trajectory file to compare condition numbers with (repeatable)")
    p.add_argument("--force", action="store_true", help="overwrite --out")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--verbose", action="store_true", help="IPOPT's iteration log")
    p.add_argument("--debug", action="store_true", help="traceback on internal errors")
    return p


def _refined(r):
    return f" ({r['refinements']} re-solves with tightened grid limits)" if r["refinements"] else ""


def _floats(text, name):
    if text is None:
        return None
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"{name}: expected comma-separated numbers") from None


def excite_main(argv: list[str]) -> int:
    """``roboadapt excite ROBOT.yaml --out TRAJ.yaml [...]`` (exit codes: common.md)."""
    args = _parser().parse_args(argv)
    from roboadapt.symbolic.description import DescriptionError
    try:
        return _run(args)
    except DescriptionError as err:
        for path, reason in err.problems:
            print(f"error: {path}: {reason}" if path else f"error: {reason}", file=sys.stderr)
        return 2
    except DesignFailed as err:
        print(f"error: {err}", file=sys.stderr)
        return 3 if err.budget else 1
    except Exception as err:  # noqa: BLE001 - one-line message, traceback with --debug
        if args.debug:
            raise
        print(f"error: internal: {type(err).__name__}: {err}".splitlines()[0], file=sys.stderr)
        return 3


def _run(args) -> int:
    from roboadapt.symbolic.description import DescriptionError, load
    from roboadapt.symbolic.model import build_model
    bad = []
    if not (math.isfinite(args.period) and args.period > 0):
        bad.append(("--period", "must be positive"))
    if args.harmonics < 1:
        bad.append(("--harmonics", "must be at least 1"))
    if args.starts < 1:
        bad.append(("--starts", "must be at least 1"))
    if not (0 <= args.margin < 1):
        bad.append(("--margin", "must be in [0, 1)"))
    if args.position_margin < 0:
        bad.append(("--position-margin", "must be non-negative"))
    if args.grid is not None and args.grid < 4 * args.harmonics:
        bad.append(("--grid", "needs at least 4 points per harmonic"))
    if not args.time_limit > 0:
        bad.append(("--time-limit", "must be positive"))
    out = Path(args.out)
    if not out.parent.is_dir():
        bad.append(("--out", f"no such directory {out.parent}"))
    elif out.exists() and not args.force:
        bad.append(("--out", f"{out} exists (use --force)"))
    vmax = amax = None
    try:
        vmax = _floats(args.max_velocity, "--max-velocity")
        amax = _floats(args.max_acceleration, "--max-acceleration")
    except ValueError as err:
        bad.append(tuple(str(err).split(": ", 1)))
    if bad:
        raise DescriptionError(bad)
    robot = load(args.robot)
    comparisons = [(c, *load_trajectory(c, robot)[:2]) for c in args.compare]
    model = build_model(robot)
    if model.m == 0:
        raise DescriptionError([(args.robot, "the robot has no unknown parameters: nothing to excite")])
    try:
        limits_of(model, vmax, amax, args.position_margin)
    except ValueError as err:
        raise DescriptionError([tuple(str(err).split(": ", 1))]) from None
    res = design(model, args.period, args.harmonics, grid_points=args.grid, v_max=vmax, a_max=amax,
                 position_margin=args.position_margin, margin=args.margin, rest=args.rest,
                 objective=args.objective, starts=args.starts, seed=args.seed, hessian=args.hessian,
                 max_iter=args.max_iter, time_limit=args.time_limit, verbose=args.verbose)
    ana = analyze(model, res["trajectory"], args.period)
    if not ana["Y"]["positive_definite"]:
        raise DesignFailed("the best design within the limits does not excite every base parameter "
                           f"(κ = {ana['Y']['condition_number']:.3g}); nothing written")
    summary = {k: ana["Y"][k] for k in ("condition_number", "condition_number_scaled", "eigenvalues",
                                        "weakest_direction_text")}
    comp = []
    for path, traj, T in comparisons:
        a = analyze(model, traj, T)["Y"]
        comp.append({"trajectory": path, "duration": T, "condition_number": a["condition_number"],
                     "condition_number_scaled": a["condition_number_scaled"], "lambda_min_per_second":
                     a["eigenvalues"][0] / T})
    out.write_text(trajectory_yaml(res, robot.name, summary))
    report = {"robot": robot.name, "out": str(out), "objective": args.objective, "period": args.period,
              "harmonics": args.harmonics, "seconds": res["seconds"], "build_seconds": res["build_seconds"],
              "hessian": res["hessian"], "seed": args.seed, "starts": res["starts"], "best_start": res["best_start"],
              **summary, "lambda_min_per_second": summary["eigenvalues"][0] / args.period,
              "verification": res["verification"], "limits": res["limits"], "comparisons": comp}
    if args.json:
        from .excitation import _jsonable
        json.dump(_jsonable(report), sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(f"{robot.name}: wrote {out} ({args.harmonics} harmonics, period {args.period:g} s, objective "
          f"{args.objective}, {len(res['starts'])} starts, {res['seconds']:.1f} s)")
    for r in res["starts"]:
        print(f"  start {r['start']}: {r['status']}, {r['iterations']} iterations"
              f"{_refined(r)}, "
              f"{r['seconds']:.1f} s, "
              f"objective {r['objective']:.4g}, {'within limits' if r['within_limits'] else 'VIOLATES a limit'} "
              f"(worst ratio {r['worst_limit_ratio']:.3f})")
    print(f"  condition number {summary['condition_number']:.4g} (raw), {summary['condition_number_scaled']:.4g} "
          f"(unit-diagonal column scaling); λ_min/T = {report['lambda_min_per_second']:.4g}")
    print(f"  weakest direction: {summary['weakest_direction_text']}")
    for c in comp:
        print(f"  vs {c['trajectory']} ({c['duration']:g} s): condition number {c['condition_number']:.4g} "
              f"(raw), {c['condition_number_scaled']:.4g} (scaled); λ_min/T = {c['lambda_min_per_second']:.4g}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(excite_main(sys.argv[1:]))
