"""Rejection of bad robot descriptions (``symbolic.description`` and ``roboadapt check``).

Table-driven: every case starts from a *valid* example in ``robots/`` (parsed
into a dict), changes exactly one thing, and asserts that validation raises
:class:`DescriptionError` whose ``problems`` contain the exact path and a
substring of the reason.  YAML-level cases go through ``load_yaml``.  The CLI is
exercised end to end in a subprocess (exit code 2, ``error: <path>: <reason>``
on stderr, nothing on stdout, nothing written to the working directory).

``ROBUSTNESS_CASES`` (and the tests after it) are inputs that once crashed with a
different exception, were silently accepted, or stalled validation (numbers too
large for exact evaluation, alias bombs); each must be rejected cleanly with a
``DescriptionError`` naming the path.
"""
from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import pytest
import yaml

from roboadapt.symbolic.description import DescriptionError, load, load_yaml, validate

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "robots"
BAD = Path(__file__).resolve().parent / "data" / "bad"

BASE_FILES = {
    "planar": "two_link_gravity",   # joints, parameters, constants, gravity, scalar inertias
    "spatial": "spatial_elbow",     # standard DH, dict inertias, a payload
    "dh_planar": "planar_3link",    # modified DH in a planar robot, friction parameter
    "fourbar": "fourbar_arm",       # loop constraint, payload
    "one": "one_link",
}
_BASE_DOCS = {k: load_yaml((ROBOTS / f"{v}.yaml").read_text()) for k, v in BASE_FILES.items()}


def base(kind: str) -> dict:
    return copy.deepcopy(_BASE_DOCS[kind])


# ----------------------------------------------------------------------------- mutation helpers

Keys = tuple


def _walk(doc, keys: Keys):
    for k in keys:
        doc = doc[k]
    return doc


def set_(keys: Keys, value) -> Callable[[dict], None]:
    def f(doc):
        _walk(doc, keys[:-1])[keys[-1]] = copy.deepcopy(value)
    return f


def del_(keys: Keys) -> Callable[[dict], None]:
    def f(doc):
        del _walk(doc, keys[:-1])[keys[-1]]
    return f


def append(keys: Keys, value) -> Callable[[dict], None]:
    def f(doc):
        _walk(doc, keys).append(copy.deepcopy(value))
    return f


def both(*fns) -> Callable[[dict], None]:
    def f(doc):
        for fn in fns:
            fn(doc)
    return f


@dataclass(frozen=True)
class Case:
    id: str
    base: str
    mutate: Callable[[dict], None]
    path: str
    reason: str

    def doc(self) -> dict:
        d = base(self.base)
        self.mutate(d)
        return d


def problems_of(doc: Any) -> list[tuple[str, str]]:
    with pytest.raises(DescriptionError) as info:
        validate(doc)
    err = info.value
    assert isinstance(err.problems, list) and err.problems, "DescriptionError without problems"
    for p in err.problems:
        assert isinstance(p, tuple) and len(p) == 2 and all(isinstance(x, str) for x in p), p
    return err.problems


def assert_problem(problems, path: str, reason: str):
    assert any(p == path and reason in r for p, r in problems), (
        f"expected a problem at {path!r} with reason containing {reason!r}; got {problems}")


# ----------------------------------------------------------------------------- the valid bases


@pytest.mark.parametrize("kind", sorted(BASE_FILES))
def test_base_documents_are_valid(kind):
    robot = validate(base(kind))
    assert robot.name == BASE_FILES[kind]


def test_base_documents_are_not_shared_between_cases():
    d = base("planar")
    d["bodies"][0]["mass"] = -1
    assert _BASE_DOCS["planar"]["bodies"][0]["mass"] == "m1"
    validate(base("planar"))


# ----------------------------------------------------------------------------- the table

P, S, DHP, FB = "planar", "spatial", "dh_planar", "fourbar"
B0, B1 = ("bodies", 0), ("bodies", 1)
J0, J1 = B0 + ("joint",), B1 + ("joint",)
Q0, Q1 = ("coordinates", 0), ("coordinates", 1)

LOOP = {"type": "loop", "name": "pin",
        "a": {"body": "forearm", "point": [0, 0, 0]}, "b": {"body": "upper_arm", "point": [0.4, 0, 0]}}

CASES: list[Case] = [
    # --- unknown keys
    Case("unknown-key-top-level", P, set_(("colour",), "red"), "colour", "unknown key"),
    Case("unknown-key-body", P, set_(B0 + ("color",), "red"), "bodies[0].color", "unknown key"),
    Case("unknown-key-joint", P, set_(J1 + ("damping",), 0.1), "bodies[1].joint.damping", "unknown key"),
    Case("unknown-key-joint-origin", P, set_(J1 + ("origin", "xyzw"), [0, 0, 0, 1]),
         "bodies[1].joint.origin.xyzw", "unknown key"),
    Case("unknown-key-coordinate", P, set_(Q0 + ("velocity_limit",), 3), "coordinates[0].velocity_limit",
         "unknown key"),
    Case("unknown-key-friction", P, set_(Q0 + ("friction",), {"stiction": 0.1}),
         "coordinates[0].friction.stiction", "unknown key"),
    Case("unknown-key-parameter", P, set_(("parameters", "m1", "sigma"), 0.1), "parameters.m1.sigma",
         "unknown key"),
    Case("unknown-key-dh", S, set_(B0 + ("dh", "offset"), 0), "bodies[0].dh.offset", "unknown key"),
    Case("unknown-key-payload", S, set_(("payloads", 0, "parent"), "forearm"), "payloads[0].parent",
         "unknown key"),
    Case("unknown-key-inertia-dict", S, set_(B0 + ("inertia", "izx"), 0.001), "bodies[0].inertia",
         "unknown keys ['izx']"),
    Case("unknown-key-constraint", FB, set_(("constraints", 0, "tolerance"), 1e-9),
         "constraints[0].tolerance", "unknown key"),
    # --- missing required fields
    Case("missing-name", P, del_(("name",)), "name", "missing required field"),
    Case("missing-coordinates", P, del_(("coordinates",)), "coordinates", "missing required field"),
    Case("missing-bodies", P, del_(("bodies",)), "bodies", "missing required field"),
    Case("missing-mass", P, del_(B0 + ("mass",)), "bodies[0].mass", "missing required field"),
    Case("missing-inertia", P, del_(B1 + ("inertia",)), "bodies[1].inertia", "missing required field"),
    Case("missing-joint-position", P, del_(J1 + ("position",)), "bodies[1].joint.position",
         "missing required field"),
    Case("missing-body-name", P, del_(B1 + ("name",)), "bodies[1].name", "missing required field"),
    Case("missing-body-parent", P, del_(B0 + ("parent",)), "bodies[0].parent", "missing required field"),
    Case("missing-joint-type", P, del_(J0 + ("type",)), "bodies[0].joint.type", "missing required field"),
    Case("missing-coordinate-name", P, del_(Q0 + ("name",)), "coordinates[0].name", "missing required field"),
    Case("missing-coordinate-type", P, del_(Q0 + ("type",)), "coordinates[0].type", "missing required field"),
    Case("missing-parameter-nominal", P, del_(("parameters", "m1", "nominal")), "parameters.m1.nominal",
         "missing required field"),
    Case("missing-dh-convention", S, del_(B0 + ("dh", "convention")), "bodies[0].dh.convention",
         "missing required field"),
    Case("missing-payload-body", S, del_(("payloads", 0, "body")), "payloads[0].body", "missing required field"),
    Case("missing-payload-mass", S, del_(("payloads", 0, "mass")), "payloads[0].mass", "missing required field"),
    Case("missing-constraint-name", FB, del_(("constraints", 0, "name")), "constraints[0].name",
         "missing required field"),
    Case("missing-inertia-dict-izz", S, del_(B0 + ("inertia", "izz")), "bodies[0].inertia", "missing ['izz']"),
    Case("missing-joint-and-dh", P, del_(J0), "bodies[0]", "give exactly one of 'joint' or 'dh'"),
    Case("both-joint-and-dh", P, set_(B0 + ("dh",), {"convention": "standard", "theta": "q1"}), "bodies[0]",
         "give exactly one of 'joint' or 'dh'"),
    Case("loop-missing-point-b", FB, del_(("constraints", 0, "b")), "constraints[0]",
         "needs points 'a' and 'b'"),
    Case("no-coordinates", P, set_(("coordinates",), []), "coordinates",
         "at least one generalized coordinate is required"),
    # --- wrong types
    Case("string-for-coordinates-list", P, set_(("coordinates",), "q1, q2"), "coordinates", "valid list"),
    Case("mapping-for-bodies-list", P, set_(("bodies",), {"link1": {"mass": 1}}), "bodies", "valid list"),
    Case("string-for-com-list", P, set_(B0 + ("com",), "0.5 0"), "bodies[0].com", "valid list"),
    Case("string-for-axis-list", P, set_(J0 + ("axis",), "z"), "bodies[0].joint.axis", "valid list"),
    Case("string-for-body", P, set_(("bodies", 0), "link1"), "bodies[0]", "valid dictionary"),
    Case("string-for-joint", P, set_(J0, "revolute"), "bodies[0].joint", "valid dictionary"),
    Case("list-for-constants", P, set_(("constants",), [1.0, 0.5]), "constants", "valid dictionary"),
    Case("list-for-mass", P, set_(B0 + ("mass",), [1, 2]), "bodies[0].mass", "valid number"),
    Case("list-for-torque-limit", P, set_(Q0 + ("torque_limit",), [5]), "coordinates[0].torque_limit",
         "valid number"),
    Case("boolean-for-mass", P, set_(B0 + ("mass",), True), "bodies[0].mass", "not a boolean"),
    Case("boolean-false-for-mass", P, set_(B1 + ("mass",), False), "bodies[1].mass", "not a boolean"),
    Case("boolean-for-scalar-inertia", P, set_(B0 + ("inertia",), True), "bodies[0].inertia", "not a boolean"),
    Case("boolean-for-torque-limit", P, set_(Q0 + ("torque_limit",), True), "coordinates[0].torque_limit",
         "not a boolean"),
    Case("boolean-for-nominal", P, set_(("parameters", "m1", "nominal"), True), "parameters.m1.nominal",
         "not a boolean"),
    Case("boolean-for-joint-position", P, set_(J0 + ("position",), True), "bodies[0].joint.position",
         "not a boolean"),
    Case("string-for-nominal", P, set_(("parameters", "m1", "nominal"), "heavy"), "parameters.m1.nominal",
         "valid number"),
    Case("number-for-name", P, set_(("name",), 42), "name", "valid string"),
    Case("string-for-planar", P, set_(("planar",), "yes please"), "planar", "valid boolean"),
    Case("unknown-joint-type", P, set_(J0 + ("type",), "spherical"), "bodies[0].joint.type",
         "'revolute', 'prismatic' or 'fixed'"),
    Case("unknown-coordinate-type", P, set_(Q0 + ("type",), "continuous"), "coordinates[0].type",
         "'revolute' or 'prismatic'"),
    Case("unknown-dh-convention", S, set_(B0 + ("dh", "convention"), "craig"), "bodies[0].dh.convention",
         "'standard' or 'modified'"),
    Case("inertia-matrix-2x2", S, set_(B0 + ("inertia",), [[0.02, 0], [0, 0.02]]), "bodies[0].inertia",
         "expected a 3x3 matrix"),
    Case("inertia-matrix-ragged", S, set_(B0 + ("inertia",), [[0.02, 0, 0], [0, 0.02], [0, 0, 0.02]]),
         "bodies[0].inertia", "expected a 3x3 matrix"),
    Case("com-4-components", P, set_(B0 + ("com",), [0.5, 0, 0, 0]), "bodies[0].com",
         "expected 3 components, got 4"),
    Case("origin-xyz-1-component", P, set_(J1 + ("origin", "xyz"), ["l1"]), "bodies[1].joint.origin.xyz",
         "expected 3 components, got 1"),
    Case("gravity-4-components", P, set_(("gravity",), [0, -9.81, 0, 0]), "gravity", "expected a 3-vector"),
    Case("limits-3-entries", P, set_(Q0 + ("limits",), [-1, 0, 1]), "coordinates[0].limits",
         "expected [lower, upper]"),
    # --- mass
    Case("mass-zero", P, set_(B0 + ("mass",), 0), "bodies[0].mass", "must be positive"),
    Case("mass-zero-float", P, set_(B1 + ("mass",), 0.0), "bodies[1].mass", "must be positive"),
    Case("mass-negative", P, set_(B0 + ("mass",), -1.5), "bodies[0].mass", "must be positive"),
    Case("mass-negative-expression", P, set_(B0 + ("mass",), "-m1"), "bodies[0].mass", "must be positive"),
    Case("mass-zero-expression", P, set_(B0 + ("mass",), "m1 - m2"), "bodies[0].mass", "must be positive"),
    Case("mass-negative-string-number", P, set_(B0 + ("mass",), "-2"), "bodies[0].mass", "must be positive"),
    Case("mass-zero-via-parameter-nominal", P, set_(("parameters", "m1"), {"nominal": 0}), "bodies[0].mass",
         "must be positive"),
    Case("payload-mass-zero", S, set_(("payloads", 0, "mass"), 0), "payloads[0].mass", "must be positive"),
    Case("mass-division-by-zero", P, set_(B0 + ("mass",), "m1/(m2 - 1)"), "bodies[0].mass", "cannot evaluate"),
    # --- inertia
    Case("inertia-not-symmetric", S,
         set_(B0 + ("inertia",), [[0.02, 0.001, 0], [0, 0.015, 0], [0, 0, 0.02]]),
         "bodies[0].inertia", "not symmetric"),
    Case("inertia-not-symmetric-planar-matrix", P,
         set_(B0 + ("inertia",), [[0.05, 0, 0.01], [0, 0.05, 0], [0, 0, "I1"]]),
         "bodies[0].inertia", "not symmetric"),
    Case("inertia-negative-moment", S, set_(B0 + ("inertia",), {"ixx": 0.02, "iyy": -0.015, "izz": 0.02}),
         "bodies[0].inertia", "not positive definite"),
    Case("inertia-zero-matrix", S, set_(B0 + ("inertia",), [[0, 0, 0], [0, 0, 0], [0, 0, 0]]),
         "bodies[0].inertia", "not positive definite"),
    Case("inertia-singular", S, set_(B1 + ("inertia",), {"ixx": 0, "iyy": 0.03, "izz": 0.03}),
         "bodies[1].inertia", "not positive definite"),
    Case("inertia-indefinite-off-diagonal", S,
         set_(B0 + ("inertia",), {"ixx": 0.01, "iyy": 0.01, "izz": 0.02, "ixy": 0.02}),
         "bodies[0].inertia", "not positive definite"),
    Case("inertia-triangle-inequality", S, set_(B0 + ("inertia",), [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.5]]),
         "bodies[0].inertia", "triangle inequality"),
    Case("inertia-triangle-inequality-dict", S, set_(("payloads", 0, "inertia"),
                                                      {"ixx": 0.5, "iyy": 0.1, "izz": 0.1}),
         "payloads[0].inertia", "triangle inequality"),
    Case("planar-scalar-inertia-zero", P, set_(B0 + ("inertia",), 0), "bodies[0].inertia", "must be positive"),
    Case("planar-scalar-inertia-negative", P, set_(B1 + ("inertia",), -0.01), "bodies[1].inertia",
         "must be positive"),
    Case("planar-scalar-inertia-negative-expression", P, set_(B0 + ("inertia",), "-I1"), "bodies[0].inertia",
         "must be positive"),
    Case("planar-payload-scalar-inertia-zero", FB, set_(("payloads", 0, "inertia"), 0), "payloads[0].inertia",
         "must be positive"),
    Case("scalar-inertia-in-spatial-robot", S, set_(B0 + ("inertia",), 0.02), "bodies[0].inertia",
         "only allowed for planar robots"),
    Case("scalar-expression-inertia-in-spatial-robot", S, set_(("payloads", 0, "inertia"), "0.0005"),
         "payloads[0].inertia", "only allowed for planar robots"),
    # --- undeclared symbols (each place takes its own set of names)
    Case("undeclared-symbol-mass", P, set_(B0 + ("mass",), "m3"), "bodies[0].mass", "undeclared symbol 'm3'"),
    Case("coordinate-in-mass", P, set_(B0 + ("mass",), "m1*q1"), "bodies[0].mass", "undeclared symbol 'q1'"),
    Case("undeclared-symbol-joint-position", P, set_(J1 + ("position",), "q3"), "bodies[1].joint.position",
         "undeclared symbol 'q3'"),
    Case("parameter-in-joint-position", P, set_(J1 + ("position",), "q2 + m1"), "bodies[1].joint.position",
         "undeclared symbol 'm1'"),
    Case("parameter-in-joint-origin", P, set_(J1 + ("origin", "xyz"), ["m1", 0, 0]),
         "bodies[1].joint.origin.xyz[0]", "undeclared symbol 'm1'"),
    Case("undeclared-symbol-com", P, set_(B0 + ("com",), ["lc3", 0]), "bodies[0].com[0]",
         "undeclared symbol 'lc3'"),
    Case("undeclared-symbol-scalar-inertia", P, set_(B0 + ("inertia",), "I3"), "bodies[0].inertia",
         "undeclared symbol 'I3'"),
    Case("undeclared-symbol-inertia-matrix", S,
         set_(B0 + ("inertia",), [[0.02, 0, 0], [0, "Iyy", 0], [0, 0, 0.02]]), "bodies[0].inertia[1][1]",
         "undeclared symbol 'Iyy'"),
    Case("undeclared-symbol-inertia-dict", S, set_(B0 + ("inertia", "ixx"), "Ixx"), "bodies[0].inertia.ixx",
         "undeclared symbol 'Ixx'"),
    Case("constant-uses-later-constant", P, set_(("constants",), {"l1": "2*lc1", "lc1": 0.5, "lc2": 0.5}),
         "constants.l1", "undeclared symbol 'lc1'"),
    Case("coordinate-in-constant", P, set_(("constants", "l1"), "q1"), "constants.l1", "undeclared symbol 'q1'"),
    Case("undeclared-symbol-limits", P, set_(Q0 + ("limits",), ["-qmax", "qmax"]), "coordinates[0].limits[0]",
         "undeclared symbol 'qmax'"),
    Case("undeclared-symbol-friction", P, set_(Q0 + ("friction",), {"viscous": "fv1"}),
         "coordinates[0].friction.viscous", "undeclared symbol 'fv1'"),
    Case("undeclared-symbol-dh-theta", S, set_(B1 + ("dh", "theta"), "q2 + offset2"), "bodies[1].dh.theta",
         "undeclared symbol 'offset2'"),
    Case("coordinate-in-dh-a", S, set_(B1 + ("dh", "a"), "q2"), "bodies[1].dh.a", "undeclared symbol 'q2'"),
    Case("undeclared-symbol-loop-point", FB, set_(("constraints", 0, "a", "point"), ["l9", 0, 0]),
         "constraints[0].a.point[0]", "undeclared symbol 'l9'"),
    Case("undeclared-symbol-payload-origin", S, set_(("payloads", 0, "origin", "xyz"), ["tool_len", 0, 0]),
         "payloads[0].origin.xyz[0]", "undeclared symbol 'tool_len'"),
    Case("constant-cannot-evaluate", P, set_(("constants", "l1"), "1/0"), "constants.l1", "cannot evaluate"),
    # --- body tree
    Case("cycle-a-b-a", P, both(set_(B0 + ("parent",), "link2")), "bodies[0].parent",
         "cycle in the body tree: link1 -> link2 -> link1"),
    Case("cycle-self-parent", P, set_(B1 + ("parent",), "link2"), "bodies[1].parent", "cycle in the body tree"),
    Case("cycle-three-bodies", S, set_(B0 + ("parent",), "forearm"), "bodies[0].parent",
         "cycle in the body tree: base_link -> forearm -> upper_arm -> base_link"),
    Case("dangling-parent", P, set_(B1 + ("parent",), "link9"), "bodies[1].parent", "unknown parent 'link9'"),
    Case("dangling-parent-case-sensitive", P, set_(B1 + ("parent",), "Link1"), "bodies[1].parent",
         "unknown parent 'Link1'"),
    # --- duplicate names
    Case("duplicate-body-names", P, set_(B1 + ("name",), "link1"), "bodies[1].name", "duplicate name 'link1'"),
    Case("duplicate-body-and-coordinate", P, set_(B1 + ("name",), "q2"), "bodies[1].name",
         "duplicate name 'q2'"),
    Case("duplicate-constant-and-parameter", P, set_(("parameters", "l1"), {"nominal": 1.0}), "parameters.l1",
         "duplicate name 'l1'"),
    Case("duplicate-coordinates", P, set_(Q1 + ("name",), "q1"), "coordinates[1].name", "duplicate name 'q1'"),
    Case("duplicate-constant-and-coordinate", P, set_(("constants", "q2"), 0.1), "constants.q2",
         "duplicate name 'q2'"),
    Case("duplicate-body-and-constant", P, set_(B1 + ("name",), "l1"), "bodies[1].name", "duplicate name 'l1'"),
    Case("duplicate-payload-and-body", S, set_(("payloads", 0, "name"), "forearm"), "payloads[0].name",
         "duplicate name 'forearm'"),
    # --- names: C identifiers, keywords, reserved names
    Case("name-leading-digit", P, set_(B1 + ("name",), "2link"), "bodies[1].name",
         "'2link' is not a valid C identifier"),
    Case("name-hyphen", P, set_(B1 + ("name",), "link-1"), "bodies[1].name",
         "'link-1' is not a valid C identifier"),
    Case("name-space", P, set_(B1 + ("name",), "link 1"), "bodies[1].name",
         "'link 1' is not a valid C identifier"),
    Case("name-empty", P, set_(B1 + ("name",), ""), "bodies[1].name", "is not a valid C identifier"),
    Case("name-non-ascii", P, set_(B1 + ("name",), "l\u00efnk"), "bodies[1].name", "is not a valid C identifier"),
    Case("robot-name-hyphen", P, set_(("name",), "two-link"), "name", "'two-link' is not a valid C identifier"),
    Case("robot-name-keyword", P, set_(("name",), "int"), "name", "'int' is a reserved word"),
    Case("coordinate-name-leading-digit", P, set_(Q0 + ("name",), "1q"), "coordinates[0].name",
         "not a valid C identifier"),
    Case("constant-name-hyphen", P, set_(("constants", "l-1"), 1.0), "constants.l-1", "not a valid C identifier"),
    Case("parameter-name-dot", P, set_(("parameters", "m.3"), {"nominal": 1.0}), "parameters.m.3",
         "not a valid C identifier"),
    Case("c-keyword-int", P, set_(B1 + ("name",), "int"), "bodies[1].name", "'int' is a reserved word"),
    Case("c-keyword-double", P, set_(Q0 + ("name",), "double"), "coordinates[0].name",
         "'double' is a reserved word"),
    Case("c-keyword-constant", P, set_(("constants", "static"), 1.0), "constants.static",
         "'static' is a reserved word"),
    Case("python-keyword", P, set_(("constants", "lambda"), 1.0), "constants.lambda",
         "'lambda' is a reserved word"),
    Case("reserved-pi-constant", P, set_(("constants", "pi"), 3.0), "constants.pi",
         "'pi' is reserved (built-in name)"),
    Case("reserved-sin-coordinate", P, set_(Q0 + ("name",), "sin"), "coordinates[0].name",
         "'sin' is reserved (built-in name)"),
    Case("reserved-sqrt-parameter", P, set_(("parameters", "sqrt"), {"nominal": 1.0}), "parameters.sqrt",
         "'sqrt' is reserved"),
    Case("reserved-base-body", P, set_(B1 + ("name",), "base"), "bodies[1].name", "'base' is reserved"),
    Case("reserved-t-coordinate", P, set_(Q1 + ("name",), "t"), "coordinates[1].name", "'t' is reserved"),
    # --- kinematic structure
    Case("coordinate-moves-no-body", P, append(("coordinates",), {"name": "q3", "type": "revolute"}),
         "coordinates[2]", "coordinate 'q3' moves no body"),
    Case("coordinate-moves-no-body-spatial", S, set_(B1 + ("dh", "theta"), "q1"), "coordinates[1]",
         "coordinate 'q2' moves no body"),
    Case("joint-position-no-coordinate-constant", P, set_(J1 + ("position",), "l1"), "bodies[1].joint.position",
         "does not depend on any coordinate"),
    Case("joint-position-no-coordinate-number", P, set_(J0 + ("position",), 0.5), "bodies[0].joint.position",
         "does not depend on any coordinate"),
    Case("joint-position-no-coordinate-pi", P, set_(J0 + ("position",), "pi/2"), "bodies[0].joint.position",
         "does not depend on any coordinate"),
    Case("dh-no-coordinate", S, set_(B1 + ("dh", "theta"), "pi/2"), "bodies[1].dh",
         "neither theta nor d depends on a coordinate"),
    Case("fixed-joint-with-position", P, set_(J1, {"type": "fixed", "origin": {"xyz": ["l1", 0, 0]},
                                                   "position": "q2"}),
         "bodies[1].joint.position", "a fixed joint has no position"),
    Case("zero-joint-axis", P, set_(J0 + ("axis",), [0, 0, 0]), "bodies[0].joint.axis",
         "expected a non-zero 3-vector"),
    Case("two-component-joint-axis", P, set_(J0 + ("axis",), [0, 1]), "bodies[0].joint.axis",
         "expected a non-zero 3-vector"),
    Case("planar-revolute-axis-x", P, set_(J0 + ("axis",), [1, 0, 0]), "bodies[0].joint.axis",
         "planar robot: revolute axes must be along z"),
    Case("planar-revolute-axis-tilted", P, set_(J1 + ("axis",), [0, 0.1, 1]), "bodies[1].joint.axis",
         "planar robot: revolute axes must be along z"),
    Case("planar-prismatic-axis-z", P, both(set_(Q1 + ("type",), "prismatic"),
                                            set_(J1 + ("type",), "prismatic")),
         "bodies[1].joint.axis", "planar robot: prismatic axes must lie in the x-y plane"),
    Case("planar-origin-roll", P, set_(J1 + ("origin", "rpy"), [0.1, 0, 0]), "bodies[1].joint.origin.rpy",
         "planar robot: only a rotation about z"),
    Case("planar-dh-alpha-nonzero", DHP, set_(B1 + ("dh", "alpha"), "pi/2"), "bodies[1].dh.alpha",
         "planar robot: alpha must be 0"),
    Case("planar-dh-alpha-small", DHP, set_(("bodies", 2, "dh", "alpha"), 1e-9), "bodies[2].dh.alpha",
         "planar robot: alpha must be 0"),
    # --- parameters
    Case("parameter-nominal-above-upper", P, set_(("parameters", "m1", "nominal"), 20), "parameters.m1.nominal",
         "outside [lower, upper]"),
    Case("parameter-nominal-below-lower", P, set_(("parameters", "I2", "nominal"), 0.0001),
         "parameters.I2.nominal", "outside [lower, upper]"),
    Case("parameter-nominal-above-upper-only", P, set_(("parameters", "m1"), {"nominal": 2, "upper": 1}),
         "parameters.m1.nominal", "outside [lower, upper]"),
    Case("parameter-lower-above-upper", P, set_(("parameters", "m1"), {"nominal": 1, "lower": 10, "upper": 0.1}),
         "parameters.m1", "lower bound exceeds upper bound"),
    # --- coordinates: friction, torque limits, limits
    Case("negative-viscous-friction", P, set_(Q0 + ("friction",), {"viscous": -0.1}),
         "coordinates[0].friction.viscous", "must be non-negative"),
    Case("negative-coulomb-friction", P, set_(Q1 + ("friction",), {"coulomb": -1}),
         "coordinates[1].friction.coulomb", "must be non-negative"),
    Case("negative-friction-via-parameter", DHP, set_(("parameters", "fc3"), {"nominal": -0.3}),
         "coordinates[2].friction.coulomb", "must be non-negative"),
    Case("torque-limit-zero", P, set_(Q0 + ("torque_limit",), 0), "coordinates[0].torque_limit",
         "must be positive"),
    Case("torque-limit-negative", P, set_(Q1 + ("torque_limit",), -5), "coordinates[1].torque_limit",
         "must be positive"),
    Case("limits-equal", P, set_(Q0 + ("limits",), [1, 1]), "coordinates[0].limits",
         "lower limit must be below upper limit"),
    Case("limits-reversed", P, set_(Q1 + ("limits",), ["pi", "-pi"]), "coordinates[1].limits",
         "lower limit must be below upper limit"),
    # --- constraints and payloads
    Case("constraint-crank-not-supported", S, set_(("constraints",), [{"type": "crank", "name": "c1"}]),
         "constraints[0].type", "'crank' constraints (thesis ch. 8) belong in a mechanism document"),
    Case("constraint-contour-not-supported", S, set_(("constraints",), [{"type": "contour", "name": "c1"}]),
         "constraints[0].type", "'contour' constraints (thesis ch. 8) belong in a mechanism document"),
    Case("constraint-unknown-type", FB, set_(("constraints", 0, "type"), "gear"), "constraints[0].type",
         "unknown constraint type 'gear' (supported: loop)"),
    Case("constraint-type-case-sensitive", FB, set_(("constraints", 0, "type"), "Loop"), "constraints[0].type",
         "unknown constraint type 'Loop'"),
    Case("loop-unknown-body-a", FB, set_(("constraints", 0, "a", "body"), "coupler2"), "constraints[0].a.body",
         "unknown body 'coupler2'"),
    Case("loop-unknown-body-b", S, set_(("constraints",), [dict(LOOP, b={"body": "elbow", "point": [0, 0, 0]})]),
         "constraints[0].b.body", "unknown body 'elbow'"),
    Case("payload-unknown-body", S, set_(("payloads", 0, "body"), "gripper"), "payloads[0].body",
         "unknown body 'gripper'"),
    Case("payload-on-payload", S, append(("payloads",), {"name": "tool2", "body": "tool", "mass": 0.1,
                                                          "inertia": {"ixx": 1e-4, "iyy": 1e-4, "izz": 1e-4}}),
         "payloads[1].body", "unknown body 'tool'"),
]

# --- unsafe / malformed expressions, all written as bodies[0].joint.position of the planar base
UNSAFE_EXPRESSIONS = [
    ("import-system", "__import__('os').system('echo pwned')", "unexpected character \"'\" at column 12"),
    ("import-no-quotes", "__import__(os)", "unknown function '__import__'"),
    ("dunder-attribute", "q1.__class__", "unexpected character '.'"),
    ("dunder-attribute-chain", "q1.__class__.__mro__", "unexpected character '.'"),
    ("eval", "eval(1)", "unknown function 'eval'"),
    ("exec", "exec(1)", "unknown function 'exec'"),
    ("lambda", "lambda: 1", "unexpected character ':'"),
    ("lambda-name", "lambda", "undeclared symbol 'lambda'"),
    ("open", "open('x')", "unexpected character \"'\""),
    ("open-no-quotes", "open(x)", "unknown function 'open'"),
    ("getattr", "getattr(q1, real)", "unknown function 'getattr'"),
    ("builtins-name", "__builtins__", "undeclared symbol '__builtins__'"),
    ("string-literal", "'q1'", "unexpected character \"'\""),
    ("semicolon", "1; 2", "unexpected character ';'"),
    ("subscript", "q1[0]", "unexpected character '['"),
    ("dict-literal", "{}", "unexpected character '{'"),
    ("python-power", "q1 ** 2", "unexpected '*'"),
    ("conditional", "q1 if q1 else 0", "unexpected 'if'"),
    ("comparison", "q1 < 1", "unexpected character '<'"),
    ("unbalanced-open", "(q1 + 1", "unexpected end of expression"),
    ("unbalanced-close", "q1 + 1)", "unexpected ')'"),
    ("unbalanced-call", "sin(q1", "unexpected end of expression"),
    ("empty-parens", "()", "unexpected ')'"),
    ("unknown-function", "foo(q1)", "unknown function 'foo'"),
    ("unknown-function-like-allowed", "sinh(q1)", "unknown function 'sinh'"),
    ("function-without-arguments", "sin", "function 'sin' used without arguments"),
    ("wrong-arity", "atan2(q1)", "atan2() takes 2 argument(s), got 1"),
    ("wrong-arity-2", "sin(q1, q1)", "sin() takes 1 argument(s), got 2"),
    ("trailing-operator", "q1 +", "unexpected end of expression"),
    ("empty", "", "empty expression"),
    ("blank", "   ", "empty expression"),
    ("too-long", "q1" + " + 0" * 500, "expression longer than 2000 characters"),
    ("too-deep-parentheses", "(" * 100 + "q1" + ")" * 100, "expression nested deeper than 64 levels"),
    ("too-deep-unary", "-" * 100 + "q1", "expression nested deeper than 64 levels"),
    ("too-deep-calls", "sin(" * 80 + "q1" + ")" * 80, "expression nested deeper than 64 levels"),
    ("too-deep-powers", "q1" + "^q1" * 80, "expression nested deeper than 64 levels"),
]
for _id, _text, _reason in UNSAFE_EXPRESSIONS:
    CASES.append(Case(f"expression-{_id}", P, set_(J0 + ("position",), _text), "bodies[0].joint.position",
                      "invalid expression: " + _reason))
# the same grammar guards every other place an expression may appear
CASES += [
    Case("expression-import-in-mass", P, set_(B0 + ("mass",), "__import__(os) * m1"), "bodies[0].mass",
         "unknown function '__import__'"),
    Case("expression-import-in-constant", P, set_(("constants", "l1"), "__import__(os)"), "constants.l1",
         "unknown function '__import__'"),
    Case("expression-attribute-in-com", P, set_(B0 + ("com",), ["lc1.real", 0]), "bodies[0].com[0]",
         "unexpected character '.'"),
    Case("expression-eval-in-dh", S, set_(B0 + ("dh", "d"), "eval(d1)"), "bodies[0].dh.d",
         "unknown function 'eval'"),
    Case("expression-too-deep-in-inertia", P, set_(B0 + ("inertia",), "(" * 70 + "I1" + ")" * 70),
         "bodies[0].inertia", "expression nested deeper than 64 levels"),
    Case("expression-too-long-in-limits", P, set_(Q0 + ("limits",), [-1, "1" + "+0" * 1000]),
         "coordinates[0].limits[1]", "expression longer than 2000 characters"),
]


def test_case_ids_are_unique():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_description_is_rejected(case: Case):
    problems = problems_of(case.doc())
    assert_problem(problems, case.path, case.reason)


_MESSAGE_CASES = [c for c in CASES if c.id in {
    "unknown-key-top-level", "missing-mass", "boolean-for-mass", "mass-negative", "inertia-not-symmetric",
    "expression-import-system", "cycle-a-b-a", "name-hyphen", "constraint-crank-not-supported"}]


@pytest.mark.parametrize("case", _MESSAGE_CASES, ids=[c.id for c in _MESSAGE_CASES])
def test_error_message_is_path_colon_reason(case: Case):
    assert len(_MESSAGE_CASES) == 9
    with pytest.raises(DescriptionError) as info:
        validate(case.doc())
    lines = str(info.value).splitlines()
    assert any(line.startswith(f"{case.path}: ") and case.reason in line for line in lines), lines


def test_nothing_mutates_the_input_document():
    doc = base("spatial")
    before = copy.deepcopy(doc)
    validate(doc)
    assert doc == before


# ----------------------------------------------------------------------------- several problems at once


def test_three_independent_semantic_errors_are_all_reported():
    doc = base("planar")
    doc["bodies"][0]["mass"] = 0                                # bodies[0].mass
    doc["coordinates"][1]["torque_limit"] = -1                  # coordinates[1].torque_limit
    doc["parameters"]["m2"]["nominal"] = 100                    # parameters.m2.nominal
    problems = problems_of(doc)
    assert_problem(problems, "bodies[0].mass", "must be positive")
    assert_problem(problems, "coordinates[1].torque_limit", "must be positive")
    assert_problem(problems, "parameters.m2.nominal", "outside [lower, upper]")


def test_three_independent_schema_errors_are_all_reported():
    doc = base("planar")
    doc["colour"] = "red"
    del doc["bodies"][1]["mass"]
    doc["coordinates"][0]["torque_limit"] = "lots"
    problems = problems_of(doc)
    assert_problem(problems, "colour", "unknown key")
    assert_problem(problems, "bodies[1].mass", "missing required field")
    assert_problem(problems, "coordinates[0].torque_limit", "valid number")


def test_mixed_errors_in_a_spatial_robot_are_all_reported():
    doc = base("spatial")
    doc["bodies"][1]["inertia"] = {"ixx": 0.1, "iyy": 0.1, "izz": 0.5}       # triangle inequality
    doc["bodies"][2]["dh"]["theta"] = "q3 + open(x)"                        # unsafe expression
    doc["payloads"][0]["body"] = "gripper"                                  # unknown body
    doc["constraints"] = [{"type": "crank", "name": "c"}]                   # not supported
    problems = problems_of(doc)
    assert_problem(problems, "bodies[1].inertia", "triangle inequality")
    assert_problem(problems, "bodies[2].dh.theta", "unknown function 'open'")
    assert_problem(problems, "payloads[0].body", "unknown body 'gripper'")
    assert_problem(problems, "constraints[0].type", "belong in a mechanism document")


def test_every_body_problem_is_reported_not_only_the_first():
    doc = base("spatial")
    for b in doc["bodies"]:
        b["mass"] = -1
    problems = problems_of(doc)
    for i in range(3):
        assert_problem(problems, f"bodies[{i}].mass", "must be positive")


# ----------------------------------------------------------------------------- YAML level

VALID_TAIL = """\
planar: true
coordinates:
  - {name: q, type: revolute}
bodies:
  - name: link
    parent: base
    joint: {type: revolute, axis: [0, 0, 1], position: q}
    mass: 1.0
    inertia: 0.02
"""

YAML_CASES = [
    ("duplicate-top-level-key", "name: a\nname: b\n" + VALID_TAIL, "<document>", "duplicate key 'name'"),
    ("duplicate-key-reports-line", "name: a\n" + VALID_TAIL + "planar: false\n", "<document>",
     "line 11, column 1: duplicate key 'planar'"),
    ("duplicate-key-in-body", "name: a\n" + VALID_TAIL + "    mass: 2.0\n", "<document>", "duplicate key 'mass'"),
    ("duplicate-key-in-flow-mapping", "name: a\n" + VALID_TAIL.replace("type: revolute}", "type: revolute, "
                                                                       "type: prismatic}", 1),
     "<document>", "duplicate key 'type'"),
    ("duplicate-constant", "name: a\nconstants: {l1: 1.0, l1: 2.0}\n" + VALID_TAIL, "<document>",
     "duplicate key 'l1'"),
    ("python-object-apply-tag", 'name: !!python/object/apply:os.system ["echo pwned"]\n' + VALID_TAIL,
     "<document>", "unsupported YAML tag"),
    ("python-name-tag", "name: !!python/name:os.system\n" + VALID_TAIL, "<document>", "unsupported YAML tag"),
    ("python-module-tag", "name: !!python/module:os\n" + VALID_TAIL, "<document>", "unsupported YAML tag"),
    ("python-object-new-tag", "name: !!python/object/new:os.system [echo pwned]\n" + VALID_TAIL, "<document>",
     "unsupported YAML tag"),
    ("python-tuple-tag", "name: a\ngravity: !!python/tuple [0, -9.81, 0]\n" + VALID_TAIL, "<document>",
     "unsupported YAML tag"),
    ("custom-tag", "name: !robot a\n" + VALID_TAIL, "<document>", "unsupported YAML tag"),
    ("tag-in-nested-expression", "name: a\n" + VALID_TAIL.replace("mass: 1.0", "mass: !!python/name:os.getpid"),
     "<document>", "unsupported YAML tag"),
    ("syntax-error", "name: [unclosed\n" + VALID_TAIL, "<document>", "line"),
    ("tab-indentation", "name: a\nbodies:\n\t- name: link\n", "<document>", "line"),
]


@pytest.mark.parametrize("text,path,reason", [c[1:] for c in YAML_CASES], ids=[c[0] for c in YAML_CASES])
def test_bad_yaml_is_rejected(text, path, reason):
    with pytest.raises(DescriptionError) as info:
        validate(load_yaml(text))
    assert_problem(info.value.problems, path, reason)


def test_valid_tail_is_valid():
    assert validate(load_yaml("name: a\n" + VALID_TAIL)).name == "a"


@pytest.mark.parametrize("text", ["- 1\n- 2\n", "just a string\n", "42\n", "", "# only a comment\n",
                                  "[name: a]\n"],
                         ids=["list", "string", "number", "empty", "comment-only", "flow-list"])
def test_top_level_not_a_mapping(text):
    problems = problems_of(load_yaml(text))
    assert_problem(problems, "<document>", "expected a mapping at the top level")


@pytest.mark.parametrize("doc", [None, [], "x", 1, [("name", "a")]], ids=["none", "list", "str", "int", "pairs"])
def test_validate_rejects_non_mapping_python_values(doc):
    assert_problem(problems_of(doc), "<document>", "expected a mapping at the top level")


def test_load_names_the_file_in_yaml_errors(tmp_path):
    f = tmp_path / "dupe.yaml"
    f.write_text("name: a\nname: b\n" + VALID_TAIL)
    with pytest.raises(DescriptionError) as info:
        load(f)
    assert_problem(info.value.problems, "<dupe.yaml>", "duplicate key 'name'")


def test_load_missing_file(tmp_path):
    with pytest.raises(DescriptionError) as info:
        load(tmp_path / "nope.yaml")
    assert_problem(info.value.problems, "<file>", "cannot read")


# ----------------------------------------------------------------------------- nothing executes


def _touch_payloads(marker: Path) -> dict[str, str]:
    cmd = f"touch {marker}"
    return {
        "object-apply": f'name: !!python/object/apply:os.system ["{cmd}"]\n' + VALID_TAIL,
        "object-new": f'name: !!python/object/new:os.system ["{cmd}"]\n' + VALID_TAIL,
        "object-apply-nested": "name: a\n" + VALID_TAIL.replace(
            "mass: 1.0", f'mass: !!python/object/apply:os.system ["{cmd}"]'),
        "object-apply-in-key": f'? !!python/object/apply:os.system ["{cmd}"]\n: 1\nname: a\n' + VALID_TAIL,
    }


def test_yaml_payload_positive_control(tmp_path):
    """The payload really would run under an unsafe loader (so the tests below prove something)."""
    marker = tmp_path / "pwned_control"
    yaml.unsafe_load(_touch_payloads(marker)["object-apply"])
    assert marker.exists()


@pytest.mark.parametrize("kind", sorted(_touch_payloads(Path("/x"))))
def test_yaml_tags_do_not_execute(tmp_path, kind):
    marker = tmp_path / "pwned"
    text = _touch_payloads(marker)[kind]
    with pytest.raises(DescriptionError) as info:
        validate(load_yaml(text))
    assert_problem(info.value.problems, "<document>", "unsupported YAML tag")
    assert not marker.exists(), "the YAML payload was executed"
    # through a file as well
    f = tmp_path / "evil.yaml"
    f.write_text(text)
    with pytest.raises(DescriptionError) as info:
        load(f)
    assert_problem(info.value.problems, "<evil.yaml>", "unsupported YAML tag")
    assert not marker.exists(), "the YAML payload was executed"


def test_expression_payload_positive_control(tmp_path):
    marker = tmp_path / "pwned_control"
    eval(f"__import__('os').system('touch {marker}')")  # noqa: S307 - proves the payload is live
    assert marker.exists()


@pytest.mark.parametrize("where", ["joint.position", "mass", "constant", "com", "limits", "friction"])
def test_import_expression_does_not_execute(tmp_path, where):
    marker = tmp_path / "pwned"
    payload = f"__import__('os').system('touch {marker}')"
    doc = base("planar")
    path = {
        "joint.position": "bodies[0].joint.position",
        "mass": "bodies[0].mass",
        "constant": "constants.l1",
        "com": "bodies[0].com[0]",
        "limits": "coordinates[0].limits[1]",
        "friction": "coordinates[0].friction.viscous",
    }[where]
    if where == "joint.position":
        doc["bodies"][0]["joint"]["position"] = payload
    elif where == "mass":
        doc["bodies"][0]["mass"] = payload
    elif where == "constant":
        doc["constants"]["l1"] = payload
    elif where == "com":
        doc["bodies"][0]["com"] = [payload, 0]
    elif where == "limits":
        doc["coordinates"][0]["limits"] = [0, payload]
    else:
        doc["coordinates"][0]["friction"] = {"viscous": payload}
    assert_problem(problems_of(doc), path, "invalid expression: unexpected character")
    assert not marker.exists(), "the expression was executed"


# ----------------------------------------------------------------------------- robustness
# Each of these must be rejected with a DescriptionError naming the path.  They once crashed
# validate() with another exception (so `roboadapt check` printed a traceback and exited 1
# instead of 2), were silently accepted, or hung.  The reason text is mostly not prescribed.

ROBUSTNESS_CASES = [
    # float('nan')/float('inf') (YAML .nan/.inf) reach ex.parse -> Fraction('nan') -> plain ValueError
    Case("mass-nan", P, set_(B0 + ("mass",), float("nan")), "bodies[0].mass", ""),
    Case("mass-inf", P, set_(B0 + ("mass",), float("inf")), "bodies[0].mass", ""),
    # NaN passes the `<= 0` / `< lower` checks, which are written so that NaN fails open
    Case("torque-limit-nan", P, set_(Q0 + ("torque_limit",), float("nan")), "coordinates[0].torque_limit", ""),
    Case("parameter-nominal-nan", P, set_(("parameters", "m1", "nominal"), float("nan")),
         "parameters.m1.nominal", ""),
    Case("joint-axis-nan", P, set_(J0 + ("axis",), [float("nan"), 0, 1]), "bodies[0].joint.axis[0]", "not a finite number"),
    # booleans inside lists become 1.0/0.0 silently (the _no_bool guard only sees whole fields)
    Case("boolean-in-com", P, set_(B0 + ("com",), [True, 0]), "bodies[0].com[0]", ""),
    Case("boolean-in-axis", P, set_(J0 + ("axis",), [0, 0, True]), "bodies[0].joint.axis[2]", ""),
    Case("boolean-in-limits", P, set_(Q0 + ("limits",), [False, True]), "coordinates[0].limits[0]", ""),
    # _C_IDENT uses '$', which also matches before a trailing newline
    Case("name-trailing-newline", P, set_(B1 + ("name",), "link2\n"), "bodies[1].name",
         "is not a valid C identifier"),
    # float evaluation errors that are not caught (ZeroDivisionError / ValueError / OverflowError)
    Case("limits-division-by-zero", P, set_(Q0 + ("limits",), [0, "1/0"]), "coordinates[0].limits[1]", "division by zero"),
    Case("friction-division-by-zero", P, set_(Q0 + ("friction",), {"viscous": "1/0"}),
         "coordinates[0].friction.viscous", ""),
    Case("friction-math-domain-error", P, set_(Q0 + ("friction",), {"viscous": "sqrt(-1)"}),
         "coordinates[0].friction.viscous", ""),
    Case("mass-overflow", P, set_(B0 + ("mass",), "exp(1000)"), "bodies[0].mass", ""),
    Case("inertia-overflow", P, set_(B0 + ("inertia",), "10^10^10"), "bodies[0].inertia", ""),
    Case("planar-rpy-division-by-zero", P, set_(J1 + ("origin", "rpy"), ["1/0", 0, 0]),
         "bodies[1].joint.origin.rpy[0]", "division by zero"),
    Case("planar-dh-alpha-math-domain-error", DHP, set_(B1 + ("dh", "alpha"), "log(0)"), "bodies[1].dh.alpha", ""),
    # a flat expression within MAX_LENGTH builds an AST ~1000 levels deep; evaluate()/symbols_of()
    # then recurse past the interpreter limit (RecursionError)
    Case("long-flat-sum-in-mass", P, set_(B0 + ("mass",), "+".join(["1"] * 999)), "bodies[0].mass", ""),
    Case("long-flat-sum-in-position", P, set_(J0 + ("position",), "q1" + "+0" * 990), "bodies[0].joint.position",
         ""),
    # exact rationals that would take minutes to build: a huge decimal exponent, a huge integer
    # power, nested powers of an exact number
    Case("constant-huge-exponent", P, set_(("constants", "l1"), "1e99999999"), "constants.l1", "out of range"),
    Case("constant-huge-power", P, set_(("constants", "l1"), "(1+1e-9)^1000000000"), "constants.l1",
         "integer exponent"),
    Case("mass-nested-powers", P, set_(B0 + ("mass",), "((((1.000001^64)^64)^64)^64)^64"), "bodies[0].mass", ""),
    # strings in number-only fields are errors, not silently converted
    Case("torque-limit-string", P, set_(Q0 + ("torque_limit",), "9"), "coordinates[0].torque_limit", "not a string"),
    Case("gravity-strings", P, set_(("gravity",), ["0", "-9.81", "0"]), "gravity[0]", "not a string"),
    Case("axis-strings", P, set_(J0 + ("axis",), ["0", "0", "1"]), "bodies[0].joint.axis[0]", "not a string"),
    # a mass that the declared bounds let go negative
    Case("mass-parameter-bound-negative", P, set_(("parameters", "m2", "lower"), -5), "bodies[1].mass",
         "negative for parameter values within their bounds (m2 = -5)"),
    # constraint names become check names and C identifiers
    Case("constraint-name-not-identifier", FB, set_(("constraints", 0, "name"), "bad-name x"),
         "constraints[0].name", "is not a valid C identifier"),
    Case("constraint-name-duplicate", FB, set_(("constraints", 0, "name"), "link1"),
         "constraints[0].name", "duplicate name 'link1'"),
]


@pytest.mark.parametrize("case", ROBUSTNESS_CASES, ids=[c.id for c in ROBUSTNESS_CASES])
def test_robustness_rejected_cleanly(case: Case):
    problems = problems_of(case.doc())
    assert_problem(problems, case.path, case.reason)


ROBUSTNESS_YAML = [
    # an unhashable (sequence/mapping) key makes _mapping_no_duplicates raise TypeError
    ("unhashable-sequence-key", "? [a, b]\n: 1\nname: a\n" + VALID_TAIL),
    ("unhashable-mapping-key", "{a: 1}: 2\nname: a\n" + VALID_TAIL),
    # PyYAML's composer recurses: deep nesting raises RecursionError, not a YAMLError
    ("deeply-nested-flow-sequence", "name: a\nconstants: " + "[" * 3000 + "]" * 3000 + "\n" + VALID_TAIL),
    # "billion laughs": 72 aliases expanding to 9^9 nodes
    ("alias-bomb", "x:\n  a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n"
     + "".join(f"  a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]\n" for i in range(1, 9))
     + "name: a\nbodies: *a8\n"),
]


@pytest.mark.parametrize("text", [c[1] for c in ROBUSTNESS_YAML], ids=[c[0] for c in ROBUSTNESS_YAML])
def test_robustness_yaml_rejected_cleanly(text):
    with pytest.raises(DescriptionError) as info:
        validate(load_yaml(text))
    assert_problem(info.value.problems, "<document>", "")


# ----------------------------------------------------------------------------- the CLI, end to end


def _run_cli(args: list[str], cwd: Path, console_script: bool = False) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    cmd = [shutil.which("roboadapt")] if console_script else [sys.executable, "-m", "roboadapt.runtime.cli"]
    return subprocess.run(cmd + args, cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


CLI_BAD = [
    ("negative_mass.yaml", [("bodies[0].mass", "must be positive")]),
    ("yaml_tag_apply.yaml", [("<yaml_tag_apply.yaml>", "unsupported YAML tag")]),
    ("yaml_tag_name.yaml", [("<yaml_tag_name.yaml>", "unsupported YAML tag")]),
    ("unsafe_expression.yaml", [("bodies[0].joint.position", "invalid expression: unexpected character")]),
    ("duplicate_key.yaml", [("<duplicate_key.yaml>", "duplicate key 'mass'")]),
    ("not_mapping.yaml", [("<document>", "expected a mapping at the top level")]),
    ("cycle.yaml", [("bodies[0].parent", "cycle in the body tree")]),
    ("three_errors.yaml", [("bodies[0].mass", "must be positive"),
                           ("coordinates[1].torque_limit", "must be positive"),
                           ("parameters.m2.nominal", "outside [lower, upper]")]),
    # a ZeroDivisionError once escaped validate() (traceback, exit 1)
    ("limits_division_by_zero.yaml", [("coordinates[0].limits[1]", "division by zero")]),
]


@pytest.mark.parametrize("fname,expected", CLI_BAD, ids=[c[0] for c in CLI_BAD])
def test_cli_rejects_bad_file(tmp_path, fname, expected):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    src = BAD / fname
    r = _run_cli(["check", str(src)], cwd)
    assert r.returncode == 2, f"exit code {r.returncode}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"
    assert r.stdout == ""
    assert "Traceback" not in r.stderr
    lines = r.stderr.splitlines()
    assert lines and all(line.startswith("error: ") for line in lines), r.stderr
    for path, reason in expected:
        assert any(line.startswith(f"error: {path}: ") and reason in line for line in lines), (path, reason, lines)
    assert sorted(p.name for p in cwd.iterdir()) == [], "the CLI created files in the working directory"
    assert not (cwd / "pwned").exists()


def test_non_utf8_file_is_rejected(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes(b"name: \xff\xfe\n")
    with pytest.raises(DescriptionError) as info:
        load(p)
    assert_problem(info.value.problems, "<file>", "is not UTF-8 text")


def test_generate_on_a_bad_description_writes_nothing(tmp_path):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    out = tmp_path / "out"
    r = _run_cli(["generate", str(BAD / "negative_mass.yaml"), "--law", "slotine-li", "--adaptation", "gradient",
                  "--out", str(out)], cwd)
    assert r.returncode == 2 and "error: bodies[0].mass: must be positive" in r.stderr, r.stderr
    assert not out.exists() and not any(cwd.iterdir())


def test_cli_bad_file_with_relative_path_creates_nothing(tmp_path):
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    for fname in ("yaml_tag_apply.yaml", "unsafe_expression.yaml"):
        shutil.copy(BAD / fname, cwd / fname)
    for fname in ("yaml_tag_apply.yaml", "unsafe_expression.yaml"):
        r = _run_cli(["check", fname, "--json"], cwd)
        assert r.returncode == 2, r.stderr
        assert r.stdout == ""
        assert r.stderr.startswith("error: ")
    assert sorted(p.name for p in cwd.iterdir()) == ["unsafe_expression.yaml", "yaml_tag_apply.yaml"]


def test_cli_missing_file(tmp_path):
    r = _run_cli(["check", str(tmp_path / "nope.yaml")], tmp_path)
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr.startswith("error: <file>: cannot read")
    assert list(tmp_path.iterdir()) == []


def test_cli_good_file_exits_0(tmp_path):
    r = _run_cli(["check", str(ROBOTS / "one_link.yaml")], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "all checks hold" in r.stdout
    assert "error:" not in r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(shutil.which("roboadapt") is None, reason="console script not installed")
def test_console_script_rejects_bad_file(tmp_path):
    r = _run_cli(["check", str(BAD / "negative_mass.yaml")], tmp_path, console_script=True)
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr.strip() == "error: bodies[0].mass: must be positive"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("text,reason", [
    ("name: a\ngravity: &g [0, *g]\n" + VALID_TAIL, "recursive alias"),
    ("x: &x 1\n" + "".join(f"y{i}: *x\n" for i in range(1100)) + "name: a\n" + VALID_TAIL, "more than 1000 aliases"),
    ("name: a\n# " + "x" * 4_000_001 + "\n" + VALID_TAIL, "document larger than"),
], ids=["recursive-alias", "too-many-aliases", "too-large"])
def test_yaml_limits(text, reason):
    with pytest.raises(DescriptionError) as info:
        validate(load_yaml(text))
    assert any(reason in r for _, r in info.value.problems), info.value.problems


def test_computed_huge_exponent_is_refused():
    doc = base("planar")
    doc["constants"]["l1"] = "(1+1e-9)^(1000*1000*1000)"
    assert_problem(problems_of(doc), "constants.l1", "integer exponent")


def test_mass_bound_of_zero_is_allowed():
    """A lower bound of exactly 0 (e.g. 'no payload') is a valid bound; only a negative mass is not."""
    doc = base("planar")
    doc["parameters"]["m2"]["lower"] = 0
    validate(doc)
