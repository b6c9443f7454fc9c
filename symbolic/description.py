"""Robot descriptions: safe YAML loading, structural schema and semantic validation.

The document format is documented in README.md ("Robot description").  This
module turns a YAML file into a validated :class:`Robot`, or raises
:class:`DescriptionError` listing every problem as ``path: reason`` (e.g.
``bodies[1].inertia: not positive definite``).  Nothing is evaluated with
``eval``: YAML is read with a safe loader that also rejects duplicate keys, and
expressions go through :mod:`roboadapt.symbolic.expressions`.

Decisions written down here:

* Units are SI (m, kg, rad, s, N, N·m).
* A body's frame moves relative to its parent by a chain of elementary
  transforms: a URDF-style ``joint`` (origin ``xyz``/``rpy``, then a rotation
  about / translation along ``axis`` by ``position``) or a Denavit–Hartenberg
  row ``dh`` (``standard``: Rz(θ)·Tz(d)·Tx(a)·Rx(α); ``modified`` (Craig):
  Rx(α)·Tx(a)·Rz(θ)·Tz(d)).  ``position``, θ and d are expressions in the
  generalized coordinates and constants, so a body may move by a *kinematic
  relation* such as ``q2 - q1``: this is how a four-bar transmission is written
  from its physical parts (crank, coupler, driven link; see
  ``robots/fourbar_arm.yaml``).
* Inertial data (mass, centre of mass, inertia about the centre of mass in the
  body frame) may be numbers or expressions in constants and declared
  ``parameters``; an inertial or friction quantity that depends on a declared
  parameter is *unknown*.  ``unknown: true`` on a body or payload makes all of
  its standard parameters unknown.  Positivity, symmetry, positive
  definiteness and the triangle inequality are checked at the nominal values.
* Payloads are rigid bodies fixed to a body (a ``fixed`` joint).
* ``reference_parameters`` (optional) names a published parametrization, e.g.
  eq. 3-20, as expressions in the standard-parameter names (``Izz_link1``,
  ``mx_link2``, ``m_load``, ``fv_q1`` …); ``roboadapt check`` proves it is an
  invertible linear function of the automatically found base parameters and
  prints that map.
* Friction is per generalized coordinate: τ_f = f_v q̇ + f_c sgn(q̇).
* ``constraints`` of type ``loop`` state that two body points coincide for
  every configuration (a closed chain modelled as an open tree, e.g. the
  four-bar's coupler pin); ``roboadapt check`` proves it.  ``crank`` and
  ``contour`` (thesis ch. 8) are reserved names, rejected until implemented.
* What the input layer refuses before any work (docs/descriptions.md has the
  tables): the reader reads at most MAX_YAML_BYTES + 1 bytes and stops
  composing after MAX_YAML_NODES nodes; names follow :mod:`.names` (start with
  a letter, no ``__``, at most 64 characters, no trailing ``_`` in the robot
  name); numbers lie in the physical ranges of :mod:`.limits` and have a finite
  real *exact* value; joint positions are defined and smooth for every
  configuration (:func:`_kinematic_problem`); inertial and friction formulas
  are polynomials in the declared parameters (:func:`_parameter_problem`); a
  declared name is not a generated standard-parameter name; 2-component
  vectors only in planar robots.
* A joint axis is a direction and is normalised; one further than 1e-6 from
  unit length is accepted with an entry in ``Robot.warnings``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Literal, Optional, Union

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from . import expressions as ex
from . import limits as _lim
from . import names as _names
from .errors import DescriptionError
from .urdf import import_urdf

__all__ = ["DescriptionError", "Robot", "load", "load_yaml", "validate", "read_text", "float_value"]

# ----------------------------------------------------------------------------- errors


def _path(loc) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


# ----------------------------------------------------------------------------- YAML


#: A robot or scenario description is a few kB.  The reader reads at most this many bytes (+1,
#: to tell "exactly the limit" from "more"), so /dev/zero or a huge file is refused at once.
MAX_YAML_BYTES = 1_000_000
MAX_YAML_ALIASES = 1000         # aliases let a small text expand exponentially ("billion laughs")
#: Nodes (scalars, sequences, mappings) a document may have, counted while it is composed (so a
#: huge flat list is refused after this many nodes, in well under a second, not after the whole
#: parse) and again with every alias expanded.  The largest bundled document has ~220 nodes and
#: a 50-body plain description ~3,000.
MAX_YAML_NODES = 20_000


def _expanded_size(node, memo: dict) -> int:
    """Number of nodes of a composed YAML document with every alias expanded (memoized, so a
    node shared by many aliases is counted once per reference without being walked again)."""
    key = id(node)
    if key in memo:
        if memo[key] is None:      # still being walked: the node contains itself
            raise DescriptionError([("<document>", "recursive alias (a node that contains itself)")])
        return memo[key]
    memo[key] = None
    if isinstance(node, yaml.SequenceNode):
        size = 1 + sum(_expanded_size(x, memo) for x in node.value)
    elif isinstance(node, yaml.MappingNode):
        size = 1 + sum(_expanded_size(k, memo) + _expanded_size(v, memo) for k, v in node.value)
    else:
        size = 1
    memo[key] = size
    return size


class _StrictSafeLoader(yaml.SafeLoader):
    """Safe loader that refuses duplicate mapping keys and limits aliases and nodes.

    Both limits are enforced in the composer, node by node, so the parse stops as soon as one is
    exceeded (the count is not taken after the whole document has been built)."""

    _aliases = 0
    _nodes = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_YAML_ALIASES:
                raise yaml.composer.ComposerError(None, None, f"more than {MAX_YAML_ALIASES} aliases",
                                                  event.start_mark)
        else:
            self._nodes += 1
            if self._nodes > MAX_YAML_NODES:
                raise yaml.composer.ComposerError(None, None, f"more than {MAX_YAML_NODES} nodes "
                                                  "(a description has a few thousand)", event.start_mark)
        return super().compose_node(parent, index)


def _mapping_no_duplicates(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, "mapping keys must be plain scalars", key_node.start_mark) from None
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


_StrictSafeLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping_no_duplicates)


def load_yaml(text: str, what: str = "document") -> Any:
    """Parse YAML safely (no Python tags, no duplicate keys, a bounded size and number of aliases)."""
    if len(text) > MAX_YAML_BYTES:
        raise DescriptionError([(f"<{what}>", f"document larger than {MAX_YAML_BYTES} characters")])
    if "\x00" in text:   # PyYAML refuses NUL anyway, but only after scanning up to it
        raise DescriptionError([(f"<{what}>", "document contains a NUL character (not a text file)")])
    try:
        loader = _StrictSafeLoader(text)       # a SafeLoader subclass: no Python tags
        try:
            node = loader.get_single_node()
            if node is not None and _expanded_size(node, {}) > MAX_YAML_NODES:
                raise DescriptionError([(f"<{what}>", f"document expands (through aliases) to more than "
                                                      f"{MAX_YAML_NODES} nodes")])
            return loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except RecursionError:
        raise DescriptionError([(f"<{what}>", "document nested too deeply")]) from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None) or getattr(err, "context_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else what
        problem = getattr(err, "problem", None) or str(err)
        if "could not determine a constructor" in str(err):
            problem = "unsupported YAML tag (only plain YAML is accepted): " + str(problem)
        raise DescriptionError([(f"<{what}>", f"{where}: {problem}")]) from None


# ----------------------------------------------------------------------------- schema

Scalar = Union[float, str]
Vec3 = list[Scalar]
_C_IDENT = _names.C_IDENT
_C_KEYWORDS = _names.C_KEYWORDS
RESERVED = _names.RESERVED


_ELEMENT = "\x00"  # separates the element index inside a validator message (moved into the path)
#: fields typed as plain numbers: a quoted number there is an error, not silently converted
_NUMBER_ONLY = {"axis", "torque_limit", "nominal", "lower", "upper", "gravity"}


def _looks_numeric(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=False)

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool(cls, v, info):
        # YAML 'yes'/'true' must not silently become 1.0, and .nan/.inf are not numbers we accept
        if info.field_name in ("unknown", "planar", "use_bounds"):
            return v
        stack = [(v, "")]
        while stack:
            x, where = stack.pop(0)  # first offending element in document order
            if isinstance(x, bool):
                raise ValueError(f"{_ELEMENT}{where}{_ELEMENT}expected a number or expression, not a boolean")
            if isinstance(x, float) and not math.isfinite(x):
                raise ValueError(f"{_ELEMENT}{where}{_ELEMENT}not a finite number ({x})")
            if isinstance(x, str) and info.field_name in _NUMBER_ONLY and _looks_numeric(x):
                raise ValueError(f"{_ELEMENT}{where}{_ELEMENT}expected a number, not a string "
                                 "(expressions are not accepted in this field)")
            if isinstance(x, list):
                stack.extend((y, f"{where}[{i}]") for i, y in enumerate(x))
        return v


class Origin(_Strict):
    xyz: Vec3 = [0, 0, 0]
    rpy: Vec3 = [0, 0, 0]


class Joint(_Strict):
    type: Literal["revolute", "prismatic", "fixed"]
    origin: Origin = Origin()
    axis: list[float] = [0.0, 0.0, 1.0]
    position: Optional[Scalar] = None


class DH(_Strict):
    convention: Literal["standard", "modified"]
    a: Scalar = 0
    alpha: Scalar = 0
    d: Scalar = 0
    theta: Scalar = 0


class Inertial(_Strict):
    mass: Scalar
    com: Vec3 = [0, 0, 0]
    inertia: Union[Scalar, list[list[Scalar]], dict[str, Scalar]]
    unknown: bool = False


class Body(Inertial):
    name: str
    parent: str
    joint: Optional[Joint] = None
    dh: Optional[DH] = None


class Payload(Inertial):
    name: str
    body: str
    origin: Origin = Origin()


class Friction(_Strict):
    viscous: Scalar = 0
    coulomb: Scalar = 0


class Coordinate(_Strict):
    name: str
    type: Literal["revolute", "prismatic"]
    limits: Optional[list[Scalar]] = None
    torque_limit: Optional[float] = None
    friction: Friction = Friction()


class Parameter(_Strict):
    nominal: float
    lower: Optional[float] = None
    upper: Optional[float] = None


class PointOnBody(_Strict):
    body: str
    point: Vec3


class Constraint(_Strict):
    type: str
    name: str
    a: Optional[PointOnBody] = None
    b: Optional[PointOnBody] = None


class Document(_Strict):
    name: str
    title: str = ""
    planar: bool = False
    gravity: Optional[list[float]] = None
    coordinates: list[Coordinate]
    constants: dict[str, Scalar] = {}
    parameters: dict[str, Parameter] = {}
    bodies: list[Body]
    payloads: list[Payload] = []
    constraints: list[Constraint] = []
    reference_parameters: dict[str, Scalar] = {}


# ----------------------------------------------------------------------------- validated model


@dataclass
class Transform:
    """One elementary transform: kind in {xyz, rpy, rot, trans}; values are ASTs."""
    kind: str
    values: tuple  # xyz/rpy: 3 ASTs; rot/trans: (axis floats tuple, AST)


@dataclass
class BodyData:
    name: str
    parent: str
    transforms: list[Transform]
    mass: tuple
    com: tuple  # 3 ASTs
    inertia: tuple  # 3x3 ASTs (about the com, body frame)
    unknown: bool
    is_payload: bool = False
    path: str = ""


@dataclass
class CoordinateData:
    name: str
    type: str
    limits: Optional[tuple[float, float]]
    torque_limit: Optional[float]
    viscous: tuple
    coulomb: tuple


@dataclass
class LoopData:
    name: str
    body_a: str
    point_a: tuple
    body_b: str
    point_b: tuple


@dataclass
class Robot:
    name: str
    title: str
    planar: bool
    gravity: np.ndarray
    coordinates: list[CoordinateData]
    constants: dict[str, tuple]          # name -> AST
    constant_values: dict[str, float]
    parameters: dict[str, Parameter]
    bodies: list[BodyData]               # topological order; payloads included
    loops: list[LoopData] = field(default_factory=list)
    reference: dict[str, tuple] = field(default_factory=dict)  # name -> AST (optional published set)
    source: str = ""
    #: things the user should know that do not make the description invalid ("path: message"),
    #: e.g. links cut off by a URDF ``tip``; the CLI prints them to stderr
    warnings: list[str] = field(default_factory=list)

    @property
    def n(self) -> int:
        return len(self.coordinates)

    @property
    def coordinate_names(self) -> list[str]:
        return [c.name for c in self.coordinates]


# ----------------------------------------------------------------------------- validation


class _Collector:
    def __init__(self):
        self.problems: list[tuple[str, str]] = []
        #: exact (SymPy) values of the constants and the nominal parameters, for _exact_problem;
        #: filled by validate()
        self.exact: dict[str, Any] = {}
        #: constants whose exact value may differ from the float one beyond rounding
        self.transcendental: set[str] = set()

    def add(self, path, reason):
        self.problems.append((path, reason))

    def value(self, path, node, env):
        """float_value with errors reported at ``path`` (None on failure)."""
        try:
            v = float_value(node, env)
        except (ValueError, ZeroDivisionError, OverflowError, TypeError) as err:
            self.add(path, f"cannot evaluate: {err}")
            return None
        if not math.isfinite(v):
            self.add(path, f"not a finite number ({v})")
            return None
        if v != 0 and abs(v) < _lim.MIN_MAGNITUDE:
            self.add(path, f"{v:g} is below the smallest magnitude accepted ({_lim.MIN_MAGNITUDE:g}; "
                           "write 0 if it is zero -- exact elimination would divide by it)")
            return None
        why = self.exact_problem(node)
        if why is not None:
            self.add(path, why)
            return None
        return v

    def exact_problem(self, node, symbols: tuple = ()) -> Optional[str]:
        """Why ``node`` has no finite real *exact* value (None if it has one, or cannot differ).

        The derivation evaluates descriptions exactly (SymPy), the validator in floating point,
        and the two disagree where a function meets a pole or an undefined point: in floating
        point tan(pi/2) is 1.6e16, atan2(0, 0) is 0 and 0*tan(pi/2) is 0; exactly they are
        infinite, undefined and NaN.  Only expressions that call a function, or use a constant
        that does, can differ; ``symbols`` (coordinates) stay symbolic."""
        if not (_has_call(node) or ex.symbols_of(node) & self.transcendental):
            return None
        import sympy as sp
        env = {"pi": sp.pi, **self.exact, **{s: sp.Symbol(s) for s in symbols}}
        try:
            v = ex.evaluate(node, env, _sympy_funcs(), sp.Rational)
        except (ex.ExpressionError, ArithmeticError, ValueError, TypeError, KeyError) as err:
            return f"cannot evaluate exactly: {err}"
        if isinstance(v, sp.Basic) and v.has(sp.nan, sp.zoo, sp.oo, -sp.oo, sp.I):
            return (f"not a finite real number when evaluated exactly ({v}); e.g. tan(pi/2), "
                    "atan2(0, 0) and 1/sin(pi) have no finite value")
        return None

    def ranged(self, path, value, limit: float, unit: str = ""):
        """Add a problem if a finite ``value`` exceeds ``limit`` in magnitude (see :mod:`.limits`)."""
        if value is not None and abs(value) > limit:
            self.add(path, f"{value:g}{unit} is outside the physical range accepted "
                           f"(|value| <= {limit:g}{unit}; see docs/descriptions.md)")
            return None
        return value

    def parse(self, path, text, names):
        try:
            return ex.parse(text, names)
        except ex.ExpressionError as err:
            self.add(path, f"invalid expression: {err}")
            return None


_FLOAT_FUNCS = {
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "sqrt": math.sqrt, "exp": math.exp,
    "log": math.log, "asin": math.asin, "acos": math.acos, "atan": math.atan, "atan2": math.atan2,
    "abs": abs,
}


def _negative_within_bounds(node, params: dict, nominal_env: dict, max_params: int = 10) -> dict | None:
    """A corner of the declared parameters' bound box at which ``node`` (a mass) is < 0, or None
    (a bound of exactly 0, e.g. "no payload", is allowed; the nominal mass must be > 0).

    Only the parameters the expression uses and that have a bound move; a missing bound keeps the
    nominal value on that side.  Corners decide exactly for masses affine in each parameter (the
    usual case: a mass that *is* a parameter, or a sum of parameters)."""
    import itertools
    used = [k for k in ex.symbols_of(node) if k in params
            and (params[k].lower is not None or params[k].upper is not None)]
    if not used or len(used) > max_params:
        return None
    sides = [sorted({params[k].lower if params[k].lower is not None else params[k].nominal,
                     params[k].upper if params[k].upper is not None else params[k].nominal}) for k in used]
    for values in itertools.product(*sides):
        env = {**nominal_env, **dict(zip(used, values))}
        try:
            v = float_value(node, env)
        except (ValueError, ZeroDivisionError, OverflowError):
            continue
        if not v >= 0:
            return dict(zip(used, values))
    return None


def _has_call(node) -> bool:
    stack = [node]
    while stack:
        nd = stack.pop()
        if nd[0] == "call":
            return True
        if nd[0] not in ("num", "sym"):
            stack.extend(nd[1:])
    return False


def _sympy_funcs() -> dict:
    import sympy as sp
    return {"sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "sqrt": sp.sqrt, "exp": sp.exp, "log": sp.log,
            "asin": sp.asin, "acos": sp.acos, "atan": sp.atan, "atan2": sp.atan2, "abs": sp.Abs}


def float_value(node, env) -> float:
    """Numeric value of an AST (constants/parameters from ``env``)."""
    return float(ex.evaluate(node, {"pi": math.pi, **env}, _FLOAT_FUNCS, float))


def _check_name(c: _Collector, path: str, name: str, seen: dict, robot: bool = False):
    """The rules of :mod:`roboadapt.symbolic.names`, and no duplicates (``seen``: name -> path)."""
    why = _names.problem(name, robot=robot)
    if why is not None:
        c.add(path, why)
    elif name in seen:
        c.add(path, f"duplicate name {name!r} (already used at {seen[name]})")
    else:
        seen[name] = path


def _inertia_matrix(c: _Collector, path: str, raw, planar: bool, names) -> Optional[tuple]:
    zero = ("num", Fraction(0))
    if isinstance(raw, (int, float, str)):
        if not planar:
            c.add(path, "a scalar inertia is only allowed for planar robots; give a 3x3 matrix or {ixx, iyy, izz, ixy, ixz, iyz}")
            return None
        izz = c.parse(path, raw, names)
        return None if izz is None else ((zero, zero, zero), (zero, zero, zero), (zero, zero, izz))
    if isinstance(raw, dict):
        keys = {"ixx", "iyy", "izz", "ixy", "ixz", "iyz"}
        bad = set(raw) - keys
        if bad:
            c.add(path, f"unknown keys {sorted(bad)} (allowed: {sorted(keys)})")
            return None
        missing = {"ixx", "iyy", "izz"} - set(raw)
        if missing:
            c.add(path, f"missing {sorted(missing)}")
            return None
        v = {k: c.parse(f"{path}.{k}", raw.get(k, 0), names) for k in keys}
        if any(x is None for x in v.values()):
            return None
        return ((v["ixx"], v["ixy"], v["ixz"]), (v["ixy"], v["iyy"], v["iyz"]), (v["ixz"], v["iyz"], v["izz"]))
    if len(raw) != 3 or any(len(r) != 3 for r in raw):
        c.add(path, "expected a 3x3 matrix")
        return None
    m = tuple(tuple(c.parse(f"{path}[{i}][{j}]", raw[i][j], names) for j in range(3)) for i in range(3))
    if any(x is None for r in m for x in r):
        return None
    return m


def _vec3(c, path, raw, names, planar: bool = True):
    """Three ASTs from a list; a planar robot may give 2 components (z = 0)."""
    if len(raw) == 2 and planar:
        raw = list(raw) + [0]
    if len(raw) != 3:
        c.add(path, f"expected 3 components, got {len(raw)}"
              + (" (2 components are accepted only for a planar robot)" if len(raw) == 2 else ""))
        return None
    out = tuple(c.parse(f"{path}[{i}]", v, names) for i, v in enumerate(raw))
    return None if any(x is None for x in out) else out


def validate(doc: Any, source: str = "") -> Robot:
    """Validate a parsed YAML document and build a :class:`Robot`."""
    if not isinstance(doc, dict):
        raise DescriptionError([("<document>", "expected a mapping at the top level")])
    try:
        d = Document.model_validate(doc)
    except ValidationError as err:
        probs = []
        for e in err.errors():
            msg = e["msg"]
            if e["type"] == "extra_forbidden":
                msg = "unknown key"
            elif e["type"] == "missing":
                msg = "missing required field"
            loc = [p for p in e["loc"] if not (isinstance(p, str) and p in (
                "float", "str", "list[list[union[float,str]]]", "dict[str,union[float,str]]",
                "list[list[union[float, str]]]", "dict[str,union[float, str]]"))]
            if _ELEMENT in msg:  # element-level problem found by _Strict._no_bool
                _, where, msg = msg.split(_ELEMENT, 2)
                probs.append((_path(loc) + where, msg))
                continue
            probs.append((_path(loc), msg))
        # de-duplicate union noise
        seen, uniq = set(), []
        for p in probs:
            if p not in seen:
                seen.add(p)
                uniq.append(p)
        raise DescriptionError(uniq) from None

    c = _Collector()
    warns: list[str] = []
    names: dict[str, str] = {}
    _check_name(c, "name", d.name, {}, robot=True)
    for i, q in enumerate(d.coordinates):
        _check_name(c, f"coordinates[{i}].name", q.name, names)
    coord_names = [q.name for q in d.coordinates]
    if not coord_names:
        c.add("coordinates", "at least one generalized coordinate is required")

    # constants, in order; each may use earlier constants
    constants, constant_values = {}, {}
    for k, v in d.constants.items():
        _check_name(c, f"constants.{k}", k, names)
        node = c.parse(f"constants.{k}", v, list(constants))
        if node is not None:
            val = c.value(f"constants.{k}", node, constant_values)
            c.ranged(f"constants.{k}", val, _lim.MAX_MAGNITUDE)   # reported; kept to avoid follow-up errors
            if val is not None:
                constants[k] = node
                constant_values[k] = val
                if _has_call(node) or ex.symbols_of(node) & (c.transcendental | {"pi"}):
                    import sympy as sp
                    c.transcendental.add(k)
                    c.exact[k] = ex.evaluate(node, {"pi": sp.pi, **c.exact}, _sympy_funcs(), sp.Rational)
                else:
                    c.exact[k] = _exact_number(node, c.exact)
    params = {}
    for k, p in d.parameters.items():
        _check_name(c, f"parameters.{k}", k, names)
        if p.lower is not None and p.upper is not None and p.lower > p.upper:
            c.add(f"parameters.{k}", "lower bound exceeds upper bound")
        if (p.lower is not None and p.nominal < p.lower) or (p.upper is not None and p.nominal > p.upper):
            c.add(f"parameters.{k}.nominal", "outside [lower, upper]")
        for side in ("nominal", "lower", "upper"):
            c.ranged(f"parameters.{k}.{side}", getattr(p, side), _lim.MAX_MAGNITUDE)
        params[k] = p
    nominal_env = {**constant_values, **{k: p.nominal for k, p in params.items()}}
    for k, p in params.items():
        c.exact[k] = Fraction(repr(float(p.nominal)))
    const_names = list(constants)
    inertial_names = const_names + list(params)
    kin_names = const_names + coord_names

    # coordinates
    coords = []
    for i, q in enumerate(d.coordinates):
        base = f"coordinates[{i}]"
        lim = None
        if q.limits is not None:
            if len(q.limits) != 2:
                c.add(f"{base}.limits", "expected [lower, upper]")
            else:
                lo_hi = [c.parse(f"{base}.limits[{j}]", v, const_names) for j, v in enumerate(q.limits)]
                if None not in lo_hi:
                    lim = tuple(c.value(f"{base}.limits[{j}]", v, constant_values) for j, v in enumerate(lo_hi))
                    lim = tuple(c.ranged(f"{base}.limits[{j}]", v, _lim.MAX_JOINT_LIMIT)
                                for j, v in enumerate(lim))
                    if None in lim:
                        lim = None
                    elif lim[0] >= lim[1]:
                        c.add(f"{base}.limits", "lower limit must be below upper limit")
        if q.torque_limit is not None and q.torque_limit <= 0:
            c.add(f"{base}.torque_limit", "must be positive")
        elif q.torque_limit is not None:
            c.ranged(f"{base}.torque_limit", q.torque_limit, _lim.MAX_TORQUE_LIMIT)
        fv = c.parse(f"{base}.friction.viscous", q.friction.viscous, inertial_names)
        fc = c.parse(f"{base}.friction.coulomb", q.friction.coulomb, inertial_names)
        for nm, node in (("viscous", fv), ("coulomb", fc)):
            why = _parameter_problem(node, set(d.parameters)) if node is not None else None
            if why is not None:
                c.add(f"{base}.friction.{nm}", why)
        for nm, node in (("viscous", fv), ("coulomb", fc)):
            val = c.value(f"{base}.friction.{nm}", node, nominal_env) if node is not None else None
            if val is not None and val < 0:
                c.add(f"{base}.friction.{nm}", "must be non-negative")
            else:
                c.ranged(f"{base}.friction.{nm}", val, _lim.MAX_FRICTION)
        coords.append(CoordinateData(q.name, q.type, lim, q.torque_limit, fv, fc))

    # bodies and payloads
    bodies: list[BodyData] = []
    body_names = {}
    for i, b in enumerate(d.bodies):
        _check_name(c, f"bodies[{i}].name", b.name, names)
        body_names[b.name] = f"bodies[{i}]"
    for i, p in enumerate(d.payloads):
        _check_name(c, f"payloads[{i}].name", p.name, names)
        body_names[p.name] = f"payloads[{i}]"

    def polynomial(path, node):
        why = _parameter_problem(node, set(params)) if node is not None else None
        if why is not None:
            c.add(path, why)      # reported; evaluation goes on, to report what else is wrong
        return node

    def inertial(path, b: Inertial):
        mass = polynomial(f"{path}.mass", c.parse(f"{path}.mass", b.mass, inertial_names))
        com = _vec3(c, f"{path}.com", b.com, inertial_names, d.planar)
        if com is not None:
            com = tuple(polynomial(f"{path}.com[{i}]", x) for i, x in enumerate(com))
        inert = _inertia_matrix(c, f"{path}.inertia", b.inertia, d.planar, inertial_names)
        if inert is not None:
            for r in inert:
                for x in r:
                    polynomial(f"{path}.inertia", x)
        if mass is not None:
            mv = c.value(f"{path}.mass", mass, nominal_env)
            if mv is not None and mv <= 0:
                c.add(f"{path}.mass", "must be positive")
            elif mv is not None and not _lim.MIN_MASS <= mv <= _lim.MAX_MASS:
                c.add(f"{path}.mass", f"{mv:g} kg is outside the physical range accepted "
                                      f"([{_lim.MIN_MASS:g}, {_lim.MAX_MASS:g}] kg; see docs/descriptions.md)")
            elif mv is not None:
                corner = _negative_within_bounds(mass, params, nominal_env)
                if corner:
                    c.add(f"{path}.mass", "negative for parameter values within their bounds ("
                                          + ", ".join(f"{k} = {v:g}" for k, v in corner.items()) + ")")
        if com is not None:
            for i, x in enumerate(com):
                c.ranged(f"{path}.com[{i}]", c.value(f"{path}.com[{i}]", x, nominal_env), _lim.MAX_LENGTH, " m")
        if inert is not None:
            vals = [[c.value(f"{path}.inertia", x, nominal_env) for x in r] for r in inert]
            big = [v for r in vals for v in r if v is not None and abs(v) > _lim.MAX_INERTIA]
            if big:
                c.ranged(f"{path}.inertia", big[0], _lim.MAX_INERTIA, " kg m^2")
            elif all(v is not None for r in vals for v in r):
                _check_inertia(c, f"{path}.inertia", np.array(vals), d.planar)
        return mass, com, inert

    def transforms_of(path, b: Body):
        out = []
        if (b.joint is None) == (b.dh is None):
            c.add(path, "give exactly one of 'joint' or 'dh'")
            return out
        if b.joint is not None:
            j = b.joint
            xyz = _vec3(c, f"{path}.joint.origin.xyz", j.origin.xyz, const_names, d.planar)
            rpy = _vec3(c, f"{path}.joint.origin.rpy", j.origin.rpy, const_names, d.planar)
            if xyz:
                lengths(f"{path}.joint.origin.xyz", xyz)
                out.append(Transform("xyz", xyz))
            if rpy:
                out.append(Transform("rpy", rpy))
                vals = [c.value(f"{path}.joint.origin.rpy[{i}]", v, constant_values) for i, v in enumerate(rpy)]
                if d.planar and None not in vals and any(v != 0 for v in vals[:2]):
                    c.add(f"{path}.joint.origin.rpy", "planar robot: only a rotation about z (yaw) is allowed")
            axis = np.array(j.axis, dtype=float)
            if j.type == "fixed":
                if j.position is not None:
                    c.add(f"{path}.joint.position", "a fixed joint has no position")
                return out
            if axis.shape != (3,) or np.linalg.norm(axis) == 0:
                c.add(f"{path}.joint.axis", "expected a non-zero 3-vector")
                return out
            norm = float(np.linalg.norm(axis))
            if abs(norm - 1) > AXIS_TOLERANCE:
                # an axis is a direction: [0, 1, 1] is the exact way to write a 45° tilt (the
                # derivation normalises it exactly), but a scaled axis meant as a transmission
                # ratio would silently lose the ratio -- so it is accepted and the user is told
                unit = ", ".join(f"{v:.6g}" for v in axis / norm)
                warns.append(f"{path}.joint.axis: not a unit vector (norm {norm:.6g}); used as the direction "
                             f"[{unit}] (a transmission ratio belongs in 'position', not in the axis)")
            axis = axis / norm
            if j.position is None:
                c.add(f"{path}.joint.position", "missing required field (an expression in the coordinates)")
                return out
            pos = c.parse(f"{path}.joint.position", j.position, kin_names)
            if pos is None:
                return out
            if not kinematic(f"{path}.joint.position", pos):
                return out
            if not (ex.symbols_of(pos) & set(coord_names)):
                c.add(f"{path}.joint.position", "does not depend on any coordinate (use type: fixed)")
            if d.planar:
                if j.type == "revolute" and abs(abs(axis[2]) - 1) > 1e-12:
                    c.add(f"{path}.joint.axis", "planar robot: revolute axes must be along z")
                if j.type == "prismatic" and abs(axis[2]) > 1e-12:
                    c.add(f"{path}.joint.axis", "planar robot: prismatic axes must lie in the x-y plane")
            out.append(Transform("rot" if j.type == "revolute" else "trans", (tuple(axis), pos)))
            return out
        h = b.dh
        vals = {}
        for k in ("a", "alpha", "d", "theta"):
            allowed = kin_names if k in ("d", "theta") else const_names
            vals[k] = c.parse(f"{path}.dh.{k}", getattr(h, k), allowed)
        if any(v is None for v in vals.values()):
            return out
        if not all([kinematic(f"{path}.dh.{k}", vals[k]) for k in ("d", "theta")]):
            return out
        for k in ("a", "d"):
            if not (ex.symbols_of(vals[k]) & set(coord_names)):
                lengths(f"{path}.dh.{k}", (vals[k],), single=True)
        if not ((ex.symbols_of(vals["d"]) | ex.symbols_of(vals["theta"])) & set(coord_names)):
            c.add(f"{path}.dh", "neither theta nor d depends on a coordinate")
        alpha = c.value(f"{path}.dh.alpha", vals["alpha"], constant_values)
        if d.planar and alpha is not None and alpha != 0:
            c.add(f"{path}.dh.alpha", "planar robot: alpha must be 0")
        zero = ("num", Fraction(0))
        ez, ex_ = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)
        rz, tz = Transform("rot", (ez, vals["theta"])), Transform("trans", (ez, vals["d"]))
        tx, rx = Transform("xyz", (vals["a"], zero, zero)), Transform("rot", (ex_, vals["alpha"]))
        out.extend([rz, tz, tx, rx] if h.convention == "standard" else [rx, tx, rz, tz])
        return out

    def lengths(path, nodes, single=False):
        for i, x in enumerate(nodes):
            where = path if single else f"{path}[{i}]"
            c.ranged(where, c.value(where, x, constant_values), _lim.MAX_LENGTH, " m")

    def kinematic(path, node) -> bool:
        why = _kinematic_problem(node, set(coord_names)) or c.exact_problem(node, tuple(coord_names))
        if why is not None:
            c.add(path, why)
        return why is None

    for i, b in enumerate(d.bodies):
        path = f"bodies[{i}]"
        if b.parent != "base" and b.parent not in body_names:
            c.add(f"{path}.parent", f"unknown parent {b.parent!r}")
        trs = transforms_of(path, b)
        mass, com, inert = inertial(path, b)
        bodies.append(BodyData(b.name, b.parent, trs, mass, com, inert, b.unknown, False, path))
    for i, p in enumerate(d.payloads):
        path = f"payloads[{i}]"
        if p.body not in [b.name for b in d.bodies]:
            c.add(f"{path}.body", f"unknown body {p.body!r}")
        xyz = _vec3(c, f"{path}.origin.xyz", p.origin.xyz, const_names, d.planar)
        rpy = _vec3(c, f"{path}.origin.rpy", p.origin.rpy, const_names, d.planar)
        if xyz:
            lengths(f"{path}.origin.xyz", xyz)
        trs = [Transform("xyz", xyz), Transform("rpy", rpy)] if xyz and rpy else []
        mass, com, inert = inertial(path, p)
        bodies.append(BodyData(p.name, p.body, trs, mass, com, inert, p.unknown, True, path))

    # tree: cycles and order
    by_name = {b.name: b for b in bodies}
    order, state = [], {}

    def visit(b: BodyData, stack):
        if state.get(b.name) == 2:
            return
        if state.get(b.name) == 1:
            c.add(f"{b.path}.parent", "cycle in the body tree: " + " -> ".join(stack + [b.name]))
            return
        state[b.name] = 1
        if b.parent in by_name:
            visit(by_name[b.parent], stack + [b.name])
        state[b.name] = 2
        order.append(b)

    for b in bodies:
        visit(b, [])

    # every coordinate must move something
    used = set()
    for b in bodies:
        for t in b.transforms:
            if t.kind in ("rot", "trans") and t.values[1] is not None:
                used |= ex.symbols_of(t.values[1])
    for i, q in enumerate(coord_names):
        if q not in used and not c.problems:
            c.add(f"coordinates[{i}]", f"coordinate {q!r} moves no body")

    gravity = np.zeros(3)
    if d.gravity is not None:
        if len(d.gravity) not in (2, 3):
            c.add("gravity", "expected a 3-vector (m/s^2)")
        else:
            gravity = np.array(list(d.gravity) + [0.0] * (3 - len(d.gravity)), dtype=float)
            if len(d.gravity) == 2 and not d.planar:
                c.add("gravity", "expected 3 components, got 2 (2 components are accepted only for a planar robot)")
            for i, v in enumerate(d.gravity):
                c.ranged(f"gravity[{i}]", v, _lim.MAX_GRAVITY, " m/s^2")

    loops = []
    for i, k in enumerate(d.constraints):
        path = f"constraints[{i}]"
        _check_name(c, f"{path}.name", k.name, names)   # becomes a check name and a C identifier
        if k.type in ("crank", "contour"):
            c.add(f"{path}.type", f"'{k.type}' constraints (thesis ch. 8) belong in a mechanism document, which "
                                  "places this robot and ties it to the crank or contour (docs/mechanisms.md), "
                                  "not in a robot description")
            continue
        if k.type != "loop":
            c.add(f"{path}.type", f"unknown constraint type {k.type!r} (supported: loop)")
            continue
        if k.a is None or k.b is None:
            c.add(path, "a loop constraint needs points 'a' and 'b'")
            continue
        pts = []
        for side, pob in (("a", k.a), ("b", k.b)):
            if pob.body != "base" and pob.body not in by_name:
                c.add(f"{path}.{side}.body", f"unknown body {pob.body!r}")
            pts.append(_vec3(c, f"{path}.{side}.point", pob.point, const_names, d.planar))
            if pts[-1] is not None:
                lengths(f"{path}.{side}.point", pts[-1])
        if None not in pts:
            loops.append(LoopData(k.name, k.a.body, pts[0], k.b.body, pts[1]))

    # optional reference parametrization (e.g. eq. 3-20), written in standard-parameter names
    kinds = ("m", "mx", "my", "Izz") if d.planar else (
        "m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
    std_names = [f"{k}_{b.name}" for b in bodies for k in kinds] + [
        f"{k}_{q}" for q in coord_names for k in ("fv", "fc")]
    # a declared name may not be a generated standard-parameter name: the plant's parameter table
    # and reference_parameters address both by name, so m_link2 as link 1's mass would be ambiguous
    std_owner = {f"{k}_{b.name}": f"{k} of body {b.name!r}" for b in bodies for k in kinds}
    std_owner.update({f"{k}_{q}": f"{k} of coordinate {q!r}" for q in coord_names for k in ("fv", "fc")})
    # (allowed: the one case where both names denote the same quantity -- a parameter m_load that
    # *is* the whole mass of body 'load' (or fv_q1 the whole viscous friction of q1) and is used
    # nowhere else)
    fields = [(f"m_{b.name}", b.mass) for b in bodies] + [
        (f"{k}_{q.name}", node) for q in coords for k, node in (("fv", q.viscous), ("fc", q.coulomb))]
    uses: dict[str, int] = {}
    for b in bodies:
        for node in (b.mass, *(b.com or ()), *(x for r in (b.inertia or ()) for x in r)):
            for sym in (ex.symbols_of(node) if node is not None else ()):
                uses[sym] = uses.get(sym, 0) + 1
    for q in coords:
        for node in (q.viscous, q.coulomb):
            for sym in (ex.symbols_of(node) if node is not None else ()):
                uses[sym] = uses.get(sym, 0) + 1
    same = {std for std, node in fields if node == ("sym", std) and uses.get(std) == 1}
    for section in ("constants", "parameters"):
        for k in getattr(d, section):
            if k in std_owner and not (section == "parameters" and k in same):
                c.add(f"{section}.{k}", f"{k!r} is the name of a generated standard parameter "
                                        f"({std_owner[k]}) but is not exactly that quantity; choose another name")
    reference = {}
    for k, v in d.reference_parameters.items():
        if not _C_IDENT.match(k):
            c.add(f"reference_parameters.{k}", f"{k!r} is not a valid C identifier")
        node = c.parse(f"reference_parameters.{k}", v, const_names + list(params) + std_names)
        if node is not None:
            reference[k] = node

    if c.problems:
        raise DescriptionError(list(dict.fromkeys(c.problems)))
    return Robot(d.name, d.title, d.planar, gravity, coords, constants, constant_values,
                 params, order, loops, reference, source, warns)


#: a joint axis further than this from unit length gets a warning (it is normalised either way)
AXIS_TOLERANCE = 1e-6
#: highest polynomial degree in the coordinates of a joint position (a transmission is affine)
MAX_POSITION_DEGREE = 4
#: functions a joint position may apply to an expression in the coordinates: defined, finite
#: and smooth for every configuration
_SMOOTH_EVERYWHERE = {"sin", "cos", "atan"}
_WHY_NOT = {
    "sqrt": "undefined for negative arguments", "log": "undefined for arguments <= 0",
    "tan": "infinite at odd multiples of pi/2", "asin": "undefined outside [-1, 1]",
    "acos": "undefined outside [-1, 1]", "atan2": "undefined at (0, 0)",
    "exp": "grows without bound (overflows in double precision)", "abs": "not differentiable at 0",
}


def _kinematic_problem(node: tuple, coords: set[str]) -> Optional[str]:
    """Why an expression in the coordinates cannot be a joint position (None if it can).

    A joint position (and a DH theta or d) must be defined, finite and smooth for *every*
    configuration: the dynamics are derived and checked for all q, and the controller runs
    wherever the arm goes.  So, on sub-expressions that depend on a coordinate, only + - *,
    a division *by* a coordinate-free expression, a literal non-negative integer power and
    sin/cos/atan are allowed, with a total polynomial degree of at most
    :data:`MAX_POSITION_DEGREE`.  sqrt(q1), log(q1), tan(q1), 1/q1 or q1^q2 are rejected here, by
    the validator, with the reason (the grammar itself stays general: inertial formulas in
    constants and parameters may use every function)."""
    return _restricted_problem(node, coords, _SMOOTH_EVERYWHERE, MAX_POSITION_DEGREE,
                               "the coordinates", "undefined where it vanishes", "for every configuration")


def _parameter_problem(node: tuple, params: set[str]) -> Optional[str]:
    """Why an inertial or friction formula is not a polynomial in the declared parameters.

    The dynamics are linear in the standard parameters, and the base parameters and the
    reference map are found by exact linear algebra on their coefficients as polynomials in the
    declared parameters: so on sub-expressions that depend on a declared parameter only + - *,
    a division by a parameter-free expression and literal non-negative integer powers are
    allowed (``m_load*lc^2``, ``h2*cos(delta)`` with a constant delta; not ``abs(m1)``,
    ``sqrt(m1)`` or ``1/m1``)."""
    return _restricted_problem(node, params, set(), None, "the declared parameters",
                               "the formula would not be a polynomial in them", "(a polynomial is required)")


def _restricted_problem(node, variables: set[str], functions: set[str], max_degree: Optional[int],
                        what: str, why_div: str, scope: str) -> Optional[str]:
    def deg(nd) -> int:
        kind = nd[0]
        if kind == "num":
            return 0
        if kind == "sym":
            return 1 if nd[1] in variables else 0
        if not (ex.symbols_of(nd) & variables):
            return 0
        if kind == "neg":
            return deg(nd[1])
        if kind in ("add", "sub"):
            return max(deg(nd[1]), deg(nd[2]))
        if kind == "mul":
            return deg(nd[1]) + deg(nd[2])
        if kind == "div":
            if ex.symbols_of(nd[2]) & variables:
                raise _Reject(f"divides by {ex.to_text(nd[2])}, an expression in {what} ({why_div})")
            return deg(nd[1])
        if kind == "pow":
            e = nd[2]
            if ex.symbols_of(e) & variables:
                raise _Reject(f"{ex.to_text(nd)}: an exponent that depends on {what} is not allowed {scope}")
            if not (e[0] == "num" and e[1].denominator == 1 and e[1] >= 0):
                raise _Reject(f"{ex.to_text(nd)}: only literal non-negative integer powers of an expression "
                              f"in {what} are allowed {scope}")
            return deg(nd[1]) * int(e[1])
        if kind == "call":
            if nd[1] not in functions:
                if not functions:
                    raise _Reject(f"{nd[1]}() of an expression in {what} {scope}")
                raise _Reject(f"{nd[1]}() of an expression in {what}: {_WHY_NOT.get(nd[1], 'not allowed')} "
                              f"(allowed: {', '.join(sorted(functions))})")
            return max(deg(a) for a in nd[2])
        raise _Reject(f"unsupported operation {kind!r}")  # pragma: no cover - the parser builds no other

    try:
        d = deg(node)
    except _Reject as why:
        return str(why)
    if max_degree is not None and d > max_degree:
        return f"polynomial degree {d} in {what} (at most {max_degree} is accepted)"
    return None


class _Reject(Exception):
    pass


def _exact_number(node, exact: dict):
    """Exact value of an arithmetic-only AST whose symbols are in ``exact`` (Fractions or SymPy
    numbers), as a Fraction when possible (no SymPy needed)."""
    try:
        return ex.evaluate(node, exact, {}, Fraction)
    except (ZeroDivisionError, ex.ExpressionError, TypeError, ValueError, OverflowError, KeyError):
        import sympy as sp
        return ex.evaluate(node, {"pi": sp.pi, **exact}, _sympy_funcs(), sp.Rational)


def _check_inertia(c: _Collector, path: str, I: np.ndarray, planar: bool):
    if planar:
        if abs(I[0, 0]) + abs(I[1, 1]) + abs(I[0, 1]) + abs(I[0, 2]) + abs(I[1, 2]) == 0:
            if I[2, 2] <= 0:
                c.add(path, "must be positive")
            return
    if not np.allclose(I, I.T, atol=0, rtol=0):
        c.add(path, "not symmetric")
        return
    w = np.linalg.eigvalsh(I)
    if w[0] <= 0:
        c.add(path, "not positive definite")
        return
    tol = 1e-12 * w[-1]
    if w[0] + w[1] < w[2] - tol:
        c.add(path, "violates the triangle inequality (principal moments: I1 + I2 >= I3)")


def read_text(p: Path) -> str:
    """A description file's text (UTF-8), or a DescriptionError saying why it cannot be read.

    At most :data:`MAX_YAML_BYTES` + 1 bytes are read: a larger file (or a device such as
    ``/dev/zero``) is refused without reading the rest."""
    try:
        with open(p, "rb") as f:
            data = f.read(MAX_YAML_BYTES + 1)
    except OSError as err:
        raise DescriptionError([("<file>", f"cannot read {p}: {err.strerror}")]) from None
    if len(data) > MAX_YAML_BYTES:
        raise DescriptionError([("<file>", f"{p} is larger than {MAX_YAML_BYTES} bytes "
                                           "(a description is a few kB)")])
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise DescriptionError([("<file>", f"{p} is not UTF-8 text (byte {err.start}: {err.reason})")]) from None


def load(path: str | Path) -> Robot:
    """Load and validate a description file."""
    p = Path(path)
    text = read_text(p)
    doc = load_yaml(text, p.name)
    warnings: list[str] = []
    if isinstance(doc, dict) and "urdf" in doc:
        imp = import_urdf(doc, p.parent)
        doc, warnings = imp.description, list(imp.warnings)
    robot = validate(doc, str(p))
    robot.warnings[:0] = warnings
    return robot
