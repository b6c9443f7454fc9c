"""Persistent excitation of a desired trajectory (thesis ch. 4, §6.5): ``roboadapt excitation``.

What is computed, for a robot model and a desired trajectory q_d(t) on [0, T]:

* Y_d(t) = Y(q_d, q̇_d, q̇_d, q̈_d), the Slotine–Li regressor of eq. 3-4 over the adapted base
  parameters a (Lemma 4.1: its persistent excitation is the convergence condition of Theorem 4.2),
  and the persistent-excitation matrix of §4.3, P = ∫₀ᵀ Y_dᵀ Y_d dt;
* W_d = L(p)[Y₁(q_d, q̇_d, q̈_d)] with L(p) = λ_f/(p + λ_f), the filtered regressor of the
  prediction-error estimators (eq. 6-4, §6.5), from rest (W_d(0) = 0, as the estimators start),
  and P_W = ∫₀ᵀ W_dᵀ W_d dt;
* for each: eigenvalues, the condition number κ = λ_max/λ_min (the §4.3 measure), the condition
  number after *unit-diagonal column scaling* (P_s = D⁻¹ P D⁻¹ with D = diag(√P_ii), i.e. each
  column of Y_d normalised to unit energy; it removes the dependence on the units of the base
  parameters, and by van der Sluis' theorem is within a factor m of the best diagonal scaling),
  the weakest direction (unit eigenvector of λ_min, written as a combination of the base
  parameters), and the sliding-window levels of Definition 4.2,
  α₁(δ) = min over t₁ of λ_min ∫_{t₁}^{t₁+δ} Y_dᵀY_d dt,  α₂(δ) = max over t₁ of λ_max of the same,
  over windows [t₁, t₁ + δ] ⊂ [0, T] starting on the grid.

Quadrature: the trajectory is sampled on a uniform grid of N (even) intervals, h = T/N ≤ ``dt``
(default 1 ms, at most ``MAX_INTERVALS``); P is the composite Simpson rule on that grid (error
O(h⁴) for a smooth integrand; ``tests/test_excitation.py`` measures the order). The window
integrals of α(δ) come from the cumulative trapezoidal rule on the same grid (O(h²)), δ rounded
to a whole number of steps. The filter is advanced by its exact solution for an input linear
between samples (first-order hold), O(h²).

``excitation_main`` is the command; it exits 0 when P is positive definite (the trajectory is
persistently exciting over [0, T] in the sense λ_min(P) > 1e-10·λ_max(P)), 1 when it is not,
2 on bad input, 3 on an internal error.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

DT = 1e-3
MAX_INTERVALS = 20000
RANK_TOL = 1e-10
DEFAULT_LAMBDA_F = 30.0      # rad/s: the filter bandwidth of the §6.6 simulations


# ------------------------------------------------------------------ sampling
def grid(T: float, dt: float = DT) -> np.ndarray:
    """Uniform grid of [0, T] with an even number N of intervals, h = T/N ≤ dt (N ≤ MAX_INTERVALS)."""
    N = max(2, 2 * math.ceil(T / (2 * dt)))
    N = min(N, MAX_INTERVALS)
    return np.linspace(0.0, T, N + 1)


def sample_trajectory(traj, ts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d, q̇_d, q̈_d at the times ts, each (len(ts), n)."""
    vals = [traj(float(t)) for t in ts]
    return tuple(np.array([np.asarray(v[i], dtype=float) for v in vals]) for i in range(3))


def _mapped(fn, args):
    """Evaluate a CasADi function at N points at once; each output as (N, rows, cols)."""
    N = args[0].shape[0]
    F = fn.map(N)
    outs = F(*[a.T for a in args])
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    r, c = fn.size_out(0)
    return np.array(outs[0]).reshape(r, N, c).transpose(1, 0, 2)


def desired_regressor(model, q, qd, qdd) -> np.ndarray:
    """Y_d(t_j) = Y(q_d, q̇_d, q̇_d, q̈_d) (Lemma 4.1), shape (N, n, m)."""
    return _mapped(model.function("Y"), [q, qd, qd, qdd])


def filtered_regressor(model, q, qd, qdd, h: float, lambda_f: float) -> np.ndarray:
    """W_d = λ_f/(p + λ_f)[Y₁(q_d, q̇_d, q̈_d)] (eq. 6-4, §6.5), W_d(0) = 0, uniform step h.

    Exact step of ẇ = λ_f (y − w) for y linear between samples:
    w⁺ = e w + y⁺ − e y − (1 − e)/(λ_f h) (y⁺ − y), e = exp(−λ_f h)."""
    Y1 = _mapped(model.function("Y1"), [q, qd, qdd])
    e = math.exp(-lambda_f * h)
    g = (1 - e) / (lambda_f * h)
    W = np.zeros_like(Y1)
    for k in range(len(Y1) - 1):
        W[k + 1] = e * W[k] + Y1[k + 1] - e * Y1[k] - g * (Y1[k + 1] - Y1[k])
    return W


def simpson_weights(N: int, h: float) -> np.ndarray:
    """Composite Simpson weights h/3·(1, 4, 2, 4, …, 4, 1) for N (even) intervals."""
    if N % 2:
        raise ValueError("Simpson's rule needs an even number of intervals")
    w = np.full(N + 1, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    return w * h / 3.0


def excitation_matrix(Ys: np.ndarray, h: float) -> np.ndarray:
    """P = ∫ Yᵀ Y dt (§4.3) by composite Simpson over samples Ys (N+1, n, m)."""
    w = simpson_weights(len(Ys) - 1, h)
    return np.einsum("j,jia,jib->ab", w, Ys, Ys)


def window_levels(Ys: np.ndarray, h: float, windows) -> list[dict]:
    """Definition 4.2 over sliding windows: α₁(δ) = min_t₁ λ_min, α₂(δ) = max_t₁ λ_max of
    ∫_{t₁}^{t₁+δ} Yᵀ Y dt, for t₁ on the grid and [t₁, t₁ + δ] inside the sampled interval."""
    G = np.einsum("jia,jib->jab", Ys, Ys)
    cum = np.concatenate([np.zeros((1,) + G.shape[1:]), np.cumsum(0.5 * h * (G[1:] + G[:-1]), axis=0)])
    N = len(Ys) - 1
    out = []
    for d in windows:
        k = int(round(d / h))
        if k < 1 or k > N:
            continue
        S = cum[k:] - cum[:-k]
        ev = np.linalg.eigvalsh(S)
        j = int(np.argmin(ev[:, 0]))
        out.append({"delta": k * h, "alpha1": float(ev[j, 0]), "alpha2": float(ev[:, -1].max()),
                    "t1_at_alpha1": float(j * h)})
    return out


# ------------------------------------------------------------------ analysis
def combination(v: np.ndarray, names: list[str], tol: float = 0.01) -> str:
    """'0.98·a1 − 0.17·a3' for a unit vector (sign fixed: largest component positive)."""
    v = v * (1.0 if v[np.argmax(np.abs(v))] >= 0 else -1.0)
    terms = [(c, nm) for c, nm in zip(v, names) if abs(c) >= tol]
    s = ""
    for i, (c, nm) in enumerate(terms):
        sign = ("-" if c < 0 else "") if i == 0 else (" - " if c < 0 else " + ")
        s += f"{sign}{abs(c):.3g}*{nm}"
    return s or "0"


def spectrum(P: np.ndarray, names: list[str]) -> dict:
    """Eigenvalues, κ raw and unit-diagonal-scaled, weakest directions of a PE matrix."""
    w, V = np.linalg.eigh(P)
    d = np.sqrt(np.clip(np.diag(P), 0, None))
    ok = bool(np.all(d > 0))
    out = {"eigenvalues": w.tolist(),
           "condition_number": float(w[-1] / w[0]) if w[0] > 0 else math.inf,
           "positive_definite": bool(w[0] > RANK_TOL * max(w[-1], 0.0)),
           "weakest_direction": _sign(V[:, 0]).tolist(),
           "weakest_direction_text": combination(V[:, 0], names)}
    if ok:
        Ps = P / np.outer(d, d)
        ws, Vs = np.linalg.eigh(Ps)
        u = Vs[:, 0] / d
        u = _sign(u / np.linalg.norm(u))
        out.update({"scaled_eigenvalues": ws.tolist(),
                    "condition_number_scaled": float(ws[-1] / ws[0]) if ws[0] > 0 else math.inf,
                    "weakest_direction_scaled": u.tolist(),
                    "weakest_direction_scaled_text": combination(u, names)})
    else:
        out.update({"scaled_eigenvalues": None, "condition_number_scaled": math.inf,
                    "weakest_direction_scaled": None, "weakest_direction_scaled_text": None})
    return out


def _sign(v):
    return v * (1.0 if v[np.argmax(np.abs(v))] >= 0 else -1.0)


def default_windows(T: float, count: int = 24) -> np.ndarray:
    """Window lengths δ, log-spaced from T/100 to T."""
    return np.geomspace(T / 100.0, T, count)


def analyze(model, traj, T: float, dt: float = DT, lambda_f: float = DEFAULT_LAMBDA_F, windows=None) -> dict:
    """The full excitation report of ``traj`` on [0, T] (see the module docstring)."""
    ts = grid(T, dt)
    h = ts[1] - ts[0]
    q, qd, qdd = sample_trajectory(traj, ts)
    names = list(model.base.names)
    Yd = desired_regressor(model, q, qd, qdd)
    Wd = filtered_regressor(model, q, qd, qdd, h, lambda_f)
    win = default_windows(T) if windows is None else np.asarray(windows, dtype=float)
    res = {"duration": T, "intervals": len(ts) - 1, "step": h,
           "quadrature": "composite Simpson (P); cumulative trapezoid (windows); first-order-hold filter",
           "lambda_f": lambda_f,
           "base_parameters": [{"name": nm, "expression": _fmt(e), "nominal": float(v)}
                               for nm, e, v in zip(names, model.base.expressions, model.base.nominal)]}
    for key, Ys in (("Y", Yd), ("W", Wd)):
        P = excitation_matrix(Ys, h)
        res[key] = {"matrix": P.tolist(), **spectrum(P, names), "windows": window_levels(Ys, h, win)}
    return res


def _fmt(expr):
    from roboadapt.symbolic.base_parameters import format_expression
    return format_expression(expr)


def plot(res: dict, path: str | Path, title: str = "") -> None:
    """Eigenvalues of P and P_W, and α₁(δ), α₂(δ) of Definition 4.2 (matplotlib, Agg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    m = len(res["Y"]["eigenvalues"])
    x = np.arange(1, m + 1)
    for off, key, lab in ((-0.2, "Y", "P (Y_d)"), (0.2, "W", f"P_W (W_d, λ_f = {res['lambda_f']:g})")):
        ev = np.clip(res[key]["eigenvalues"], 1e-300, None)
        ax1.bar(x + off, ev, width=0.4, label=f"{lab}, κ = {res[key]['condition_number']:.3g}")
    ax1.set_yscale("log")
    ax1.set_xlabel("eigenvalue index")
    ax1.set_ylabel("eigenvalue")
    ax1.legend(fontsize=8)
    for key, st in (("Y", "-"), ("W", "--")):
        wl = res[key]["windows"]
        d = [r["delta"] for r in wl]
        ax2.loglog(d, np.clip([r["alpha1"] for r in wl], 1e-300, None), "b" + st, label=f"α1(δ), {key}")
        ax2.loglog(d, [r["alpha2"] for r in wl], "r" + st, label=f"α2(δ), {key}")
    ax2.set_xlabel("window δ (s)")
    ax2.set_ylabel("min λ_min / max λ_max over windows")
    ax2.legend(fontsize=8)
    fig.suptitle(title or "persistent excitation (Definition 4.2)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ chapter-4 studies
THESIS_PATHS = (("s3_4_4_adaptive", "sinusoid (eq. 3-23), 3 s"),
                ("s3_4_6_polyrest_adaptive", "polynomial + rest (§3.4.6A), 4 s"),
                ("s3_4_6_poly_adaptive", "polynomial (§3.4.6C), 4 s"))


def thesis_studies(scenario_dir: str | Path | None = None) -> dict:
    """The §4.3 condition numbers of the §3.4 trajectories on the four-bar arm, and the §4.4A
    harmonic example (Y_d(1,3) for q_d = (2 sin t, sin t), velocity squared as in eq. 3-21):
    its harmonic amplitudes at kω, k = 0..7, and the excitation of that one-frequency path over 2π.
    For ``reproduce``; every number is the same computation as ``roboadapt excitation``."""
    from roboadapt.runtime import scenario as scenario_mod
    from roboadapt.runtime.simulate import trajectory_of
    from roboadapt.runtime.trajectories import Expression
    from roboadapt.symbolic.model import build_model
    folder = Path(scenario_dir) if scenario_dir else Path(__file__).resolve().parents[1] / "robots" / "scenarios" / "thesis"
    model, rows = None, []
    for stem, label in THESIS_PATHS:
        scn = scenario_mod.load(folder / f"{stem}.yaml")
        model = model or build_model(scn.robot)
        r = analyze(model, trajectory_of(scn), scn.doc.duration, windows=[])
        rows.append({"scenario": stem, "trajectory": label, "duration": scn.doc.duration,
                     **{k: r["Y"][k] for k in ("condition_number", "condition_number_scaled", "eigenvalues",
                                                "weakest_direction_text")},
                     "condition_number_W": r["W"]["condition_number"]})
    traj = Expression(["2*sin(t)", "sin(t)"])
    N = 256
    ts = np.arange(N) * 2 * math.pi / N
    Ys = desired_regressor(model, *sample_trajectory(traj, ts))
    amp = np.abs(np.fft.rfft(Ys[:, 0, 2])) * 2 / N
    amp[0] /= 2
    h = analyze(model, traj, 2 * math.pi, windows=[])
    return {"paths": rows,
            "harmonic_example": {"Yd13_amplitudes": amp[:8].tolist(),
                                 "condition_number": h["Y"]["condition_number"],
                                 "condition_number_scaled": h["Y"]["condition_number_scaled"],
                                 "weakest_direction_text": h["Y"]["weakest_direction_text"]}}


# ------------------------------------------------------------------ input
def load_trajectory(path: str | Path, robot, duration: float | None = None):
    """(trajectory, duration, source, scenario-or-None) from a scenario file or a trajectory block.

    A block file is either a mapping ``trajectory: {...}`` (optionally with ``duration``) or the
    trajectory mapping itself (it has ``type``). The duration is ``duration`` if given, else the
    file's, else a fourier trajectory's period or a point-to-point trajectory's own length."""
    from pydantic import ValidationError

    from roboadapt.runtime import scenario as scenario_mod
    from roboadapt.runtime.simulate import trajectory_of
    from roboadapt.symbolic.description import DescriptionError, _path, load_yaml, read_text

    path = Path(path)
    raw = load_yaml(read_text(path), path.name)
    if not isinstance(raw, dict):
        raise DescriptionError([(str(path), "expected a mapping (a scenario or a trajectory block)")])
    scn = None
    if "law" in raw or "robot" in raw:
        scn = scenario_mod.load(path)
        if scn.robot.name != robot.name:
            raise DescriptionError([(f"{path}: robot", f"the scenario is for robot {scn.robot.name!r}, "
                                     f"not {robot.name!r}")])
        tr, T = scn.doc.trajectory, scn.doc.duration
    else:
        block, where = (raw["trajectory"], "trajectory") if "trajectory" in raw else (raw, "")
        extra = set(raw) - {"trajectory", "duration", "name"} if "trajectory" in raw else set()
        if extra:
            raise DescriptionError([(f"{path}: {sorted(extra)[0]}", "unknown key")])
        if not isinstance(block, dict):
            raise DescriptionError([(f"{path}: {where or '<document>'}", "expected a mapping")])
        try:
            tr = scenario_mod.Trajectory.model_validate(block)
        except ValidationError as err:
            raise DescriptionError([(f"{path}: " + ".".join(x for x in (where, _path(e["loc"])) if x),
                                     "unknown key" if e["type"] == "extra_forbidden" else e["msg"])
                                    for e in err.errors()]) from None
        problems = _block_problems(tr, robot.n, where or "trajectory")
        if problems:
            raise DescriptionError([(f"{path}: {p}", r) for p, r in problems])
        T = raw.get("duration") if "trajectory" in raw else None
        if T is not None and not (isinstance(T, (int, float)) and math.isfinite(T) and T > 0):
            raise DescriptionError([(f"{path}: duration", "must be a positive number")])
    traj = trajectory_of(SimpleNamespace(doc=SimpleNamespace(trajectory=tr), robot=robot))
    T = duration if duration is not None else T
    if T is None:
        T = getattr(traj, "period", None) or getattr(traj, "duration", None)
    if T is None:
        raise DescriptionError([("--duration", f"{path} gives no duration; pass --duration")])
    return traj, float(T), scn


def _block_problems(tr, n, where):
    """The scenario loader's trajectory checks, for a trajectory given on its own."""
    from roboadapt.runtime import scenario as scenario_mod
    from roboadapt.symbolic import expressions as ex
    if tr.type == "fourier":
        return scenario_mod.fourier_problems(tr, n, where)
    out = []
    if tr.type == "expression":
        if not tr.q or len(tr.q) != n:
            return [(f"{where}.q", f"expected {n} expressions in t")]
        for i, txt in enumerate(tr.q):
            try:
                ex.parse(txt, ["t"])
            except ex.ExpressionError as err:
                out.append((f"{where}.q[{i}]", f"invalid expression: {err}"))
    if tr.type == "point-to-point":
        wp = tr.waypoints_deg or tr.waypoints
        if not wp or len(wp) < 2 or any(len(w) != n for w in wp):
            out.append((f"{where}.waypoints_deg", f"expected at least two waypoints of {n} values"))
        if not tr.move_time > 0 or tr.rest_time < 0 or tr.repeat < 1:
            out.append((where, "move_time must be positive, rest_time non-negative, repeat >= 1"))
    if tr.type == "sinusoid":
        for k in ("offset", "amplitude", "omega"):
            v = getattr(tr, k)
            if v is not None and len(v) != n:
                out.append((f"{where}.{k}", f"expected {n} values"))
    return out


# ------------------------------------------------------------------ command
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="roboadapt excitation",
                                description="persistent excitation of a desired trajectory (thesis ch. 4, §6.5)")
    p.add_argument("robot", help="robot description (YAML)")
    p.add_argument("trajectory", help="scenario file, or a file with a trajectory block")
    p.add_argument("--duration", type=float, help="analyse [0, T] (default: the scenario's duration)")
    p.add_argument("--dt", type=float, default=DT, help=f"largest quadrature step, s (default {DT})")
    p.add_argument("--lambda-f", type=float, help="filter bandwidth of W_d, rad/s (default: the "
                   f"scenario's gains.lambda_f, else {DEFAULT_LAMBDA_F:g})")
    p.add_argument("--windows", help="comma-separated window lengths δ in s (default: 24 from T/100 to T)")
    p.add_argument("--plot", help="write the figure (PNG) here")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--debug", action="store_true", help="traceback on internal errors")
    return p


def excitation_main(argv: list[str]) -> int:
    """``roboadapt excitation ROBOT.yaml TRAJECTORY [--json] [--plot F.png]`` (exit codes: common)."""
    args = _parser().parse_args(argv)
    from roboadapt.symbolic.description import DescriptionError
    try:
        return _run(args)
    except DescriptionError as err:
        for path, reason in err.problems:
            print(f"error: {path}: {reason}" if path else f"error: {reason}", file=sys.stderr)
        return 2
    except (OSError, MemoryError, RuntimeError, ValueError, np.linalg.LinAlgError) as err:
        if args.debug:
            raise
        print(f"error: internal: {type(err).__name__}: {err}".splitlines()[0], file=sys.stderr)
        return 3


def _run(args) -> int:
    from roboadapt.symbolic.description import DescriptionError, load
    from roboadapt.symbolic.model import build_model
    bad = []
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        bad.append(("--duration", "must be positive"))
    if not (math.isfinite(args.dt) and args.dt > 0):
        bad.append(("--dt", "must be positive"))
    if args.lambda_f is not None and not (math.isfinite(args.lambda_f) and args.lambda_f > 0):
        bad.append(("--lambda-f", "must be positive"))
    windows = None
    if args.windows:
        try:
            windows = [float(x) for x in args.windows.split(",")]
        except ValueError:
            bad.append(("--windows", "expected comma-separated numbers"))
        else:
            if not all(math.isfinite(x) and x > 0 for x in windows):
                bad.append(("--windows", "window lengths must be positive"))
    if bad:
        raise DescriptionError(bad)
    robot = load(args.robot)
    traj, T, scn = load_trajectory(args.trajectory, robot, args.duration)
    if windows is not None and max(windows) > T:
        raise DescriptionError([("--windows", f"a window is longer than the duration {T:g} s")])
    lam = args.lambda_f or (scn.doc.gains.lambda_f if scn is not None and scn.doc.gains.lambda_f else None) \
        or DEFAULT_LAMBDA_F
    model = build_model(robot)
    if model.m == 0:
        raise DescriptionError([(args.robot, "the robot has no unknown parameters: nothing to excite")])
    res = analyze(model, traj, T, args.dt, lam, windows)
    res.update({"robot": robot.name, "trajectory": str(args.trajectory)})
    ok = res["Y"]["positive_definite"]
    if args.plot:
        plot(res, args.plot, f"{robot.name}: {Path(args.trajectory).name}, T = {T:g} s")
    if args.json:
        json.dump(_jsonable(res), sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0 if ok else 1
    print(f"{robot.name}: excitation of {args.trajectory} over [0, {T:g}] s "
          f"({res['intervals']} Simpson intervals, h = {res['step']:.3g} s)")
    for b in res["base_parameters"]:
        print(f"  {b['name']} = {b['expression']}")
    for key, lab in (("Y", "P = ∫ Y_dᵀY_d dt (§4.3)"), ("W", f"P_W = ∫ W_dᵀW_d dt (§6.5, λ_f = {lam:g})")):
        r = res[key]
        print(f"  {lab}")
        print("    eigenvalues: " + ", ".join(f"{v:.4g}" for v in r["eigenvalues"]))
        print(f"    condition number {r['condition_number']:.4g} (raw), {r['condition_number_scaled']:.4g} "
              f"(unit-diagonal column scaling)")
        print(f"    weakest direction: {r['weakest_direction_text']}")
        if r["weakest_direction_scaled_text"]:
            print(f"    weakest direction (scaled): {r['weakest_direction_scaled_text']}")
        print("    window δ (s) -> α1, α2: " + "; ".join(
            f"{w['delta']:.3g} -> {w['alpha1']:.3g}, {w['alpha2']:.3g}" for w in r["windows"][::4]))
    print("persistently exciting over [0, T]" if ok else "NOT persistently exciting: P is singular")
    return 0 if ok else 1


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


if __name__ == "__main__":  # pragma: no cover
    sys.exit(excitation_main(sys.argv[1:]))
