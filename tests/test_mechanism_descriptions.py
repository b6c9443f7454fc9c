"""Mechanism documents: every validation error is reported as ``path: reason`` (exit 2)."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from roboadapt.symbolic.description import DescriptionError
from roboadapt.symbolic.mechanism import is_mechanism_document, load
from roboadapt.symbolic.mechanism_checks import check_main

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
TWO_LINK = str(ROBOTS / "two_link_gravity.yaml")


def crank_doc(**over):
    doc = {
        "name": "m", "gravity": [0, -9.81, 0],
        "parameters": {"I_c": {"nominal": 0.2}},
        "robots": [{"name": "arm", "description": TWO_LINK, "q_seed": [0.2, 1.4]}],
        "constraints": [{"type": "crank", "name": "crank", "pivot": [1.0, 1.0], "radius": 0.3, "inertia": "I_c",
                         "grips": [{"robot": "arm", "body": "link2", "point": [1.0, 0]}]}],
        "coordinates": [{"name": "theta", "of": "crank", "range": ["-pi", "pi"]}],
    }
    doc.update(over)
    return doc


def contour_doc(curve=None, rng=(-1, 1)):
    return {
        "name": "c", "gravity": [0, -9.81, 0],
        "robots": [{"name": "arm", "description": TWO_LINK, "q_seed": [-0.2, 1.2]}],
        "constraints": [{"type": "contour", "name": "wall", "grip": {"robot": "arm", "body": "link2", "point": [1, 0]},
                         "curve": curve or {"x": "1.2 + 0.3*s^3", "y": "0.3*s^2"}}],
        "coordinates": [{"name": "s", "of": "wall", "range": list(rng)}],
    }


def problems(tmp_path, doc):
    p = tmp_path / "mech.yaml"
    p.write_text(yaml.safe_dump(doc))
    with pytest.raises(DescriptionError) as err:
        load(p)
    return err.value.problems


def has(probs, path, words):
    return any(p == path and all(w in r for w in words) for p, r in probs), probs


def edit(doc, fn):
    fn(doc)
    return doc


CASES = {
    "unknown top-level key": (crank_doc(colour="red"), "colour", ["unknown key"]),
    "unknown crank key": (edit(crank_doc(), lambda d: d["constraints"][0].update(mass=1)),
                          "constraints[0].mass", ["unknown key"]),
    "unknown constraint type": (edit(crank_doc(), lambda d: d["constraints"][0].update(type="hinge")),
                                "constraints[0].type", ["unknown constraint type"]),
    "name not a C identifier": (edit(crank_doc(), lambda d: d["robots"][0].update(name="2arm")),
                                "robots[0].name", ["not a valid C identifier"]),
    "coordinate name reserved": (edit(crank_doc(), lambda d: d["coordinates"][0].update(name="sin")),
                                 "coordinates[0].name", ["reserved"]),
    "robot file missing": (edit(crank_doc(), lambda d: d["robots"][0].update(description="nope.yaml")),
                           "robots[0].description", ["cannot read"]),
    "grip on unknown body": (edit(crank_doc(), lambda d: d["constraints"][0]["grips"][0].update(body="link9")),
                             "constraints[0].grips[0].body", ["unknown body 'link9'"]),
    "grip by unknown robot": (edit(crank_doc(), lambda d: d["constraints"][0]["grips"][0].update(robot="bob")),
                              "constraints[0].grips[0].robot", ["unknown robot"]),
    "unreachable crank": (edit(crank_doc(), lambda d: d["constraints"][0].update(pivot=[2.5, 1.0])),
                          "constraints[0].grips[0]", ["cannot reach"]),
    "crank through the folded singularity": (
        edit(crank_doc(), lambda d: (d["constraints"][0].update(pivot=[0.25, 0.0], radius=0.25),
                                     d["robots"][0].update(q_seed=[1.0, 2.5]))),
        "constraints[0].grips[0]", ["singular"]),
    "crank reachable only in part": (edit(crank_doc(), lambda d: d["constraints"][0].update(pivot=[1.5, 1.0])),
                                     "constraints[0].grips[0]", ["cannot reach", "theta = "]),
    "missing constraint type": (edit(crank_doc(), lambda d: d["constraints"][0].pop("type")),
                                "constraints[0].type", ["missing required field"]),
    "zero line direction": (edit(contour_doc(), lambda d: d["constraints"][0].update(
        curve=None, line={"point": [1.2, 0], "direction": [0, 0]})), "constraints[0].line.direction", ["zero"]),
    "second arm cannot reach": (edit(crank_doc(), lambda d: (
        d["robots"].append({"name": "far", "description": TWO_LINK, "base": {"xyz": [4.0, 0]}}),
        d["constraints"][0]["grips"].append({"robot": "far", "body": "link2", "point": [1.0, 0]}))),
        "constraints[0].grips[1]", ["robot 'far' cannot reach"]),
    "base xyz with four components": (edit(crank_doc(), lambda d: d["robots"][0].update(base={"xyz": [0, 0, 0, 1]})),
                                      "robots[0].base.xyz", ["expected 2 or 3 components"]),
    "radius uses a parameter": (edit(crank_doc(), lambda d: d["constraints"][0].update(radius="I_c")),
                                "constraints[0].radius", ["must be known"]),
    "negative inertia": (edit(crank_doc(), lambda d: d["constraints"][0].update(inertia=-0.1)),
                         "constraints[0].inertia", [">= 0"]),
    "tilted crank axis": (edit(crank_doc(), lambda d: d["constraints"][0].update(axis=[1.0, 0.0, 0.0])),
                          "constraints[0].axis", ["+z"]),
    "gravity mismatch": (crank_doc(gravity=[0, 0, 0]), "robots[0].description", ["gravity"]),
    "roll of a planar base": (edit(crank_doc(), lambda d: d["robots"][0].update(base={"rpy": [0.1, 0, 0]})),
                              "robots[0].base.rpy[0]", ["about z only"]),
    "no coordinate for the crank": (crank_doc(coordinates=[]), "constraints[0]", ["no generalized coordinate"]),
    "coordinate of unknown constraint": (
        edit(crank_doc(), lambda d: d["coordinates"].append({"name": "phi", "of": "wheel", "range": [0, 1]})),
        "coordinates[1].of", ["unknown constraint"]),
    "empty range": (edit(crank_doc(), lambda d: d["coordinates"][0].update(range=[1, 1])),
                    "coordinates[0].range", ["below"]),
    "cusp in a contour": (contour_doc(), "constraints[0].curve", ["zero-speed", "s = 0"]),
    "contour with both shapes": (edit(contour_doc(), lambda d: d["constraints"][0].update(
        line={"point": [1, 0], "direction": [0, 1]})), "constraints[0]", ["exactly one of"]),
    "curve uses an undeclared name": (contour_doc({"x": "1 + t2", "y": "s"}), "constraints[0].curve.x",
                                      ["undeclared symbol 't2'"]),
}


@pytest.mark.parametrize("case", list(CASES))
def test_error_has_path_and_reason(tmp_path, case):
    doc, path, words = CASES[case]
    ok, probs = has(problems(tmp_path, doc), path, words)
    assert ok, probs


def test_dof_count_refused_for_a_redundant_arm(tmp_path):
    """A 3-link arm on a crank: Grübler gives 3 + 1 - 2 = 2 DOF, one coordinate declared."""
    doc = crank_doc()
    doc["robots"][0].update(description=str(ROBOTS / "planar_3link.yaml"), q_seed=[0.2, 1.0, 0.5])
    probs = problems(tmp_path, doc)
    assert has(probs, "coordinates", ["2 degree(s) of freedom", "3 (arm) + 1 (crank) - 2 (grip arm) = 2",
                                      "1 generalized coordinate"])[0], probs
    assert has(probs, "robots[0]", ["3 joint(s)", "redundant"])[0], probs


def test_robot_held_twice_and_robot_held_by_nothing(tmp_path):
    doc = crank_doc()
    doc["robots"].append({"name": "idle", "description": TWO_LINK})
    doc["constraints"][0]["grips"].append({"robot": "arm", "body": "link2", "point": [1.0, 0]})
    probs = problems(tmp_path, doc)
    assert has(probs, "constraints[0].grips[1].robot", ["already held"])[0], probs


def test_free_robot_refused(tmp_path):
    doc = crank_doc()
    doc["robots"].append({"name": "idle", "description": TWO_LINK})
    assert has(problems(tmp_path, doc), "robots[1]", ["not held by any constraint"])[0]


def test_inner_description_errors_are_prefixed(tmp_path):
    bad = tmp_path / "bad_robot.yaml"
    text = Path(TWO_LINK).read_text().replace("mass: m1", "mass: -1")
    bad.write_text(text)
    doc = crank_doc()
    doc["robots"][0]["description"] = str(bad)
    probs = problems(tmp_path, doc)
    assert any(p == "robots[0].description" and "bodies[0].mass" in r for p, r in probs), probs


def test_check_main_exit_codes(tmp_path, capsys):
    p = tmp_path / "mech.yaml"
    p.write_text(yaml.safe_dump(edit(crank_doc(), lambda d: d["constraints"][0]["grips"][0].update(body="link9"))))
    assert is_mechanism_document(p)
    assert not is_mechanism_document(ROBOTS / "two_link_gravity.yaml")
    assert check_main(str(p), False) == 2
    err = capsys.readouterr().err
    assert "error: constraints[0].grips[0].body: unknown body 'link9'" in err


@pytest.mark.parametrize("name", ["two_link_line", "two_link_circle", "two_arms_crank"])
def test_bundled_mechanisms_pass_check(name, capsys):
    assert check_main(str(ROBOTS / "mechanisms" / f"{name}.yaml"), False) == 0
    out = capsys.readouterr().out
    for check in ("Mdot_minus_2C_skew_symmetric", "C_thetad_equals_b"):
        line = next(x for x in out.splitlines() if check in x)
        assert "[exact]" in line and "holds" in line
