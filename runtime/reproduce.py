"""``roboadapt reproduce``: the thesis's simulation and experiment studies, side by side.

Every study runs scenario files of ``robots/scenarios/thesis/`` (one per thesis
figure) through the compiled closed loop (generated C controller and plant, one C call
per run), in parallel on the available cores.  The chapter 3, 4, 6 and 7 simulations run
in continuous time where the continuous-time mode allows, the chapter 5 experiments at the
hardware's 200 Hz zero-order hold (:func:`.study_runs.engine_of`); the report's header and
each study's *Engine* line state the engine of every run, its step, the change of the quoted
numbers when that step is halved (the convergence evidence) and, for a sampled run of a
continuous chapter, why it is not continuous.  The report lays the numbers the thesis quotes
beside ours with a one-line verdict:

* *matches* — within 10 % of the quoted value (or the quoted inequality holds);
* *qualitatively matches* — same sign and within a factor 1.5;
* *differs* — otherwise; the report says why where we know.

Each study also lists the qualitative claims of its section as checks on our
runs (:data:`STUDIES`); the same checks are what ``tests/test_reproduce.py``
asserts (at reduced duration).  Readings of ambiguous or mistyped thesis text
(``docs/thesis-notes.md``) are stated per study.

The pieces: :mod:`.study_runs` runs the scenario files and picks their engine, :mod:`.studies` defines the studies,
:mod:`.verdicts` judges numbers; this module writes the report.
"""
from __future__ import annotations

import json
import os
import re
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from importlib import import_module

from .studies import STUDIES as _SCENARIO_STUDIES
from .study_runs import run_all
from .verdicts import WORDING, quote_verdict


def _cell(text: str) -> str:
    """A Markdown table cell: a literal | would end the cell."""
    return text.replace("|", "\\|")


def last_seconds(log: dict, seconds: float) -> dict:
    """The samples of a run's log in its last ``seconds`` (time series sliced, the rest kept)."""
    t = log["t"]
    keep = t >= t[-1] - seconds
    return {k: (v[keep] if hasattr(v, "shape") and v.shape[:1] == t.shape else v) for k, v in log.items()}


def _text(x, R) -> str:
    return x(R) if callable(x) else x


#: Modules that add studies (each defines ``STUDIES: list[Study]``) to the scenario studies of
#: :mod:`.studies`; the report orders all of them by section number.
STUDY_MODULES: tuple[str, ...] = ("studies_cartesian", "studies_ch4", "studies_ch8", "studies_contour")


def all_studies() -> list:
    """Every study of the report: :mod:`.studies`' scenario studies and those of each module of
    :data:`STUDY_MODULES`, in thesis order (by the section number that leads the key, e.g. "4.3"
    of "4.3-drift"; stable, so studies of one section keep their modules' order)."""
    out = list(_SCENARIO_STUDIES)
    for mod in STUDY_MODULES:
        out += list(import_module(f"roboadapt.runtime.{mod}").STUDIES)
    return sorted(out, key=_section)


def _section(study) -> tuple[int, ...]:
    lead = re.match(r"[0-9]+(?:\.[0-9]+)*", study.key)
    return tuple(int(p) for p in lead.group(0).split(".")) if lead else (10 ** 6,)


STUDIES = all_studies()


def _pct(x) -> str:
    if x is None:
        return "not measured"
    if x == float("inf"):
        return "∞ (one of the two diverged)"
    return f"{100 * x:.2g} %"


def engine_line(names, runs) -> str:
    """One line on the engines of a study's runs: per (engine, step, sample period) group, the
    runs' count (or names), the step, the largest change of the quoted numbers under halving it,
    the runs whose change exceeds the tolerance, and why the group is not continuous."""
    groups: dict = {}
    for n in names:
        e = runs[n].metrics.get("engine") if hasattr(runs[n], "metrics") else None
        if e:
            groups.setdefault((e["engine"], e["step"], e["sample_period"]), []).append(e | {"name": n})
    parts = []
    for (engine, step, period), items in groups.items():
        who = (f"{len(items)} runs" if len(items) > 3 else ", ".join(f"`{i['name']}`" for i in items))
        changes = [i["halving_change"] for i in items]
        worst = None if any(c is None for c in changes) else max(changes)
        if engine == "continuous":
            txt = (f"continuous time (RK4, step {step * 1e3:.3g} ms, logged every {period * 1e3:g} ms; halving the step "
                   f"changes the quoted numbers by {_pct(worst)} at most)")
        elif engine == "sampled":
            txt = (f"sampled at {1 / period:g} Hz, zero-order hold (plant RK4 substep {step * 1e3:.3g} ms; halving the "
                   f"substep changes the quoted numbers by {_pct(worst)} at most)")
        else:
            txt = f"the Python loop at {1 / period:g} Hz"
        bad = [i for i in items if i["converged"] is False]
        if bad:
            txt += " — NOT CONVERGED to 0.5 %: " + ", ".join(f"`{i['name']}` ({_pct(i['halving_change'])})" for i in bad)
        whys = list(dict.fromkeys(i["why_not_continuous"] for i in items if i.get("why_not_continuous")))
        if whys:
            txt += " — not continuous: " + "; ".join(whys)
        parts.append(f"{who}: {txt}")
    return "Engine: " + "; ".join(parts) + "." if parts else ""


def _totals(studies, runs) -> str:
    """The header's count of runs per engine and the largest halving change per engine."""
    names = sorted({n for st in studies for n in st.runs})
    by: dict = {}
    for n in names:
        e = runs[n].metrics.get("engine") or {}
        by.setdefault(e.get("engine", "?"), []).append(e)
    parts = []
    for engine, es in sorted(by.items()):
        known = [e["halving_change"] for e in es if e.get("halving_change") is not None]
        bad = sum(e.get("converged") is False for e in es)
        parts.append(f"{len(es)} {engine}" + (f" (largest change under halving {_pct(max(known))}"
                                              + (f"; {bad} not converged to 0.5 %" if bad else "") + ")" if known else ""))
    return f"Runs: {', '.join(parts)}." if parts else ""


# Measured wall seconds of each computed study (idle machine, 2026-12-16), to start the longest first.
COMPUTE_COST = {"8.4.2": 40.0, "3.7": 20.0, "8.4.3": 20.0, "4.3-drift": 6.0}


def _compute_one(key: str, out: Path, figures: bool):
    """One computed study in a worker process (its progress lines are not forwarded)."""
    st = next(s for s in STUDIES if s.key == key)
    return key, dict(st.compute(out, figures, lambda line: None))


def compute_all(studies, out: Path, figures: bool, workers, say):
    """Run the studies' ``compute`` functions; in parallel on ``workers`` processes (default: one per
    core, at most one per study), the longest first (:data:`COMPUTE_COST`); ``workers == 1`` runs them
    here, in order, with their progress lines.  Each study writes only its own figures into ``out``, and
    its result is independent of the others', so the order does not change the report.  Yields
    ``(key, result)`` in the studies' order."""
    if not studies:
        return
    workers = workers or max(1, min(len(studies), os.cpu_count() or 1))
    if workers == 1:
        for st in studies:
            say(f"study §{st.key}: computing")
            yield st.key, dict(st.compute(out, figures, say))
        return
    order = sorted(studies, key=lambda st: COMPUTE_COST.get(st.key, 1.0), reverse=True)
    done = {}
    with ProcessPoolExecutor(max_workers=workers) as ex:
        futs = [ex.submit(_compute_one, st.key, out, figures) for st in order]
        try:
            for fut in as_completed(futs):
                key, res = fut.result()
                say(f"study §{key}: computed")
                done[key] = res
        except BaseException:
            ex.shutdown(wait=False, cancel_futures=True)      # a failed study fails the report now
            raise
    for st in studies:
        yield st.key, done[st.key]


def reproduce(out: Path, only: str | None = None, overrides=None, workers=None, figures=True,
              progress=None) -> dict:
    """Run the studies; write figures, report.md and metrics.json into ``out``.
    ``progress(line)``: one line per finished run and per study written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    studies = [s for s in STUDIES if only is None or s.key.startswith(only.lstrip("s§"))]
    if not studies:
        raise ValueError(f"no study matches {only!r} (choose from: {', '.join(s.key for s in STUDIES)})")
    names = sorted({r for s in studies for r in s.runs})
    runs = run_all(names, overrides, workers, progress)
    say = progress or (lambda line: None)
    summary = {"studies": {}, "runs": {n: r.metrics for n, r in runs.items()}, "computed": {}}
    computed_figures = {}
    for key, res in compute_all([st for st in studies if st.compute is not None], out, figures, workers, say):
        computed_figures[key] = res.pop("_figures", [])
        summary["computed"][key] = res.pop("_metrics", None)
        runs.update(res)
    lines = ["# Reproduction of the thesis studies (W. Li, *Adaptive Control of Robot Motion*, 1990)", "",
             "Generated by `roboadapt reproduce`: every scenario run is the generated C controller against the "
             "generated C plant (four-bar arm, `robots/fourbar_arm.yaml`), the whole closed loop in one C call.  "
             "The thesis simulated chapters 3, 4, 6 and 7 in continuous time: those studies run the closed loop "
             "(plant, actuators, â, P and the filters) as one ODE, RK4 with the step halved from 1 ms until the "
             "quoted numbers (peak and RMS error per joint, final ‖â − a‖) change by less than 0.5 %.  The "
             "chapter 5 experiments, the runs that compare controller rates and any law the continuous-time mode "
             "does not support run sampled at the scenario's rate (zero-order hold, RK4 plant substeps; the "
             "convergence evidence is then halving the plant substep).  Each study's *Engine* line gives the "
             "step, the change under halving and, where not continuous, why; computed studies (mechanisms, "
             "Cartesian control, chapter 4 tools) state their own setup in their readings.  "
             + _totals(studies, runs) + "  Verdicts: *matches* within 10 %, "
             "*qualitatively matches* same sign within a factor 1.5, *differs* otherwise.", ""]
    for st in studies:
        say(f"study §{st.key}: verdicts{' and figures' if figures else ''}")
        lines += [f"## §{st.key}: {st.title}", ""]
        eng = engine_line(st.runs, runs)
        if eng:
            lines += [eng, ""]
        for name in st.runs:
            if runs[name].diverged:
                lines += [f"- run `{name}` diverged at t = {runs[name].metrics['diverged_at']:.3f} s "
                          f"({runs[name].metrics['diverged_reason']})", ""]
        rec = {"quotes": [], "claims": []}
        if st.quotes:
            lines += ["| quantity | thesis | ours | verdict |", "|---|---|---|---|"]
            for qt in st.quotes:
                ours = float(qt.ours(runs))
                v = quote_verdict(qt, ours)
                bound = {"greater": "> ", "less": "< "}.get(qt.kind, "")
                note = _text(qt.note, runs) if qt.note and v != "matches" else ""
                lines.append(f"| {_cell(qt.quantity)} | {bound}{qt.thesis:g} {qt.unit} | "
                             f"{ours:+.3f} {qt.unit} | {v}"
                             f"{' — ' + _cell(note) if note else ''} |")
                rec["quotes"].append({"quantity": qt.quantity, "thesis": qt.thesis, "ours": ours, "verdict": v,
                                      "why": note or None})
            lines.append("")
        if st.extra is not None:
            table = st.extra()
            rec["extra"] = table
            lines += ["| trajectory | condition number |", "|---|---|"]
            lines += [f"| {k} | {v:.4g} |" for k, v in table.items()]
            vals = list(table.values())
            ok = vals[0] < min(vals[1:])
            lines += ["", f"- {'holds' if ok else 'DOES NOT HOLD'}: the sinusoid is the best-conditioned "
                          "(most persistently exciting) trajectory", ""]
            rec["claims"].append({"claim": "sinusoid best conditioned", "holds": ok})
        if st.claims:
            lines += ["| the thesis says (or *(ours)*: a check of our own setup) | rule | our numbers | verdict |",
                      "|---|---|---|---|"]
        for cl in st.claims:
            ok = bool(cl.check(runs))
            why = "" if ok or not cl.why_not else _text(cl.why_not, runs)
            numbers = cl.measure(runs) if cl.measure else ""
            rule = f"*{cl.rule}*: {WORDING[cl.rule]}" if cl.rule else "as stated"
            lines.append(f"| {_cell(cl.text)} | {_cell(rule)} | {_cell(numbers)} | {'holds' if ok else 'DOES NOT HOLD'}"
                         + (f" — {_cell(why)}" if why else "") + " |")
            rec["claims"].append({"claim": cl.text, "holds": ok, "numbers": numbers or None, "why": why or None,
                                  "rule": cl.rule or None})
        if st.readings:
            lines += ["", "Readings:", *[f"- {r}" for r in st.readings]]
        if figures and st.runs:
            from .plot import plot
            lines += ["", "Figures:"]
            for name in st.runs:
                label = st.figures.get(name)
                if not label:
                    continue
                fn = f"{name}.png"
                r = runs[name]
                log, title = r.log, f"{label} (§{st.key}): {name}"
                if name in st.windows:
                    log = last_seconds(r.log, st.windows[name])
                    title += f", last {st.windows[name]:g} s"
                plot(log, r.metrics, out / fn, title=title, estimate_unit="kg·m²")
                lines.append(f"- [{label}]({fn}) — `{name}`")
        if figures and computed_figures.get(st.key):
            lines += ["", "Figures:", *[f"- [{label}]({fn})" for label, fn in computed_figures[st.key]]]
        lines.append("")
        summary["studies"][st.key] = rec
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "metrics.json").write_text(json.dumps(summary, indent=1, default=float) + "\n")
    return summary

