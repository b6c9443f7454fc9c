"""Verdicts of ``roboadapt reproduce``: how a number of ours is judged against a number the thesis
quotes, and the records a study is made of (:class:`Quote`, :class:`Claim`, :class:`Study`).

* *matches*: within 10 % of the quoted value (or the quoted inequality holds);
* *qualitatively matches*: same sign and within a factor 1.5;
* *differs*: otherwise; the report says why where we know.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

def verdict(ours: float, thesis: float) -> str:
    if thesis == 0:
        return "matches" if abs(ours) < 0.05 else "differs"
    r = ours / thesis
    if abs(r - 1) <= 0.10:
        return "matches"
    if r > 0 and 1 / 1.5 <= r <= 1.5:
        return "qualitatively matches"
    return "differs"


def quote_verdict(qt: "Quote", ours: float) -> str:
    """verdict() for a quoted value; a quoted bound ("greater"/"less") either matches or differs."""
    if qt.kind == "value":
        return verdict(ours, qt.thesis)
    return "matches" if (ours > qt.thesis if qt.kind == "greater" else ours < qt.thesis) else "differs"


@dataclass
class Quote:
    quantity: str
    thesis: float
    ours: Callable[[dict], float]
    unit: str = "deg"
    note: str | Callable[[dict], str] = ""   # why, shown when the verdict is not "matches"
    kind: str = "value"     # "value" (verdict()), "greater" / "less" (the thesis states a bound)


#: How the thesis's comparative wording is judged (a claim names its rule; the report prints it).
#: A "reduction by x %" compares our two numbers: 1 − new/old.
WORDING = {
    "smaller": "in the stated direction (smaller, larger, better, worse, faster), by any margin: the thesis "
               "gives no size",
    "considerably": "smaller by at least 20 % (on every joint the claim names)",
    "much": "smaller by at least 50 %",
    "somewhat": "in the stated direction by at least 2 %, at every instant compared (2 s and 3 s)",
    "similar": "within 25 % of each other",
    "very similar": "within 10 % of each other",
    "indistinguishable": "within 2 % of each other",
    "less oscillation": "smaller total variation of â over its net change",
    "converse": "the opposite direction of the effect the thesis reports for the opposite change",
    "same level": "magnitudes within a factor 2 of each other",
    "little drift": "over the second half of the repetitions â moves by less than 10 % of ‖a‖ "
                    "(‖â_N − â_⌈N/2⌉‖), and the last run's max |q̃| is at most 10 % above the second run's",
    "little difference": "the smaller at least 60 % of the larger (a reduction under 40 %)",
    "poor": "max |q̃| after the first second above 2° (twice the 1° the thesis calls 'quite good')",
    "close": "‖â − a‖ under 20 % of ‖a‖",
    "crashes": "the run diverges (a non-finite state, or |q̇| above 10⁴ rad/s) within its duration",
}


def reduction(new: float, old: float) -> float:
    """Relative reduction 1 − new/old (positive when new is smaller)."""
    return 1.0 - new / old if old else float("nan")


@dataclass
class Claim:
    text: str
    check: Callable[[dict], bool]
    why_not: str | Callable[[dict], str] = ""   # our explanation when it does not hold
    measure: Callable[[dict], str] | None = None  # our numbers behind the verdict
    rule: str = ""       # the WORDING rule (key) applied to the thesis's adjective, if any


@dataclass
class Study:
    key: str
    title: str
    runs: list
    figures: dict                      # run -> thesis figure label
    quotes: list = field(default_factory=list)
    claims: list = field(default_factory=list)
    readings: list = field(default_factory=list)
    extra: Callable | None = None      # extra computed table (e.g. §4.3)
    windows: dict = field(default_factory=dict)   # run -> seconds: its figure shows only the last ones
    #: A study that is not made of scenario files (mechanisms, Cartesian control, chapter 4 tools):
    #: ``compute(out, figures, progress) -> dict``.  Its result is merged into the dict of runs the
    #: quotes and claims receive (so ``R["name"]`` is whatever ``compute`` returned under "name");
    #: when ``figures`` is true it writes its own PNGs into ``out`` and lists them under the key
    #: ``"_figures"`` as ``(label, filename)`` pairs; a JSON-able ``"_metrics"`` entry goes into
    #: ``metrics.json`` under ``computed``.  It must be deterministic (seeded), like the scenario runs.
    compute: Callable | None = None

