"""Hostile and careless inputs at the description layer (YAML reader, validator, URDF import).

Each test reproduces a case that once crashed a later stage, was silently accepted or silently
truncated, or ran unbounded; it must now be refused by the input layer with ``path: reason``
(or, for the few accepted-with-a-note cases, reported in ``Robot.warnings``).
"""
from __future__ import annotations

import copy
import importlib.metadata
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from roboadapt.symbolic import names as nm
from roboadapt.symbolic.description import (MAX_YAML_BYTES, MAX_YAML_NODES, DescriptionError, load, load_yaml,
                                            read_text, validate)
from roboadapt.symbolic.urdf import import_urdf

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = ROOT / "robots"


def base(name: str) -> dict:
    return load_yaml((ROBOTS / f"{name}.yaml").read_text())


def problems(doc: dict) -> list[tuple[str, str]]:
    with pytest.raises(DescriptionError) as info:
        validate(doc)
    return info.value.problems


def has(probs, path: str, reason: str) -> bool:
    return any(p == path and reason in r for p, r in probs)


def _subprocess(code: str, timeout: float = 60) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, env=env)


# ----------------------------------------------------------------------------- bounded reading


def test_dev_zero_is_refused_without_reading_it_whole():
    # the old reader read the whole file: /dev/zero never ended (killed by the timeout here)
    proc = _subprocess("""
        from roboadapt.symbolic.description import load, DescriptionError
        try:
            load('/dev/zero')
        except DescriptionError as e:
            print(e)
    """, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("<file>: /dev/zero is larger than"), proc.stdout


def test_a_file_over_the_byte_limit_is_refused_after_limit_plus_one_bytes(tmp_path, monkeypatch):
    p = tmp_path / "big.yaml"
    p.write_bytes(b"# " + b"x" * MAX_YAML_BYTES + b"\n")
    with pytest.raises(DescriptionError) as info:
        read_text(p)
    assert info.value.problems[0][0] == "<file>" and "larger than" in info.value.problems[0][1]
    # the reader asks for at most MAX_YAML_BYTES + 1 bytes
    asked = []
    real_open = open

    class Spy:
        def __init__(self, f):
            self.f = f

        def __enter__(self):
            return self

        def __exit__(self, *a):
            self.f.close()

        def read(self, n=-1):
            asked.append(n)
            return self.f.read(n)

    monkeypatch.setattr("builtins.open", lambda *a, **k: Spy(real_open(*a, **k)))
    with pytest.raises(DescriptionError):
        read_text(p)
    assert asked == [MAX_YAML_BYTES + 1]


def test_a_huge_flat_list_is_refused_while_it_is_parsed():
    # 200,000 list items (800 kB, under the byte limit): the old reader composed all of them
    # (and a 2 M-item file for minutes) before counting; now the composer stops at the limit
    text = "name: a\nbodies:\n" + "- 1\n" * 200_000
    with pytest.raises(DescriptionError) as info:
        load_yaml(text)
    (path, reason), = info.value.problems
    assert path == "<document>" and f"more than {MAX_YAML_NODES} nodes" in reason
    line = int(reason.split("line ")[1].split(",")[0])
    assert line <= MAX_YAML_NODES + 3          # it stopped where the limit was crossed, not at the end


def test_nodes_reached_through_aliases_still_count():
    text = "a: &a [" + ", ".join(["1"] * 900) + "]\nb: [" + ", ".join(["*a"] * 900) + "]\n"
    with pytest.raises(DescriptionError) as info:
        load_yaml(text)
    assert "through aliases" in str(info.value)


# ----------------------------------------------------------------------------- URDF parsing

_LINK = ('<link name="{n}"><inertial><mass value="1"/>'
         '<inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>')


def _joint(name, parent, child, extra="", attrs=""):
    return (f'<joint name="{name}" type="revolute"{attrs}><parent link="{parent}"/><child link="{child}"/>'
            f'<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>{extra}</joint>')


def _amplified_urdf() -> str:
    """Well-formed XML (Python's expat parses it completely) whose third joint uses an entity
    expanding to 1 MB, beyond libxml2's entity amplification limit."""
    ents = '<!ENTITY e0 "' + "x" * 100 + '">' + '<!ENTITY e1 "' + "&e0;" * 100 + '">' \
        + '<!ENTITY e2 "' + "&e1;" * 100 + '">'
    links = "".join(_LINK.format(n=f"l{i}") for i in range(4))
    joints = _joint("j1", "l0", "l1") + _joint("j2", "l1", "l2") + _joint("j3", "l2", "l3", attrs=' note="&e2;"')
    return f'<?xml version="1.0"?>\n<!DOCTYPE robot [{ents}]>\n<robot name="r">{links}{joints}</robot>\n'


def test_entity_expansion_refused_by_libxml2_is_an_error_not_a_truncated_robot(tmp_path):
    import xml.etree.ElementTree as ET
    text = _amplified_urdf()
    assert len(ET.fromstring(text).findall("joint")) == 3      # well-formed: 3 joints
    (tmp_path / "r.urdf").write_text(text)
    # the old import fell back to a recovering parser and built a robot with 2 of the 3 joints
    with pytest.raises(DescriptionError) as info:
        import_urdf({"urdf": {"file": "r.urdf"}}, tmp_path)
    (path, reason), = info.value.problems
    assert path == "urdf.file" and "cannot parse" in reason and "amplification" in reason


def test_external_entities_are_not_loaded(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("0.5")
    links = _LINK.format(n="a") + _LINK.format(n="b")
    text = (f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY s SYSTEM "file://{secret}">]>\n'
            f'<robot name="r">{links}<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
            f'<origin xyz="&s; 0 0"/></joint></robot>')
    (tmp_path / "r.urdf").write_text(text)
    with pytest.raises(DescriptionError) as info:
        import_urdf({"urdf": {"file": "r.urdf"}}, tmp_path)
    assert info.value.problems[0][0] == "urdf.file"


def test_external_parameter_entities_are_not_loaded(tmp_path):
    # lxml < 6.1.3 loaded external *parameter* entities even with resolve_entities="internal"
    (tmp_path / "evil.dtd").write_text('<!ENTITY x "0.5">')
    links = _LINK.format(n="a") + _LINK.format(n="b")
    text = (f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY % p SYSTEM "file://{tmp_path / "evil.dtd"}"> %p;]>\n'
            f'<robot name="r">{links}<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
            f'<origin xyz="&x; 0 0"/></joint></robot>')
    (tmp_path / "r.urdf").write_text(text)
    with pytest.raises(DescriptionError) as info:
        import_urdf({"urdf": {"file": "r.urdf"}}, tmp_path)
    assert info.value.problems[0][0] == "urdf.file"


def test_urdf_import_does_not_import_mesh_libraries():
    # yourdfpy imports all of trimesh (and scipy, networkx, PIL, shapely when present) at import
    # time, even with load_meshes=False; the import reads the strictly parsed tree itself
    proc = _subprocess(f"""
        import sys
        from roboadapt.symbolic.description import load
        r = load({str(ROBOTS / 'panda.yaml')!r})
        assert r.n == 7
        print(sorted(m for m in ('yourdfpy', 'trimesh', 'networkx', 'PIL', 'shapely', 'rtree')
                     if m in sys.modules))
    """, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def _shipped_and_example_urdfs() -> list[Path]:
    files = sorted((ROBOTS / "urdf").glob("*/*.urdf"))
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        files += sorted(Path(dist.locate_file(str(f))) for f in dist.files or [] if str(f).endswith(".urdf"))
    except importlib.metadata.PackageNotFoundError:
        pass
    return files + [Path(__file__).resolve().parent / "data" / "urdf" / "small_arm.urdf"]


def test_urdf_reader_agrees_with_yourdfpy():
    """Second method: yourdfpy (when installed) reads the same numbers from every URDF it can
    parse -- our reader replaces it so that no mesh library is imported."""
    yourdfpy = pytest.importorskip("yourdfpy")
    from roboadapt.symbolic.urdf import _load
    compared = 0
    for f in _shipped_and_example_urdfs():
        try:
            ref = yourdfpy.URDF.load(str(f), build_scene_graph=False, build_collision_scene_graph=False,
                                     load_meshes=False, load_collision_meshes=False).robot
        except Exception:  # noqa: BLE001 - yourdfpy cannot read a few of them (e.g. ur3.urdf)
            continue
        mine = _load(f)
        assert [j.name for j in mine.joints] == [j.name for j in ref.joints], f
        assert [ln.name for ln in mine.links] == [ln.name for ln in ref.links], f
        for a, b in zip(mine.joints, ref.joints):
            assert (a.type, a.parent, a.child) == (b.type, b.parent, b.child)
            ta = np.eye(4) if a.origin is None else a.origin
            tb = np.eye(4) if b.origin is None else b.origin
            assert np.allclose(ta, tb, rtol=0, atol=1e-15), (f.name, a.name)
            ax = np.array([1.0, 0, 0]) if a.axis is None else a.axis
            bx = np.array([1.0, 0, 0]) if b.axis is None else b.axis
            assert np.array_equal(ax, bx), (f.name, a.name)
            for attr, fields in (("limit", ("lower", "upper", "effort")), ("dynamics", ("damping", "friction")),
                                 ("mimic", ("joint", "multiplier", "offset"))):
                x, y = getattr(a, attr), getattr(b, attr)
                assert (x is None) == (y is None), (f.name, a.name, attr)
                if x is None:
                    continue
                for k in fields:
                    vx, vy = getattr(x, k), getattr(y, k)
                    if vy is None:
                        continue
                    if vx is None:      # absent attribute: the import uses the URDF default
                        vx = {"multiplier": 1.0, "offset": 0.0, "damping": 0.0, "friction": 0.0}[k]
                    assert vx == (vy if k == "joint" else float(vy)), (f.name, a.name, attr, k)
        for a, b in zip(mine.links, ref.links):
            assert (a.inertial is None) == (b.inertial is None), (f.name, a.name)
            if a.inertial is not None:
                assert a.inertial.mass == b.inertial.mass
                assert np.array_equal(a.inertial.inertia, b.inertial.inertia)
                tb = np.eye(4) if b.inertial.origin is None else b.inertial.origin
                assert np.allclose(a.inertial.origin, tb, rtol=0, atol=1e-15), (f.name, a.name)
        compared += 1
    assert compared >= 3


def test_bundled_urdf_robots_load_without_example_robot_data(monkeypatch):
    real = importlib.metadata.distribution

    def no_erd(name):
        if name.replace("_", "-") == "example-robot-data":
            raise importlib.metadata.PackageNotFoundError(name)
        return real(name)

    monkeypatch.setattr(importlib.metadata, "distribution", no_erd)
    for name, n in (("panda", 7), ("ur5", 6)):
        robot = load(ROBOTS / f"{name}.yaml")
        assert robot.n == n
        assert robot.warnings == []


def test_shipped_urdfs_keep_their_licence_notice():
    for folder in ("panda", "ur5"):
        d = ROBOTS / "urdf" / folder
        assert (d / "LICENSE").stat().st_size > 1000 and (d / "NOTICE").is_file()


def test_description_and_urdf_modules_do_not_import_each_other():
    proc = _subprocess("""
        import sys
        import roboadapt.symbolic.urdf
        print('roboadapt.symbolic.description' in sys.modules)
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


# ----------------------------------------------------------------------------- names


@pytest.mark.parametrize("name, reason", [
    ("_myrobot", "must start with a letter"),
    ("my__robot", "two consecutive underscores"),
    ("myrobot_", "ends with an underscore"),
    ("int_", "ends with an underscore"),            # what the old URDF import produced for <robot name="int">
    ("r" * 240, f"longer than {nm.MAX_NAME_LENGTH} characters"),
])
def test_robot_names_that_crashed_code_generation_are_rejected(name, reason):
    doc = base("one_link")
    doc["name"] = name
    assert has(problems(doc), "name", reason)


@pytest.mark.parametrize("where, name, reason", [
    (("coordinates", 0, "name"), "_q", "must start with a letter"),
    (("bodies", 0, "name"), "my__link", "two consecutive underscores"),
])
def test_other_names_follow_the_same_rules(where, name, reason):
    doc = base("one_link")
    node = doc
    for k in where[:-1]:
        node = node[k]
    node[where[-1]] = name
    if where[0] == "coordinates":
        doc["bodies"][0]["joint"]["position"] = name
    assert has(problems(doc), ".".join([where[0] + f"[{where[1]}]", where[2]]), reason)


def test_casadi_accepts_every_function_name_built_from_accepted_names():
    import casadi as ca
    for name in ("a", "arm_2", "q1_", "Z9", "x" * nm.MAX_NAME_LENGTH):
        robot_ok = nm.problem(name, robot=True) is None
        if robot_ok:
            assert ca.Function.check_name(f"{name}_plant_H")
        assert nm.problem(name) is None
        assert ca.Function.check_name(f"loop_closure_{name}")
    for bad in ("_a", "a__b", "a_"):
        assert nm.problem(bad, robot=True) is not None
        assert not ca.Function.check_name(f"{bad}_plant_H")


@pytest.mark.parametrize("raw, kind", [
    ("int", "robot"), ("int", "joint"), ("base", "link"), ("1st", "link"), ("_a__b_", "joint"),
    ("wrist-roll", "joint"), ("hand.1", "link"), ("__", "link"), ("", "robot"), ("pi", "joint"),
    ("é", "link"), ("x" * 300, "robot"), ("t", "joint"), ("null", "robot"),
])
def test_urdf_names_are_always_acceptable(raw, kind):
    out = nm.sanitise(raw, set(), kind)
    assert nm.problem(out, robot=kind == "robot") is None, out


def _write_urdf(tmp_path, body: str, robot: str = "r") -> Path:
    (tmp_path / "r.urdf").write_text(f'<robot name="{robot}">{body}</robot>')
    return tmp_path / "r.urdf"


def test_urdf_names_work_end_to_end(tmp_path):
    """<robot name="int">, a joint named "int" and links "1st" / "base": the old import produced
    int_ (CasADi RuntimeError); now they check, generate and compile."""
    from roboadapt.codegen.generate import write_sources
    from roboadapt.runtime.build import build_shared
    from roboadapt.symbolic.checks import check_model
    from roboadapt.symbolic.model import build_model

    body = ('<link name="base"/>' + _LINK.format(n="1st") +
            '<joint name="int" type="revolute"><parent link="base"/><child link="1st"/><origin xyz="0 0 0.1"/>'
            '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>')
    _write_urdf(tmp_path, body, robot="int")
    (tmp_path / "r.yaml").write_text("urdf: {file: r.urdf}\ngravity: null\n")
    robot = load(tmp_path / "r.yaml")
    assert (robot.name, robot.coordinate_names, [b.name for b in robot.bodies]) == ("int_robot", ["int_joint"], ["link_1st"])
    model = build_model(robot)
    assert all(r.holds for r in check_model(model))
    out = tmp_path / "gen"
    write_sources(model, [("slotine-li", "gradient")], out)
    assert build_shared(out, robot.name).is_file()


def test_trailing_underscores_in_non_robot_names_work_end_to_end(tmp_path):
    from roboadapt.codegen.generate import write_sources
    from roboadapt.runtime.build import build_shared
    from roboadapt.symbolic.checks import check_model
    from roboadapt.symbolic.model import build_model

    doc = base("one_link")
    doc["name"] = "arm_2"
    doc["coordinates"][0]["name"] = "q_"
    doc["bodies"][0].update(name="link_", joint={"type": "revolute", "axis": [0, 0, 1], "position": "q_"})
    model = build_model(validate(doc))
    assert all(r.holds for r in check_model(model))
    write_sources(model, [("slotine-li", "gradient")], tmp_path / "gen")
    assert build_shared(tmp_path / "gen", "arm_2").is_file()


# ----------------------------------------------------------------------------- numbers


def test_huge_constant_is_a_range_error_not_a_linalg_traceback():
    doc = base("two_link_gravity")
    doc["constants"]["l1"] = 1e200            # once: LinAlgError (SVD did not converge) in build_model
    probs = problems(doc)
    assert has(probs, "constants.l1", "outside the physical range")
    assert has(probs, "bodies[1].joint.origin.xyz[0]", "outside the physical range")


@pytest.mark.parametrize("position, reason", [
    ("sqrt(q1)", "undefined for negative arguments"),
    ("log(q1)", "undefined for arguments <= 0"),
    ("q1^q2", "an exponent that depends on the coordinates"),
    ("q1^0.5", "only literal non-negative integer powers"),
    ("q1^-1", "only literal non-negative integer powers"),
    ("1/q1", "divides by q1"),
    ("tan(q1)", "infinite at odd multiples of pi/2"),
    ("asin(q1)", "undefined outside [-1, 1]"),
    ("exp(q1)", "grows without bound"),
    ("abs(q1)", "not differentiable at 0"),
    ("atan2(q1, 1)", "undefined at (0, 0)"),
    ("q1^5", "polynomial degree 5"),
    ("sin(q1*q1*q1*q1*q1)", "polynomial degree 5"),
])
def test_joint_positions_undefined_somewhere_are_rejected(position, reason):
    doc = base("two_link_gravity")
    doc["bodies"][0]["joint"]["position"] = position
    assert has(problems(doc), "bodies[0].joint.position", reason)


def test_dh_theta_follows_the_joint_position_rules():
    doc = base("spatial_elbow")
    dh = next(b for b in doc["bodies"] if "dh" in b)
    dh["dh"]["theta"] = "log(" + dh["dh"]["theta"] + ")"
    probs = problems(doc)
    assert any(p.endswith(".dh.theta") and "undefined for arguments <= 0" in r for p, r in probs)


@pytest.mark.parametrize("position", ["q1", "q2 - q1", "-2*q1 + 0.1", "q1^2", "sin(q1) + atan(q1)", "q1/2", "l1*q1"])
def test_smooth_joint_positions_are_accepted_and_build(position):
    from roboadapt.symbolic.model import build_model
    doc = base("two_link_gravity")
    doc["bodies"][0]["joint"]["position"] = position
    model = build_model(validate(doc))
    assert np.all(np.isfinite(model.base.nominal))


def test_urdf_mass_1e308_is_rejected(tmp_path):
    body = ('<link name="a"/><link name="b"><inertial><mass value="1e308"/>'
            '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
            '<joint name="j" type="continuous"><parent link="a"/><child link="b"/></joint>')
    _write_urdf(tmp_path, body)
    with pytest.raises(DescriptionError) as info:
        import_urdf({"urdf": {"file": "r.urdf"}}, tmp_path)
    assert "mass 1e+308 kg is outside the physical range" in str(info.value)


@pytest.mark.parametrize("field, value, path", [
    (("bodies", 0, "mass"), 1e7, "bodies[0].mass"),
    (("bodies", 0, "mass"), 1e-12, "bodies[0].mass"),
    (("bodies", 0, "com"), [1e5, 0], "bodies[0].com[0]"),
    (("bodies", 0, "inertia"), 1e10, "bodies[0].inertia"),
    (("gravity",), [0, -1e4, 0], "gravity[1]"),
    (("coordinates", 0, "torque_limit"), 1e12, "coordinates[0].torque_limit"),
])
def test_physical_ranges(field, value, path):
    doc = base("two_link_gravity")
    for k in ("m1", "I1"):
        doc["parameters"][k].pop("upper")
    node = doc
    for k in field[:-1]:
        node = node[k]
    node[field[-1]] = value
    assert has(problems(doc), path, "outside the physical range")


def test_a_parameter_may_not_reuse_a_standard_parameter_name():
    doc = base("two_link_gravity")
    # m_link2 as link 1's mass: the plant's parameter table would change the wrong body
    doc["parameters"]["m_link2"] = doc["parameters"].pop("m1")
    doc["bodies"][0]["mass"] = "m_link2"
    assert has(problems(doc), "parameters.m_link2", "name of a generated standard parameter")


def test_a_parameter_that_is_exactly_its_standard_parameter_is_accepted():
    doc = base("two_link_gravity")
    doc["parameters"]["m_link2"] = doc["parameters"].pop("m2")
    doc["bodies"][1]["mass"] = "m_link2"
    doc["reference_parameters"] = {}
    validate(doc)
    doc["bodies"][0]["com"] = ["lc1*m_link2", 0]           # ... but not when used elsewhere too
    assert has(problems(doc), "parameters.m_link2", "not exactly that quantity")


# ----------------------------------------------------------------------------- silent surprises


def test_two_component_com_in_a_spatial_robot_is_rejected():
    doc = base("spatial_elbow")
    doc["bodies"][0]["com"] = [0, -0.1]
    assert has(problems(doc), "bodies[0].com", "2 components are accepted only for a planar robot")


def test_two_component_vectors_stay_accepted_for_planar_robots():
    validate(base("two_link_gravity"))        # com: [lc1, 0]


def test_non_unit_axis_is_accepted_with_a_warning_naming_the_direction_used():
    doc = base("two_link_gravity")
    doc["bodies"][0]["joint"]["axis"] = [0, 0, 2]            # once: normalised without a word
    robot = validate(doc)
    assert robot.warnings == ["bodies[0].joint.axis: not a unit vector (norm 2); used as the direction "
                              "[0, 0, 1] (a transmission ratio belongs in 'position', not in the axis)"]
    # the direction is what counts: the same dynamics as the unit axis
    from roboadapt.symbolic.model import build_model
    ref = build_model(validate(base("two_link_gravity")))
    got = build_model(robot)
    q, pi = np.array([0.3, -0.8]), np.array([p.nominal for p in ref.params])
    assert np.allclose(np.asarray(got.function("H")(q=q, pi=pi)["H"]),
                       np.asarray(ref.function("H")(q=q, pi=pi)["H"]), rtol=0, atol=1e-14)


def _spatial_one_joint(axis) -> dict:
    return {"name": "tilted", "coordinates": [{"name": "q", "type": "revolute"}],
            "bodies": [{"name": "link", "parent": "base",
                        "joint": {"type": "revolute", "axis": axis, "position": "q"},
                        "mass": 1.0, "com": [0.1, 0, 0], "inertia": {"ixx": 0.01, "iyy": 0.01, "izz": 0.01}}]}


def test_axis_rounding_gets_no_warning():
    assert validate(_spatial_one_joint([0.7071067811865476, 0.7071067811865476, 0.0])).warnings == []
    (w,) = validate(_spatial_one_joint([0, 1, 1])).warnings      # the exact way to write a 45° tilt
    assert "norm 1.41421" in w and "[0, 0.707107, 0.707107]" in w


def _camera_urdf(tmp_path, extra: str = "") -> Path:
    body = ('<link name="base"/>' + _LINK.format(n="l1") + _LINK.format(n="l2") +
            '<link name="camera"><inertial><mass value="0.22"/>'
            '<inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>'
            '<link name="marker"><inertial><mass value="0.03"/>'
            '<inertia ixx="1e-5" iyy="1e-5" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>' +
            _joint("j1", "base", "l1") + _joint("j2", "l1", "l2") +
            '<joint name="cam" type="fixed"><parent link="l1"/><child link="camera"/><origin xyz="0 0.1 0"/></joint>'
            '<joint name="mk" type="fixed"><parent link="camera"/><child link="marker"/></joint>' + extra)
    return _write_urdf(tmp_path, body)


def test_tip_cutting_rigidly_attached_links_warns_with_their_mass(tmp_path):
    _camera_urdf(tmp_path)
    imp = import_urdf({"urdf": {"file": "r.urdf", "tip": "l2"}}, tmp_path)
    (w,) = imp.warnings
    assert w.startswith("urdf.tip: cuts off 2 link(s)") and "total mass 0.25 kg" in w
    assert "camera (0.22 kg, on l1)" in w
    # through load(): the warning reaches Robot.warnings
    (tmp_path / "r.yaml").write_text("urdf: {file: r.urdf, tip: l2}\n")
    assert load(tmp_path / "r.yaml").warnings == [w]
    # keeping the camera (as a second tip) merges it and warns no more
    imp = import_urdf({"urdf": {"file": "r.urdf", "tip": ["l2", "marker"]}}, tmp_path)
    assert imp.warnings == []
    l1 = next(b for b in imp.description["bodies"] if b["name"] == "l1")
    assert l1["mass"] == pytest.approx(1.25)


def test_payload_on_a_link_cut_off_by_tip_says_so(tmp_path):
    _camera_urdf(tmp_path)
    doc = {"urdf": {"file": "r.urdf", "tip": "l2"},
           "payloads": [{"name": "lens", "body": "camera", "mass": 0.1, "com": [0, 0, 0],
                         "inertia": {"ixx": 1e-5, "iyy": 1e-5, "izz": 1e-5}}]}
    with pytest.raises(DescriptionError) as info:
        import_urdf(doc, tmp_path)
    assert info.value.problems == [("payloads[0].body", "link 'camera' was cut off by urdf.tip (it is not on a "
                                                        "path root -> tip; add it to urdf.tip)")]
    doc2 = {"urdf": {"file": "r.urdf", "tip": "l2"}, "unknown_bodies": ["marker"]}
    with pytest.raises(DescriptionError) as info:
        import_urdf(doc2, tmp_path)
    assert info.value.problems[0][0] == "unknown_bodies[0]" and "cut off by urdf.tip" in info.value.problems[0][1]


def test_mimic_joint_damping_is_honoured_by_virtual_work(tmp_path):
    """Driver j1 (damping d1, friction f1), mimic j2 = k*q1 + o (damping d2, friction f2).  The
    friction power of the two URDF joints, d1*w^2 + f1*|w| + d2*(k w)^2 + f2*|k w|, must equal
    that of the one coordinate, fv*w^2 + fc*|w|, for every velocity w."""
    d1, f1, d2, f2, k = 0.1, 0.02, 0.3, 0.05, -2.0
    body = ('<link name="base"/>' + _LINK.format(n="l1") + _LINK.format(n="l2") +
            _joint("j1", "base", "l1", f'<dynamics damping="{d1}" friction="{f1}"/>') +
            _joint("j2", "l1", "l2", f'<dynamics damping="{d2}" friction="{f2}"/>'
                   f'<mimic joint="j1" multiplier="{k}" offset="0.1"/>'))
    _write_urdf(tmp_path, body)
    imp = import_urdf({"urdf": {"file": "r.urdf"}}, tmp_path)
    (c,) = imp.description["coordinates"]
    fv, fc = c["friction"]["viscous"], c["friction"]["coulomb"]
    for w in (-3.0, -0.2, 0.7, 5.0):
        urdf_power = d1 * w * w + f1 * abs(w) + d2 * (k * w) ** 2 + f2 * abs(k * w)
        assert fv * w * w + fc * abs(w) == pytest.approx(urdf_power, rel=1e-14)
    assert imp.warnings == []
    # an override of the driver's friction replaces the mimic's share too: said so
    imp = import_urdf({"urdf": {"file": "r.urdf"}, "coordinates_extra": {"j1": {"friction": {"viscous": 1.0}}}},
                      tmp_path)
    (w,) = imp.warnings
    assert w.startswith("coordinates_extra.j1.friction: replaces") and "j2" in w
    assert imp.description["coordinates"][0]["friction"] == {"viscous": 1.0}


def test_negative_or_non_finite_urdf_damping_is_rejected(tmp_path):
    body = ('<link name="base"/>' + _LINK.format(n="l1") +
            _joint("j1", "base", "l1", '<dynamics damping="-1"/>'))
    _write_urdf(tmp_path, body)
    with pytest.raises(DescriptionError) as info:
        import_urdf({"urdf": {"file": "r.urdf"}}, tmp_path)
    assert "must be finite and non-negative" in str(info.value)


def test_constants_in_range_keep_the_bundled_robots_valid():
    for p in sorted(ROBOTS.glob("*.yaml")):
        robot = load(p)
        assert robot.warnings == [], (p.name, robot.warnings)
        assert all(math.isfinite(v) for v in robot.constant_values.values())


# ----------------------------------------------------------------------------- found by tests/test_properties.py


@pytest.mark.parametrize("com", ["atan2(0, 0)", "0*tan(pi/2)", "1/sin(pi)*0"])
def test_values_finite_in_floating_point_but_not_exactly_are_rejected(com):
    # float: atan2(0, 0) = 0, tan(pi/2) = 1.6e16, sin(pi) = 1.2e-16 -- accepted, then the exact
    # derivation met NaN / zoo and crashed (TypeError in standard_parameters)
    doc = base("one_link")
    doc["bodies"][0]["com"][0] = com
    assert has(problems(doc), "bodies[0].com[0]", "not a finite real number when evaluated exactly")


def test_a_constant_with_an_exact_zero_is_followed_into_later_fields():
    doc = base("one_link")
    doc["constants"] = {"z": "cos(pi/2)"}             # 6e-17 in floating point, 0 exactly
    doc["bodies"][0]["mass"] = "1 + 0*(1/z)"
    assert has(problems(doc), "bodies[0].mass", "not a finite real number when evaluated exactly")
    doc = base("one_link")
    doc["bodies"][0]["joint"]["position"] = "q + 0*tan(pi/2)"
    assert has(problems(doc), "bodies[0].joint.position", "not a finite real number when evaluated exactly")


@pytest.mark.parametrize("mass, reason", [("abs(m1)", "abs() of an expression in the declared parameters"),
                                          ("sqrt(m1)", "sqrt() of an expression in the declared parameters"),
                                          ("1/m1", "divides by m1"), ("m1^0.5", "only literal non-negative")])
def test_inertial_formulas_must_be_polynomials_in_the_parameters(mass, reason):
    # abs(m1) once passed validation and crashed build_model (sympy PolynomialError)
    doc = base("two_link_gravity")
    doc["bodies"][0]["mass"] = mass
    assert has(problems(doc), "bodies[0].mass", reason)


def test_irrational_reference_map_is_not_truncated_into_rationals():
    """A com of atan2(l1, 2) makes the reference map r = M a irrational; adopting it converted M
    with int() (a ZeroDivisionError here, a silently wrong K elsewhere).  Now the automatic base
    set is kept, and the reference check still reports the (invertible) map."""
    import sympy as sp

    from roboadapt.symbolic.checks import _reference_check
    from roboadapt.symbolic.model import build_model
    doc = base("two_link_gravity")
    doc["bodies"][0]["com"][0] = "atan2(l1, 2)"
    model = build_model(validate(doc))
    assert model.base.automatic is None                      # not adopted
    assert model.base.names != list(doc["reference_parameters"])
    res = _reference_check(model)
    assert res.holds, res.detail
    assert any(not sp.sympify(v).is_Rational for row in res.data["map"] for v in row)   # irrational M
    # the map applied to the automatic set's nominal values gives the reference formulas
    # evaluated directly at the nominal values (they still use the constant lc1 = 0.5)
    m1, lc1, l1, m2, lc2, I1, I2 = 1.0, 0.5, 1.0, 1.0, 0.5, 0.0833333333333, 0.0833333333333
    expected = {"a3_plus_l1sq_a1": I1 + m1 * lc1 ** 2 + l1 ** 2 * m2, "a2": m2 * lc2,
                "a4": I2 + m2 * lc2 ** 2, "g_moment": m1 * lc1 + m2 * l1}
    for k, v in expected.items():
        assert res.data["reference_nominal"][k] == pytest.approx(v, rel=1e-12)


def test_a_non_zero_number_below_physical_resolution_is_rejected():
    # com 1e-206: accepted, then the exact elimination divided by it (nominal base parameters -inf)
    doc = base("two_link_gravity")
    doc["bodies"][0]["com"][0] = 1.083274746957136e-206
    assert has(problems(doc), "bodies[0].com[0]", "below the smallest magnitude accepted")
