"""The chapter 4 studies of ``roboadapt reproduce`` (thesis §4.3, §4.4A, with §3.4.7C): persistent
excitation measured on the thesis's trajectories and linked to what the closed loop does.

* ``4.3`` — the condition numbers of ∫ Y_dᵀY_d dt on the §3.4 trajectories (the table of
  :func:`roboadapt.runtime.excitation.thesis_studies`);
* ``4.3-direction`` — at the end of a non-exciting run (the §3.4.6 polynomial paths) the parameter
  error ã = â − a lies along the weakest eigenvector of that path's excitation matrix; the
  exciting sinusoid is the control;
* ``4.3-second-path`` — the §4.3 "straight line, then circle" remark: estimates learned on one
  path reused, adaptive and non-adaptive (Γ = 0), on a new path, against starting from scratch;
* ``4.4A`` — the harmonic example, Y_d(1,3) for q_d = (2 sin t, sin t);
* ``4.4-design`` — the designed trajectory against the sinusoid at the same Γ: parameter
  convergence times (the issue's acceptance: faster convergence, measured);
* ``4.3-drift`` — excitation level against parameter drift under velocity noise, 600 s, with and
  without the dead zone, on a designed exciting trajectory, the sinusoid and a polynomial path.

Every run is the generated C closed loop of :func:`roboadapt.runtime.compiled_loop.run_compiled`
at 1 kHz (the §3.4 simulation setting of ``robots/scenarios/thesis``).  The designed trajectory
(``robots/scenarios/trajectories/fourbar_excited.yaml``, ``roboadapt excite``'s output) is a
``type: fourier`` block; the compiled loop does not run that type yet, so it runs as the
*expression* trajectory of the same Fourier series (:func:`fourier_as_expression`; its
derivatives are CasADi's exact ones, equal to the Fourier class's to rounding, tested).

Decisions (docs/excitation.md, "Chapter 4 in reproduce"):

* the weakest direction is that of P = ∫₀ᵀ Y_dᵀY_d dt over the run's own duration (the same base
  parameters a as the estimates); the angle is between the lines (0°–90°, the sign of an
  eigenvector is arbitrary);
* the new path of the second-path study is a joint-space circle,
  q_d = (π/2 + 0.6 sin 4t, 2π/3 + 0.6 cos 4t), 3 s — a motion neither first path contains;
* the drift study's noise is white velocity noise of σ = 0.05 rad/s on every measurement (the
  level of ``robots/sweeps/fourbar_noise_deadzone.yaml``), the same seed on every path; the dead
  zone is 0.2 rad/s on each sᵢ, i.e. 4σ (the thesis sizes it from the sensor resolution, §5.3);
  the excitation level is α₁(δ) of Definition 4.2 with δ = 2π s (the sinusoid's common period,
  longer than one period of the other two paths), over windows starting in [0, 2π];
* drift is measured after the initial adaptation: D = max over [60 s, T] of ‖ã(t)‖ − ‖ã(60 s)‖; the
  level of the parameter error on a path is the mean of ‖ã(t)‖ over [60 s, T] (the largest value
  is one noise excursion), and the level of the tracking error the RMS of |q̃| over [60 s, T] (a
  peak is one excursion: its order between paths changes with the noise seed, the RMS's does not);
  the paths are ranked by κ over one period of each (the §4.3 measure), and α₁ is checked against
  that ranking.
"""
from __future__ import annotations

import copy
import functools
import math
from pathlib import Path

import numpy as np

from .verdicts import Claim, Study, reduction

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "robots" / "scenarios" / "thesis"
DESIGNED = ROOT / "robots" / "scenarios" / "trajectories" / "fourbar_excited.yaml"
A_TRUE = np.array([0.15, 0.04, 0.03, 0.025])
A_NORM = float(np.linalg.norm(A_TRUE))

NEW_PATH = ["pi/2 + 0.6*sin(4*t)", "2*pi/3 + 0.6*cos(4*t)"]
NOISE = 0.05            # rad/s, white velocity noise (σ)
DEADZONE = 0.2          # rad/s on each s_i: 4σ
DRIFT_FROM = 60.0       # s: drift is measured after the initial adaptation
ALPHA_WINDOW = 2 * math.pi
PERIODS = {"sinusoid": 2 * math.pi, "polyrest": 4.0}   # the designed one's is its file's period
DIRECTION_LOG_EVERY = 10   # the direction runs: every 10th sample (the last one is always kept)
DRIFT_LOG_EVERY = 10    # drift runs keep every 10th sample (100 Hz); the metrics of the run itself stay at 1 kHz


# ------------------------------------------------------------------ plumbing
@functools.lru_cache(maxsize=None)
def _raw(name: str) -> dict:
    from roboadapt.symbolic.description import load_yaml, read_text
    return load_yaml(read_text(SCEN / f"{name}.yaml"), f"{name}.yaml")


def scenario_doc(base: str, **update) -> dict:
    """A thesis scenario document (``robots/scenarios/thesis/BASE.yaml``) with top-level keys replaced."""
    doc = copy.deepcopy(_raw(base))
    doc.update(copy.deepcopy(update))
    return doc


@functools.lru_cache(maxsize=None)
def model():
    """The four-bar arm's model (built once per process)."""
    from roboadapt.symbolic.description import load
    from roboadapt.symbolic.model import build_model
    return build_model(load(ROOT / "robots" / "fourbar_arm.yaml"))


def simulate(doc: dict):
    """Validate ``doc`` as a scenario (relative paths against the thesis folder) and run it in C."""
    from .compiled_loop import run_compiled
    from .scenario import from_document
    scn = from_document(doc, SCEN / f"{doc.get('name', 'ch4')}.yaml", allow_long=True)
    return scn, run_compiled(scn, model())


def fourier_as_expression(tr: dict) -> dict:
    """The expression trajectory q_i = c_i + Σ_k S_ik sin(kωt) + C_ik cos(kωt), ω = 2π/period, of
    a ``type: fourier`` block (numbers written with ``repr``, so the series is the same double for
    double up to the order of the sums)."""
    w = 2 * math.pi / float(tr["period"])
    out = []
    for c, S, C in zip(tr["offset"], tr["sin"], tr["cos"]):
        terms = [repr(float(c))]
        for k, (s, co) in enumerate(zip(S, C), start=1):
            terms += [f"({float(s)!r})*sin({k}*{w!r}*t)", f"({float(co)!r})*cos({k}*{w!r}*t)"]
        out.append(" + ".join(terms))
    return {"type": "expression", "q": out}


@functools.lru_cache(maxsize=None)
def designed_trajectory() -> dict:
    """The committed ``roboadapt excite`` design for the four-bar arm (its ``trajectory:`` block)."""
    from roboadapt.symbolic.description import load_yaml, read_text
    return load_yaml(read_text(DESIGNED), DESIGNED.name)["trajectory"]


def _traj_obj(tr: dict):
    from types import SimpleNamespace

    from .scenario import Trajectory
    from .simulate import trajectory_of
    return trajectory_of(SimpleNamespace(doc=SimpleNamespace(trajectory=Trajectory.model_validate(tr)),
                                         robot=model().robot))


def excitation_of(tr: dict, T: float, windows=()) -> dict:
    """The Y_d part of ``roboadapt excitation``'s analysis of a trajectory block over [0, T] (the same
    functions of :mod:`roboadapt.runtime.excitation`: grid, Simpson P, spectrum, window levels; the
    filtered W_d is not needed here): ``matrix``, ``eigenvalues``, ``condition_number``,
    ``weakest_direction(_text)``, ``windows``."""
    from . import excitation as ex
    ts = ex.grid(T)
    h = ts[1] - ts[0]
    Y = ex.desired_regressor(model(), *ex.sample_trajectory(_traj_obj(tr), ts))
    P = ex.excitation_matrix(Y, h)
    return {"matrix": P.tolist(), **ex.spectrum(P, list(model().base.names)),
            "windows": ex.window_levels(Y, h, list(windows))}


def angle_to(v: np.ndarray, x: np.ndarray) -> float:
    """Angle in degrees between the lines of v and x (0–90°)."""
    c = abs(float(np.dot(v, x))) / (np.linalg.norm(v) * np.linalg.norm(x))
    return math.degrees(math.acos(min(1.0, c)))


def _peaks(r, t_max=None, t_min=0.0):
    t = r.log["t"]
    e = np.degrees(np.abs(r.log["q"] - r.log["q_d"]))
    m = (t >= t_min) & ((t <= t_max) if t_max is not None else True)
    return [float(x) for x in e[m].max(axis=0)]


def _a_err(r):
    return np.linalg.norm(r.log["a_hat"] - r.log["a_true"], axis=1)


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _fmt(x: float) -> str:
    return f"{x:.3g}"


# ------------------------------------------------------------------ §4.3: condition numbers
@functools.lru_cache(maxsize=None)
def _thesis_studies() -> dict:
    from .excitation import thesis_studies
    return thesis_studies(SCEN)


def pe_condition_numbers() -> dict:
    """§4.3: condition number of ∫ Y_dᵀY_d dt with Y_d = Y(q_d, q̇_d, q̇_d, q̈_d), per trajectory
    (the computation of ``roboadapt excitation``, :func:`roboadapt.runtime.excitation.thesis_studies`)."""
    return {row["trajectory"]: float(row["condition_number"]) for row in _thesis_studies()["paths"]}


# ------------------------------------------------------------------ ã along the weakest direction
DIRECTION_RUNS = (("poly_x10", "s3_4_6_poly_adaptive_x10", "polynomial §3.4.6C"),
                  ("polyrest_x10", "s3_4_6_polyrest_adaptive_x10", "polynomial + rest §3.4.6A"),
                  ("poly", "s3_4_6_poly_adaptive", "polynomial §3.4.6C"),
                  ("polyrest", "s3_4_6_polyrest_adaptive", "polynomial + rest §3.4.6A"),
                  ("sinusoid", "s3_4_4_adaptive", "sinusoid eq. 3-23 (control)"),
                  ("sinusoid_40", "s3_4_4_adaptive", "sinusoid eq. 3-23 (control)"))


def direction_study(out=None, figures=False, progress=None, durations: dict | None = None) -> dict:
    """§4.1.1/§4.3: on a trajectory that is not persistently exciting, parameter errors along the
    weak directions of P = ∫₀ᵀ Y_dᵀY_d dt cause (almost) no tracking error, so adaptation leaves
    them: at the end of the run ã = â − a should lie along P's weakest eigenvector.  Per run: the
    angle between ã(T) and that eigenvector, ‖ã(T)‖, the share of ‖ã‖² in each eigen-direction, and
    the angle over time.  ``durations``: run key → seconds (the tests shorten the 40-s runs)."""
    say = progress or (lambda line: None)
    durations = durations or {}
    res, curves = {}, {}
    for key, name, label in DIRECTION_RUNS:
        T = durations.get(key, 40.0 if key == "sinusoid_40" else _raw(name)["duration"])
        doc = scenario_doc(name, duration=T, log_every=DIRECTION_LOG_EVERY)
        if doc["trajectory"]["type"] == "point-to-point":
            cyc = doc["trajectory"]["move_time"] * 2 + 2 * doc["trajectory"]["rest_time"]
            doc["trajectory"]["repeat"] = max(1, int(math.ceil(T / cyc)))
        scn, r = simulate(doc)
        ex = excitation_of(doc["trajectory"], T)
        P = np.array(ex["matrix"])
        w, V = np.linalg.eigh(P)
        e = _a_err(r)
        at = r.log["a_hat"] - r.log["a_true"]
        share = (V.T @ at[-1]) ** 2 / float(at[-1] @ at[-1])
        res[key] = {"label": f"{label}, {T:g} s", "scenario": name, "duration": T, "condition_number": float(w[-1] / w[0]),
                    "eigenvalues": w.tolist(), "weakest_direction": ex["weakest_direction_text"],
                    "a_err": float(e[-1]), "a_err_rel": float(e[-1] / A_NORM),
                    "angle_deg": angle_to(V[:, 0], at[-1]), "share": share.tolist(),
                    "a_tilde": at[-1].tolist()}
        k = np.unique(np.linspace(0, len(at) - 1, 400).astype(int))
        curves[key] = (r.log["t"][k], [angle_to(V[:, 0], at[j]) if e[j] > 0 else 90.0 for j in k], e[k])
        say(f"study §4.3-direction: {key} angle {res[key]['angle_deg']:.2f}°")
    figs = []
    if figures and out is not None:
        plt = _plt()
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.2))
        for key, (t, ang, e) in curves.items():
            ax1.plot(t, ang, label=res[key]["label"])
            ax2.semilogy(t, np.maximum(e, 1e-12), label=res[key]["label"])
        ax1.set_xlabel("t (s)")
        ax1.set_ylabel("angle between ã(t) and P's weakest eigenvector (deg)")
        ax1.set_ylim(0, 90)
        ax2.set_xlabel("t (s)")
        ax2.set_ylabel("‖â − a‖ (kg·m²)")
        ax2.legend(fontsize=7)
        fig.suptitle("§4.3: ã along the weakest excitation direction (angle 0° = along it)")
        fig.tight_layout()
        fig.savefig(Path(out) / "s4_3_weakest_direction.png", dpi=110)
        plt.close(fig)
        figs.append(("ã and the weakest direction of P, over time", "s4_3_weakest_direction.png"))
    return {"ch4_direction": res, "_figures": figs, "_metrics": res}


def _d(R, key, field):
    return R["ch4_direction"][key][field]


# ------------------------------------------------------------------ §4.3: second path
def second_path_study(out=None, figures=False, progress=None, duration: float = 3.0) -> dict:
    """§4.3 ("a straight line, then a circle"): learn â on a first path, then run the new path
    (:data:`NEW_PATH`, ``duration`` s) from those estimates, adaptive (Γ = 0.03) and non-adaptive
    (adaptation ``none``: Γ = 0, â fixed), against the adaptive run from â(0) = 0.  First paths:
    the exciting sinusoid of eq. 3-23 (3 s) and the non-exciting polynomial + rest (§3.4.6A, 4 s).
    Per run: the peak |q̃| of each joint in the first second and over the run, ‖ã‖ at the end."""
    say = progress or (lambda line: None)
    first = {}
    for key, name in (("sinusoid", "s3_4_4_adaptive"), ("polyrest", "s3_4_6_polyrest_adaptive")):
        _, r = simulate(scenario_doc(name))
        first[key] = {"scenario": name, "a_hat": [float(x) for x in r.metrics["final_a_hat"]],
                      "a_err": float(_a_err(r)[-1])}
    new = {"type": "expression", "q": list(NEW_PATH)}
    runs = (("scratch", "zero", "gradient", "adaptive from â(0) = 0"),
            ("sin_adaptive", first["sinusoid"]["a_hat"], "gradient", "adaptive from the sinusoid's â"),
            ("sin_fixed", first["sinusoid"]["a_hat"], "none", "non-adaptive (Γ = 0) with the sinusoid's â"),
            ("poly_adaptive", first["polyrest"]["a_hat"], "gradient", "adaptive from the polynomial's â"),
            ("poly_fixed", first["polyrest"]["a_hat"], "none", "non-adaptive (Γ = 0) with the polynomial's â"))
    res, logs = {"first": first, "new_path": list(NEW_PATH), "duration": duration}, {}
    for key, a0, adapt, label in runs:
        doc = scenario_doc("s3_4_4_adaptive", name=f"ch4_second_{key}", trajectory=new, duration=duration,
                           initial_estimates=a0, adaptation=adapt)
        _, r = simulate(doc)
        res[key] = {"label": label, "first_second": _peaks(r, t_max=1.0), "peak": _peaks(r),
                    "last_second": _peaks(r, t_min=duration - 1.0), "a_err": float(_a_err(r)[-1])}
        logs[key] = r.log
        say(f"study §4.3-second-path: {key}")
    res["new_path_condition_number"] = float(excitation_of(new, duration)["condition_number"])
    figs = []
    if figures and out is not None:
        plt = _plt()
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharex=True)
        for key, *_rest in runs:
            lg = logs[key]
            e = np.degrees(lg["q"] - lg["q_d"])
            for j, ax in enumerate(axes):
                ax.plot(lg["t"], e[:, j], label=res[key]["label"])
        for j, ax in enumerate(axes):
            ax.set_xlabel("t (s)")
            ax.set_ylabel(f"q̃{j + 1} (deg)")
        axes[1].legend(fontsize=7)
        fig.suptitle("§4.3: estimates learned on a first path, reused on a new path (joint-space circle)")
        fig.tight_layout()
        fig.savefig(Path(out) / "s4_3_second_path.png", dpi=110)
        plt.close(fig)
        figs.append(("the new path from learned and from zero estimates", "s4_3_second_path.png"))
    return {"ch4_second": res, "_figures": figs, "_metrics": res}


def _sp(R, key, field="first_second"):
    return R["ch4_second"][key][field]


def _much_smaller(R, key, ref="scratch"):
    return all(reduction(a, b) >= 0.5 for a, b in zip(_sp(R, key), _sp(R, ref)))


def _sp_numbers(*keys):
    return lambda R: "; ".join(f"{R['ch4_second'][k]['label']}: first 1 s |q̃|max "
                               + ", ".join(f"{x:.3g}°" for x in _sp(R, k)) for k in keys)


# ------------------------------------------------------------------ §4.4A: harmonic example
def harmonic_study(out=None, figures=False, progress=None) -> dict:
    """§4.4A: Y_d(1,3) for q_d = (2 sin t, sin t): its harmonic amplitudes (at kω, ω = 1 rad/s),
    our model's entry against the thesis's worked expression −cos(sin t) sin t + sin(sin t) cos²t
    (the squared-velocity reading of the printed Y_d(1,3), note 6 of docs/thesis-notes.md), and the
    excitation of that one-frequency trajectory over one period."""
    from .excitation import desired_regressor, sample_trajectory
    from .trajectories import Expression
    h = dict(_thesis_studies()["harmonic_example"])
    ts = np.linspace(0.0, 2 * math.pi, 1001)
    Y = desired_regressor(model(), *sample_trajectory(Expression(["2*sin(t)", "sin(t)"]), ts))
    thesis = -np.cos(np.sin(ts)) * np.sin(ts) + np.sin(np.sin(ts)) * np.cos(ts) ** 2
    h["max_difference_from_worked_expression"] = float(np.abs(Y[:, 0, 2] - thesis).max())
    return {"ch4_harmonic": h, "_metrics": h}


def _amp(R, k):
    return R["ch4_harmonic"]["Yd13_amplitudes"][k]


# ------------------------------------------------------------------ drift under noise
DRIFT_PATHS = (("designed", "designed exciting (roboadapt excite)"),
               ("sinusoid", "sinusoid eq. 3-23"),
               ("polyrest", "polynomial + rest §3.4.6A"))


def drift_paths(duration: float) -> dict:
    """The three trajectory blocks of the drift study: the designed one as an expression (the C
    loop), the §3.4.4 sinusoid, and the polynomial + rest repeated over ``duration``."""
    return {"designed": fourier_as_expression(designed_trajectory()),
            "sinusoid": copy.deepcopy(_raw("s3_4_4_adaptive")["trajectory"]),
            "polyrest": {**copy.deepcopy(_raw("s3_4_6_polyrest_adaptive")["trajectory"]),
                         "repeat": max(1, int(math.ceil(duration / 4.0)))}}


def drift_study(out=None, figures=False, progress=None, duration: float = 600.0, noise: float = NOISE,
                deadzone: float = DEADZONE, drift_from: float = DRIFT_FROM) -> dict:
    """§4.3 ("the level of robustness ... is dependent on the level of persistent excitation") and
    §3.4.7C (drift on polynomial paths under measurement noise; a small dead zone relieves it): the
    §3.4.4 adaptive controller (k_d = 3, λ = 10, Γ = 0.03, 1 kHz) on three paths under the same
    velocity noise, ``duration`` s, without and with the dead zone.  Per run: ‖ã‖ at ``drift_from``
    and at the end, its maximum after ``drift_from``, the drift D (module docstring), the peak
    |q̃| after ``drift_from``; per path, α₁(2π) of Definition 4.2 and κ over one window."""
    say = progress or (lambda line: None)
    paths = drift_paths(duration)
    analysed = {"designed": designed_trajectory(), **{k: paths[k] for k in ("sinusoid", "polyrest")}}
    res = {"noise": noise, "deadzone": deadzone, "duration": duration, "drift_from": drift_from,
           "alpha_window": ALPHA_WINDOW, "paths": {}}
    curves = {}
    for key, label in DRIFT_PATHS:
        ex = excitation_of(analysed[key], 2 * ALPHA_WINDOW, windows=[ALPHA_WINDOW])
        period = PERIODS[key] if key in PERIODS else float(analysed[key]["period"])
        row = {"label": label, "alpha1": ex["windows"][0]["alpha1"], "alpha2": ex["windows"][0]["alpha2"],
               "period": period, "condition_number": excitation_of(analysed[key], period)["condition_number"]}
        for dz in (0.0, deadzone):
            gains = dict(_raw("s3_4_4_adaptive")["gains"])
            if dz:
                gains["deadzone"] = dz
            doc = scenario_doc("s3_4_4_adaptive", name=f"ch4_drift_{key}", trajectory=paths[key], duration=duration,
                               gains=gains, sensors={"velocity_noise": noise}, seed=0, log_every=DRIFT_LOG_EVERY)
            _, r = simulate(doc)
            t, e = r.log["t"], _a_err(r)
            k0 = int(np.argmin(np.abs(t - drift_from)))
            late = np.degrees(np.abs(r.log["q"] - r.log["q_d"]))[t >= drift_from]
            tag = "deadzone" if dz else "plain"
            row[tag] = {"a_err_from": float(e[k0]), "a_err_end": float(e[-1]), "a_err_max_after": float(e[k0:].max()),
                        "a_err_mean_after": float(e[k0:].mean()),
                        "drift": float(e[k0:].max() - e[k0]), "late_peak": [float(x) for x in late.max(axis=0)],
                        "late_rms": [float(x) for x in np.sqrt((late ** 2).mean(axis=0))],
                        "peak": [float(x) for x in r.metrics["peak_error_deg"]],
                        "a_hat_end": [float(x) for x in r.log["a_hat"][-1]]}
            step = max(1, len(t) // 6000)         # the figure: at most about 6000 points a curve
            curves[(key, tag)] = (t[::step], e[::step])
            say(f"study §4.3-drift: {key} {tag}: ‖ã‖ {e[k0]:.3g} at {drift_from:g} s, {e[-1]:.3g} at {duration:g} s")
        res["paths"][key] = row
    figs = []
    if figures and out is not None:
        plt = _plt()
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [3, 1]})
        colours = {"designed": "C0", "sinusoid": "C1", "polyrest": "C3"}
        for (key, tag), (t, e) in curves.items():
            ax1.semilogy(t, np.maximum(e, 1e-6), colours[key], ls="-" if tag == "plain" else "--",
                         label=f"{res['paths'][key]['label']}, {'dead zone ' + _fmt(deadzone) if tag != 'plain' else 'no dead zone'}")
        ax1.set_xlabel("t (s)")
        ax1.set_ylabel("‖â − a‖ (kg·m²)")
        ax1.legend(fontsize=7)
        keys = [k for k, _ in DRIFT_PATHS]
        ax2.bar(range(3), [res["paths"][k]["alpha1"] for k in keys], color=[colours[k] for k in keys])
        ax2.set_yscale("log")
        ax2.set_xticks(range(3), ["designed", "sinusoid", "poly+rest"], fontsize=8)
        ax2.set_ylabel(f"α₁(δ = {ALPHA_WINDOW:.3g} s)")
        fig.suptitle(f"§4.3/§3.4.7C: parameter drift under velocity noise σ = {noise:g} rad/s, {duration:g} s")
        fig.tight_layout()
        fig.savefig(Path(out) / "s4_3_drift.png", dpi=110)
        plt.close(fig)
        figs.append(("‖â − a‖ under noise, with and without the dead zone; excitation levels", "s4_3_drift.png"))
    return {"ch4_drift": res, "_figures": figs, "_metrics": res}


def _p(R, key):
    return R["ch4_drift"]["paths"][key]


def _by_alpha(R):
    """Path keys ordered from the most exciting (largest α₁) to the least."""
    return sorted(R["ch4_drift"]["paths"], key=lambda k: -_p(R, k)["alpha1"])


def _by_kappa(R):
    """Path keys ordered from the best conditioned (smallest κ over one period, the §4.3 measure) to the worst."""
    return sorted(R["ch4_drift"]["paths"], key=lambda k: _p(R, k)["condition_number"])


def _ordered(R, value, order=_by_alpha) -> bool:
    """``value(path)`` strictly increases along ``order`` (from the most to the least exciting path)."""
    v = [value(k) for k in order(R)]
    return all(a < b for a, b in zip(v, v[1:]))


def _drift_numbers(value, unit="", order=_by_alpha):
    return lambda R: "; ".join(f"{_p(R, k)['label']}: α₁ {_fmt(_p(R, k)['alpha1'])}, κ "
                               f"{_fmt(_p(R, k)['condition_number'])}, {_fmt(value(R, k))}{unit}" for k in order(R))


def _am(R, k):
    return _p(R, k)["plain"]["a_err_max_after"]


def _amean(R, k):
    return _p(R, k)["plain"]["a_err_mean_after"]


# ------------------------------------------------------------------ §4.4: the designed trajectory
SINUSOID_PEAKS = {"velocity": (6.0, 5.0), "acceleration": (18.0, 25.0)}   # eq. 3-23: A·ω and A·ω² per joint


def settling_time(t, e, threshold: float) -> float:
    """The first time after which ``e`` stays below ``threshold`` (inf if it never does)."""
    above = np.nonzero(np.asarray(e) >= threshold)[0]
    if len(above) == 0:
        return float(t[0])
    return float(t[above[-1] + 1]) if above[-1] + 1 < len(t) else math.inf


def design_study(out=None, figures=False, progress=None, duration: float = 8.0) -> dict:
    """§4.4 (beyond the thesis): the §3.4.4 adaptive run (same gains and Γ = 0.03, â(0) = 0, no
    noise) on the designed trajectory against the sinusoid of eq. 3-23, both ``duration`` s: the
    time after which ‖â − a‖/‖a‖ stays below 10 % and 1 %, the peak errors and torques; and the
    design's κ, λ_min per second and peak |q̇_d|, |q̈_d| (from its Fourier series on a 1-ms grid)
    against the sinusoid's limits it was designed within."""
    say = progress or (lambda line: None)
    tr = designed_trajectory()
    F = _traj_obj(tr)
    ts = np.arange(0.0, float(tr["period"]), 1e-3)
    vals = [F(t) for t in ts]
    res = {"duration": duration, "designed_limits": {
        "velocity": np.abs([v[1] for v in vals]).max(axis=0).tolist(),
        "acceleration": np.abs([v[2] for v in vals]).max(axis=0).tolist()}}
    curves = {}
    for key, traj, period in (("designed", fourier_as_expression(tr), float(tr["period"])),
                              ("sinusoid", _raw("s3_4_4_adaptive")["trajectory"], 2 * math.pi)):
        _, r = simulate(scenario_doc("s3_4_4_adaptive", name=f"ch4_design_{key}", trajectory=traj, duration=duration))
        t, e = r.log["t"], _a_err(r) / A_NORM
        ex = excitation_of(tr if key == "designed" else traj, period)
        res[key] = {"settle_10": settling_time(t, e, 0.10), "settle_1": settling_time(t, e, 0.01),
                    "peak": _peaks(r), "torque_peak": [float(x) for x in np.abs(r.log["tau"]).max(axis=0)],
                    "condition_number": float(ex["condition_number"]),
                    "lambda_min_per_s": float(ex["eigenvalues"][0]) / period, "a_err_end": float(e[-1] * A_NORM)}
        curves[key] = (t, e)
        say(f"study §4.4-design: {key} settles below 1 % at {res[key]['settle_1']:.3g} s")
    figs = []
    if figures and out is not None:
        plt = _plt()
        fig, ax = plt.subplots(figsize=(8, 4))
        for key, (t, e) in curves.items():
            ax.semilogy(t, np.maximum(e, 1e-6), label=f"{key}: κ {res[key]['condition_number']:.3g}, below 1 % from "
                                                        f"{res[key]['settle_1']:.3g} s")
        ax.axhline(0.01, color="k", lw=0.5, ls=":")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("‖â − a‖ / ‖a‖")
        ax.legend(fontsize=8)
        fig.suptitle("§4.4: parameter convergence on the designed trajectory and the sinusoid (Γ = 0.03)")
        fig.tight_layout()
        fig.savefig(Path(out) / "s4_4_design.png", dpi=110)
        plt.close(fig)
        figs.append(("parameter convergence, designed against sinusoid", "s4_4_design.png"))
    return {"ch4_design": res, "_figures": figs, "_metrics": res}


def _ds(R, key, field):
    return R["ch4_design"][key][field]


# ------------------------------------------------------------------ the studies
STUDIES: list[Study] = [
    Study("4.3", "Persistent excitation: condition number of ∫ Y_dᵀ Y_d", [], {},
          claims=[], extra=pe_condition_numbers,
          readings=["Y_d = Y(q_d, q̇_d, q̇_d, q̈_d) of the adapted parameters, integrated at 1 kHz over the "
                    "trajectory's duration."]),
    Study("4.3-direction", "ã at the end of a non-exciting run lies along the weakest excitation direction",
          [], {}, compute=direction_study,
          claims=[
              Claim("(ours, from §4.1.1/§4.3) at the end of the ten polynomial cycles (§3.4.6, 40 s), ã lies along the "
                    "weakest eigenvector of P: angle below 5° on both polynomial paths",
                    lambda R: max(_d(R, "poly_x10", "angle_deg"), _d(R, "polyrest_x10", "angle_deg")) < 5.0,
                    measure=lambda R: "; ".join(f"{_d(R, k, 'label')}: angle {_d(R, k, 'angle_deg'):.2f}°, ‖ã‖ "
                                                f"{_fmt(_d(R, k, 'a_err'))}, κ {_fmt(_d(R, k, 'condition_number'))}"
                                                for k in ("poly_x10", "polyrest_x10"))),
              Claim("(ours) after one 4-s cycle the polynomial paths' ã is already mostly along it (more than half of "
                    "‖ã‖² in the weakest direction)",
                    lambda R: min(_d(R, "poly", "share")[0], _d(R, "polyrest", "share")[0]) > 0.5,
                    measure=lambda R: "; ".join(f"{_d(R, k, 'label')}: share {_d(R, k, 'share')[0]:.2f}, angle "
                                                f"{_d(R, k, 'angle_deg'):.1f}°" for k in ("poly", "polyrest"))),
              Claim("(ours) control: on the exciting sinusoid ã becomes small (below 10 % of the polynomial runs' "
                    "after the same 40 s) and is not confined to the weakest direction (angle above 20°)",
                    lambda R: _d(R, "sinusoid_40", "a_err") < 0.1 * _d(R, "poly_x10", "a_err")
                    and min(_d(R, "sinusoid", "angle_deg"), _d(R, "sinusoid_40", "angle_deg")) > 20.0,
                    measure=lambda R: "; ".join(f"{_d(R, k, 'label')}: angle {_d(R, k, 'angle_deg'):.1f}°, ‖ã‖ "
                                                f"{_fmt(_d(R, k, 'a_err'))}" for k in ("sinusoid", "sinusoid_40"))),
          ],
          readings=["P over the run's own duration, Y_d over the adapted base parameters (those of â); the angle is "
                    "between lines (0–90°).",
                    "The thesis does not state this as a result; it follows from its §4.3 reading of persistent "
                    "excitation (a parameter error in an excited direction causes tracking error, so adaptation "
                    "removes it), and the issue asks for it to be measured."]),
    Study("4.3-second-path", "Estimates learned on one path reused on a new path (§4.3)", [], {},
          compute=second_path_study,
          claims=[
              Claim("'the estimated parameters at the end of the [exciting] motion can be used for the ... adaptive "
                    "control of the following [new] motion, leading to accurate tracking even in the beginning': peak "
                    "|q̃| in the first second much smaller than starting from â = 0, each joint",
                    lambda R: _much_smaller(R, "sin_adaptive"), rule="much",
                    measure=_sp_numbers("sin_adaptive", "scratch")),
              Claim("... and for the non-adaptive control (Γ = 0, â fixed at the learned values): peak |q̃| in the first "
                    "second much smaller than adaptive from â = 0, each joint",
                    lambda R: _much_smaller(R, "sin_fixed"), rule="much",
                    measure=_sp_numbers("sin_fixed", "scratch")),
              Claim("'if the first trajectory does not have persistent excitation, the estimated parameters at the end "
                    "... will be meaningless': reused, the polynomial path's estimates give much larger first-second "
                    "errors than the sinusoid's (each joint; adaptive and non-adaptive)",
                    lambda R: all(reduction(b, a) >= 0.5 for x, y in (("sin_adaptive", "poly_adaptive"),
                                                                      ("sin_fixed", "poly_fixed"))
                                  for b, a in zip(_sp(R, x), _sp(R, y))), rule="much",
                    measure=_sp_numbers("poly_adaptive", "sin_adaptive", "poly_fixed", "sin_fixed")),
              Claim("'use of them as initial parameters on the new trajectory is likely to cause large initial tracking "
                    "errors': the polynomial path's estimates, non-adaptive, give larger first-second errors than "
                    "starting adaptive from â = 0 (each joint)",
                    lambda R: all(a > b for a, b in zip(_sp(R, "poly_fixed"), _sp(R, "scratch"))), rule="smaller",
                    measure=_sp_numbers("poly_fixed", "scratch"),
                    why_not=lambda R: (
                        "larger on joint(s) " + ", ".join(str(j + 1) for j, (a, b) in enumerate(
                            zip(_sp(R, "poly_fixed"), _sp(R, "scratch"))) if a > b) + " only (" + ", ".join(f"{a:.3g}° vs {b:.3g}°" for a, b in
                                                              zip(_sp(R, "poly_fixed"), _sp(R, "scratch")))
                        + f"): the polynomial path's estimates are not meaningless, its excited directions did converge "
                          f"(‖â − a‖ {_fmt(R['ch4_second']['first']['polyrest']['a_err'])} after it, against "
                          f"‖a‖ = {A_NORM:.3g} for â = 0), so they help joint 1 and hurt joint 2")),
          ],
          readings=["New path: the joint-space circle q_d = (π/2 + 0.6 sin 4t, 2π/3 + 0.6 cos 4t), 3 s, zero initial "
                    "tracking error; gains of Fig. 3-6 (k_d = 3, λ = 10, Γ = 0.03), 1 kHz.",
                    "First paths: the sinusoid of eq. 3-23 (3 s, exciting) and the polynomial + rest of §3.4.6A (4 s, "
                    "not exciting), each from â(0) = 0; 'non-adaptive' is adaptation `none`, i.e. Γ = 0."]),
    Study("4.4A", "The harmonic example: Y_d(1,3) for q_d = (2 sin t, sin t)", [], {}, compute=harmonic_study,
          claims=[
              Claim("our Y_d(1,3) is the thesis's worked expression −cos(sin t) sin t + sin(sin t) cos²t (to 1e-12)",
                    lambda R: R["ch4_harmonic"]["max_difference_from_worked_expression"] < 1e-12,
                    measure=lambda R: f"max difference {R['ch4_harmonic']['max_difference_from_worked_expression']:.2g}"),
              Claim("'desired positions with only one sinusoidal component lead to a Y_d with more than one sinusoidal "
                    "component' (a harmonic above ω carries more than 10 % of the ω amplitude)",
                    lambda R: max(R["ch4_harmonic"]["Yd13_amplitudes"][2:]) > 0.1 * _amp(R, 1),
                    measure=lambda R: "amplitudes at ω, 2ω, 3ω, 5ω: " + ", ".join(
                        f"{_amp(R, k):.3g}" for k in (1, 2, 3, 5))),
              Claim("'Y_d will contain both frequency ω and frequency 2ω' (2ω amplitude above 1 % of ω's)",
                    lambda R: _amp(R, 2) > 0.01 * _amp(R, 1),
                    measure=lambda R: f"amplitude at 2ω {_amp(R, 2):.2g}, at 3ω {_amp(R, 3):.3g} (ω: {_amp(R, 1):.3g})",
                    why_not=lambda R: (
                        f"the entry has no even harmonics (2ω: {_amp(R, 2):.1g}); sin²t's 2ω is multiplied by "
                        "sin(sin t), which has only odd harmonics, so the second component is at 3ω "
                        f"({_amp(R, 3):.3g}): the conclusion (more than one frequency) holds, the frequency does not")),
              Claim("(ours) this one-frequency q_d excites all four parameters over one period (finite κ), where the "
                    "linear-plant rule would want m/2 = 2 sinusoids",
                    lambda R: math.isfinite(R["ch4_harmonic"]["condition_number"]),
                    measure=lambda R: (f"κ {_fmt(R['ch4_harmonic']['condition_number'])} raw, "
                                       f"{_fmt(R['ch4_harmonic']['condition_number_scaled'])} scaled; weakest "
                                       f"direction {R['ch4_harmonic']['weakest_direction_text']}")),
          ],
          readings=["Note 6 (docs/thesis-notes.md): the printed Y_d(1,3) drops a square; the velocity term is "
                    "−s_d21 q̇_d2², as eq. 3-21 and the thesis's own worked expression show.",
                    "Amplitudes from 256 samples of one period (2π s) by the FFT."]),
    Study("4.4-design", "A designed exciting trajectory against the sinusoid (§4.4, beyond the thesis)", [], {},
          compute=design_study,
          claims=[
              Claim("(ours) the design (roboadapt excite) stays within the sinusoid's peak velocities and "
                    "accelerations (eq. 3-23: |q̇| ≤ 6, 5 rad/s, |q̈| ≤ 18, 25 rad/s²), re-evaluated from its Fourier series",
                    lambda R: all(v <= lim * (1 + 1e-9) for kind in ("velocity", "acceleration")
                                  for v, lim in zip(R["ch4_design"]["designed_limits"][kind], SINUSOID_PEAKS[kind])),
                    measure=lambda R: "; ".join(f"peak |{'q̇' if k == 'velocity' else 'q̈'}| " + ", ".join(
                        f"{v:.3g}" for v in R["ch4_design"]["designed_limits"][k]) for k in ("velocity", "acceleration"))),
              Claim("(ours) it is better conditioned than the sinusoid over one period (κ smaller)",
                    lambda R: _ds(R, "designed", "condition_number") < _ds(R, "sinusoid", "condition_number"),
                    rule="smaller",
                    measure=lambda R: (f"κ designed {_fmt(_ds(R, 'designed', 'condition_number'))}, sinusoid "
                                       f"{_fmt(_ds(R, 'sinusoid', 'condition_number'))}; λ_min per s "
                                       f"{_fmt(_ds(R, 'designed', 'lambda_min_per_s'))} and "
                                       f"{_fmt(_ds(R, 'sinusoid', 'lambda_min_per_s'))}")),
              Claim("(ours) at the same Γ the estimates converge faster on the design: ‖â − a‖/‖a‖ stays below 1 % "
                    "from an earlier time (by at least 20 %, 'considerably')",
                    lambda R: reduction(_ds(R, "designed", "settle_1"), _ds(R, "sinusoid", "settle_1")) >= 0.2,
                    rule="considerably",
                    measure=lambda R: "; ".join(f"{k}: below 10 % from {_fmt(_ds(R, k, 'settle_10'))} s, below 1 % from "
                                                f"{_fmt(_ds(R, k, 'settle_1'))} s" for k in ("designed", "sinusoid"))),
              Claim("(ours) neither run reaches the 9 N·m torque limit",
                    lambda R: max(max(_ds(R, k, "torque_peak")) for k in ("designed", "sinusoid")) < 9.0,
                    measure=lambda R: "; ".join(f"{k}: peak |τ| " + ", ".join(f"{x:.3g}" for x in _ds(R, k, "torque_peak"))
                                                + " N·m, peak |q̃| " + ", ".join(f"{x:.3g}°" for x in _ds(R, k, "peak"))
                                                for k in ("designed", "sinusoid"))),
          ],
          readings=["Both runs: Fig. 3-6's gains (k_d = 3, λ = 10, Γ = 0.03), â(0) = 0, no noise, 1 kHz, 8 s; the design "
                    "is robots/scenarios/trajectories/fourbar_excited.yaml, run as the expression of its Fourier series.",
                    "κ over one period of each (6 s and 2π s)."]),
    Study("4.3-drift", "Excitation level and parameter drift under velocity noise (§4.3, §3.4.7C)", [], {},
          compute=drift_study,
          claims=[
              Claim("§4.3: 'the level of robustness ... is dependent on the level of persistent excitation', with the "
                    "thesis's measure of the level, κ of P over one period ('close to 1 implies good persistent "
                    "excitation'): under the same noise, the mean ‖â − a‖ after the initial adaptation is smaller on the "
                    "better-conditioned path, for every pair of paths (no dead zone)",
                    lambda R: _ordered(R, lambda k: _amean(R, k), _by_kappa), rule="smaller",
                    measure=_drift_numbers(_amean, " kg·m² (mean ‖â − a‖ after 60 s)", _by_kappa)),
              Claim("§4.3: '... and have smaller steady-state errors on trajectories with strong persistent "
                    "excitation': the RMS |q̃| after the initial adaptation is smaller on the better-conditioned path, "
                    "each joint, for every pair (no dead zone)",
                    lambda R: all(_ordered(R, lambda k, j=j: _p(R, k)["plain"]["late_rms"][j], _by_kappa) for j in (0, 1)),
                    rule="smaller",
                    measure=lambda R: "; ".join(
                        f"{_p(R, k)['label']}: κ {_fmt(_p(R, k)['condition_number'])}, RMS |q̃| after 60 s "
                        + ", ".join(f"{x:.3g}°" for x in _p(R, k)["plain"]["late_rms"])
                        + " (peak " + ", ".join(f"{x:.3g}°" for x in _p(R, k)["plain"]["late_peak"]) + ")"
                        for k in _by_kappa(R))),
              Claim("(ours) the excitation level α₁(2π s) of Definition 4.2 ranks the paths as κ does (so the two "
                    "claims above hold with it too)",
                    lambda R: _by_alpha(R) == _by_kappa(R),
                    measure=lambda R: "; ".join(f"{_p(R, k)['label']}: α₁ {_fmt(_p(R, k)['alpha1'])}, κ "
                                                f"{_fmt(_p(R, k)['condition_number'])}" for k in _by_kappa(R)),
                    why_not=lambda R: (
                        f"the sinusoid has the larger α₁ ({_fmt(_p(R, 'sinusoid')['alpha1'])} against the design's "
                        f"{_fmt(_p(R, 'designed')['alpha1'])}: the design maximised λ_min over its own 6-s period, within "
                        "the sinusoid's peak velocities and accelerations, and the sinusoid's full 2π-s period is "
                        "slightly better) but the larger κ, and its parameter and tracking errors are the larger "
                        f"(mean ‖â − a‖ {_fmt(_amean(R, 'sinusoid'))} against {_fmt(_amean(R, 'designed'))}): our runs "
                        "follow κ, not λ_min alone")),
              Claim("§3.4.7C: on the polynomial path under noise 'the estimated parameters are found to drift slowly, "
                    "though tracking errors remain small': ‖â − a‖ at the end more than twice its value at 60 s, "
                    "peak |q̃| after 60 s below 0.5°",
                    lambda R: _p(R, "polyrest")["plain"]["a_err_end"] > 2 * _p(R, "polyrest")["plain"]["a_err_from"]
                    and max(_p(R, "polyrest")["plain"]["late_peak"]) < 0.5,
                    measure=lambda R: (f"‖â − a‖ {_fmt(_p(R, 'polyrest')['plain']['a_err_from'])} at 60 s, "
                                       f"{_fmt(_p(R, 'polyrest')['plain']['a_err_end'])} at the end (‖a‖ = {A_NORM:.3g}); "
                                       f"peak |q̃| after 60 s {_fmt(max(_p(R, 'polyrest')['plain']['late_peak']))}°")),
              Claim("(ours) on the exciting paths there is no drift: ‖â − a‖ after 60 s stays below 2 % of ‖a‖ "
                    "(no dead zone)",
                    lambda R: max(_am(R, k) for k in ("designed", "sinusoid")) < 0.02 * A_NORM,
                    measure=lambda R: "; ".join(f"{_p(R, k)['label']}: max ‖â − a‖ after 60 s {_fmt(_am(R, k))}"
                                                for k in ("designed", "sinusoid"))),
              Claim("§3.4.7C: 'parameter drift can be greatly relieved by incorporating a small dead-zone': on the "
                    "polynomial path the drift D with the dead zone is at most 10 % of D without",
                    lambda R: _p(R, "polyrest")["deadzone"]["drift"] <= 0.1 * _p(R, "polyrest")["plain"]["drift"],
                    measure=lambda R: (f"D {_fmt(_p(R, 'polyrest')['deadzone']['drift'])} with the dead zone "
                                       f"{R['ch4_drift']['deadzone']:g} rad/s, {_fmt(_p(R, 'polyrest')['plain']['drift'])} "
                                       f"without; ‖â − a‖ at the end {_fmt(_p(R, 'polyrest')['deadzone']['a_err_end'])} "
                                       f"and {_fmt(_p(R, 'polyrest')['plain']['a_err_end'])}")),
              Claim("(ours) the dead zone's price on the polynomial path: learning stops where it is (‖â − a‖ at the "
                    "end within 20 % of its 60-s value) and the late tracking errors are larger",
                    lambda R: abs(_p(R, "polyrest")["deadzone"]["a_err_end"] / _p(R, "polyrest")["deadzone"]["a_err_from"]
                                  - 1) <= 0.2
                    and max(_p(R, "polyrest")["deadzone"]["late_peak"]) > max(_p(R, "polyrest")["plain"]["late_peak"]),
                    measure=lambda R: (f"‖â − a‖ {_fmt(_p(R, 'polyrest')['deadzone']['a_err_from'])} at 60 s, "
                                       f"{_fmt(_p(R, 'polyrest')['deadzone']['a_err_end'])} at the end; peak |q̃| after "
                                       f"60 s {_fmt(max(_p(R, 'polyrest')['deadzone']['late_peak']))}° with, "
                                       f"{_fmt(max(_p(R, 'polyrest')['plain']['late_peak']))}° without the dead zone")),
          ],
          readings=["White velocity noise σ = 0.05 rad/s on every 1-kHz measurement, seed 0 on every path; dead zone "
                    "0.2 rad/s (4σ) on each sᵢ in the adaptation (§5.3's form); gains of Fig. 3-6; 600 simulated s.",
                    "Excitation level: α₁(δ) of Definition 4.2, δ = 2π s, windows starting in [0, 2π]; drift "
                    "D = max over [60 s, T] of ‖â − a‖ minus its value at 60 s.",
                    "The designed trajectory (robots/scenarios/trajectories/fourbar_excited.yaml) runs in the C loop "
                    "as the expression of its Fourier series."]),
]

_ORDER = ("4.3", "4.3-direction", "4.3-second-path", "4.3-drift", "4.4A", "4.4-design")
STUDIES.sort(key=lambda st: _ORDER.index(st.key))
