"""Import a robot from a URDF file into the YAML description format.

A description may name a URDF instead of listing its coordinates and bodies::

    name: panda                       # optional (default: the URDF robot name, sanitised)
    title: Franka Panda arm           # optional (default: "<robot> (URDF <file>)")
    urdf:
      package: example-robot-data     # an installed distribution: the file is looked up in
      path: robots/panda_description/urdf/panda.urdf   #   its share/<package>/ folder, or
      # file: ../urdf/my_robot.urdf   # a path relative to the YAML file (absolute is fine too)
      root: panda_link0               # optional: the link fixed to 'base' (default: URDF root link)
      tip: panda_link8                # optional: a link, or a list of links; keep only the
                                      #   chains root -> tip (everything else is dropped)
      lock: {panda_finger_joint1: 0.0, panda_finger_joint2: 0.0}   # optional: joints held fixed
    gravity: [0, 0, -9.81]            # optional; DEFAULT [0, 0, -9.81] for a URDF robot
                                      #   (gravity: null = no gravity)
    coordinates_extra:                # optional per-joint overrides (URDF joint name or
      panda_joint1:                   #   coordinate name): friction, torque_limit, limits
        friction: {viscous: fv1, coulomb: 0.2}
        torque_limit: 80
    unknown_bodies: [panda_link7]     # optional: bodies (or links merged into them) with
                                      #   unknown standard parameters (unknown: true)
    parameters: {fv1: {nominal: 0.1}} # constants, parameters, payloads, constraints,
    payloads: [...]                   #   reference_parameters, planar: as in a plain description

:func:`expand_urdf` turns such a document into a plain description (a new dict,
without ``urdf``, ``coordinates_extra`` and ``unknown_bodies``) that
:func:`roboadapt.symbolic.description.validate` accepts; a document without ``urdf`` is
returned unchanged.  :func:`import_urdf` does the same and also returns where
every kept URDF link ended up (for forward kinematics of merged frames).

Decisions
---------
* **Parsing.**  The file is parsed once, strictly, by libxml2 (lxml with
  ``recover=False``, no network, external entities not loaded): anything it
  refuses (malformed XML, an entity expansion beyond libxml2's amplification
  limit, an external entity) is an error -- never a fallback to a recovering
  parser, which silently drops what follows the problem (yourdfpy's
  ``URDF.load`` does that).  The links, inertials and joints are then read
  from the parsed tree here; visual and collision geometry is never read, so
  ``package://`` mesh references or missing meshes never matter and no mesh
  library (yourdfpy, trimesh, ...) is imported.  Joint types
  ``floating`` and ``planar`` are rejected inside the imported tree (choose a
  ``root`` below them, or cut them off with ``tip``).
* **Package look-up.**  ``package`` is a distribution name, found with
  :mod:`importlib.metadata`; the file is ``<share>/<path>``, where ``<share>``
  is the distribution's installed ``share/<package>/`` folder (e.g. the cmeel
  wheel's ``cmeel.prefix/share/example-robot-data/``).  ``file`` may be used in
  place of ``path`` with ``package``.
* **Tree.**  ``root`` (default: the URDF's root link; several roots are an
  error) is fixed to ``base``: its inertia, and that of every link rigidly
  attached to it, belongs to the base and is dropped.  Links outside the
  root's subtree are dropped.  With ``tip``, only the links on the paths from
  the root to the tip link(s) are kept.
* **Coordinates.**  One per kept revolute / continuous / prismatic joint that
  is neither locked nor a mimic, in depth-first order from the root (children
  in document order; Pinocchio instead sorts siblings by joint name).  The
  name is the joint name sanitised to a C identifier.  ``revolute``/``continuous`` -> ``revolute``
  (continuous: no limits), ``prismatic`` -> ``prismatic``.  ``<limit lower
  upper>`` -> ``limits`` (only when lower < upper), ``effort`` > 0 ->
  ``torque_limit``, ``<dynamics damping friction>`` -> ``friction {viscous,
  coulomb}`` (only when non-zero).  ``coordinates_extra`` overrides
  ``friction``, ``torque_limit`` and ``limits``.
* **Names.**  Generated names always satisfy the description's name rules
  (:mod:`roboadapt.symbolic.names`: start with a letter, no ``__``, at most 64
  characters, not reserved; the robot name does not end with ``_``), so the
  import never produces a name that validation would then reject.  Every
  character outside ``[A-Za-z0-9_]`` becomes ``_``, runs of ``_`` collapse and
  leading/trailing ``_`` are dropped; a name that does not start with a letter
  gets the kind in front (``1st`` -> ``joint_1st``), a reserved word gets it
  behind (``int`` -> ``int_joint``, ``base`` -> ``base_link``, robot ``int`` ->
  ``int_robot``).  Clashes (with each other or with names the user declares)
  get ``_2``, ``_3``, ...; coordinates are named first, then bodies.  Bodies are
  named after their links, coordinates after their joints.
* **Bodies and merging.**  A link moved by a coordinate (or by a mimic joint)
  becomes a body whose joint origin is the URDF joint origin composed with any
  fixed transforms between it and the nearest body (or the base) above it, and
  whose axis is the URDF axis (joint frame; default (1, 0, 0)), normalised.
  A link attached by a ``fixed`` joint, or by a locked joint at its lock value
  (origin . Motion(axis, value)), is *merged* into the body (or base) it hangs
  from: its mass is added, its centre of mass and inertia are moved into that
  body's frame (R I Rᵀ, then the parallel-axis theorem about the combined
  centre of mass), and its children are re-parented with the composed
  transform.  A massless link in the middle of a fixed chain therefore only
  contributes its frame (folded into its children's origins).
* **Inertia.**  The URDF ``<inertial>`` (origin xyz/rpy, inertia about the
  centre of mass in the inertial frame) becomes ``com`` = the inertial origin
  in the link frame and the inertia about the com in the link axes, R I Rᵀ,
  written as ``{ixx, iyy, izz, ixy, ixz, iyz}`` (exactly symmetric).  A
  missing ``<inertial>`` means mass 0.  A single contributor keeps its numbers
  exactly; merged bodies are combined in floating point.
* **Massless bodies.**  The description requires mass > 0.  A body whose
  total mass is 0 and which (after this rule is applied recursively) has no
  child bodies is dropped.  A massless body that still carries child bodies
  cannot be represented (two motions would have to be composed in one body)
  and is an error, as is a coordinate that, after the drops, moves no body:
  lock such joints or cut them off with ``tip``.  A massless link with a
  rotational inertia counts as massless.
* **Mimic joints.**  ``<mimic joint=M multiplier=k offset=o>`` makes the link
  a body whose joint ``position`` is ``k*<coordinate of M> + o`` (no coordinate
  of its own; a mimic of a mimic is composed).  If M is locked, or k = 0, the
  mimic joint is fixed at k*value + o and merged.  Locking a mimic joint
  explicitly fixes it at the given value.  The mimic joint's own
  ``<dynamics damping friction>`` is honoured: by virtual work its friction
  torque d·q̇_j + f·sgn(q̇_j), with q̇_j = k·q̇, acts on the driving coordinate
  as k²·d·q̇ + |k|·f·sgn(q̇), which is added to that coordinate's friction
  (a warning says so when ``coordinates_extra`` overrides the coordinate's
  friction and the mimic's share is therefore not applied).
* **Warnings** (``UrdfImport.warnings``, copied to ``Robot.warnings`` and printed by
  the CLI): links with mass that ``tip`` cuts off although they are rigidly
  attached (fixed or locked joints only) to a kept link -- their total mass is
  lost from the model (list them in ``tip`` to keep them).
* **Lock.**  ``lock`` maps joint names to numbers; only revolute, continuous
  and prismatic joints can be locked.  Joints outside the kept tree may be
  listed (they are dropped anyway).
* **User additions.**  ``payloads[].body`` and ``unknown_bodies`` name a body,
  or the URDF link (raw or sanitised name) that was merged into a body; a
  payload's numeric origin is then composed with the link's transform.  A
  payload or unknown body on a link that ``tip`` cut off is an error that says so.
  ``coordinates`` and ``bodies`` may not be given together with ``urdf``.
  Other top-level keys are passed through to validation unchanged.
* **Numbers** are written as Python floats (their ``repr`` is exact); angles
  are written as the floats they are (1.5707963267948966, not ``pi/2``).
* **Errors** are :class:`roboadapt.symbolic.description.DescriptionError` (a
  ``ValueError``) with ``path: reason`` lines, e.g. ``urdf.bogus: unknown
  key``, ``urdf.file: no such file ...``, ``urdf.package: no installed
  distribution ...``.
"""
from __future__ import annotations

import copy
import importlib.metadata as metadata
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from . import limits as _lim
from . import names as _names
from .errors import DescriptionError

__all__ = ["expand_urdf", "import_urdf", "UrdfImport", "DEFAULT_GRAVITY"]

#: gravity of an imported URDF robot when the document gives none (m/s^2, base frame)
DEFAULT_GRAVITY = [0.0, 0.0, -9.81]

_URDF_KEYS = ("file", "package", "path", "root", "tip", "lock")
_EXTRA_KEYS = ("friction", "torque_limit", "limits")
_MOVING = ("revolute", "continuous", "prismatic")


def _error(path: str, reason: str):
    return DescriptionError([(path, reason)])


# ----------------------------------------------------------------------------- geometry


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def _matrix_rpy(R: np.ndarray) -> list[float]:
    """(roll, pitch, yaw) with R = Rz(yaw) Ry(pitch) Rx(roll), robust near pitch = ±pi/2.

    Roll is read first; pitch and yaw are then fitted to what remains, so the
    result reproduces R to rounding even where roll and yaw are coupled
    (gimbal lock, where only yaw ∓ roll is defined).
    """
    r = math.atan2(R[2, 1], R[2, 2])  # at pitch = ±pi/2 this is noise, and yaw absorbs it
    cr, sr = math.cos(r), math.sin(r)
    M1 = R @ np.array([[1.0, 0.0, 0.0], [0.0, cr, sr], [0.0, -sr, cr]])  # R Rx(r)^T = Rz Ry
    p = math.atan2(-M1[2, 0], M1[2, 2])
    cp, sp = math.cos(p), math.sin(p)
    M2 = M1 @ np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])  # Rz
    y = math.atan2(M2[1, 0], M2[0, 0])
    out = [r, p, y]
    err = float(np.max(np.abs(_rpy_matrix(out) - R)))
    if err > 1e-12:  # pragma: no cover - R is a rotation built from rpy products
        raise ValueError(f"cannot convert a rotation to roll-pitch-yaw (residual {err:.1e})")
    return [0.0 if v == 0 else float(v) for v in out]  # no -0.0 in the output


def _motion(axis: np.ndarray, kind: str, value: float) -> np.ndarray:
    """4x4 transform of a joint of type ``kind`` at ``value`` about/along a unit ``axis``."""
    T = np.eye(4)
    if kind == "prismatic":
        T[:3, 3] = axis * value
    else:
        k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
        T[:3, :3] = np.eye(3) + math.sin(value) * k + (1.0 - math.cos(value)) * (k @ k)
    return T


def _is_identity(T: np.ndarray) -> bool:
    return bool(np.array_equal(T, np.eye(4)))


def _compose(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    # keep the exact numbers of the other factor when one is the identity
    if _is_identity(A):
        return B.copy()
    if _is_identity(B):
        return A.copy()
    return A @ B


def _floats(v) -> list[float]:
    return [0.0 if x == 0 else float(x) for x in v]


# ----------------------------------------------------------------------------- names


def _sanitise(raw: str, taken: set[str], kind: str) -> str:
    return _names.sanitise(raw, taken, kind)


# ----------------------------------------------------------------------------- the urdf: mapping


def _number(path: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise _error(path, f"expected a finite number, got {v!r}")
    return float(v)


def _share_folder(package: str) -> Path:
    try:
        dist = metadata.distribution(package)
    except metadata.PackageNotFoundError:
        raise _error("urdf.package", f"no installed distribution {package!r}") from None
    names = {package, package.replace("-", "_"), package.replace("_", "-"), dist.metadata["Name"] or package}
    candidates = []
    for f in dist.files or []:
        s = str(f).replace("\\", "/")
        for n in names:
            key = f"share/{n}/"
            i = s.find(key)
            if i >= 0 and (i == 0 or s[i - 1] == "/"):
                candidates.append(s[: i + len(key)])
    for c in dict.fromkeys(candidates):
        folder = Path(dist.locate_file(c)).resolve()
        if folder.is_dir():
            return folder
    raise _error("urdf.package", f"distribution {package!r} has no share/{package}/ folder")


def _resolve_file(spec: dict, base_dir: Path) -> Path:
    for k in ("file", "path", "package"):
        if k in spec and not isinstance(spec[k], str):
            raise _error(f"urdf.{k}", f"expected a string, got {spec[k]!r}")
    if "package" in spec:
        if "file" in spec and "path" in spec:
            raise _error("urdf", "give one of 'path' or 'file' with 'package'")
        key = "path" if "path" in spec else "file"
        if key not in spec:
            raise _error("urdf.path", "missing required field (the file inside the package's share folder)")
        p = _share_folder(spec["package"]) / spec[key]
        if not p.is_file():
            raise _error(f"urdf.{key}", f"no such file {p} (in package {spec['package']!r})")
        return p
    if "path" in spec:
        raise _error("urdf.path", "only allowed with 'package' (use 'file' for a path relative to the description)")
    if "file" not in spec:
        raise _error("urdf", "missing 'file' (or 'package' and 'path')")
    p = Path(spec["file"])
    if not p.is_absolute():
        p = Path(base_dir) / p
    if not p.is_file():
        raise _error("urdf.file", f"no such file {p}")
    return p


#: a URDF is at most a few MB (Tiago's, with every link: ~0.2 MB); the reader reads no more
MAX_URDF_BYTES = 20_000_000


def _strict_tree(path: Path):
    """The URDF's root element, parsed strictly by libxml2 (no recovery, no network, no external
    entities, libxml2's entity amplification limits in force)."""
    from lxml import etree

    try:
        with open(path, "rb") as f:
            data = f.read(MAX_URDF_BYTES + 1)
    except OSError as err:
        raise _error("urdf.file", f"cannot read {path}: {err.strerror}") from None
    if len(data) > MAX_URDF_BYTES:
        raise _error("urdf.file", f"{path} is larger than {MAX_URDF_BYTES} bytes")
    parser = etree.XMLParser(recover=False, no_network=True, resolve_entities="internal",
                             load_dtd=False, huge_tree=False, remove_blank_text=True, remove_comments=True,
                             remove_pis=True)
    try:
        root = etree.fromstring(data, parser=parser, base_url=str(path))
    except etree.XMLSyntaxError as err:
        raise _error("urdf.file", f"cannot parse {path}: {err}") from None
    if root is None:  # pragma: no cover - fromstring raises for an empty document
        raise _error("urdf.file", f"cannot parse {path}: empty document")
    for node in root.iter():
        if isinstance(node, etree._Entity):
            raise _error("urdf.file", f"{path} refers to the entity &{node.name}; that is not defined "
                                      "in the document (external entities are not loaded)")
    if root.tag != "robot":
        raise _error("urdf.file", f"{path} is not a URDF (root element <{root.tag}>, expected <robot>)")
    return root


@dataclass
class _Inertial:
    mass: float
    origin: np.ndarray           # 4x4, inertial frame in the link frame
    inertia: np.ndarray          # 3x3 about the com, inertial-frame axes


@dataclass
class _Link:
    name: str
    inertial: Optional[_Inertial]


@dataclass
class _Limit:
    lower: Optional[float]
    upper: Optional[float]
    effort: Optional[float]


@dataclass
class _Dynamics:
    damping: Optional[float]
    friction: Optional[float]


@dataclass
class _Mimic:
    joint: str
    multiplier: Optional[float]
    offset: Optional[float]


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    origin: Optional[np.ndarray]
    axis: Optional[np.ndarray]
    limit: Optional[_Limit]
    dynamics: Optional[_Dynamics]
    mimic: Optional[_Mimic]


@dataclass
class _Robot:
    name: str
    links: list[_Link]
    joints: list[_Joint]


class _Malformed(Exception):
    pass


def _attr(el, key: str, where: str) -> str:
    v = el.get(key)
    if v is None:
        raise _Malformed(f"{where}: <{el.tag}> has no '{key}' attribute")
    return v


def _float(text: str, where: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise _Malformed(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise _Malformed(f"{where}: {text!r} is not a finite number")
    return v


def _floats_attr(el, key: str, n: int, where: str, default: str) -> list[float]:
    parts = (el.get(key, default) or "").split()
    if len(parts) != n:
        raise _Malformed(f"{where}: <{el.tag} {key}> needs {n} numbers, got {el.get(key)!r}")
    return [_float(x, f"{where}: <{el.tag} {key}>") for x in parts]


def _origin(el, where: str) -> Optional[np.ndarray]:
    """<origin xyz rpy> as a 4x4 transform (URDF: rotation R = Rz(yaw) Ry(pitch) Rx(roll) about
    fixed axes, then the translation)."""
    if el is None:
        return None
    T = np.eye(4)
    xyz = _floats_attr(el, "xyz", 3, where, "0 0 0")
    rpy = _floats_attr(el, "rpy", 3, where, "0 0 0")
    T[:3, :3] = _rpy_matrix(rpy)
    T[:3, 3] = xyz
    return T


def _optional_float(el, key: str, where: str) -> Optional[float]:
    v = None if el is None else el.get(key)
    return None if v is None else _float(v, f"{where}: <{el.tag} {key}>")


def _read_robot(root) -> _Robot:
    """The parts of a URDF document the import uses (links' inertials; joints' type, parent,
    child, origin, axis, limit, dynamics, mimic), read from the strictly parsed tree.

    Only what URDF requires is required: a link's ``name``; an inertial's ``<mass value>`` and
    all six ``<inertia>`` attributes; a joint's ``name``, ``type``, ``<parent link>`` and
    ``<child link>``.  Visual and collision geometry (meshes) are never read."""
    links, joints = [], []
    for el in root.findall("link"):
        name = _attr(el, "name", "<link>")
        where = f"link {name!r}"
        inertial = None
        ie = el.find("inertial")
        if ie is not None:
            me = ie.find("mass")
            if me is None:
                raise _Malformed(f"{where}: <inertial> has no <mass>")
            mass = _float(_attr(me, "value", where), f"{where}: <mass value>")
            Te = _origin(ie.find("origin"), where)
            ine = ie.find("inertia")
            if ine is None:
                raise _Malformed(f"{where}: <inertial> has no <inertia>")
            v = {k: _float(_attr(ine, k, where), f"{where}: <inertia {k}>")
                 for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
            I = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                          [v["ixz"], v["iyz"], v["izz"]]])
            inertial = _Inertial(mass, np.eye(4) if Te is None else Te, I)
        links.append(_Link(name, inertial))
    for el in root.findall("joint"):
        name = _attr(el, "name", "<joint>")
        where = f"joint {name!r}"
        kind = _attr(el, "type", where)
        ends = []
        for tag in ("parent", "child"):
            e = el.find(tag)
            if e is None:
                raise _Malformed(f"{where}: no <{tag}>")
            ends.append(_attr(e, "link", where))
        ae = el.find("axis")
        axis = None if ae is None else np.array(_floats_attr(ae, "xyz", 3, where, "1 0 0"))
        le = el.find("limit")
        limit = None if le is None else _Limit(*(_optional_float(le, k, where) for k in ("lower", "upper", "effort")))
        de = el.find("dynamics")
        dyn = None if de is None else _Dynamics(*(_optional_float(de, k, where) for k in ("damping", "friction")))
        mi = el.find("mimic")
        mimic = None if mi is None else _Mimic(_attr(mi, "joint", where), _optional_float(mi, "multiplier", where),
                                               _optional_float(mi, "offset", where))
        joints.append(_Joint(name, kind, ends[0], ends[1], _origin(el.find("origin"), where), axis, limit, dyn, mimic))
    return _Robot(root.get("name", ""), links, joints)


def _load(path: Path) -> _Robot:
    """The URDF at ``path``: parsed strictly (never by a recovering parser, which silently drops
    everything after a problem -- yourdfpy falls back to one when libxml2 refuses a document),
    then read by :func:`_read_robot`.  No mesh library is imported."""
    root = _strict_tree(path)
    try:
        return _read_robot(root)
    except _Malformed as err:
        raise _error("urdf.file", f"cannot parse {path}: {err}") from None


# ----------------------------------------------------------------------------- import


@dataclass
class _Contribution:
    mass: float
    com: np.ndarray          # in the host frame
    inertia: np.ndarray      # about com, host axes


@dataclass
class _Body:
    name: str
    link: str
    joint: str
    parent: str                  # body name or 'base'
    origin: np.ndarray           # 4x4 in the parent frame
    axis: np.ndarray
    kind: str                    # revolute | prismatic
    position: str                # expression
    coordinates: set[str]        # the coordinates the position uses
    parts: list[_Contribution] = field(default_factory=list)
    children: list[str] = field(default_factory=list)

    @property
    def mass(self) -> float:
        return sum(p.mass for p in self.parts)


@dataclass
class UrdfImport:
    """Result of :func:`import_urdf`.

    ``frames[link] = (body, T)``: a kept URDF link's frame is ``T`` (4x4) in the
    frame of ``body`` (a body name, or ``'base'``).  ``link_body`` maps each
    link that became a body to the body name; ``coordinate_joint`` maps each
    coordinate to its URDF joint; ``dropped`` lists links removed as massless
    leaves; ``warnings`` lists what the user should know ("path: message").
    """
    description: dict
    urdf_path: Path
    frames: dict[str, tuple[str, np.ndarray]]
    link_body: dict[str, str]
    coordinate_joint: dict[str, str]
    dropped: list[str]
    warnings: list[str] = field(default_factory=list)


def _combine(parts: list[_Contribution]) -> tuple[float, np.ndarray, np.ndarray]:
    massive = [p for p in parts if p.mass != 0 or np.any(p.inertia != 0)]
    if len(massive) == 1:
        p = massive[0]
        return p.mass, p.com, p.inertia
    m = sum(p.mass for p in massive)
    com = sum(p.mass * p.com for p in massive) / m
    inertia = np.zeros((3, 3))
    for p in massive:
        d = p.com - com
        inertia = inertia + p.inertia + p.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return m, com, inertia


def _link_inertial(link) -> _Contribution:
    """The link's inertial data in the link frame (com, inertia about com in link axes)."""
    inr = link.inertial
    mass = 0.0 if inr is None or inr.mass is None else float(inr.mass)
    if not math.isfinite(mass) or mass < 0:
        raise _error("urdf", f"link {link.name!r} has a negative mass ({mass})")
    if mass > _lim.MAX_MASS:
        raise _error("urdf", f"link {link.name!r}: mass {mass:g} kg is outside the physical range accepted "
                             f"(<= {_lim.MAX_MASS:g} kg; see docs/descriptions.md)")
    if inr is None:
        return _Contribution(mass, np.zeros(3), np.zeros((3, 3)))
    T = np.eye(4) if inr.origin is None else np.asarray(inr.origin, dtype=float)
    I = np.zeros((3, 3)) if inr.inertia is None else np.asarray(inr.inertia, dtype=float)
    if not np.all(np.isfinite(I)) or np.max(np.abs(I)) > _lim.MAX_INERTIA:
        raise _error("urdf", f"link {link.name!r}: inertia outside the physical range accepted "
                             f"(finite, |element| <= {_lim.MAX_INERTIA:g} kg m^2; see docs/descriptions.md)")
    if not np.all(np.isfinite(T)) or np.max(np.abs(T[:3, 3])) > _lim.MAX_LENGTH:
        raise _error("urdf", f"link {link.name!r}: inertial origin outside the physical range accepted "
                             f"(|xyz| <= {_lim.MAX_LENGTH:g} m)")
    R = T[:3, :3]
    if not np.array_equal(R, np.eye(3)):
        I = R @ I @ R.T
        I = 0.5 * (I + I.T)
    return _Contribution(mass, T[:3, 3].copy(), I)


def _transform_part(T: np.ndarray, part: _Contribution) -> _Contribution:
    if _is_identity(T):
        return part
    R = T[:3, :3]
    I = R @ part.inertia @ R.T
    return _Contribution(part.mass, R @ part.com + T[:3, 3], 0.5 * (I + I.T))


def _fmt_affine(k: float, coord: str, o: float) -> str:
    s = coord if k == 1.0 else f"{k!r}*{coord}"
    if o > 0:
        s += f" + {o!r}"
    elif o < 0:
        s += f" - {-o!r}"
    return s


def import_urdf(doc: dict, base_dir: Path) -> UrdfImport:
    """Build the plain description from ``doc['urdf']`` and the user's additions."""
    spec = doc["urdf"]
    if not isinstance(spec, dict):
        raise _error("urdf", "expected a mapping (file or package/path, root, tip, lock)")
    for k in spec:
        if k not in _URDF_KEYS:
            raise _error(f"urdf.{k}", f"unknown key (allowed: {', '.join(_URDF_KEYS)})")
    for k in ("coordinates", "bodies"):
        if k in doc:
            raise _error(k, "not allowed together with 'urdf' (they come from the URDF; "
                            "use coordinates_extra / unknown_bodies / payloads)")
    path = _resolve_file(spec, Path(base_dir))
    robot = _load(path)

    links = {}
    for ln in robot.links:
        if ln.name in links:
            raise _error("urdf.file", f"duplicate link {ln.name!r} in {path.name}")
        links[ln.name] = ln
    joints, child_joint, children = {}, {}, {n: [] for n in links}
    for j in robot.joints:
        if j.name in joints:
            raise _error("urdf.file", f"duplicate joint {j.name!r} in {path.name}")
        for end in (j.parent, j.child):
            if end not in links:
                raise _error("urdf.file", f"joint {j.name!r} refers to an undefined link {end!r}")
        if j.child in child_joint:
            raise _error("urdf.file", f"link {j.child!r} is the child of two joints "
                                      f"({child_joint[j.child].name!r}, {j.name!r})")
        joints[j.name] = j
        child_joint[j.child] = j
        children[j.parent].append(j)

    # root and kept links
    if "root" in spec:
        root = spec["root"]
        if not isinstance(root, str) or root not in links:
            raise _error("urdf.root", f"no link {root!r} in {path.name}")
    else:
        roots = [n for n in links if n not in child_joint]
        if len(roots) != 1:
            raise _error("urdf", f"the URDF has {len(roots)} root links {roots}; choose one with urdf.root")
        root = roots[0]
    order: list[str] = []  # depth-first pre-order below the root, children in document order
    stack = [root]
    seen = set()
    while stack:
        ln = stack.pop()
        if ln in seen:
            raise _error("urdf.file", f"the link tree has a cycle through {ln!r}")
        seen.add(ln)
        order.append(ln)
        stack.extend(j.child for j in reversed(children[ln]))
    kept = set(order)
    warnings: list[str] = []
    tip_cut: list[str] = []       # links below the root that tip removes
    if "tip" in spec:
        tips = spec["tip"] if isinstance(spec["tip"], list) else [spec["tip"]]
        keep: set[str] = set()
        for i, tip in enumerate(tips):
            where = "urdf.tip" if not isinstance(spec["tip"], list) else f"urdf.tip[{i}]"
            if not isinstance(tip, str) or tip not in links:
                raise _error(where, f"no link {tip!r} in {path.name}")
            if tip not in kept:
                raise _error(where, f"link {tip!r} is not below the root link {root!r}")
            ln = tip
            while ln != root:
                keep.add(ln)
                ln = child_joint[ln].parent
            keep.add(root)
        kept = keep
        tip_cut = [ln for ln in order if ln not in kept]
        order = [ln for ln in order if ln in kept]

    # locks
    lock = spec.get("lock", {}) or {}
    if not isinstance(lock, dict):
        raise _error("urdf.lock", "expected a mapping {joint name: value}")
    locks = {}
    for jn, v in lock.items():
        if jn not in joints:
            raise _error(f"urdf.lock.{jn}", f"no joint {jn!r} in {path.name}")
        if joints[jn].type not in _MOVING:
            raise _error(f"urdf.lock.{jn}", f"joint {jn!r} is {joints[jn].type}; only revolute, "
                                            "continuous and prismatic joints can be locked")
        locks[jn] = _number(f"urdf.lock.{jn}", v)

    # tip cuts off links that are rigidly attached to a kept link (a camera, a flange): their
    # mass silently leaves the model, so say so
    rigid_cut = []
    for ln in tip_cut:
        x = ln
        while x not in kept and (child_joint[x].type == "fixed" or child_joint[x].name in locks):
            x = child_joint[x].parent
        inr = links[ln].inertial
        try:
            m = 0.0 if inr is None or inr.mass is None else float(inr.mass)
        except (TypeError, ValueError):
            m = 0.0
        if x in kept and m > 0 and math.isfinite(m):
            rigid_cut.append((ln, m, x))
    if rigid_cut:
        total = sum(m for _, m, _ in rigid_cut)
        warnings.append("urdf.tip: cuts off {} link(s) rigidly attached to kept links, total mass {:g} kg, "
                        "which the model does not contain: {} (add them to urdf.tip to keep them)".format(
                            len(rigid_cut), total,
                            ", ".join(f"{ln} ({m:g} kg, on {host})" for ln, m, host in rigid_cut)))

    kept_joints = [child_joint[ln] for ln in order if ln != root]
    for j in kept_joints:
        if j.type not in _MOVING + ("fixed",):
            raise _error("urdf", f"joint {j.name!r} is of type {j.type!r}, which is not supported "
                                 "(choose urdf.root below it or cut it off with urdf.tip)")
    kept_joint_names = {j.name for j in kept_joints}

    def axis_of(j) -> np.ndarray:
        a = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float).reshape(-1)
        n = float(np.linalg.norm(a)) if a.shape == (3,) else 0.0
        if not math.isfinite(n) or n == 0:
            raise _error("urdf", f"joint {j.name!r} has an invalid axis {a.tolist()}")
        return a if n == 1.0 else a / n

    # what drives each moving joint: ('coord', None) | ('locked', value) | ('mimic', (k, o, driver))
    drive: dict[str, tuple] = {}

    def resolve(jn: str, trail: tuple = ()) -> tuple:
        if jn in drive:
            return drive[jn]
        if jn in trail:
            raise _error("urdf", "mimic joints form a cycle: " + " -> ".join(trail + (jn,)))
        j = joints[jn]
        if jn in locks:
            out = ("locked", locks[jn])
        elif j.mimic is None:
            out = ("coord", None)
        else:
            mn = j.mimic.joint
            k = 1.0 if j.mimic.multiplier is None else float(j.mimic.multiplier)
            o = 0.0 if j.mimic.offset is None else float(j.mimic.offset)
            if mn not in joints:
                raise _error("urdf", f"joint {jn!r} mimics an undefined joint {mn!r}")
            if joints[mn].type not in _MOVING:
                raise _error("urdf", f"joint {jn!r} mimics {mn!r}, which is {joints[mn].type}")
            if mn not in kept_joint_names and mn not in locks:
                raise _error("urdf", f"joint {jn!r} mimics {mn!r}, which is not part of the imported "
                                     "tree (see urdf.root / urdf.tip); lock it (urdf.lock)")
            kind, val = resolve(mn, trail + (jn,))
            if kind == "locked":
                out = ("locked", k * val + o)
            elif k == 0:
                out = ("locked", o)
            elif kind == "coord":
                out = ("mimic", (k, o, mn))
            else:
                k2, o2, driver = val
                out = ("mimic", (k * k2, k * o2 + o, driver))
        drive[jn] = out
        return out

    for j in kept_joints:
        if j.type in _MOVING:
            resolve(j.name)

    # names
    taken: set[str] = set()
    for k in ("constants", "parameters"):
        if isinstance(doc.get(k), dict):
            taken |= set(map(str, doc[k]))
    if isinstance(doc.get("payloads"), list):
        taken |= {str(p.get("name")) for p in doc["payloads"] if isinstance(p, dict) and "name" in p}
    coord_of: dict[str, str] = {}
    for j in kept_joints:
        if j.type in _MOVING and drive[j.name][0] == "coord":
            coord_of[j.name] = _sanitise(j.name, taken, "joint")

    # walk the tree: hosts, bodies, merged inertia
    host: dict[str, tuple[str, np.ndarray]] = {root: ("base", np.eye(4))}
    bodies: dict[str, _Body] = {}
    link_body: dict[str, str] = {}
    for ln in order:
        if ln != root:
            j = child_joint[ln]
            T0 = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
            ph, pT = host[j.parent]
            kind = drive[j.name][0] if j.type in _MOVING else "fixed"
            if kind in ("fixed", "locked"):
                T = T0 if kind == "fixed" else _compose(
                    T0, _motion(axis_of(j), "prismatic" if j.type == "prismatic" else "revolute",
                                drive[j.name][1]))
                host[ln] = (ph, _compose(pT, T))
            else:
                if kind == "coord":
                    position, used = coord_of[j.name], {coord_of[j.name]}
                else:
                    k, o, driver = drive[j.name][1]
                    position, used = _fmt_affine(k, coord_of[driver], o), {coord_of[driver]}
                name = _sanitise(ln, taken, "link")
                bodies[name] = _Body(name, ln, j.name, ph, _compose(pT, T0), axis_of(j),
                                     "prismatic" if j.type == "prismatic" else "revolute", position, used)
                if ph != "base":
                    bodies[ph].children.append(name)
                link_body[ln] = name
                host[ln] = (name, np.eye(4))
        h, T = host[ln]
        part = _link_inertial(links[ln])
        if h != "base" and (part.mass != 0 or np.any(part.inertia != 0)):
            bodies[h].parts.append(_transform_part(T, part))

    # massless bodies: drop leaves (recursively), refuse intermediate ones
    dropped: list[str] = []
    for name in reversed(list(bodies)):
        b = bodies[name]
        if b.mass == 0 and not b.children:
            dropped.append(b.link)
            del bodies[name]
            if b.parent != "base":
                bodies[b.parent].children.remove(name)
    for b in bodies.values():
        if b.mass == 0:
            raise _error("urdf", f"link {b.link!r} (moved by joint {b.joint!r}) has no mass but carries "
                                 f"moving links; the description needs mass > 0: give it an <inertial>, "
                                 f"or lock joint {b.joint!r} (urdf.lock)")
    moved = set().union(*(b.coordinates for b in bodies.values())) if bodies else set()
    for jn, cn in coord_of.items():
        if cn not in moved:
            raise _error("urdf", f"joint {jn!r} moves only massless links; lock it (urdf.lock) "
                                 "or cut it off (urdf.tip)")
    dropped_set = set(dropped)
    frames = {}
    for ln in order:
        h, T = host[ln]
        if h == "base" or h in bodies:
            frames[ln] = (h, T)
        else:
            dropped_set.add(ln)

    # coordinates
    extra = doc.get("coordinates_extra", {}) or {}
    if not isinstance(extra, dict):
        raise _error("coordinates_extra", "expected a mapping {joint name: {friction, torque_limit, limits}}")
    by_coord = {cn: jn for jn, cn in coord_of.items()}
    extras: dict[str, dict] = {}
    for key, val in extra.items():
        jn = key if key in coord_of else by_coord.get(key)
        if jn is None:
            why = ("no joint of that name in the URDF" if key not in joints
                   else "not a coordinate (fixed, locked, mimic or outside the imported tree)")
            raise _error(f"coordinates_extra.{key}", why)
        if not isinstance(val, dict):
            raise _error(f"coordinates_extra.{key}", "expected a mapping {friction, torque_limit, limits}")
        for k in val:
            if k not in _EXTRA_KEYS:
                raise _error(f"coordinates_extra.{key}.{k}", f"unknown key (allowed: {', '.join(_EXTRA_KEYS)})")
        if jn in extras:
            raise _error(f"coordinates_extra.{key}", f"joint {jn!r} is given twice")
        extras[jn] = val
    def dynamics(j) -> tuple[float, float]:
        dyn = j.dynamics
        if dyn is None:
            return 0.0, 0.0
        try:
            fv = float(dyn.damping) if dyn.damping is not None else 0.0
            fc = float(dyn.friction) if dyn.friction is not None else 0.0
        except (TypeError, ValueError):
            raise _error("urdf", f"joint {j.name!r}: <dynamics> damping/friction are not numbers") from None
        if not (math.isfinite(fv) and math.isfinite(fc)) or fv < 0 or fc < 0:
            raise _error("urdf", f"joint {j.name!r}: <dynamics> damping/friction must be finite and "
                                 f"non-negative (got {fv!r}, {fc!r})")
        return fv, fc

    # a mimic joint's own friction acts on the coordinate that drives it (virtual work: the
    # torque d*qdot_j + f*sgn(qdot_j) at qdot_j = k*qdot does power k^2*d*qdot^2 + |k|*f*|qdot|)
    mimic_friction: dict[str, list] = {}
    for j in kept_joints:
        if j.type in _MOVING and drive[j.name][0] == "mimic":
            fv, fc = dynamics(j)
            if fv or fc:
                k, _, driver = drive[j.name][1]
                mimic_friction.setdefault(driver, []).append((j.name, k * k * fv, abs(k) * fc))

    coordinates = []
    for j in kept_joints:
        if j.name not in coord_of:
            continue
        c: dict[str, Any] = {"name": coord_of[j.name],
                             "type": "prismatic" if j.type == "prismatic" else "revolute"}
        lim = j.limit
        if j.type != "continuous" and lim is not None and lim.lower is not None and lim.upper is not None \
                and float(lim.lower) < float(lim.upper):
            c["limits"] = [float(lim.lower), float(lim.upper)]
        if lim is not None and lim.effort is not None and float(lim.effort) > 0:
            c["torque_limit"] = float(lim.effort)
        fv, fc = dynamics(j)
        for _, dv, dc in mimic_friction.get(j.name, []):
            fv, fc = fv + dv, fc + dc
        if fv or fc:
            c["friction"] = {"viscous": fv, "coulomb": fc}
        if mimic_friction.get(j.name) and "friction" in extras.get(j.name, {}):
            warnings.append(f"coordinates_extra.{coord_of[j.name]}.friction: replaces the friction of joint "
                            f"{j.name!r}, including that of the mimic joint(s) it drives "
                            f"({', '.join(m for m, _, _ in mimic_friction[j.name])}); write their share "
                            "(multiplier^2 * damping, |multiplier| * friction) into it if it is meant to count")
        for k, v in extras.get(j.name, {}).items():
            c[k] = copy.deepcopy(v)
        coordinates.append(c)

    # where a user-named body is: a body name, or a link (raw or sanitised) merged into one
    sanitised_link = {re.sub(r"[^A-Za-z0-9_]", "_", ln): ln for ln in frames}

    def locate(name) -> Optional[tuple[str, np.ndarray]]:
        if not isinstance(name, str):
            return None
        if name in bodies:
            return name, np.eye(4)
        ln = name if name in frames else sanitised_link.get(name)
        return frames[ln] if ln is not None else None

    cut_by_tip = set(tip_cut) | {re.sub(r"[^A-Za-z0-9_]", "_", ln) for ln in tip_cut}

    def not_found(name) -> str:
        if name in cut_by_tip:
            return f"link {name!r} was cut off by urdf.tip (it is not on a path root -> tip; add it to urdf.tip)"
        if name in dropped_set:
            return f"{name!r}: dropped (massless)"
        return f"{name!r}: no such body or link"

    unknown: set[str] = set()
    ub = doc.get("unknown_bodies", []) or []
    if not isinstance(ub, list):
        raise _error("unknown_bodies", "expected a list of body (or link) names")
    for i, nm in enumerate(ub):
        loc = locate(nm)
        if loc is None:
            raise _error(f"unknown_bodies[{i}]", not_found(nm))
        if loc[0] == "base":
            raise _error(f"unknown_bodies[{i}]", f"{nm!r} is fixed to the base (it has no dynamics)")
        unknown.add(loc[0])

    payloads = copy.deepcopy(doc.get("payloads", []))
    if isinstance(payloads, list):
        for i, p in enumerate(payloads):
            if not isinstance(p, dict) or "body" not in p or p["body"] in bodies:
                continue
            loc = locate(p["body"])
            if loc is None:
                if p["body"] in cut_by_tip:
                    raise _error(f"payloads[{i}].body", not_found(p["body"]))
                continue  # validation reports the unknown body
            if loc[0] == "base":
                raise _error(f"payloads[{i}].body", f"link {p['body']!r} is fixed to the base")
            h, T = loc
            p["body"] = h
            if not _is_identity(T):
                org = p.get("origin", {}) or {}
                xyz, rpy = org.get("xyz", [0, 0, 0]), org.get("rpy", [0, 0, 0])
                try:
                    P = np.eye(4)
                    P[:3, :3] = _rpy_matrix([_number("", v) for v in rpy])
                    P[:3, 3] = [_number("", v) for v in xyz]
                except (DescriptionError, TypeError, ValueError):
                    raise _error(f"payloads[{i}].origin", "must be numeric when the payload is attached "
                                                          "to a link merged into another body") from None
                Tp = T @ P
                p["origin"] = {"xyz": _floats(Tp[:3, 3]), "rpy": _matrix_rpy(Tp[:3, :3])}

    body_list = []
    for b in bodies.values():
        m, com, I = _combine(b.parts)
        entry = {
            "name": b.name,
            "parent": b.parent,
            "joint": {
                "type": b.kind,
                "origin": {"xyz": _floats(b.origin[:3, 3]), "rpy": _matrix_rpy(b.origin[:3, :3])},
                "axis": _floats(b.axis),
                "position": b.position,
            },
            "mass": float(m),
            "com": _floats(com),
            "inertia": {"ixx": float(I[0, 0]), "iyy": float(I[1, 1]), "izz": float(I[2, 2]),
                        "ixy": float(I[0, 1]), "ixz": float(I[0, 2]), "iyz": float(I[1, 2])},
        }
        if b.name in unknown:
            entry["unknown"] = True
        body_list.append(entry)

    out: dict[str, Any] = {
        "name": doc.get("name", _sanitise(robot.name or "robot", set(), "robot")),
        "title": doc.get("title", f"{robot.name} (URDF {path.name})"),
        "gravity": doc.get("gravity", list(DEFAULT_GRAVITY)),
        "coordinates": coordinates,
        "bodies": body_list,
    }
    if "payloads" in doc:
        out["payloads"] = payloads
    for k, v in doc.items():
        if k not in out and k not in ("urdf", "coordinates_extra", "unknown_bodies", "payloads"):
            out[k] = copy.deepcopy(v)
    return UrdfImport(out, path, frames, {ln: n for ln, n in link_body.items() if n in bodies},
                      {c["name"]: by_coord[c["name"]] for c in coordinates}, sorted(dropped_set), warnings)


def expand_urdf(doc: dict, base_dir: Path) -> dict:
    """If ``doc`` has a ``urdf`` key, return a new plain description built from it; else ``doc``.

    ``base_dir`` is the folder of the YAML file (``urdf.file`` is relative to it).
    Raises :class:`roboadapt.symbolic.description.DescriptionError` (a ``ValueError``).
    """
    if not isinstance(doc, dict) or "urdf" not in doc:
        return doc
    return import_urdf(doc, base_dir).description
