"""Property-based tests (Hypothesis) of the input layer: the expression grammar, the YAML reader,
the name rules and the description validator.

Properties:

* the grammar never raises anything but ``ExpressionError`` (no traceback), a parsed expression
  evaluates to a number or to one of the errors the validator reports, and printing then
  re-parsing it gives the same value;
* the YAML reader and the validator never raise anything but ``DescriptionError`` on any
  document, whatever is mutated in a valid one;
* a description the validator accepts is one ``build_model`` can process (no exception, finite
  nominal base parameters);
* the URDF name sanitiser always returns a name the validator accepts.

Every test has a deadline, so a hang is a failure.  The default run is a short deterministic
slice (``derandomize``, ~200 examples per property, a few seconds); the long run is::

    ROBOADAPT_HYPOTHESIS=long python -m pytest -q tests/test_properties.py

(20,000 examples per property, random seeds; ``ROBOADAPT_HYPOTHESIS_EXAMPLES=N`` overrides the
count.)
"""
from __future__ import annotations

import copy
import math
import os
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, event, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from roboadapt.symbolic import expressions as ex  # noqa: E402
from roboadapt.symbolic import names as nm  # noqa: E402
from roboadapt.symbolic.description import DescriptionError, float_value, load_yaml, validate  # noqa: E402

ROBOTS = Path(__file__).resolve().parents[1] / "robots"

_LONG = os.environ.get("ROBOADAPT_HYPOTHESIS") == "long"
_N = int(os.environ.get("ROBOADAPT_HYPOTHESIS_EXAMPLES", 20_000 if _LONG else 200))
_COMMON = dict(derandomize=not _LONG, database=None, print_blob=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                      HealthCheck.filter_too_much])
FAST = settings(max_examples=_N, deadline=5000, **_COMMON)
#: build_model costs ~0.3 s per accepted small robot: fewer examples, a longer deadline
BUILD = settings(max_examples=max(_N // 4, 20), deadline=60_000, **_COMMON)

# ----------------------------------------------------------------------------- strategies

NAMES = ["q1", "q2", "l1", "m1", "x"]           # declared in the grammar tests
TOKENS = NAMES + list(ex.FUNCTIONS) + ["pi", "undeclared", "_", "__import__", "t"] + [
    "0", "1", "2", "0.5", "1e-3", "1e308", "1e400", "9" * 30, ".5", "3.", "1e99999999", "64", "65", "-1",
    "+", "-", "*", "/", "^", "(", ")", ",", " ", "  ", "\t", "**", "@", "$", ";", "\n", "é", "'", '"', "[", "{"]


@st.composite
def token_text(draw) -> str:
    return "".join(draw(st.lists(st.sampled_from(TOKENS), min_size=0, max_size=40)))


def _expr_tree(names):
    leaves = st.one_of(
        st.sampled_from(names + ["pi"]),
        st.integers(min_value=-10**6, max_value=10**6).map(str),
        st.floats(min_value=-1e12, max_value=1e12, allow_nan=False, allow_infinity=False).map(repr),
        st.sampled_from(["0", "1e-300", "1e300", "0.1"]),
    )

    def grow(children):
        return st.one_of(
            st.tuples(children, st.sampled_from(["+", "-", "*", "/", "^"]), children).map(
                lambda t: f"({t[0]} {t[1]} {t[2]})"),
            st.tuples(st.sampled_from(sorted(k for k, v in ex.FUNCTIONS.items() if v == 1)), children).map(
                lambda t: f"{t[0]}({t[1]})"),
            st.tuples(children, children).map(lambda t: f"atan2({t[0]}, {t[1]})"),
            children.map(lambda c: f"-{c}"),
        )
    return st.recursive(leaves, grow, max_leaves=12)


expression_text = st.one_of(token_text(), _expr_tree(NAMES))

_FLOAT_FUNCS = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "sqrt": math.sqrt, "exp": math.exp,
    "log": math.log, "asin": math.asin, "acos": math.acos, "atan": math.atan, "atan2": math.atan2, "abs": abs,
}
#: the errors the validator turns into "cannot evaluate: ..." (description._Collector.value)
EVAL_ERRORS = (ValueError, ZeroDivisionError, OverflowError, TypeError)


# ----------------------------------------------------------------------------- the grammar


@FAST
@given(expression_text)
def test_parse_raises_only_expression_errors(text):
    try:
        node = ex.parse(text, NAMES)
    except ex.ExpressionError:
        return
    assert ex.symbols_of(node) <= set(NAMES) | {"pi"}
    assert ex.tree_depth(node) <= ex.MAX_TREE_DEPTH


@FAST
@given(_expr_tree(NAMES), st.lists(st.floats(min_value=-10, max_value=10), min_size=len(NAMES),
                                   max_size=len(NAMES)))
def test_parsed_expressions_evaluate_or_fail_cleanly_and_print_back(text, values):
    try:
        node = ex.parse(text, NAMES)
    except ex.ExpressionError:
        return
    env = {"pi": math.pi, **dict(zip(NAMES, values))}
    try:
        v = float(ex.evaluate(node, env, _FLOAT_FUNCS, float))
    except EVAL_ERRORS:
        return
    again = ex.parse(ex.to_text(node), NAMES)        # to_text prints every literal exactly enough
    try:
        w = float(ex.evaluate(again, env, _FLOAT_FUNCS, float))
    except EVAL_ERRORS:
        pytest.fail(f"{text!r} evaluates to {v}, its printed form {ex.to_text(node)!r} does not")
    if math.isfinite(v):
        assert w == pytest.approx(v, rel=1e-9, abs=1e-9) or not math.isfinite(w)


@FAST
@given(_expr_tree(["c"]))
def test_exact_evaluation_is_bounded(text):
    """The exact (rational) back-end either evaluates or refuses: nested powers of exact numbers
    cannot grow without bound (the deadline catches a stall)."""
    try:
        node = ex.parse(text, ["c"])
    except ex.ExpressionError:
        return
    if ex.symbols_of(node) & {"c"} or any(f in text for f in ex.FUNCTIONS) or "pi" in text:
        return
    try:
        ex.evaluate(node, {}, {}, Fraction)
    except (ex.ExpressionError, ZeroDivisionError, OverflowError, ValueError, TypeError):
        pass


# ----------------------------------------------------------------------------- YAML and names


yaml_text = st.one_of(
    st.text(max_size=300),
    st.lists(st.sampled_from(["name: a\n", "bodies:\n", "- ", "&a ", "*a ", "!!python/object ", "[", "]", "{", "}",
                              ":", ",", "? ", "x", "1", "'", '"', "\n", "  ", "\t", "%YAML 1.1\n", "---\n",
                              "!!binary ", "<<: *a\n", "\x00", "\ufeff", "1e999", ".nan", "~"]),
             max_size=60).map("".join),
)


@FAST
@given(yaml_text)
def test_yaml_reader_raises_only_description_errors(text):
    try:
        doc = load_yaml(text)
    except DescriptionError:
        return
    try:
        validate(doc)
    except DescriptionError:
        pass


@FAST
@given(st.text(max_size=80), st.sampled_from(["robot", "joint", "link"]),
       st.sets(st.text(alphabet="ab_1", max_size=4), max_size=5))
def test_urdf_name_sanitiser_output_is_always_accepted(raw, kind, taken):
    taken = set(taken)
    before = set(taken)
    out = nm.sanitise(raw, taken, kind)
    assert nm.problem(out, robot=kind == "robot") is None
    assert out not in before and out in taken


# ----------------------------------------------------------------------------- the validator

_BASES = {k: load_yaml((ROBOTS / f"{k}.yaml").read_text())
          for k in ("one_link", "two_link_gravity", "planar_3link", "spatial_elbow", "fourbar_arm")}


def _paths(doc, prefix=()):
    """Every (path, value) in a document, containers included."""
    out = [(prefix, doc)]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, prefix + (i,))
    return out


def _set(doc, path, value):
    node = doc
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value


def _delete(doc, path):
    node = doc
    for k in path[:-1]:
        node = node[k]
    del node[path[-1]]


_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e-9, 1e-12, 1e6, 1e7, 1e9, 1e10, 1e200, 1e308, -1.0, 0.5, 2.0]),
    st.integers(min_value=-10**30, max_value=10**30),
)
_any_value = st.recursive(
    st.one_of(_numbers, st.booleans(), st.none(), expression_text, st.sampled_from(["base", "q1", "link1", "q"])),
    lambda ch: st.one_of(st.lists(ch, max_size=4), st.dictionaries(st.sampled_from(
        ["name", "mass", "xyz", "ixx", "iyy", "izz", "type", "bogus", "nominal", "lower", "upper", "position"]),
        ch, max_size=4)),
    max_leaves=10)


@st.composite
def mutated_document(draw, value_strategy=_any_value):
    doc = copy.deepcopy(_BASES[draw(st.sampled_from(sorted(_BASES)))])
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        paths = [p for p, _ in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["set", "set", "set", "delete", "add"]))
        try:
            if op == "set":
                _set(doc, path, draw(value_strategy))
            elif op == "delete":
                _delete(doc, path)
            else:
                parent = doc
                for k in path[:-1]:
                    parent = parent[k]
                if isinstance(parent, dict):
                    parent[draw(st.sampled_from(["bogus", "mass", "com", "unknown", "planar", "joint"]))] = \
                        draw(value_strategy)
                elif isinstance(parent, list):
                    parent.append(draw(value_strategy))
        except (TypeError, KeyError, IndexError):
            pass
    return doc


@FAST
@given(mutated_document())
def test_validator_raises_only_description_errors(doc):
    try:
        robot = validate(doc)
    except DescriptionError as err:
        assert err.problems and all(isinstance(p, str) and isinstance(r, str) and r for p, r in err.problems)
        return
    assert robot.n >= 1


# numeric/expression mutations of the small robots: a fair share is accepted and then built
_NOT_VALUES = {"name", "type", "parent", "body", "title", "convention"}


def _names_of(doc) -> list[str]:
    return ([c["name"] for c in doc["coordinates"]] + list(doc.get("constants", {}))
            + list(doc.get("parameters", {})))


@st.composite
def numerically_mutated_document(draw):
    doc = copy.deepcopy(_BASES[draw(st.sampled_from(["one_link", "two_link_gravity"]))])
    names = _names_of(doc)
    leaves = [p for p, v in _paths(doc) if p and isinstance(v, (int, float, str)) and not isinstance(v, bool)
              and not any(isinstance(k, str) and k in _NOT_VALUES for k in p)
              and p[0] != "reference_parameters"]
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        path = draw(st.sampled_from(leaves))
        value = draw(st.one_of(
            st.floats(min_value=-3, max_value=3, allow_nan=False),
            st.sampled_from([0.0, 1e-10, 1e-9, 1e-6, 1e3, 1e4, 2e4, 1e6, 1.5e6, 1e9, 2e9, 0.25, -0.25]),
            _expr_tree(names),
        ))
        _set(doc, path, value)
    return doc


@BUILD
@given(numerically_mutated_document())
def test_accepted_descriptions_can_be_built(doc):
    from roboadapt.symbolic.model import build_model
    try:
        robot = validate(doc)
    except DescriptionError:
        event("rejected")
        return
    event("accepted")
    model = build_model(robot)
    assert np.all(np.isfinite(np.asarray(model.base.nominal, dtype=float)))
    pi = np.array([p.nominal for p in model.params])
    q, qd = np.linspace(-1.0, 1.0, robot.n), np.linspace(0.5, -0.5, robot.n)
    H = np.asarray(model.function("plant_H")(q=q, pi=pi)["H"])
    bias = np.asarray(model.function("plant_bias")(q=q, qd=qd, pi=pi)["bias"])
    assert np.all(np.isfinite(H)) and np.all(np.isfinite(bias))


def test_nominal_evaluation_agrees_with_the_parser_for_a_known_case():
    # the validator's float evaluation of a parsed expression (guards the helpers used above)
    node = ex.parse("l1*cos(pi/3) + 2^3", ["l1"])
    assert float_value(node, {"l1": 2.0}) == pytest.approx(9.0, rel=1e-15)
