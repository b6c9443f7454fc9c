"""The thesis studies that ``roboadapt reproduce`` runs: for each section, its scenario files, the
numbers the thesis quotes, the qualitative claims it makes (each a check on our runs), our
explanations where a number differs or a claim does not hold, and the readings of ambiguous or
mistyped text we chose (``docs/thesis-notes.md``, cited as "note N").

``tests/test_reproduce.py`` asserts the same claims at reduced duration.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .study_runs import SCEN
from .verdicts import Claim, Quote, Study, reduction

A_TRUE = np.array([0.15, 0.04, 0.03, 0.025])


def _q(run, fn):
    return lambda R: fn(R[run])


def _fmt(x: float) -> str:
    return "∞ (diverged)" if x == float("inf") else f"{x:.3g}"


def _m(*items):
    """Our numbers for a claim: ``(label, run, fn)`` items, ``fn(Run) -> float``."""
    return lambda R: "; ".join(f"{lab} {_fmt(fn(R[run]))}" for lab, run, fn in items)


def _pk(j, **kw):
    return lambda r: r.peak(j, **kw)


def _late(r):
    return max(r.peak(j, t_min=1.0) for j in (0, 1))


def _ae(time=None):
    return lambda r: r.a_err(time)


def _osc(r):
    return r.oscillation()


def _gn(r):
    return float(r.log["gain_norm"].max())


def _max_diff(R, a: str, b: str) -> float:
    """Largest ‖â_a(t) − â_b(t)‖ over the samples two runs share."""
    x, y = R[a].log["a_hat"], R[b].log["a_hat"]
    k = min(len(x), len(y))
    return float(np.linalg.norm(x[:k] - y[:k], axis=1).max())


def _peak_time(r, j, t_max=0.5):
    e, t = np.abs(r.err()[:, j]), r.t()
    m = t <= t_max
    return float(t[m][np.argmax(e[m])])


def _N_MODEL(R) -> str:
    return ("the experimental arm's true a is unknown (§5.2) and our plant is the §3.4.1 model: our PD "
            f"joint-1 error is {R['s5_3_pd'].peak(0) / 6.57:.2f}× the thesis's as well, so this move is harder "
            "for our model than it was for the real arm")


def _N_END(R) -> str:
    return _N_OSC(R) + "; " + _N_MODEL(R)


def _sp(j):
    """The signed peak: joint j's error of largest magnitude, with its sign (deg)."""
    def f(r):
        e = r.err()[:, j]
        return float(e[int(np.argmax(np.abs(e)))])
    return f


def _ss(j, seconds=0.1):
    """The steady-state error: joint j's mean error over the run's last ``seconds`` (deg)."""
    def f(r):
        e, t = r.err()[:, j], r.t()
        return float(e[t >= t[-1] - seconds].mean())
    return f


def _same_level(x: float, y: float) -> bool:
    """WORDING "same level": magnitudes within a factor 2 of each other."""
    lo, hi = sorted((abs(x), abs(y)))
    return lo > 0 and hi <= 2.0 * lo


#: Back-to-back repetitions of the §5 move (the thesis: "a 20-times repetition" in §5.3).
REPEATS_5_3 = 20
REPEATS_5_5 = 10
REPEATS_5_5_IDEAL = 5


def lag_floor_deg(name: str = "s5_5_adaptive_load") -> list[float]:
    """The error floor the tachometer filter puts under the §5 loop, per joint (deg): a cascade of
    ``p`` first-order filters at ω_c delays slow signals by p/ω_c, so the measured velocity is off
    by about (p/ω_c)·q̈_d and driving s = q̃̇ + λq̃ to zero leaves |q̃| ≈ (p/ω_c)·max|q̈_d|/λ.  For
    the quintic of eq. 3-24 (our reading, note 4), max|q̈_d| = 10√3/3 · Δq/T²."""
    from . import scenario
    doc = scenario.load(SCEN / f"{name}.yaml").doc
    wp = np.radians(np.asarray(doc.trajectory.waypoints_deg, dtype=float))
    dq = np.abs(wp[1] - wp[0])
    qdd = 10 * np.sqrt(3) / 3 * dq / doc.trajectory.move_time ** 2
    delay = doc.sensors.tachometer_poles / (2 * np.pi * doc.sensors.tachometer_cutoff_hz)
    lam = np.broadcast_to(np.asarray(doc.gains.Lambda, dtype=float), dq.shape)
    return [float(x) for x in np.degrees(delay * qdd / lam)]


def _repeat(name: str, count: int) -> list:
    """``count`` runs of a §5 scenario back to back: each restarts the move from A at rest with the
    previous run's final estimates (the first as the file says) and the next noise seed (note 16).
    Like the other chapter 5 runs, each is the compiled loop at the hardware's rate."""
    from . import scenario
    from .compiled_loop import run_compiled
    from .study_runs import Run, _library, _model
    keep = ("t", "q", "q_d", "tau", "tau_delivered", "a_hat", "a_true", "gain_norm")
    out, a = [], None
    for k in range(count):
        scn = scenario.load(SCEN / f"{name}.yaml")
        model = _model(scn.robot)
        if a is not None:
            scn.doc.initial_estimates = [float(x) for x in a]
        scn.doc.seed = scn.doc.seed + k
        res = run_compiled(scn, model, lib=_library(model, scn.law, scn.adaptation))
        out.append(Run(f"{name} #{k + 1}", res.metrics, {key: res.log[key] for key in keep}))
        a = res.log["a_hat"][-1]
    return out


def _series(runs) -> dict:
    return {"max_error_deg": [[r.peak(j) for j in (0, 1)] for r in runs],
            "a_err": [r.a_err() for r in runs],
            "a_hat": [[float(x) for x in r.a_final()] for r in runs]}


def repeated_runs(out, figures, say) -> dict:
    """§5.3 and §5.5 repeated back to back (the thesis: "relatively little drift ... in a 20-times
    repetition"; "long-term parameter drift was found to be virtually absent"), and §5.5 repeated
    with an ideal tachometer (note 14); the per-run maxima and ‖â − a‖ go into metrics.json and a
    figure."""
    from concurrent.futures import ProcessPoolExecutor
    jobs = {"s5_3_repeats": ("s5_3_adaptive", REPEATS_5_3), "s5_5_repeats": ("s5_5_adaptive_load", REPEATS_5_5),
            "s5_5_repeats_ideal_tachometer": ("s5_5_adaptive_load_ideal_tachometer", REPEATS_5_5_IDEAL)}
    with ProcessPoolExecutor(max_workers=2) as ex:      # the series are independent; each is sequential
        futures = {k: ex.submit(_repeat, *v) for k, v in jobs.items()}
        res = {k: f.result() for k, f in futures.items()}
    if say:
        say(f"study §5.3-5.5: {sum(len(v) for v in res.values())} repeated runs")
    res["_metrics"] = {k: _series(v) for k, v in res.items()}
    res["_figures"] = []
    if figures:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        for key, style in (("s5_3_repeats", "o-"), ("s5_5_repeats", "s-"), ("s5_5_repeats_ideal_tachometer", "^--")):
            s = res["_metrics"][key]
            k = np.arange(1, len(s["a_err"]) + 1)
            m = np.asarray(s["max_error_deg"])
            for j in (0, 1):
                ax[0].plot(k, m[:, j], style, label=f"{key}, joint {j + 1}", ms=4)
            ax[1].plot(k, s["a_err"], style, label=key, ms=4)
        from matplotlib.ticker import MaxNLocator
        for a_ in ax:
            a_.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax[0].axhline(1.0, color="k", lw=0.8, ls=":")
        ax[0].set(xlabel="run", ylabel="max |q̃| (deg)", title="max error per run")
        ax[1].set(xlabel="run", ylabel="‖â − a‖ (kg·m²)", title="parameter error at the end of each run")
        ax[0].legend(fontsize=7)
        ax[1].legend(fontsize=7)
        fig.suptitle("§5.3 / §5.5 repeated back to back (each run from the previous run's estimates)")
        fig.savefig(Path(out) / "s5_repeats.png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        res["_figures"] = [("§5.3/§5.5 repetitions", "s5_repeats.png")]
    return res


def _little_drift(runs) -> bool:
    """WORDING "little drift" (see verdicts.WORDING)."""
    h = (len(runs) + 1) // 2
    a = runs[0].log["a_true"]
    moved = float(np.linalg.norm(runs[-1].a_final() - runs[h - 1].a_final()))
    last, second = (max(r.peak(j) for j in (0, 1)) for r in (runs[-1], runs[1]))
    return moved < 0.1 * float(np.linalg.norm(a)) and last <= 1.1 * second


def _repeats_text(runs, a) -> str:
    return "; ".join(f"run {k + 1}: max |q̃| {r.peak(0):.2f}°/{r.peak(1):.2f}°, ‖â − a‖ {r.a_err():.3f}"
                     for k, r in enumerate(runs)) + f" (‖a‖ = {np.linalg.norm(a):.3g})"


def _drift_why(runs, a) -> str:
    h = (len(runs) + 1) // 2
    moved = float(np.linalg.norm(runs[-1].a_final() - runs[h - 1].a_final()))
    last, second = (max(r.peak(j) for j in (0, 1)) for r in (runs[-1], runs[1]))
    return (f"from the end of run {h} to the end of run {len(runs)} â moves by {moved:.3g} "
            f"({100 * moved / np.linalg.norm(a):.0f} % of ‖a‖); the last run's max |q̃| is {last:.2f}° against "
            f"the second run's {second:.2f}°")


def _rest_oscillation(r, t_min=0.5):
    """Dominant frequency (Hz) of joint 2's error after ``t_min`` and the peak-to-peak of each
    joint's error over the last 0.25 s (deg)."""
    e, t = r.err(), r.t()
    m = t >= t_min
    x = e[m, 1] - e[m, 1].mean()
    f = np.fft.rfftfreq(int(m.sum()), float(t[1] - t[0]))
    hz = float(f[1 + int(np.argmax(np.abs(np.fft.rfft(x))[1:]))])
    last = t >= t[-1] - 0.25
    return hz, [float(np.ptp(e[last, j])) for j in (0, 1)]


def _N_OSC(R) -> str:
    """Why the §5.3 adaptive run (a(0) = 0) fails its claims once the tachometer filter is
    integrated exactly (docs/tachometer.md, note 18 of docs/thesis-notes.md)."""
    a, i = R["s5_3_adaptive"], R["s5_3_adaptive_ideal_tachometer"]
    hz, pp = _rest_oscillation(a)
    _, ppi = _rest_oscillation(i)
    tq = max(abs(a.torque_peak(j)[0]) for j in (0, 1))
    return (f"with the full 12.7 ms lag of the four-pole filter our adaptive run from a(0) = 0 does not settle: "
            f"after the move the errors oscillate at about {hz:.0f} Hz (peak-to-peak {pp[0]:.2f}°, {pp[1]:.2f}° over "
            f"the last 0.25 s), the commanded torque reaches {tq:.0f} N·m against the 9 N·m limit and ‖â − a‖ ends "
            f"at {a.a_err():.2f} (‖a‖ = {np.linalg.norm(a.log['a_true']):.2f}); with an ideal tachometer "
            f"(`s5_3_adaptive_ideal_tachometer`) the same run settles (peak-to-peak {ppi[0]:.2f}°, {ppi[1]:.2f}°, "
            f"‖â − a‖ {i.a_err():.3f}): at these gains the lag puts our adaptive loop past its stability margin")


def _N_STEADY(R) -> str:
    w, wo = R["s5_3_adaptive"], R["s5_3_adaptive_no_stiction_compensation"]
    means = (f"the means of the last 0.1 s are {_ss(0)(wo):+.3f}°, {_ss(1)(wo):+.3f}° without the compensation and "
             f"{_ss(0)(w):+.3f}°, {_ss(1)(w):+.3f}° with it")
    if max(max(_rest_oscillation(r)[1]) for r in (w, wo)) > 0.5:     # not at rest: no steady state to compare
        return means + ", but these are not steady states: " + _N_OSC(R)
    return (means + "; where friction stops the arm at rest depends on the friction, which the thesis gives only "
            "as 'roughly 0.17 N·m at each joint'")


def _sign_note(run: str, j: int, thesis: float, ideal: str | None = None):
    """Why a signed §5 peak differs: the sign (our extreme of the thesis's sign too), the same
    quantity with an ideal tachometer (note 14), and the model difference."""
    def f(R):
        ours = _sp(j)(R[run])
        e = R[run].err()[:, j]
        parts = []
        if np.sign(ours) != np.sign(thesis):
            ext = float(e.min() if thesis < 0 else e.max())
            parts.append(f"opposite sign: our largest joint-{j + 1} error is {ours:+.2f}° (our extreme of the "
                         f"thesis's sign {ext:+.2f}°)")
        if ideal:
            x = _sp(j)(R[ideal])
            parts.append(f"with an ideal tachometer (`{ideal}`) it is {x:+.2f}°"
                         + (", the thesis's sign" if np.sign(x) == np.sign(thesis) else "")
                         + ": the filter's lag shapes our errors (note 14)")
        parts.append(_N_MODEL(R))
        return "; ".join(parts)
    return f


def _N_CT_SIGN(R) -> str:
    ex, it = R["s5_5_computed_torque_load_exact"], R["s5_5_computed_torque_load_ideal_tachometer"]
    return ("the sign of computed torque's error depends on which of two errors dominates: the rough "
            "estimates' (all below our plant's a; the real arm's a is unknown, §5.2) and the tachometer lag's; "
            f"with the load, the rough estimates alone give {_sp(0)(it):+.2f}°, {_sp(1)(it):+.2f}° (ideal tachometer), "
            f"the lag alone {_sp(0)(ex):+.2f}°, {_sp(1)(ex):+.2f}° (the true a)")


def _N_CT_CANCEL(R) -> str:
    ct, ex, it = (R[n] for n in ("s5_5_computed_torque_load", "s5_5_computed_torque_load_exact",
                                 "s5_5_computed_torque_load_ideal_tachometer"))
    return (f"computed torque's rough estimates alone give {_sp(0)(it):+.2f}° on joint 1 (ideal tachometer), the "
            f"tachometer lag alone {_sp(0)(ex):+.2f}° (the true a); together they largely cancel, {_sp(0)(ct):+.2f}°")


def _N_LOAD1(R) -> str:
    ld, no, idl, id4 = (R[n] for n in ("s5_5_adaptive_load", "s5_5_adaptive_load_no_saturation",
                                       "s5_5_adaptive_load_ideal_tachometer", "s5_4_adaptive_ideal_tachometer"))
    a1l, a10, a1r = ld.log["a_true"][0], R["s5_4_adaptive"].log["a_true"][0], ld.log["a_hat"][0][0]
    return (f"not the 9 N·m limit (without it {_fmt(no.peak(0))}°) and not only the tachometer lag (with an ideal "
            f"tachometer {_fmt(idl.peak(0))}° against §5.4's {_fmt(id4.peak(0))}°): our load raises a₁ from "
            f"{a10:.3g} to {a1l:.3g}, so the rough a₁ = {a1r:.3g} is {100 * (1 - a1r / a1l):.0f} % low instead of "
            f"{100 * (1 - a1r / a10):.0f} %, and the joint-1 peak comes at t = {_peak_time(idl, 0):.2f} s, before "
            "adaptation has corrected it; how much the real clutch changed a₁ is unknown (our reading: 0.3 kg at "
            "the hand)")


def _N_LAG(R) -> str:
    no, ex, exi, cte, s2i = (R[n] for n in (
        "s5_5_adaptive_load_no_saturation", "s5_5_adaptive_load_exact_estimates",
        "s5_5_adaptive_load_exact_estimates_ideal_tachometer", "s5_5_computed_torque_load_exact",
        "s5_5_adaptive_load_second_run_ideal_tachometer"))
    rep = R.get("s5_5_repeats")
    tail = "" if not rep else (
        f"; the lag also keeps the estimates from approaching a: ‖â − a‖ is {rep[0].a_err():.3f} after the first run "
        f"and {rep[-1].a_err():.3f} after the {len(rep)}th, whose max error is still {_fmt(max(rep[-1].peak(j) for j in (0, 1)))}°")
    return ("the cause is the tachometer filter's lag (note 14), not the 9 N·m limit (without the limit the first run "
            f"has {_fmt(no.peak(0))}°, {_fmt(no.peak(1))}°): started from the true a our adaptive run still has "
            f"{_fmt(ex.peak(0))}°, {_fmt(ex.peak(1))}° (computed torque with the true a "
            f"{_fmt(max(cte.peak(j) for j in (0, 1)))}°), without the filter {_fmt(exi.peak(0))}°, {_fmt(exi.peak(1))}°; "
            f"with an ideal tachometer the second run is within 1° ({_fmt(max(s2i.peak(j) for j in (0, 1)))}°)" + tail)


def _div(r) -> str:
    """How a run ended: diverged (when, why) or bounded (its max |q̃| after 1 s and in its last second)."""
    if r.diverged:
        return f"diverged at t = {r.metrics['diverged_at']:.2f} s ({r.metrics['diverged_reason']})"
    return (f"bounded: max |q̃| after 1 s {_fmt(_late(r))}°, in the last second "
            f"{_fmt(max(r.window(j, 1.0) for j in (0, 1)))}°, ‖â − a‖ at the end {_fmt(r.a_err())}")


def _N_CMD(R) -> str:
    r100 = R.get("s7_3_cg_0_2_actuator100_commanded")
    tail = "" if r100 is None else (
        f"; with 100 rad/s actuators the same commanded-τ run stays bounded (max |q̃| after 1 s "
        f"{_fmt(_late(r100))}°), so the 30 rad/s lag is the cause")
    return ("with the commanded torque u in y = F[u] while the plant receives 30/(p+30)·u, the prediction error "
            "is biased by the actuator lag and, at P = 0.2 I, drives the estimates away: the thesis's result needs "
            "the delivered torque (note 11 of docs/thesis-notes.md)" + tail)


STUDIES: list[Study] = [
    Study("3.4.4", "Adaptive vs PD on the sinusoids of eq. 3-23",
          ["s3_4_4_adaptive", "s3_4_4_pd"], {"s3_4_4_adaptive": "Fig. 3-6", "s3_4_4_pd": "Fig. 3-7"},
          quotes=[
              Quote("adaptive, most negative error, joint 1", -3.1, _q("s3_4_4_adaptive", lambda r: r.most_negative(0, 1.0))),
              Quote("adaptive, most negative error, joint 2", -0.7, _q("s3_4_4_adaptive", lambda r: r.most_negative(1, 1.0))),
              Quote("PD, most negative error, joint 1", -6.5, _q("s3_4_4_pd", lambda r: r.most_negative(0, 1.0))),
              Quote("PD, most negative error, joint 2", -2.0, _q("s3_4_4_pd", lambda r: r.most_negative(1, 1.0))),
              Quote("adaptive τ1 initial peak (thesis: larger than 4 N·m, at about 0.1 s)", 4.0,
                    _q("s3_4_4_adaptive", lambda r: r.torque_peak(0)[0]), "N·m", kind="greater"),
              Quote("adaptive, ‖â − a‖ at 3 s (â → a)", 0.0, _q("s3_4_4_adaptive", lambda r: r.a_err()), "kg·m²"),
          ],
          claims=[
              Claim("adaptive peak errors are smaller than PD's on both joints",
                    lambda R: all(R["s3_4_4_adaptive"].peak(j) < R["s3_4_4_pd"].peak(j) for j in (0, 1)),
                    measure=_m(("adaptive |q̃1|max", "s3_4_4_adaptive", _pk(0)), ("PD", "s3_4_4_pd", _pk(0)),
                               ("adaptive |q̃2|max", "s3_4_4_adaptive", _pk(1)), ("PD", "s3_4_4_pd", _pk(1))),
                    rule="smaller"),
              Claim("adaptive errors converge (last 0.3 s below 0.2°), PD's do not (above 0.5°)",
                    lambda R: max(R["s3_4_4_adaptive"].window(j, 0.3) for j in (0, 1)) < 0.2
                    and max(R["s3_4_4_pd"].window(j, 0.3) for j in (0, 1)) > 0.5,
                    measure=_m(("adaptive, last 0.3 s", "s3_4_4_adaptive", lambda r: max(r.window(j, 0.3) for j in (0, 1))),
                               ("PD", "s3_4_4_pd", lambda r: max(r.window(j, 0.3) for j in (0, 1))))),
              Claim("estimates converge to a = (0.15, 0.04, 0.03, 0.025): ‖â − a‖ < 10 % of ‖a‖ at 3 s",
                    lambda R: R["s3_4_4_adaptive"].a_err() < 0.1 * np.linalg.norm(A_TRUE),
                    measure=_m(("‖â − a‖ at 3 s", "s3_4_4_adaptive", _ae()), ("at 1 s", "s3_4_4_adaptive", _ae(1.0)))),
              Claim("both controllers' errors first grow negatively (lag)",
                    lambda R: all(R[n].err()[5, j] < 0 for n in ("s3_4_4_adaptive", "s3_4_4_pd") for j in (0, 1)),
                    measure=_m(("adaptive q̃1 at the 6th sample", "s3_4_4_adaptive", lambda r: r.err()[5, 0]),
                               ("PD", "s3_4_4_pd", lambda r: r.err()[5, 0]))),
              Claim("the adaptive τ1 has its sharp peak (> 4 N·m) near 0.1 s",
                    lambda R: abs(R["s3_4_4_adaptive"].torque_peak(0)[0]) > 4.0
                    and R["s3_4_4_adaptive"].torque_peak(0)[1] < 0.25,
                    measure=_m(("τ1 peak (N·m)", "s3_4_4_adaptive", lambda r: r.torque_peak(0)[0]),
                               ("at t (s)", "s3_4_4_adaptive", lambda r: r.torque_peak(0)[1]))),
          ],
          readings=["Note 9 (docs/thesis-notes.md): the quoted peaks of 'the first joint' and 'the second joint' belong to joints 2 "
                    "and 1; zero initial *tracking* errors, q(0) = q_d(0).",
                    "Note 3 (docs/thesis-notes.md): the PD law uses each joint's own error, K_p = k_d λ = 30.",
                    "Note 5 (docs/thesis-notes.md): λ in 1/s.  The adapted parameters are exactly eq. 3-20's a (the description's "
                    "reference_parameters), so γ = 0.03 has the thesis's meaning.",
                    "'Peak' is the most negative error of the first second (the lag the thesis describes)."]),
    Study("3.4.4-rates", "§3.4.4 at 10 kHz, 1 kHz and 200 Hz controller rates",
          ["s3_4_4_adaptive_10khz", "s3_4_4_adaptive_1khz", "s3_4_4_adaptive_200hz", "s3_4_4_adaptive"],
          {"s3_4_4_adaptive_10khz": "Fig. 3-6 (10 kHz)", "s3_4_4_adaptive_200hz": "Fig. 3-6 (200 Hz)"},
          quotes=[
              Quote("10 kHz, most negative error, joint 1", -3.1, _q("s3_4_4_adaptive_10khz", lambda r: r.most_negative(0, 1.0))),
              Quote("10 kHz, most negative error, joint 2", -0.7, _q("s3_4_4_adaptive_10khz", lambda r: r.most_negative(1, 1.0))),
              Quote("1 kHz, most negative error, joint 1", -3.1, _q("s3_4_4_adaptive_1khz", lambda r: r.most_negative(0, 1.0))),
              Quote("1 kHz, most negative error, joint 2", -0.7, _q("s3_4_4_adaptive_1khz", lambda r: r.most_negative(1, 1.0))),
              Quote("200 Hz, most negative error, joint 1", -3.1, _q("s3_4_4_adaptive_200hz", lambda r: r.most_negative(0, 1.0))),
              Quote("200 Hz, most negative error, joint 2", -0.7, _q("s3_4_4_adaptive_200hz", lambda r: r.most_negative(1, 1.0))),
          ],
          claims=[Claim("(ours) 200 Hz sampling moves the peak errors by less than 10 % from the 10 kHz values",
                        lambda R: all(abs(R["s3_4_4_adaptive_200hz"].most_negative(j, 1.0) /
                                          R["s3_4_4_adaptive_10khz"].most_negative(j, 1.0) - 1) < 0.10 for j in (0, 1)),
                        measure=_m(("200 Hz q̃1 min", "s3_4_4_adaptive_200hz", lambda r: r.most_negative(0, 1.0)),
                                   ("10 kHz", "s3_4_4_adaptive_10khz", lambda r: r.most_negative(0, 1.0)),
                                   ("200 Hz q̃2 min", "s3_4_4_adaptive_200hz", lambda r: r.most_negative(1, 1.0)),
                                   ("10 kHz", "s3_4_4_adaptive_10khz", lambda r: r.most_negative(1, 1.0)))),
                  Claim("(ours) 1 kHz is within 2 % of 10 kHz",
                        lambda R: all(abs(R["s3_4_4_adaptive_1khz"].most_negative(j, 1.0) /
                                          R["s3_4_4_adaptive_10khz"].most_negative(j, 1.0) - 1) < 0.02 for j in (0, 1)),
                        measure=_m(("1 kHz q̃1 min", "s3_4_4_adaptive_1khz", lambda r: r.most_negative(0, 1.0)),
                                   ("q̃2 min", "s3_4_4_adaptive_1khz", lambda r: r.most_negative(1, 1.0)))),
                  Claim("(ours) 10 kHz sampling is within 2 % of continuous time",
                        lambda R: all(abs(R["s3_4_4_adaptive_10khz"].most_negative(j, 1.0) /
                                          R["s3_4_4_adaptive"].most_negative(j, 1.0) - 1) < 0.02 for j in (0, 1)),
                        measure=_m(("10 kHz q̃1 min", "s3_4_4_adaptive_10khz", lambda r: r.most_negative(0, 1.0)),
                                   ("continuous", "s3_4_4_adaptive", lambda r: r.most_negative(0, 1.0)),
                                   ("10 kHz q̃2 min", "s3_4_4_adaptive_10khz", lambda r: r.most_negative(1, 1.0)),
                                   ("continuous", "s3_4_4_adaptive", lambda r: r.most_negative(1, 1.0))))],
          readings=["The thesis simulations are continuous-time: the simulation studies (ch. 3, 4, 6, 7) run in "
                    "continuous time (`s3_4_4_adaptive` is this run so); the runs of this study are sampled at the "
                    "rate they name; the experiments (ch. 5) at the hardware's 200 Hz."]),
    Study("3.4.5", "Effects of the design parameters",
          ["s3_4_4_adaptive", "s3_4_5_gamma_0_1", "s3_4_5_gamma_0_4", "s3_4_5_kd6_lambda5", "s3_4_5_kd1_5_lambda20",
           "s3_4_5_lambda20", "s3_4_5_lambda5"],
          {"s3_4_5_gamma_0_1": "Fig. 3-8", "s3_4_5_gamma_0_4": "Fig. 3-9", "s3_4_5_kd6_lambda5": "Fig. 3-10",
           "s3_4_5_lambda20": "Fig. 3-11", "s3_4_5_kd1_5_lambda20": "§3.4.5B converse (ours)",
           "s3_4_5_lambda5": "§3.4.5C converse (ours)"},
          claims=[
              Claim("γ = 0.1: 'the tracking errors are now considerably smaller' than with γ = 0.03 (peak |q̃|, each joint)",
                    lambda R: all(reduction(R["s3_4_5_gamma_0_1"].peak(j), R["s3_4_4_adaptive"].peak(j)) >= 0.2
                                  for j in (0, 1)),
                    measure=_m(("γ=0.1 |q̃1|max", "s3_4_5_gamma_0_1", _pk(0)), ("γ=0.03", "s3_4_4_adaptive", _pk(0)),
                               ("γ=0.1 |q̃2|max", "s3_4_5_gamma_0_1", _pk(1)), ("γ=0.03", "s3_4_4_adaptive", _pk(1))),
                    rule="considerably",
                    why_not=lambda R: (
                        "the reductions are " + ", ".join(
                            f"{100 * reduction(R['s3_4_5_gamma_0_1'].peak(j), R['s3_4_4_adaptive'].peak(j)):.0f} %"
                            for j in (0, 1)) + " (joint 1, joint 2): considerable on joint 1 only")),
              Claim("γ = 0.1: 'the estimated parameters rise more quickly, and converge faster' (‖â − a‖ smaller at 1, 2 and 3 s)",
                    lambda R: all(R["s3_4_5_gamma_0_1"].a_err(t) < R["s3_4_4_adaptive"].a_err(t) for t in (1.0, 2.0, None)),
                    measure=_m(("γ=0.1 ‖â − a‖ at 1 s", "s3_4_5_gamma_0_1", _ae(1.0)), ("γ=0.03", "s3_4_4_adaptive", _ae(1.0)),
                               ("γ=0.1 at 3 s", "s3_4_5_gamma_0_1", _ae()), ("γ=0.03", "s3_4_4_adaptive", _ae())),
                    rule="smaller",
                    why_not=lambda R: (
                        f"‖â − a‖ at 1 s is {_fmt(R['s3_4_5_gamma_0_1'].a_err(1.0))} against "
                        f"{_fmt(R['s3_4_4_adaptive'].a_err(1.0))}, and smaller from 2 s on "
                        f"({_fmt(R['s3_4_5_gamma_0_1'].a_err(2.0))} vs {_fmt(R['s3_4_4_adaptive'].a_err(2.0))}): "
                        "faster final convergence, not a uniformly faster approach")),
              Claim("γ = 0.1: 'more oscillatory' than γ = 0.03",
                    lambda R: R["s3_4_5_gamma_0_1"].oscillation() > R["s3_4_4_adaptive"].oscillation(),
                    measure=_m(("oscillation γ=0.1", "s3_4_5_gamma_0_1", _osc), ("γ=0.03", "s3_4_4_adaptive", _osc)),
                    rule="less oscillation"),
              Claim("γ = 0.4: 'the convergence ... is found to be worse' than with γ = 0.1 (‖â − a‖ at 3 s larger, "
                    "or more oscillation)",
                    lambda R: R["s3_4_5_gamma_0_4"].a_err() > R["s3_4_5_gamma_0_1"].a_err()
                    or R["s3_4_5_gamma_0_4"].oscillation() > R["s3_4_5_gamma_0_1"].oscillation(),
                    measure=_m(("‖â − a‖ γ=0.4", "s3_4_5_gamma_0_4", _ae()), ("γ=0.1", "s3_4_5_gamma_0_1", _ae()),
                               ("oscillation γ=0.4", "s3_4_5_gamma_0_4", _osc), ("γ=0.1", "s3_4_5_gamma_0_1", _osc)),
                    rule="smaller"),
              Claim("K_d = 6, Λ = 5: 'the initial tracking errors are considerably smaller' than Fig. 3-6 "
                    "(peak |q̃| in the first 0.5 s, each joint)",
                    lambda R: all(reduction(R["s3_4_5_kd6_lambda5"].peak(j, 0.5), R["s3_4_4_adaptive"].peak(j, 0.5)) >= 0.2
                                  for j in (0, 1)),
                    measure=_m(("first 0.5 s |q̃1|max", "s3_4_5_kd6_lambda5", _pk(0, t_max=0.5)),
                               ("Fig. 3-6", "s3_4_4_adaptive", _pk(0, t_max=0.5)),
                               ("|q̃2|max", "s3_4_5_kd6_lambda5", _pk(1, t_max=0.5)),
                               ("Fig. 3-6", "s3_4_4_adaptive", _pk(1, t_max=0.5))),
                    rule="considerably",
                    why_not=lambda R: (
                        "smaller, but by " + ", ".join(
                            f"{100 * reduction(R['s3_4_5_kd6_lambda5'].peak(j, 0.5), R['s3_4_4_adaptive'].peak(j, 0.5)):.0f} %"
                            for j in (0, 1)) + " (joint 1, joint 2): the direction holds, not the size")),
              Claim("K_d = 6, Λ = 5: 'the first joint torque has a smaller initial peak'",
                    lambda R: abs(R["s3_4_5_kd6_lambda5"].torque_peak(0)[0]) < abs(R["s3_4_4_adaptive"].torque_peak(0)[0]),
                    measure=_m(("τ1 peak (N·m)", "s3_4_5_kd6_lambda5", lambda r: r.torque_peak(0)[0]),
                               ("Fig. 3-6", "s3_4_4_adaptive", lambda r: r.torque_peak(0)[0])),
                    rule="smaller"),
              Claim("K_d = 6, Λ = 5: 'the estimated parameters are more sluggish' (‖â − a‖ larger at 0.5, 1 and 2 s)",
                    lambda R: all(R["s3_4_5_kd6_lambda5"].a_err(t) > R["s3_4_4_adaptive"].a_err(t) for t in (0.5, 1.0, 2.0)),
                    measure=_m(("‖â − a‖ at 1 s", "s3_4_5_kd6_lambda5", _ae(1.0)), ("Fig. 3-6", "s3_4_4_adaptive", _ae(1.0)),
                               ("at 2 s", "s3_4_5_kd6_lambda5", _ae(2.0)), ("Fig. 3-6", "s3_4_4_adaptive", _ae(2.0))),
                    rule="smaller"),
              Claim("K_d = 1.5, Λ = 20 (a reduced K_d): 'converse effects' — larger initial errors (first 0.5 s, each "
                    "joint) and less sluggish estimates (‖â − a‖ at 1 s smaller) than Fig. 3-6",
                    lambda R: all(R["s3_4_5_kd1_5_lambda20"].peak(j, 0.5) > R["s3_4_4_adaptive"].peak(j, 0.5) for j in (0, 1))
                    and R["s3_4_5_kd1_5_lambda20"].a_err(1.0) < R["s3_4_4_adaptive"].a_err(1.0),
                    measure=_m(("first 0.5 s |q̃1|max", "s3_4_5_kd1_5_lambda20", _pk(0, t_max=0.5)),
                               ("Fig. 3-6", "s3_4_4_adaptive", _pk(0, t_max=0.5)),
                               ("|q̃2|max", "s3_4_5_kd1_5_lambda20", _pk(1, t_max=0.5)),
                               ("Fig. 3-6", "s3_4_4_adaptive", _pk(1, t_max=0.5)),
                               ("‖â − a‖ at 1 s", "s3_4_5_kd1_5_lambda20", _ae(1.0)), ("Fig. 3-6", "s3_4_4_adaptive", _ae(1.0))),
                    rule="converse"),
              Claim("Λ = 20: 'the tracking error is better' than Fig. 3-6 (peak |q̃|, each joint)",
                    lambda R: all(R["s3_4_5_lambda20"].peak(j) < R["s3_4_4_adaptive"].peak(j) for j in (0, 1)),
                    measure=_m(("Λ=20 |q̃1|max", "s3_4_5_lambda20", _pk(0)), ("Fig. 3-6", "s3_4_4_adaptive", _pk(0)),
                               ("|q̃2|max", "s3_4_5_lambda20", _pk(1)), ("Fig. 3-6", "s3_4_4_adaptive", _pk(1))),
                    rule="smaller"),
              Claim("Λ = 20: 'the estimated parameters are somewhat worse' (‖â − a‖ larger by ≥ 2 % at 2 s and at 3 s)",
                    lambda R: all(R["s3_4_5_lambda20"].a_err(t) >= 1.02 * R["s3_4_4_adaptive"].a_err(t) for t in (2.0, None)),
                    measure=_m(("‖â − a‖ Λ=20 at 2 s", "s3_4_5_lambda20", _ae(2.0)), ("Fig. 3-6", "s3_4_4_adaptive", _ae(2.0)),
                               ("at 3 s", "s3_4_5_lambda20", _ae()), ("Fig. 3-6", "s3_4_4_adaptive", _ae())),
                    rule="somewhat",
                    why_not=lambda R: (
                        "worse, by " + ", ".join(
                            f"{100 * (R['s3_4_5_lambda20'].a_err(t) / R['s3_4_4_adaptive'].a_err(t) - 1):.1f} %"
                            for t in (2.0, None)) + " at 2 s and 3 s: the direction holds, by less than the 2 % we "
                        "require of 'somewhat'")),
              Claim("Λ = 5 (a smaller Λ): 'converse effects' — worse tracking (peak |q̃|, each joint) and better "
                    "estimates (‖â − a‖ at 3 s smaller) than Fig. 3-6",
                    lambda R: all(R["s3_4_5_lambda5"].peak(j) > R["s3_4_4_adaptive"].peak(j) for j in (0, 1))
                    and R["s3_4_5_lambda5"].a_err() < R["s3_4_4_adaptive"].a_err(),
                    measure=_m(("Λ=5 |q̃1|max", "s3_4_5_lambda5", _pk(0)), ("Fig. 3-6", "s3_4_4_adaptive", _pk(0)),
                               ("|q̃2|max", "s3_4_5_lambda5", _pk(1)), ("Fig. 3-6", "s3_4_4_adaptive", _pk(1)),
                               ("‖â − a‖", "s3_4_5_lambda5", _ae()), ("Fig. 3-6", "s3_4_4_adaptive", _ae())),
                    rule="converse",
                    why_not=lambda R: (
                        f"tracking is worse as stated, but ‖â − a‖ at 3 s is {_fmt(R['s3_4_5_lambda5'].a_err())} against "
                        f"{_fmt(R['s3_4_4_adaptive'].a_err())}: Λ hardly changes the final parameter error in our runs, in "
                        "either direction (Λ = 20 changes it by about 2 %)")),
          ],
          readings=["'Oscillatory' is measured as the total variation of â over its net change.",
                    "Comparative adjectives are judged by the rules in the rule column (the same rules for every "
                    "study); the converse runs (K_d = 1.5 with Λ = 20, and Λ = 5) are ours: the thesis states their "
                    "outcome without figures."]),
    Study("3.4.6", "Polynomial(+rest) trajectories: accurate tracking with inaccurate parameters",
          ["s3_4_6_polyrest_adaptive", "s3_4_6_polyrest_adaptive_x10", "s3_4_6_polyrest_pd",
           "s3_4_6_poly_adaptive", "s3_4_6_poly_adaptive_x10"],
          {"s3_4_6_polyrest_adaptive": "Fig. 3-14", "s3_4_6_polyrest_adaptive_x10": "Fig. 3-15",
           "s3_4_6_polyrest_pd": "Fig. 3-16", "s3_4_6_poly_adaptive": "Fig. 3-18",
           "s3_4_6_poly_adaptive_x10": "Fig. 3-18 (ten times)"},
          windows={"s3_4_6_polyrest_adaptive_x10": 4.0, "s3_4_6_poly_adaptive_x10": 4.0},   # "during the last 4-seconds"
          claims=[
              Claim("after the repetitions the tracking errors are small (last 4 s below 0.5°)",
                    lambda R: max(R["s3_4_6_polyrest_adaptive_x10"].peak(j, t_min=R["s3_4_6_polyrest_adaptive_x10"].t()[-1] - 4)
                                  for j in (0, 1)) < 0.5,
                    measure=_m(("last 4 s max |q̃|", "s3_4_6_polyrest_adaptive_x10", lambda r: max(r.peak(j, t_min=r.t()[-1] - 4) for j in (0, 1))))),
              Claim("... but the estimates are far from a (‖â − a‖ > 20 % of ‖a‖), unlike on the sinusoid",
                    lambda R: R["s3_4_6_polyrest_adaptive_x10"].a_err() > 0.2 * np.linalg.norm(A_TRUE),
                    measure=lambda R: (f"‖â − a‖ {_fmt(R['s3_4_6_polyrest_adaptive_x10'].a_err())} "
                                       f"(‖a‖ = {np.linalg.norm(A_TRUE):.3g}); sinusoid {_fmt(R['s3_4_4_adaptive'].a_err())}")),
              Claim("the same holds without rests", lambda R: R["s3_4_6_poly_adaptive_x10"].a_err() > 0.2 * np.linalg.norm(A_TRUE)
                    and max(R["s3_4_6_poly_adaptive_x10"].peak(j, t_min=R["s3_4_6_poly_adaptive_x10"].t()[-1] - 4)
                            for j in (0, 1)) < 0.5,
                    measure=_m(("‖â − a‖", "s3_4_6_poly_adaptive_x10", _ae()),
                               ("last 4 s max |q̃|", "s3_4_6_poly_adaptive_x10", lambda r: max(r.peak(j, t_min=r.t()[-1] - 4) for j in (0, 1))))),
              Claim("without rests the errors converge faster than with rests (max |q̃| over the last cycle)",
                    lambda R: max(R["s3_4_6_poly_adaptive_x10"].peak(j, t_min=R["s3_4_6_poly_adaptive_x10"].t()[-1] - 2)
                                  for j in (0, 1))
                    < max(R["s3_4_6_polyrest_adaptive_x10"].peak(j, t_min=R["s3_4_6_polyrest_adaptive_x10"].t()[-1] - 4)
                          for j in (0, 1)),
                    measure=_m(("no rests, last 2-s cycle", "s3_4_6_poly_adaptive_x10",
                                lambda r: max(r.peak(j, t_min=r.t()[-1] - 2) for j in (0, 1))),
                               ("with rests, last 4-s cycle", "s3_4_6_polyrest_adaptive_x10", lambda r: max(r.peak(j, t_min=r.t()[-1] - 4) for j in (0, 1)))),
                    rule="smaller"),
              Claim("in the first second adaptive and PD errors differ little (ratio of peaks > 0.6)",
                    lambda R: all(R["s3_4_6_polyrest_adaptive"].peak(j, 1.0) > 0.6 * R["s3_4_6_polyrest_pd"].peak(j, 1.0)
                                  for j in (0, 1)),
                    measure=_m(("first 1 s |q̃1|max adaptive", "s3_4_6_polyrest_adaptive", _pk(0, t_max=1.0)),
                               ("PD", "s3_4_6_polyrest_pd", _pk(0, t_max=1.0)),
                               ("|q̃2|max adaptive", "s3_4_6_polyrest_adaptive", _pk(1, t_max=1.0)),
                               ("PD", "s3_4_6_polyrest_pd", _pk(1, t_max=1.0))),
                    rule="little difference"),
              Claim("no initial torque peak (zero initial desired acceleration): |τ| < 1 N·m in the first 0.1 s",
                    lambda R: np.abs(R["s3_4_6_polyrest_adaptive"].log["tau"][R["s3_4_6_polyrest_adaptive"].t() < 0.1]).max() < 1.0,
                    measure=_m(("max |τ| in the first 0.1 s (N·m)", "s3_4_6_polyrest_adaptive",
                                lambda r: np.abs(r.log["tau"][r.t() < 0.1]).max()))),
          ],
          readings=["Note 4 (docs/thesis-notes.md): eq. 3-24 is the quintic 10τ³ − 15τ⁴ + 6τ⁵; 'Figure 3.11' in §3.4.6B means 3.12.",
                    "The polynomial trajectory without rests is the A→B→A cycle of 2 s; 'ten times' is read as ten "
                    "4-s windows (40 s) for both trajectories."]),
    Study("3.4.7", "Non-parametric uncertainties: Coulomb friction and actuator dynamics",
          ["s3_4_7_coulomb_sin", "s3_4_7_coulomb_polyrest", "s3_4_7_actuator_sin", "s3_4_7_actuator_polyrest",
           "s3_4_6_polyrest_adaptive"],
          {"s3_4_7_coulomb_sin": "Fig. 3-19", "s3_4_7_coulomb_polyrest": "Fig. 3-20",
           "s3_4_7_actuator_sin": "Fig. 3-21", "s3_4_7_actuator_polyrest": "Fig. 3-22"},
          quotes=[Quote("Coulomb 0.3 N·m, sinusoid: errors converge to within (deg)", 1.0,
                        _q("s3_4_7_coulomb_sin", lambda r: max(r.window(j, 1.0) for j in (0, 1))), kind="less")],
          claims=[
              Claim("Coulomb friction, sinusoid: errors within 1° in the last second",
                    lambda R: max(R["s3_4_7_coulomb_sin"].window(j, 1.0) for j in (0, 1)) < 1.0,
                    measure=_m(("last 1 s max |q̃|", "s3_4_7_coulomb_sin", lambda r: max(r.window(j, 1.0) for j in (0, 1))))),
              Claim("Coulomb friction, sinusoid: estimates stay near a (‖â − a‖ < 30 % of ‖a‖)",
                    lambda R: R["s3_4_7_coulomb_sin"].a_err() < 0.3 * np.linalg.norm(A_TRUE),
                    measure=_m(("‖â − a‖", "s3_4_7_coulomb_sin", _ae()))),
              Claim("Coulomb friction, polynomial + rest: still performs well (peak < 1.5 × frictionless)",
                    lambda R: all(R["s3_4_7_coulomb_polyrest"].peak(j) < 1.5 * R["s3_4_6_polyrest_adaptive"].peak(j) + 0.2
                                  for j in (0, 1)),
                    measure=_m(("|q̃1|max", "s3_4_7_coulomb_polyrest", _pk(0)), ("frictionless", "s3_4_6_polyrest_adaptive", _pk(0)),
                               ("|q̃2|max", "s3_4_7_coulomb_polyrest", _pk(1)), ("frictionless", "s3_4_6_polyrest_adaptive", _pk(1)))),
              Claim("actuator dynamics: performs well on both trajectories (last second below 1°)",
                    lambda R: all(R[n].window(j, 1.0) < 1.0 for n in ("s3_4_7_actuator_sin", "s3_4_7_actuator_polyrest")
                                  for j in (0, 1)),
                    measure=_m(("last 1 s max |q̃| sinusoid", "s3_4_7_actuator_sin", lambda r: max(r.window(j, 1.0) for j in (0, 1))),
                               ("polynomial + rest", "s3_4_7_actuator_polyrest", lambda r: max(r.window(j, 1.0) for j in (0, 1))))),
          ]),
    Study("5.3-5.5", "The experiments, simulated under the §5.1 hardware conditions",
          ["s5_3_pd", "s5_3_adaptive", "s5_3_adaptive_no_stiction_compensation", "s5_4_computed_torque",
           "s5_4_adaptive", "s5_5_pd_load", "s5_5_computed_torque_load", "s5_5_adaptive_load",
           "s5_5_adaptive_load_second_run", "s5_5_pd_load_no_saturation", "s5_5_adaptive_load_no_saturation",
           "s5_5_adaptive_load_exact_estimates", "s5_5_computed_torque_load_exact",
           "s5_5_adaptive_load_exact_estimates_ideal_tachometer", "s5_3_adaptive_ideal_tachometer",
           "s5_4_adaptive_ideal_tachometer", "s5_5_adaptive_load_ideal_tachometer",
           "s5_5_computed_torque_load_ideal_tachometer", "s5_5_adaptive_load_second_run_ideal_tachometer"],
          {"s5_3_pd": "Fig. 5-4", "s5_3_adaptive": "Fig. 5-5", "s5_4_computed_torque": "Fig. 5-6",
           "s5_4_adaptive": "Fig. 5-7", "s5_5_pd_load": "Fig. 5-8", "s5_5_computed_torque_load": "Fig. 5-9",
           "s5_5_adaptive_load": "Fig. 5-10", "s5_5_adaptive_load_second_run": "§5.5 second run",
           "s5_3_adaptive_no_stiction_compensation": "§5.3 without stiction compensation (ours)",
           "s5_5_adaptive_load_exact_estimates": "§5.5 from the true a (ours)",
           "s5_5_adaptive_load_exact_estimates_ideal_tachometer": "§5.5 from the true a, ideal tachometer (ours)",
           "s5_5_adaptive_load_second_run_ideal_tachometer": "§5.5 second run, ideal tachometer (ours)"},
          quotes=[
              Quote("§5.3 PD max error, joint 1 (unsigned in the thesis: magnitude)", 6.57, _q("s5_3_pd", lambda r: r.peak(0)),
                    note=_N_MODEL),
              Quote("§5.3 PD max error, joint 2 (unsigned in the thesis: magnitude)", 4.0, _q("s5_3_pd", lambda r: r.peak(1)),
                    note=_N_MODEL),
              Quote("§5.3 adaptive max error, joint 1 (signed)", -2.12, _q("s5_3_adaptive", _sp(0)),
                    note=_sign_note("s5_3_adaptive", 0, -2.12, "s5_3_adaptive_ideal_tachometer")),
              Quote("§5.3 adaptive max error, joint 2 (signed)", -2.0, _q("s5_3_adaptive", _sp(1)),
                    note=_sign_note("s5_3_adaptive", 1, -2.0, "s5_3_adaptive_ideal_tachometer")),
              Quote("§5.3 adaptive errors stop growing at 'roughly t = 0.15 second' (joint-1 peak time, first 0.5 s)", 0.15,
                    _q("s5_3_adaptive", lambda r: _peak_time(r, 0)), "s",
                    note="the thesis reads the time off its plot ('roughly'); ours is the sample of the largest "
                         "joint-1 error"),
              Quote("§5.3 adaptive error at t = 0.5 s, joint 1", -0.4, _q("s5_3_adaptive", lambda r: r.at(0, 0.5)),
                    note=_N_END),
              Quote("§5.3 adaptive error at t = 0.5 s, joint 2", -0.4, _q("s5_3_adaptive", lambda r: r.at(1, 0.5)),
                    note=_N_END),
              Quote("§5.3 adaptive steady-state error (mean of the last 0.1 s), joint 1", -0.09,
                    _q("s5_3_adaptive", _ss(0)), note=_N_STEADY),
              Quote("§5.3 adaptive steady-state error (mean of the last 0.1 s), joint 2", -0.135,
                    _q("s5_3_adaptive", _ss(1)), note=_N_STEADY),
              Quote("§5.3 adaptive steady-state error without stiction compensation, joint 1 ('about −0.3°')", -0.3,
                    _q("s5_3_adaptive_no_stiction_compensation", _ss(0)), note=_N_STEADY),
              Quote("§5.3 adaptive steady-state error without stiction compensation, joint 2 ('about −0.3°')", -0.3,
                    _q("s5_3_adaptive_no_stiction_compensation", _ss(1)), note=_N_STEADY),
              Quote("§5.4 computed torque max error, joint 1 (signed)", 1.0, _q("s5_4_computed_torque", _sp(0)),
                    note=_N_CT_SIGN),
              Quote("§5.4 computed torque max error, joint 2 (signed)", -2.5, _q("s5_4_computed_torque", _sp(1)),
                    note=lambda R: _N_CT_SIGN(R) + "; in magnitude our computed torque's only model error is the rough "
                                   "estimates, while the thesis's arm also carried the force sensor's unmodeled mass "
                                   "(§5.4) and unmodeled link friction (§5.6a)"),
              Quote("§5.4 adaptive max error, joint 1 (signed)", 0.95, _q("s5_4_adaptive", _sp(0)),
                    note=_sign_note("s5_4_adaptive", 0, 0.95, "s5_4_adaptive_ideal_tachometer")),
              Quote("§5.4 adaptive max error, joint 2 (signed)", -0.96, _q("s5_4_adaptive", _sp(1)),
                    note=_sign_note("s5_4_adaptive", 1, -0.96, "s5_4_adaptive_ideal_tachometer")),
              Quote("§5.5 PD max error, joint 1 (unsigned in the thesis: magnitude)", 10.2, _q("s5_5_pd_load", lambda r: r.peak(0)),
                    note=lambda R: "the 9 N·m limit: with our 0.3 kg load PD saturates on joint 1 (without the limit "
                                   f"{_fmt(R['s5_5_pd_load_no_saturation'].peak(0))}°); the clutch is given only as "
                                   "'roughly half the size and weight of the second link' (our reading: 0.3 kg at "
                                   "the hand), and the move is harder for our model (see §5.3)"),
              Quote("§5.5 PD max error, joint 2 (unsigned in the thesis: magnitude)", 7.4, _q("s5_5_pd_load", lambda r: r.peak(1)),
                    note=_N_MODEL),
              Quote("§5.5 PD final error, joint 1 (magnitude)", 1.3, _q("s5_5_pd_load", lambda r: abs(r.err()[-1, 0]))),
              Quote("§5.5 PD final error, joint 2 (magnitude)", 0.9, _q("s5_5_pd_load", lambda r: abs(r.err()[-1, 1])),
                    note=_N_MODEL),
              Quote("§5.5 computed torque max error, joint 1 (signed)", 1.9, _q("s5_5_computed_torque_load", _sp(0)),
                    note=lambda R: _N_CT_SIGN(R) + "; in magnitude, our computed torque's joint-1 error is small because "
                                   "two errors of opposite sign cancel: " + _N_CT_CANCEL(R)),
              Quote("§5.5 computed torque max error, joint 2 (signed)", -4.7, _q("s5_5_computed_torque_load", _sp(1))),
              Quote("§5.5 computed torque: increase of the max |error| over §5.4, joint 1", 0.9,
                    lambda R: R["s5_5_computed_torque_load"].peak(0) - R["s5_4_computed_torque"].peak(0),
                    note=lambda R: "our load lowers it: " + _N_CT_CANCEL(R)),
              Quote("§5.5 computed torque: increase of the max |error| over §5.4, joint 2", 2.2,
                    lambda R: R["s5_5_computed_torque_load"].peak(1) - R["s5_4_computed_torque"].peak(1),
                    note=lambda R: f"with the load ours is {_fmt(R['s5_5_computed_torque_load'].peak(1))}° as in the "
                                   f"thesis, but our §5.4 baseline is {_fmt(R['s5_4_computed_torque'].peak(1))}° "
                                   "against 2.5° (see the §5.4 row)"),
              Quote("§5.5 adaptive max error, joint 1 (signed)", 0.9, _q("s5_5_adaptive_load", _sp(0)),
                    note=lambda R: _sign_note("s5_5_adaptive_load", 0, 0.9, "s5_5_adaptive_load_ideal_tachometer")(R)
                    + "; " + _N_LOAD1(R)),
              Quote("§5.5 adaptive max error, joint 2 (signed)", -2.0, _q("s5_5_adaptive_load", _sp(1)),
                    note=_sign_note("s5_5_adaptive_load", 1, -2.0, "s5_5_adaptive_load_ideal_tachometer")),
              Quote("§5.5 adaptive: increase of the max |error| over §5.4, joint 2", 1.04,
                    lambda R: R["s5_5_adaptive_load"].peak(1) - R["s5_4_adaptive"].peak(1),
                    note=lambda R: "both maxima are above the thesis's and carry the tachometer lag's floor (note 14): "
                                   f"§5.4 {_fmt(R['s5_4_adaptive'].peak(1))}°, §5.5 {_fmt(R['s5_5_adaptive_load'].peak(1))}°"),
              Quote("§5.5 second run, max |error| (within 1°)", 1.0,
                    _q("s5_5_adaptive_load_second_run", lambda r: max(r.peak(j) for j in (0, 1))), kind="less",
                    note=lambda R: _N_LAG(R)),
          ],
          claims=[
              Claim("§5.3: adaptive max errors smaller than PD's on both joints",
                    lambda R: all(R["s5_3_adaptive"].peak(j) < R["s5_3_pd"].peak(j) for j in (0, 1)),
                    measure=_m(("adaptive |q̃1|max", "s5_3_adaptive", _pk(0)), ("PD", "s5_3_pd", _pk(0)),
                               ("adaptive |q̃2|max", "s5_3_adaptive", _pk(1)), ("PD", "s5_3_pd", _pk(1))),
                    why_not=_N_OSC,
                    rule="smaller"),
              Claim("§5.3: the adaptive errors stop growing early (joint-1 |q̃| peaks within the first 0.25 s), "
                    "while PD's keep growing through the move",
                    lambda R: _peak_time(R["s5_3_adaptive"], 0) < 0.25 < _peak_time(R["s5_3_pd"], 0),
                    measure=_m(("adaptive peak at t (s)", "s5_3_adaptive", lambda r: _peak_time(r, 0)),
                               ("PD", "s5_3_pd", lambda r: _peak_time(r, 0)))),
              Claim("§5.3: the stiction compensation reduces the steady-state errors (|mean of the last 0.1 s|, each joint)",
                    lambda R: all(abs(_ss(j)(R["s5_3_adaptive"])) < abs(_ss(j)(R["s5_3_adaptive_no_stiction_compensation"]))
                                  for j in (0, 1)),
                    measure=_m(("with q̃1", "s5_3_adaptive", _ss(0)), ("without", "s5_3_adaptive_no_stiction_compensation", _ss(0)),
                               ("with q̃2", "s5_3_adaptive", _ss(1)), ("without", "s5_3_adaptive_no_stiction_compensation", _ss(1))),
                    why_not=lambda R: "neither run settles at rest; " + _N_OSC(R),
                    rule="smaller"),
              Claim("§5.3: without stiction compensation 'the transient errors would be basically the same' "
                    "(max |q̃| within 10 %, each joint)",
                    lambda R: all(abs(R["s5_3_adaptive_no_stiction_compensation"].peak(j) / R["s5_3_adaptive"].peak(j) - 1)
                                  <= 0.10 for j in (0, 1)),
                    measure=_m(("without |q̃1|max", "s5_3_adaptive_no_stiction_compensation", _pk(0)),
                               ("with", "s5_3_adaptive", _pk(0)),
                               ("without |q̃2|max", "s5_3_adaptive_no_stiction_compensation", _pk(1)),
                               ("with", "s5_3_adaptive", _pk(1))),
                    rule="very similar",
                    why_not=lambda R: "without the compensation the max errors are larger by " + ", ".join(
                        f"{100 * (R['s5_3_adaptive_no_stiction_compensation'].peak(j) / R['s5_3_adaptive'].peak(j) - 1):+.0f} %"
                        for j in (0, 1)) + " (joint 1, joint 2): close, but not within the 10 % of 'basically the same'"),
              Claim("§5.3: 'the PD controller has the same level of steady state errors' (as the adaptive controller "
                    "without compensation: PD has none), each joint",
                    lambda R: all(_same_level(_ss(j)(R["s5_3_pd"]), _ss(j)(R["s5_3_adaptive_no_stiction_compensation"]))
                                  for j in (0, 1)),
                    measure=_m(("PD q̃1", "s5_3_pd", _ss(0)), ("adaptive without", "s5_3_adaptive_no_stiction_compensation", _ss(0)),
                               ("with", "s5_3_adaptive", _ss(0)),
                               ("PD q̃2", "s5_3_pd", _ss(1)), ("adaptive without", "s5_3_adaptive_no_stiction_compensation", _ss(1)),
                               ("with", "s5_3_adaptive", _ss(1))),
                    why_not=lambda R: "the adaptive runs do not settle at rest; " + _N_OSC(R),
                    rule="same level"),
              Claim(f"§5.3: 'relatively little drift of estimated parameters in a 20-times repetition' (dead zones; "
                    f"{REPEATS_5_3} runs back to back)",
                    lambda R: _little_drift(R["s5_3_repeats"]),
                    measure=lambda R: _repeats_text(R["s5_3_repeats"], A_TRUE),
                    rule="little drift",
                    why_not=lambda R: _drift_why(R["s5_3_repeats"], A_TRUE) + "; the first run already ends far "
                    "from a and each repetition starts from the previous one's estimates: " + _N_OSC(R)),
              Claim("§5.4: adaptive max error smaller than computed torque's on joint 2",
                    lambda R: R["s5_4_adaptive"].peak(1) < R["s5_4_computed_torque"].peak(1),
                    why_not=lambda R: (
                        "in our model the rough estimates give computed torque a joint-2 error of only "
                        f"{_fmt(R['s5_4_computed_torque'].peak(1))}° (the thesis's arm, with an unmodeled force sensor, "
                        f"§5.4: 2.5°); the adaptive run's {_fmt(R['s5_4_adaptive'].peak(1))}° is mostly the tachometer lag's: "
                        f"with an ideal tachometer it is {_fmt(R['s5_4_adaptive_ideal_tachometer'].peak(1))}°"),
                    measure=_m(("adaptive |q̃2|max", "s5_4_adaptive", _pk(1)),
                               ("computed torque", "s5_4_computed_torque", _pk(1)),
                               ("adaptive, ideal tachometer", "s5_4_adaptive_ideal_tachometer", _pk(1))),
                    rule="smaller"),
              Claim("§5.5: under the large load, adaptive < computed torque < PD (largest joint error)",
                    lambda R: max(R["s5_5_adaptive_load"].peak(j) for j in (0, 1))
                    < max(R["s5_5_computed_torque_load"].peak(j) for j in (0, 1))
                    < max(R["s5_5_pd_load"].peak(j) for j in (0, 1)),
                    measure=_m(("adaptive", "s5_5_adaptive_load", lambda r: max(r.peak(j) for j in (0, 1))),
                               ("computed torque", "s5_5_computed_torque_load", lambda r: max(r.peak(j) for j in (0, 1))),
                               ("PD", "s5_5_pd_load", lambda r: max(r.peak(j) for j in (0, 1)))),
                    rule="smaller"),
              Claim("§5.5: under the large load, adaptive < computed torque on each joint (thesis: 0.9° vs 1.9°, "
                    "2.0° vs 4.7°)",
                    lambda R: all(R["s5_5_adaptive_load"].peak(j) < R["s5_5_computed_torque_load"].peak(j) for j in (0, 1)),
                    why_not=lambda R: "not on joint 1, and not because of the 9 N·m limit (without it adaptive "
                                      f"{_fmt(R['s5_5_adaptive_load_no_saturation'].peak(0))}°): " + _N_CT_CANCEL(R)
                                      + "; and with an ideal tachometer adaptive is still above computed torque on joint 1 ("
                                      f"{_fmt(R['s5_5_adaptive_load_ideal_tachometer'].peak(0))}° against "
                                      f"{_fmt(R['s5_5_computed_torque_load_ideal_tachometer'].peak(0))}°), its peak at "
                                      f"t = {_peak_time(R['s5_5_adaptive_load_ideal_tachometer'], 0):.2f} s, before "
                                      "adaptation has corrected the rough estimates",
                    measure=_m(("adaptive |q̃1|max", "s5_5_adaptive_load", _pk(0)),
                               ("computed torque", "s5_5_computed_torque_load", _pk(0)),
                               ("adaptive |q̃2|max", "s5_5_adaptive_load", _pk(1)),
                               ("computed torque", "s5_5_computed_torque_load", _pk(1)),
                               ("computed torque with the true a, |q̃1|max", "s5_5_computed_torque_load_exact", _pk(0))),
                    rule="smaller"),
              Claim("§5.5: the load does not increase the adaptive joint-1 error over §5.4 (within 10 %)",
                    lambda R: R["s5_5_adaptive_load"].peak(0) <= 1.1 * R["s5_4_adaptive"].peak(0),
                    why_not=_N_LOAD1,
                    measure=_m(("with load |q̃1|max", "s5_5_adaptive_load", _pk(0)),
                               ("§5.4 without", "s5_4_adaptive", _pk(0)),
                               ("with load, no torque limit", "s5_5_adaptive_load_no_saturation", _pk(0)),
                               ("with load, ideal tachometer", "s5_5_adaptive_load_ideal_tachometer", _pk(0)),
                               ("§5.4, ideal tachometer", "s5_4_adaptive_ideal_tachometer", _pk(0))),
                    rule="very similar"),
              Claim("§5.5: the second run's maximum errors stay within 1° on both joints",
                    lambda R: max(R["s5_5_adaptive_load_second_run"].peak(j) for j in (0, 1)) < 1.0,
                    why_not=_N_LAG,
                    measure=_m(("second run max |q̃|", "s5_5_adaptive_load_second_run", lambda r: max(r.peak(j) for j in (0, 1))),
                               ("from the true a", "s5_5_adaptive_load_exact_estimates", lambda r: max(r.peak(j) for j in (0, 1))),
                               ("second run, ideal tachometer", "s5_5_adaptive_load_second_run_ideal_tachometer",
                                lambda r: max(r.peak(j) for j in (0, 1))))),
              Claim("(ours) §5.5: the second run starting from the first run's estimates is no worse than the first",
                    lambda R: max(R["s5_5_adaptive_load_second_run"].peak(j) for j in (0, 1))
                    <= 1.05 * max(R["s5_5_adaptive_load"].peak(j) for j in (0, 1)),
                    measure=_m(("second run", "s5_5_adaptive_load_second_run", lambda r: max(r.peak(j) for j in (0, 1))),
                               ("first run", "s5_5_adaptive_load", lambda r: max(r.peak(j) for j in (0, 1))))),
              Claim("(ours) §5.5 cause: with the true a from the start the errors are still above 1° (the tachometer "
                    "lag's floor); without the tachometer filter they fall below 0.3°",
                    lambda R: max(R["s5_5_adaptive_load_exact_estimates"].peak(j) for j in (0, 1)) > 1.0
                    and max(R["s5_5_adaptive_load_exact_estimates_ideal_tachometer"].peak(j) for j in (0, 1)) < 0.3,
                    measure=lambda R: (_m(("from the true a |q̃1|max", "s5_5_adaptive_load_exact_estimates", _pk(0)),
                                          ("|q̃2|max", "s5_5_adaptive_load_exact_estimates", _pk(1)),
                                          ("ideal tachometer |q̃1|max", "s5_5_adaptive_load_exact_estimates_ideal_tachometer", _pk(0)),
                                          ("|q̃2|max", "s5_5_adaptive_load_exact_estimates_ideal_tachometer", _pk(1)),
                                          ("computed torque with the true a, max |q̃|", "s5_5_computed_torque_load_exact",
                                           lambda r: max(r.peak(j) for j in (0, 1))))(R)
                                       + "; lag floor τ_g·max|q̈_d|/λ: " + ", ".join(f"{x:.2f}°" for x in lag_floor_deg()))),
              Claim("(ours) §5.5 cause: with an ideal tachometer the second run stays within 1° on both joints (the "
                    "thesis's result)",
                    lambda R: max(R["s5_5_adaptive_load_second_run_ideal_tachometer"].peak(j) for j in (0, 1)) < 1.0,
                    measure=_m(("first run, ideal tachometer", "s5_5_adaptive_load_ideal_tachometer",
                                lambda r: max(r.peak(j) for j in (0, 1))),
                               ("second run", "s5_5_adaptive_load_second_run_ideal_tachometer",
                                lambda r: max(r.peak(j) for j in (0, 1))))),
              Claim(f"§5.5: 'long-term parameter drift was found to be virtually absent' ({REPEATS_5_5} runs back to back, "
                    "each from the previous run's estimates)",
                    lambda R: _little_drift(R["s5_5_repeats"]),
                    measure=lambda R: _repeats_text(R["s5_5_repeats"], R["s5_5_repeats"][0].log["a_true"]),
                    rule="little drift",
                    why_not=lambda R: _drift_why(R["s5_5_repeats"], R["s5_5_repeats"][0].log["a_true"]) + (
                        "; the estimates do not drift, the error criterion fails: run 2 has the lowest maximum of all "
                        f"runs ({min(max(r.peak(j) for j in (0, 1)) for r in R['s5_5_repeats']):.2f}°) and runs 3 to "
                        f"{len(R['s5_5_repeats'])} stay between "
                        f"{min(max(r.peak(j) for j in (0, 1)) for r in R['s5_5_repeats'][2:]):.2f}° and "
                        f"{max(max(r.peak(j) for j in (0, 1)) for r in R['s5_5_repeats'][2:]):.2f}°")),
              Claim(f"(ours) §5.5 repeated: with the tachometer lag the errors stay above 1° in every one of the "
                    f"{REPEATS_5_5} runs and ‖â − a‖ does not shrink; with an ideal tachometer they are within 1° from "
                    "the second run on",
                    lambda R: all(max(r.peak(j) for j in (0, 1)) > 1.0 for r in R["s5_5_repeats"])
                    and R["s5_5_repeats"][-1].a_err() >= 0.9 * R["s5_5_repeats"][0].a_err()
                    and all(max(r.peak(j) for j in (0, 1)) < 1.0 for r in R["s5_5_repeats_ideal_tachometer"][1:]),
                    measure=lambda R: "ideal tachometer: " + _repeats_text(R["s5_5_repeats_ideal_tachometer"],
                                                                          R["s5_5_repeats"][0].log["a_true"])),
          ],
          readings=["Maxima the thesis quotes with a sign are compared signed: our value is the error of largest "
                    "magnitude with its sign, and a peak of the opposite sign differs.  The PD maxima and final "
                    "errors are printed without any sign, while every other pair of §5.3–5.5 has one; they are "
                    "compared by magnitude (note 15 of docs/thesis-notes.md).",
                    "Hardware conditions (§5.1): 200 Hz, 9 N·m saturation, 12 bits/180° encoders, velocity noise "
                    "(0.02 rad/s) through a four-pole 50 Hz tachometer filter, unmodeled Coulomb friction 0.17 N·m "
                    "(the stiction level of §5.3).",
                    "Note 14 (docs/thesis-notes.md): the four-pole 50 Hz filter has the thesis's phase lag (about 5° "
                    "at 1 Hz) and a group delay of 4/(2π·50) s = 12.7 ms.  On this 0.5-s move it biases s by "
                    "about 12.7 ms × q̈_d, and the loop then holds q̃ near 12.7 ms × q̈_d/λ: an error floor no "
                    "parameter estimate removes.  The '(ours, diagnostic)' runs with `tachometer_poles: 0` show it.",
                    "Computation delay: read as the sample-and-hold delay of §5.6d (the torque computed from the "
                    "samples at t_k acts over [t_k, t_k+Δ]).  An additional full-sample delay together with the "
                    "tachometer lag makes the adaptive loop unstable at these gains in our model "
                    "(`plant.delay_samples: 1`), so it is not used.",
                    "Trajectory (§5.2C): A→B in 0.5 s by a quintic, then 0.5 s rest.  The experiments' true a "
                    "is unknown; the plant is the simulation model, a = (0.15, 0.04, 0.03, 0.025).",
                    "§5.3 gives K_p = diag(40, 30) with K_d = diag(2, 1.5) and also λ = (20, 15); these "
                    "disagree for joint 2 (1.5 × 15 = 22.5): the adaptive run uses the stated Λ, PD the stated K_p.",
                    "The large load (a clutch of half the second link's mass): 0.3 kg at the hand; it makes "
                    "a = (0.191, 0.076, 0.063, 0.044).  Known parameter bounds stop adaptation (§5.4): lower (0.05, "
                    "0.01, 0, −0.05), upper (0.3, 0.12, 0.1, 0.05).",
                    "Dead zones on s of 0.02 rad/s and stiction compensation (0.15, 0.10) N·m as in §5.3.  Steady "
                    "state: the mean error of the last 0.1 s of the rest.",
                    "Note 16 (docs/thesis-notes.md): 'repetition' and 'second run' restart the move from A at rest "
                    "with the previous run's final estimates (a new noise seed per run)."],
          compute=repeated_runs),
    Study("6.6", "The estimators on data from the PD run",
          ["s6_6_gradient_0_4", "s6_6_sls_0_4", "s6_6_bgf_0_4", "s6_6_cf_0_4", "s6_6_gradient_0_03",
           "s6_6_sls_0_03", "s6_6_bgf_0_03", "s6_6_cf_0_03"],
          {"s6_6_gradient_0_4": "Fig. 6-1", "s6_6_sls_0_4": "Fig. 6-2", "s6_6_bgf_0_4": "Fig. 6-3",
           "s6_6_cf_0_4": "Fig. 6-4", "s6_6_gradient_0_03": "Fig. 6-5(a,b)", "s6_6_sls_0_03": "Fig. 6-5(c,d)",
           "s6_6_bgf_0_03": "Fig. 6-6", "s6_6_cf_0_03": "Fig. 6-6"},
          claims=[
              Claim("gradient P = 0.4 I: very oscillatory (more than SLS)",
                    lambda R: R["s6_6_gradient_0_4"].oscillation() > R["s6_6_sls_0_4"].oscillation(),
                    measure=_m(("oscillation gradient", "s6_6_gradient_0_4", _osc), ("SLS", "s6_6_sls_0_4", _osc)),
                    rule="less oscillation"),
              Claim("SLS: smooth convergence (oscillation index under half the gradient estimator's)",
                    lambda R: R["s6_6_sls_0_4"].oscillation() < 0.5 * R["s6_6_gradient_0_4"].oscillation(),
                    measure=_m(("oscillation SLS", "s6_6_sls_0_4", _osc), ("gradient", "s6_6_gradient_0_4", _osc)),
                    rule="much"),
              Claim("BGF: smoother than gradient and faster than SLS (‖â − a‖ at 3 s)",
                    lambda R: R["s6_6_bgf_0_4"].oscillation() < R["s6_6_gradient_0_4"].oscillation()
                    and R["s6_6_bgf_0_4"].a_err() < R["s6_6_sls_0_4"].a_err(),
                    measure=_m(("oscillation BGF", "s6_6_bgf_0_4", _osc), ("gradient", "s6_6_gradient_0_4", _osc),
                               ("‖â − a‖ BGF", "s6_6_bgf_0_4", _ae()), ("SLS", "s6_6_sls_0_4", _ae())),
                    rule="less oscillation"),
              Claim("CF ≈ BGF (final estimates within 10 % of ‖a‖)",
                    lambda R: np.linalg.norm(R["s6_6_cf_0_4"].a_final() - R["s6_6_bgf_0_4"].a_final()) < 0.1 * np.linalg.norm(A_TRUE),
                    measure=lambda R: (f"‖â_CF − â_BGF‖ {np.linalg.norm(R['s6_6_cf_0_4'].a_final() - R['s6_6_bgf_0_4'].a_final()):.3g}"
                                       f" (‖a‖ = {np.linalg.norm(A_TRUE):.3g})"),
                    rule="very similar"),
              Claim("gradient P = 0.03 I: smoother than P = 0.4 I",
                    lambda R: R["s6_6_gradient_0_03"].oscillation() < R["s6_6_gradient_0_4"].oscillation(),
                    measure=_m(("oscillation 0.03", "s6_6_gradient_0_03", _osc), ("0.4", "s6_6_gradient_0_4", _osc)),
                    rule="less oscillation"),
              Claim("SLS with P(0) = 0.03 I converges more slowly than with 0.4 I",
                    lambda R: R["s6_6_sls_0_03"].a_err() > R["s6_6_sls_0_4"].a_err(),
                    measure=_m(("‖â − a‖ 0.03", "s6_6_sls_0_03", _ae()), ("0.4", "s6_6_sls_0_4", _ae())),
                    rule="smaller"),
              Claim("BGF and CF gains stay below their bounds (‖P‖ ≤ k0, and ‖P‖ ≤ ‖K0‖ for CF)",
                    lambda R: all(_gn(R[n]) <= b * (1 + 1e-9) for n, b in (
                        ("s6_6_bgf_0_4", 0.4), ("s6_6_cf_0_4", 0.4), ("s6_6_bgf_0_03", 0.03), ("s6_6_cf_0_03", 0.03))),
                    measure=_m(("max ‖P‖ BGF 0.4", "s6_6_bgf_0_4", _gn), ("CF 0.4", "s6_6_cf_0_4", _gn),
                               ("BGF 0.03", "s6_6_bgf_0_03", _gn), ("CF 0.03", "s6_6_cf_0_03", _gn))),
              Claim("BGF and CF (0.03) converge faster than gradient and SLS (0.03)",
                    lambda R: max(R["s6_6_bgf_0_03"].a_err(), R["s6_6_cf_0_03"].a_err())
                    < min(R["s6_6_gradient_0_03"].a_err(), R["s6_6_sls_0_03"].a_err()),
                    measure=_m(("‖â − a‖ BGF", "s6_6_bgf_0_03", _ae()), ("CF", "s6_6_cf_0_03", _ae()),
                               ("gradient", "s6_6_gradient_0_03", _ae()), ("SLS", "s6_6_sls_0_03", _ae())),
                    rule="smaller"),
          ],
          readings=["Note 10 (docs/thesis-notes.md): 'GBF'/'GAF' mean BGF.  The estimators run alongside the PD controller of "
                    "Fig. 3-7 (their estimates are not used for control), λ_f = 30 rad/s, â(0) = 0, "
                    "P(0) = the stated gain, CF bound K₀ = the same gain."]),
    Study("7.3", "Composite adaptation",
          ["s3_4_4_adaptive", "s7_3_cg_0_03", "s7_3_bgf_0_03", "s7_3_cf_0_03", "s7_3_bgf_0_03_polyrest",
           "s3_4_6_polyrest_adaptive", "s7_3_cg_0_4", "s7_3_bgf_0_4", "s7_3_cf_0_4", "s3_4_5_gamma_0_4",
           "s7_3_teb_0_2_actuator", "s7_3_cg_0_2_actuator_commanded", "s7_3_cg_0_2_actuator_delivered",
           "s7_3_bgf_0_2_actuator_commanded", "s7_3_bgf_0_2_actuator_delivered", "s7_3_cf_0_2_actuator_delivered",
           "s7_3_cg_0_2_actuator100_commanded", "s7_3_teb_0_2_actuator_10s", "s7_3_teb_0_3_actuator",
           "s7_3_teb_0_3_actuator_1khz"],
          {"s7_3_cg_0_03": "Fig. 7-1", "s7_3_bgf_0_03": "Fig. 7-2", "s7_3_cf_0_03": "Fig. 7-3",
           "s7_3_bgf_0_03_polyrest": "Fig. 7-4", "s7_3_cg_0_4": "Fig. 7-5", "s7_3_bgf_0_4": "Fig. 7-6",
           "s7_3_cf_0_4": "§7.3.2 CF", "s7_3_teb_0_2_actuator": "Fig. 7-7",
           "s7_3_cg_0_2_actuator_commanded": "Fig. 7-8 (commanded τ)", "s7_3_cg_0_2_actuator_delivered": "Fig. 7-8 (delivered τ)",
           "s7_3_bgf_0_2_actuator_commanded": "Fig. 7-9 (commanded τ)", "s7_3_bgf_0_2_actuator_delivered": "Fig. 7-9 (delivered τ)",
           "s7_3_cf_0_2_actuator_delivered": "§7.3.3 CF (delivered τ)",
           "s7_3_teb_0_2_actuator_10s": "Fig. 7-7 over 10 s (ours)", "s7_3_teb_0_3_actuator": "§7.3.3 TEB, P = 0.3 I (ours)",
           "s7_3_teb_0_3_actuator_1khz": "§7.3.3 TEB, P = 0.3 I, sampled at 1 kHz (ours)"},
          quotes=[Quote("CG, P = 0.2 I, actuator dynamics, commanded τ: errors after the initial adaptation within (deg)", 1.0,
                        _q("s7_3_cg_0_2_actuator_commanded", lambda r: max(r.peak(j, t_min=1.0) for j in (0, 1))),
                        kind="less", note=lambda R: _N_CMD(R)),
                  Quote("CG, P = 0.2 I, actuator dynamics, delivered τ: errors after the initial adaptation within (deg)", 1.0,
                        _q("s7_3_cg_0_2_actuator_delivered", lambda r: max(r.peak(j, t_min=1.0) for j in (0, 1))),
                        kind="less")],
          claims=[
              Claim("CG (P0 = 0.03 I): tracking and parameter errors converge better than TEB at the same gain",
                    lambda R: R["s7_3_cg_0_03"].a_err() < R["s3_4_4_adaptive"].a_err()
                    and max(R["s7_3_cg_0_03"].window(j, 1.0) for j in (0, 1)) < max(R["s3_4_4_adaptive"].window(j, 1.0) for j in (0, 1)),
                    measure=_m(("‖â − a‖ CG", "s7_3_cg_0_03", _ae()), ("TEB", "s3_4_4_adaptive", _ae()),
                               ("last 1 s max |q̃| CG", "s7_3_cg_0_03", lambda r: max(r.window(j, 1.0) for j in (0, 1))), ("TEB", "s3_4_4_adaptive", lambda r: max(r.window(j, 1.0) for j in (0, 1)))),
                    rule="smaller"),
              Claim("CG (P0 = 0.03 I): 'less oscillation is noted in these plots' than TEB (Fig. 3-6)",
                    lambda R: R["s7_3_cg_0_03"].oscillation() < R["s3_4_4_adaptive"].oscillation(),
                    measure=_m(("oscillation CG", "s7_3_cg_0_03", _osc), ("TEB", "s3_4_4_adaptive", _osc)),
                    rule="less oscillation",
                    why_not=lambda R: (
                        f"by our measure CG's estimates oscillate more ({_fmt(R['s7_3_cg_0_03'].oscillation())} against "
                        f"TEB's {_fmt(R['s3_4_4_adaptive'].oscillation())}), although they end closer to a "
                        f"(‖â − a‖ {_fmt(R['s7_3_cg_0_03'].a_err())} against {_fmt(R['s3_4_4_adaptive'].a_err())}); the "
                        "tracking errors do oscillate less (the claim above)")),
              Claim("BGF (k0 = 0.03): smooth (less oscillation than TEB) and ‖P‖ ≤ k0",
                    lambda R: R["s7_3_bgf_0_03"].oscillation() < R["s3_4_4_adaptive"].oscillation()
                    and R["s7_3_bgf_0_03"].log["gain_norm"].max() <= 0.03 * (1 + 1e-9),
                    measure=_m(("oscillation BGF", "s7_3_bgf_0_03", _osc), ("TEB", "s3_4_4_adaptive", _osc),
                               ("max ‖P‖", "s7_3_bgf_0_03", _gn)),
                    rule="less oscillation"),
              Claim("CF (K0 = 0.03 I): 'essentially undistinguishable' from BGF (‖â_CF − â_BGF‖ at every sample "
                    "within 2 % of ‖a‖)",
                    lambda R: _max_diff(R, "s7_3_cf_0_03", "s7_3_bgf_0_03") < 0.02 * np.linalg.norm(A_TRUE),
                    measure=lambda R: (f"max over time ‖â_CF − â_BGF‖ {_max_diff(R, 's7_3_cf_0_03', 's7_3_bgf_0_03'):.3g}"
                                       f" (‖a‖ = {np.linalg.norm(A_TRUE):.3g})"),
                    rule="indistinguishable",
                    why_not=lambda R: (
                        f"the largest difference is {_fmt(_max_diff(R, 's7_3_cf_0_03', 's7_3_bgf_0_03'))}, "
                        f"{100 * _max_diff(R, 's7_3_cf_0_03', 's7_3_bgf_0_03') / np.linalg.norm(A_TRUE):.0f} % of ‖a‖; at 3 s "
                        f"they differ by {np.linalg.norm(R['s7_3_cf_0_03'].a_final() - R['s7_3_bgf_0_03'].a_final()):.2g}: "
                        "alike at the end, distinguishable during the transient")),
              Claim("CF gain: ‖P‖ ≤ ‖K0‖ (K0 = 0.03 I and 0.4 I)",
                    lambda R: _gn(R["s7_3_cf_0_03"]) <= 0.03 * (1 + 1e-9) and _gn(R["s7_3_cf_0_4"]) <= 0.4 * (1 + 1e-9),
                    measure=_m(("max ‖P‖ CF 0.03", "s7_3_cf_0_03", _gn), ("CF 0.4", "s7_3_cf_0_4", _gn))),
              Claim("BGF on polynomial + rest: 'very similar but somewhat better' than TEB (Fig. 3-14): peak errors "
                    "within 10 % and smaller by ≥ 2 %, each joint",
                    lambda R: all(0.90 <= R["s7_3_bgf_0_03_polyrest"].peak(j) / R["s3_4_6_polyrest_adaptive"].peak(j) <= 0.98
                                  for j in (0, 1)),
                    measure=_m(("BGF |q̃1|max", "s7_3_bgf_0_03_polyrest", _pk(0)), ("TEB", "s3_4_6_polyrest_adaptive", _pk(0)),
                               ("BGF |q̃2|max", "s7_3_bgf_0_03_polyrest", _pk(1)), ("TEB", "s3_4_6_polyrest_adaptive", _pk(1))),
                    rule="somewhat",
                    why_not=lambda R: (
                        "BGF is better by " + ", ".join(
                            f"{100 * reduction(R['s7_3_bgf_0_03_polyrest'].peak(j), R['s3_4_6_polyrest_adaptive'].peak(j)):.0f} %"
                            for j in (0, 1)) + " (joint 1, joint 2): more than 'very similar' allows")),
              Claim("CG with P0 = 0.4 I converges much better than with 0.03 I (‖â − a‖ at 3 s, and peak errors)",
                    lambda R: R["s7_3_cg_0_4"].a_err() < 0.5 * R["s7_3_cg_0_03"].a_err()
                    and all(R["s7_3_cg_0_4"].peak(j) < R["s7_3_cg_0_03"].peak(j) for j in (0, 1)),
                    measure=_m(("‖â − a‖ 0.4", "s7_3_cg_0_4", _ae()), ("0.03", "s7_3_cg_0_03", _ae()),
                               ("|q̃1|max 0.4", "s7_3_cg_0_4", _pk(0)), ("0.03", "s7_3_cg_0_03", _pk(0))),
                    rule="much"),
              Claim("CG at P0 = 0.4 I is smooth, unlike TEB at the same gain (less oscillation)",
                    lambda R: R["s7_3_cg_0_4"].oscillation() < R["s3_4_5_gamma_0_4"].oscillation(),
                    measure=_m(("oscillation CG", "s7_3_cg_0_4", _osc), ("TEB", "s3_4_5_gamma_0_4", _osc)),
                    rule="less oscillation"),
              Claim("BGF (k0 = 0.4): 'smooth convergence clearly seen' (less oscillation than TEB at the same gain, "
                    "‖â − a‖ at 3 s below k0 = 0.03's) and ‖P‖ ≤ k0",
                    lambda R: R["s7_3_bgf_0_4"].log["gain_norm"].max() <= 0.4 * (1 + 1e-9)
                    and R["s7_3_bgf_0_4"].oscillation() < R["s3_4_5_gamma_0_4"].oscillation()
                    and R["s7_3_bgf_0_4"].a_err() < R["s7_3_bgf_0_03"].a_err(),
                    measure=_m(("max ‖P‖", "s7_3_bgf_0_4", _gn), ("oscillation", "s7_3_bgf_0_4", _osc),
                               ("TEB γ=0.4", "s3_4_5_gamma_0_4", _osc), ("‖â − a‖ k0=0.4", "s7_3_bgf_0_4", _ae()),
                               ("k0=0.03", "s7_3_bgf_0_03", _ae())),
                    rule="less oscillation"),
              Claim("CF (K0 = 0.4 I): 'the results ... are very similar' to BGF (k0 = 0.4) (final estimates within 10 % of ‖a‖)",
                    lambda R: np.linalg.norm(R["s7_3_cf_0_4"].a_final() - R["s7_3_bgf_0_4"].a_final()) < 0.10 * np.linalg.norm(A_TRUE),
                    measure=lambda R: (f"‖â_CF − â_BGF‖ {np.linalg.norm(R['s7_3_cf_0_4'].a_final() - R['s7_3_bgf_0_4'].a_final()):.3g}"
                                       f" (‖a‖ = {np.linalg.norm(A_TRUE):.3g})"),
                    rule="very similar"),
              Claim("actuator dynamics, P = 0.2 I: TEB has poor results (errors above 2° after 1 s)",
                    lambda R: max(R["s7_3_teb_0_2_actuator"].peak(j, t_min=1.0) for j in (0, 1)) > 2.0,
                    measure=_m(("TEB max |q̃| after 1 s", "s7_3_teb_0_2_actuator", _late)),
                    rule="poor"),
              Claim("actuator dynamics: 'further increase of the adaptation gain will lead to instability' of TEB "
                    "(P = 0.3 I, the next gain up: the run crashes)",
                    lambda R: R["s7_3_teb_0_3_actuator"].diverged,
                    measure=lambda R: _div(R["s7_3_teb_0_3_actuator"]) + "; the same run sampled at 1 kHz: "
                    + _div(R["s7_3_teb_0_3_actuator_1khz"]),
                    why_not=lambda R: (
                        "in continuous time (the thesis's setting) the next gain up does not crash within the 3 s: its "
                        f"errors are large (max |q̃| after 1 s {_fmt(_late(R['s7_3_teb_0_3_actuator']))}°) but bounded"
                        + (f"; the same run sampled at 1 kHz crashes at t = "
                           f"{R['s7_3_teb_0_3_actuator_1khz'].metrics['diverged_at']:.2f} s, so in our model the crash "
                           "comes with the sampling" if R["s7_3_teb_0_3_actuator_1khz"].diverged else
                           "; sampled at 1 kHz it stays bounded as well")),
                    rule="crashes"),
              Claim("(ours) actuator dynamics: TEB at P = 0.2 I stays bounded when run for 10 s instead of 3 s",
                    lambda R: not R["s7_3_teb_0_2_actuator_10s"].diverged,
                    measure=lambda R: _div(R["s7_3_teb_0_2_actuator_10s"]) + "; over the thesis's 3 s: "
                    + _div(R["s7_3_teb_0_2_actuator"]),
                    why_not=lambda R: (
                        f"it diverges at t = {R['s7_3_teb_0_2_actuator_10s'].metrics['diverged_at']:.2f} s: the "
                        "'poor results' of Fig. 7-7's 3 s are the start of an instability, so in our model P = 0.2 I "
                        "is already past TEB's stability limit with 30 rad/s actuators, not below it")),
              Claim("actuator dynamics, P = 0.2 I, commanded τ: CG 'much better' than TEB (max |q̃| after 1 s at most half TEB's)",
                    lambda R: _late(R["s7_3_cg_0_2_actuator_commanded"]) <= 0.5 * _late(R["s7_3_teb_0_2_actuator"]),
                    why_not=lambda R: _N_CMD(R),
                    measure=_m(("CG commanded τ, after 1 s", "s7_3_cg_0_2_actuator_commanded", _late),
                               ("TEB", "s7_3_teb_0_2_actuator", _late),
                               ("CG commanded τ with 100 rad/s actuators", "s7_3_cg_0_2_actuator100_commanded", _late)),
                    rule="much"),
              Claim("actuator dynamics, P = 0.2 I, delivered τ: CG 'much better' than TEB (max |q̃| after 1 s at most half TEB's)",
                    lambda R: _late(R["s7_3_cg_0_2_actuator_delivered"]) <= 0.5 * _late(R["s7_3_teb_0_2_actuator"]),
                    measure=_m(("CG delivered τ, after 1 s", "s7_3_cg_0_2_actuator_delivered", _late),
                               ("TEB", "s7_3_teb_0_2_actuator", _late)),
                    rule="much"),
              Claim("actuator dynamics, delivered τ: CG errors within 1° after the initial adaptation",
                    lambda R: max(R["s7_3_cg_0_2_actuator_delivered"].peak(j, t_min=1.0) for j in (0, 1)) < 1.0,
                    measure=_m(("CG delivered τ, after 1 s", "s7_3_cg_0_2_actuator_delivered", _late))),
              Claim("actuator dynamics, delivered τ: CG estimates close to the true values (‖â − a‖ at 3 s under "
                    "20 % of ‖a‖, and under TEB's)",
                    lambda R: R["s7_3_cg_0_2_actuator_delivered"].a_err() < min(0.2 * np.linalg.norm(A_TRUE),
                                                                               R["s7_3_teb_0_2_actuator"].a_err()),
                    measure=lambda R: (f"‖â − a‖ {_fmt(R['s7_3_cg_0_2_actuator_delivered'].a_err())} "
                                       f"(‖a‖ = {np.linalg.norm(A_TRUE):.3g}); TEB {_fmt(R['s7_3_teb_0_2_actuator'].a_err())}"),
                    rule="close"),
              Claim("actuator dynamics, delivered τ: BGF 'similar to but somewhat better than' CG (max |q̃| after 1 s "
                    "within 25 % and smaller by ≥ 2 %)",
                    lambda R: 0.75 <= _late(R["s7_3_bgf_0_2_actuator_delivered"]) / _late(R["s7_3_cg_0_2_actuator_delivered"])
                    <= 0.98,
                    measure=_m(("BGF delivered τ, after 1 s", "s7_3_bgf_0_2_actuator_delivered", _late),
                               ("CG", "s7_3_cg_0_2_actuator_delivered", _late)),
                    rule="somewhat",
                    why_not=lambda R: (
                        f"similar, but BGF's error after 1 s is {_fmt(_late(R['s7_3_bgf_0_2_actuator_delivered']))}° against "
                        f"CG's {_fmt(_late(R['s7_3_cg_0_2_actuator_delivered']))}°: "
                        f"{100 * (_late(R['s7_3_bgf_0_2_actuator_delivered']) / _late(R['s7_3_cg_0_2_actuator_delivered']) - 1):+.0f} %,"
                        " i.e. not better")),
              Claim("actuator dynamics, delivered τ: 'the CF controller again is found to have very similar results' to BGF "
                    "(max |q̃| after 1 s within 10 %)",
                    lambda R: abs(_late(R["s7_3_cf_0_2_actuator_delivered"]) - _late(R["s7_3_bgf_0_2_actuator_delivered"]))
                    <= 0.1 * _late(R["s7_3_bgf_0_2_actuator_delivered"]),
                    measure=_m(("CF delivered τ, after 1 s", "s7_3_cf_0_2_actuator_delivered", _late),
                               ("BGF", "s7_3_bgf_0_2_actuator_delivered", _late)),
                    rule="very similar"),
          ],
          readings=["The simulations run in continuous time (see §3.4.4-rates); at 200 Hz the 30 rad/s actuator lag plus "
                    "sampling destabilises TEB and CG at P = 0.2 I.",
                    "Note 11 (docs/thesis-notes.md): §7.3.3 is run twice, with the torque the controller commanded and with the "
                    "torque the actuators delivered feeding the prediction error; both are reported.",
                    "The BGF/CF composite laws use Y (not Y_m, §7.2.2's proof device) so that only the gain update "
                    "differs from CG; K_d, Λ as in Fig. 3-6; λ_f = 30 rad/s.",
                    "Note 17 (docs/thesis-notes.md): 'further increase of the adaptation gain' is run as TEB at "
                    "P = 0.3 I; Fig. 7-7's case is also run for 10 s (`s7_3_teb_0_2_actuator_10s`)."]),
]

