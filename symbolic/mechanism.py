"""Integrated mechanisms (thesis ch. 8, §8.1): robots + a mobile environment + constraints.

A *mechanism document* (YAML; format in ``docs/mechanisms.md``) composes one or more robots —
each an ordinary roboadapt description file, referenced by path and placed with a base pose —
with the constraints that tie them to the environment, and chooses the generalized coordinates
θ of the integrated mechanism.  This module loads and validates such a document into a
:class:`Mechanism`, or raises :class:`~roboadapt.symbolic.description.DescriptionError` listing
every problem as ``path: reason``.

Decisions written down here (a robotics engineer's reading where the thesis is silent):

* **Planar, or a plane in space.**  With ``planar: true`` (default) every robot must be a
  ``planar: true`` description, base poses are a translation in the x-y plane and a yaw, the crank
  axis is +z and contours are curves in the x-y plane.  With ``planar: false`` (a spatial
  mechanism) robots may be spatial, base poses are xyz + rpy (R = Rz(yaw) Ry(pitch) Rx(roll)), and
  the one supported constraint is a contour ``plane: {point, normal, axes}``: a point contact on a
  rigid unilateral plane with coordinates σ₁, σ₂ along the in-plane unit axes (default: the
  orthonormal completion of :func:`default_plane_axes`), y along the unit normal (into free space).
  A spatial crank is refused.  Spatial Grübler count: Σ nᵢ − 1 per point contact on a plane; the
  closure p(q) = p₀ + σ₁a₁ + σ₂a₂ is 3 equations, so the robot must have exactly 3 joints (the
  grip holds position only, not orientation).  The σ box is scanned on a PLANE_SAMPLES² grid.
* **Constraint types.**
  - ``crank``: a body turning about a fixed pivot; its angle θ is the angle of the handle
    (at ``radius`` from the pivot) from the world x axis.  Its handle is gripped by a named
    point of one robot's body — or of two robots (§8.4.2).  A grip is a revolute joint (the
    robot does not hold the crank's orientation): in the plane it imposes 2 equations.  The
    crank's inertia about the pivot ``inertia`` (I_c), its ``friction`` (viscous, Coulomb,
    about the pivot) and its ``first_moment`` [m·x_c, m·y_c] (in the crank frame, x along the
    handle: the gravity load) are numbers or expressions in the document's ``parameters``;
    one that depends on a parameter is *unknown* and becomes an adapted parameter.  Pivot and
    radius are kinematic and must be known (constants only).
  - ``contour``: a named point of one robot's body kept on a rigid, unilateral curve, either
    ``line: {point, direction}`` (σ is then arc length: the direction is normalized) or
    ``curve: {x, y}`` — whitelist expressions in the contour's coordinate σ and the constants.
    The generalized coordinate is the curve parameter σ *as written*: it is the thesis's arc
    length x of §8.4.3 when the parametrization has unit speed; any regular parametrization is
    a valid generalized coordinate (a circle written ``cx + R*cos(s)`` has σ = x/R), and the
    exact checks need σ to enter only through cos/sin of integer multiples of σ, or
    polynomially.  ``free_side`` (left | right of the direction of increasing σ) says where
    free space is; the unit normal ν into free space is the thesis's y direction (the normal
    coordinate used by the force resolution of §8.4.3, a later session).  ``friction`` is the
    Coulomb coefficient μ along the contour (r_f = μ r_n sgn σ̇; it enters the force
    resolution, not M, C, g).  A contact imposes 1 equation.
* **Degrees of freedom** (Grübler–Kutzbach, planar): Σ nᵢ (robot joints) + Σ (1 per crank) −
  Σ (2 per grip + 1 per contact).  It must equal the number of declared coordinates.  In
  addition each robot must be held by exactly one constraint whose closure equations
  determine its joints (crank grip: 2 equations, contour: 2 equations p(q) = r(σ) with σ
  given), i.e. its closure Jacobian J_q is square: a robot that is redundant for its
  constraint, or not held at all, is refused.
* **Closure, Z.**  The joints follow from θ by q = Q(θ) (eq. 8-1), here solved as the closure
  Φ(q, θ) = 0 by Newton, seeded by the previous sample (continuation over the θ range from
  ``q_seed``, default: the middle of the joint limits plus 0.3 rad, away from the stretched
  configuration).  Z = ∂q/∂θ = −Φ_q⁻¹ Φ_θ (eq. 8-2) by the implicit-function theorem.
* **Validation** samples the declared θ range densely (``REACH_SAMPLES`` points) and refuses a
  constraint that a robot cannot reach everywhere (within its joint limits), a singular Φ_q
  (Z undefined) inside the range, a branch jump, a contour with zero speed (a cusp) inside the
  range, a grip point on an unknown body, and a wrong degree-of-freedom count.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Optional, Union

import numpy as np
from pydantic import ValidationError

from . import expressions as ex
from .description import (DescriptionError, Parameter, Robot, _Collector, _ELEMENT, _Strict, _check_name,
                          _path, float_value, load as load_robot, load_yaml, read_text)

Scalar = Union[float, str]

#: θ samples per coordinate in the reachability / singularity scan
REACH_SAMPLES = 721
#: |det Φ_q| below this (relative to the product of the column norms of Φ_q) is singular
SINGULAR_TOL = 1e-6
#: |r'(σ)| below this fraction of its maximum over the range is a zero-speed point (cusp)
CUSP_TOL = 1e-6


# ----------------------------------------------------------------------------- schema


class Pose(_Strict):
    xyz: list[Scalar] = [0, 0, 0]
    rpy: list[Scalar] = [0, 0, 0]


class RobotEntry(_Strict):
    name: str
    description: str
    base: Pose = Pose()
    q_seed: Optional[list[float]] = None
    parameters: Literal["as_described", "known"] = "as_described"


class Grip(_Strict):
    robot: str
    body: str
    point: list[Scalar]


class CrankFriction(_Strict):
    viscous: Scalar = 0
    coulomb: Scalar = 0


class Crank(_Strict):
    type: Literal["crank"]
    name: str
    pivot: list[Scalar]
    axis: list[float] = [0.0, 0.0, 1.0]
    radius: Scalar
    inertia: Scalar
    friction: CrankFriction = CrankFriction()
    first_moment: list[Scalar] = [0, 0]
    grips: list[Grip]


class Line(_Strict):
    point: list[Scalar]
    direction: list[Scalar]


class Curve(_Strict):
    x: Scalar
    y: Scalar


class Plane(_Strict):
    point: list[Scalar]
    normal: list[Scalar]
    axes: Optional[list[list[Scalar]]] = None


class Contour(_Strict):
    type: Literal["contour"]
    name: str
    grip: Grip
    line: Optional[Line] = None
    curve: Optional[Curve] = None
    plane: Optional[Plane] = None
    free_side: Literal["left", "right"] = "left"
    friction: Scalar = 0


class CoordinateEntry(_Strict):
    name: str
    of: str
    range: list[Scalar]


class MechanismDocument(_Strict):
    name: str
    title: str = ""
    planar: bool = True
    gravity: Optional[list[float]] = None
    constants: dict[str, Scalar] = {}
    parameters: dict[str, Parameter] = {}
    robots: list[RobotEntry]
    constraints: list[dict[str, Any]]
    coordinates: list[CoordinateEntry]


# ----------------------------------------------------------------------------- validated data


@dataclass
class PlacedRobot:
    name: str
    path: str
    robot: Robot
    xyz: tuple            # 3 ASTs (constants only)
    yaw: tuple            # AST
    q_seed: np.ndarray
    index: int            # position in Mechanism.robots
    constraint: int = -1  # index of the constraint holding it
    known: bool = False   # the robot's parameters are known (nominal): only the environment is adapted
    rpy: tuple = ()       # 3 ASTs (roll, pitch, yaw; spatial mechanisms), R = Rz(yaw) Ry(pitch) Rx(roll)


@dataclass
class GripData:
    robot: int            # index into Mechanism.robots
    body: str
    point: tuple          # 3 ASTs in the body frame (robot constants and mechanism constants)


@dataclass
class CrankData:
    name: str
    pivot: tuple          # 3 ASTs
    radius: tuple
    inertia: tuple
    viscous: tuple
    coulomb: tuple
    first_moment: tuple   # 2 ASTs
    grips: list[GripData]
    coordinate: int = -1
    kind: str = "crank"


@dataclass
class ContourData:
    name: str
    grip: GripData
    shape: str            # "line" | "curve" | "plane"
    line_point: tuple | None
    line_direction: tuple | None
    curve_x: tuple | None
    curve_y: tuple | None
    free_side: int        # +1: free space to the left of the tangent, -1: to the right
    friction: tuple
    coordinate: int = -1
    kind: str = "contour"
    #: plane only: numeric point p0, unit normal ν into free space and in-plane orthonormal axes a1, a2
    #: (so a1 × a2 = ν); the coordinates (σ1, σ2) are the indices ``coordinate``, ``coordinate2``
    plane: dict | None = None
    coordinate2: int = -1

    @property
    def coordinates(self) -> list[int]:
        """Indices of this contour's coordinates in Mechanism.coordinates (two for a plane)."""
        return [c for c in (self.coordinate, self.coordinate2) if c >= 0]


@dataclass
class CoordinateData:
    name: str
    constraint: int
    range: tuple[float, float]
    angle: bool           # enters the model through cos/sin of integer multiples (ring: angle input)


@dataclass
class Mechanism:
    name: str
    title: str
    gravity: np.ndarray
    constants: dict[str, tuple]
    constant_values: dict[str, float]
    parameters: dict[str, Parameter]
    robots: list[PlacedRobot]
    constraints: list
    coordinates: list[CoordinateData]
    dof_terms: list[tuple[str, int]]
    source: str = ""
    samples: dict = field(default_factory=dict)   # validation scan: theta grid and q per robot
    planar: bool = True   # False: a spatial mechanism (robots in space, plane contours)

    @property
    def n1(self) -> int:
        return len(self.coordinates)

    @property
    def dof(self) -> int:
        return sum(v for _, v in self.dof_terms)

    def dof_statement(self) -> str:
        """The Grübler–Kutzbach count as a sentence, e.g. ``2 (arm) + 1 (crank) - 2 (grip arm) = 1``."""
        txt = " ".join(f"{'+' if v >= 0 else '-'} {abs(v)} ({what})" for what, v in self.dof_terms).lstrip("+ ")
        return f"{txt} = {self.dof}"


# ----------------------------------------------------------------------------- helpers


def _problems_of(err: ValidationError, prefix: str = "") -> list[tuple[str, str]]:
    probs = []
    for e in err.errors():
        msg = e["msg"]
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        elif e["type"] == "missing":
            msg = "missing required field"
        loc = [p for p in e["loc"] if not (isinstance(p, str) and (p in ("float", "str") or p.startswith(
            ("list[", "dict[", "literal[", "function-"))))]
        where = ""
        if _ELEMENT in msg:
            _, where, msg = msg.split(_ELEMENT, 2)
        p = _path(loc) + where
        probs.append((f"{prefix}.{p}" if prefix and p else (prefix or p), msg))
    seen, out = set(), []
    for p in probs:
        if p not in seen:
            seen.add(p)
            out.append(p)
    return out


def _rot2(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def rot_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll): a spatial robot's base orientation in a mechanism (the URDF
    convention: fixed-axis roll about x, then pitch about y, then yaw about z)."""
    cr, sr, cp, sp_, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                               math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr],
                     [sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr],
                     [-sp_, cp * sr, cp * cr]])


def robot_point_function(robot: Robot, body: str, point, dims: int = 2):
    """Numeric p(q) (in the robot's base frame: x, y, and z when ``dims`` = 3) and its Jacobian for a
    body point, via CasADi."""
    import casadi as ca
    from .kinematics import ConstantTable, forward_kinematics, point_position

    q = ca.SX.sym("q", robot.n)
    table = ConstantTable()
    kin = forward_kinematics(robot, q, table)
    p = point_position(kin, robot, body, point)[:dims]
    p = ca.substitute(p, table.vector, ca.DM(table.values)) if table.symbols else p
    return ca.Function("p", [q], [p, ca.jacobian(p, q)])


def _wrap_into(q: np.ndarray, robot: Robot) -> np.ndarray:
    """Revolute joints reduced by multiples of 2π into their limits where that is possible."""
    out = np.array(q, dtype=float)
    for i, c in enumerate(robot.coordinates):
        if c.type != "revolute":
            continue
        lo, hi = c.limits if c.limits else (-math.pi, math.pi)
        k = math.floor((out[i] - lo) / (2 * math.pi))
        cand = out[i] - 2 * math.pi * k
        if cand <= hi + 1e-12:
            out[i] = cand
    return out


def _within_limits(q: np.ndarray, robot: Robot) -> int | None:
    for i, c in enumerate(robot.coordinates):
        if c.limits and not (c.limits[0] - 1e-9 <= q[i] <= c.limits[1] + 1e-9):
            return i
    return None


def newton(residual, q0: np.ndarray, tol: float = 1e-12, max_iter: int = 50, max_step: float = 0.5):
    """Damped Newton on residual(q) -> (r, J) with square J; returns (q, converged, |r|)."""
    q = np.array(q0, dtype=float)
    for _ in range(max_iter):
        r, J = residual(q)
        nr = float(np.linalg.norm(r))
        if nr < tol:
            return q, True, nr
        try:
            dq = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            return q, False, nr
        step = float(np.linalg.norm(dq))
        if step > max_step:
            dq *= max_step / step
        q = q + dq
    r, _ = residual(q)
    nr = float(np.linalg.norm(r))
    return q, nr < 1e-10, nr


# ----------------------------------------------------------------------------- validation


def validate(doc: Any, source: str = "") -> Mechanism:
    """Validate a parsed mechanism document (``source``: its file path, for relative robot paths)."""
    if not isinstance(doc, dict):
        raise DescriptionError([("<document>", "expected a mapping at the top level")])
    try:
        d = MechanismDocument.model_validate(doc)
    except ValidationError as err:
        raise DescriptionError(_problems_of(err)) from None
    c = _Collector()
    names: dict[str, str] = {}
    _check_name(c, "name", d.name, {})
    planar = d.planar
    gravity = np.zeros(3) if d.gravity is None else np.array(d.gravity, dtype=float)
    if gravity.shape != (3,):
        c.add("gravity", f"expected 3 components, got {gravity.size}")
        gravity = np.zeros(3)
    elif planar and abs(gravity[2]) > 0:
        c.add("gravity", "a planar mechanism has no gravity along z")

    constants, constant_values = {}, {}
    for k, v in d.constants.items():
        _check_name(c, f"constants.{k}", k, names)
        node = c.parse(f"constants.{k}", v, list(constants))
        if node is not None:
            val = c.value(f"constants.{k}", node, constant_values)
            if val is not None:
                constants[k], constant_values[k] = node, val
    params = {}
    for k, p in d.parameters.items():
        _check_name(c, f"parameters.{k}", k, names)
        if p.lower is not None and p.upper is not None and p.lower > p.upper:
            c.add(f"parameters.{k}", "lower bound exceeds upper bound")
        if (p.lower is not None and p.nominal < p.lower) or (p.upper is not None and p.nominal > p.upper):
            c.add(f"parameters.{k}.nominal", "outside [lower, upper]")
        params[k] = p
    const_names = list(constants)
    nominal_env = {**constant_values, **{k: p.nominal for k, p in params.items()}}

    def known(path, raw):
        node = c.parse(path, raw, const_names)
        if node is None:
            if isinstance(raw, str):
                try:
                    if ex.symbols_of(ex.parse(raw, const_names + list(params))) & set(params):
                        c.problems[-1] = (path, "a kinematic quantity must be known: it may use constants, "
                                                "not parameters")
                except ex.ExpressionError:
                    pass
            return None
        return node if c.value(path, node, constant_values) is not None else None

    def physical(path, raw, nonneg=True):
        node = c.parse(path, raw, const_names + list(params))
        if node is None:
            return None
        v = c.value(path, node, nominal_env)
        if v is not None and nonneg and v < 0:
            c.add(path, f"must be >= 0 (nominal value {v:g})")
        return node

    # robots
    base_dir = Path(source).parent if source else Path(".")
    robots: list[PlacedRobot] = []
    by_name: dict[str, int] = {}
    for i, r in enumerate(d.robots):
        path = f"robots[{i}]"
        _check_name(c, f"{path}.name", r.name, names)
        try:
            robot = load_robot(base_dir / r.description)
        except DescriptionError as err:
            for p, why in err.problems:
                inner = f"{p}: " if p and not p.startswith("<") else ""
                c.add(f"{path}.description", f"{r.description}: {inner}{why}")
            continue
        if planar and not robot.planar:
            c.add(f"{path}.description", f"{r.description}: spatial robots in mechanisms are not supported yet "
                                         "(the robot must be planar: true)")
            continue
        raw_xyz = list(r.base.xyz) + [0] * (len(r.base.xyz) == 2)
        xyz = [known(f"{path}.base.xyz[{k}]", v) for k, v in enumerate(raw_xyz)] if len(raw_xyz) == 3 else None
        if len(raw_xyz) != 3:
            c.add(f"{path}.base.xyz", f"expected 2 or 3 components, got {len(r.base.xyz)}")
        rpy = [known(f"{path}.base.rpy[{k}]", v) for k, v in enumerate(r.base.rpy)] if len(r.base.rpy) == 3 else None
        if len(r.base.rpy) != 3:
            c.add(f"{path}.base.rpy", f"expected 3 components, got {len(r.base.rpy)}")
        if xyz is None or rpy is None or any(x is None for x in xyz + rpy):
            continue
        if planar and abs(float_value(xyz[2], constant_values)) > 0:
            c.add(f"{path}.base.xyz[2]", "a planar mechanism places robots in the x-y plane (z must be 0)")
        for k in (0, 1):
            if planar and abs(float_value(rpy[k], constant_values)) > 0:
                c.add(f"{path}.base.rpy[{k}]", "a planar mechanism rotates robots about z only (roll, pitch must be 0)")
        yaw = float_value(rpy[2], constant_values)
        g_robot = np.array(robot.gravity, dtype=float)
        if planar:
            R = np.eye(3)
            R[:2, :2] = _rot2(yaw)
        else:
            R = rot_rpy(*[float_value(x, constant_values) for x in rpy])
        if np.max(np.abs(R @ g_robot - gravity)) > 1e-9:
            fmt = lambda v: "[" + ", ".join(f"{float(x):g}" for x in v) + "]"  # noqa: E731
            c.add(f"{path}.description", f"{r.description}: its gravity {fmt(g_robot)} (in its base frame; "
                                         f"{fmt(R @ g_robot)} in the world after the base yaw) differs from the "
                                         f"mechanism's gravity {fmt(gravity)}")
        if r.q_seed is not None and len(r.q_seed) != robot.n:
            c.add(f"{path}.q_seed", f"expected {robot.n} joint values, got {len(r.q_seed)}")
            continue
        if r.q_seed is not None:
            seed = np.array(r.q_seed, dtype=float)
        else:
            seed = np.array([0.5 * (co.limits[0] + co.limits[1]) if co.limits else 0.0 for co in robot.coordinates]) + 0.3
        by_name[r.name] = len(robots)
        robots.append(PlacedRobot(r.name, str(base_dir / r.description), robot, tuple(xyz), rpy[2], seed, len(robots),
                                  known=r.parameters == "known", rpy=tuple(rpy)))
    robot_paths = {r.name: f"robots[{i}]" for i, r in enumerate(d.robots)}

    def grip(path, g: Grip) -> GripData | None:
        if g.robot not in by_name:
            if g.robot not in robot_paths:
                c.add(f"{path}.robot", f"unknown robot {g.robot!r}")
            return None
        pr = robots[by_name[g.robot]]
        if g.body not in {b.name for b in pr.robot.bodies}:
            c.add(f"{path}.body", f"unknown body {g.body!r} of robot {g.robot!r} "
                                  f"(bodies: {', '.join(b.name for b in pr.robot.bodies)})")
            return None
        pt = list(g.point) + [0] * (3 - len(g.point)) if len(g.point) in (2, 3) else None
        if pt is None:
            c.add(f"{path}.point", f"expected 2 or 3 components, got {len(g.point)}")
            return None
        rnames = list(pr.robot.constants)
        nodes = []
        for k, v in enumerate(pt):
            node = c.parse(f"{path}.point[{k}]", v, rnames)
            if node is None:
                return None
            nodes.append(node)
        if planar and abs(float_value(nodes[2], pr.robot.constant_values)) > 0:
            c.add(f"{path}.point[2]", "a planar grip point has z = 0")
        return GripData(pr.index, g.body, tuple(nodes))

    constraints: list = []
    cnames: dict[str, int] = {}
    dof_terms = [(r.name, r.robot.n) for r in robots]
    for i, raw in enumerate(d.constraints):
        path = f"constraints[{i}]"
        kind = raw.get("type") if isinstance(raw, dict) else None
        if isinstance(raw, dict) and isinstance(raw.get("name"), str):
            cnames.setdefault(raw["name"], i)     # so coordinates referring to a refused constraint stay quiet
        if isinstance(raw, dict) and "type" not in raw:
            c.add(f"{path}.type", "missing required field (crank or contour)")
            constraints.append(None)
            continue
        if kind not in ("crank", "contour"):
            c.add(f"{path}.type", f"unknown constraint type {kind!r} (supported: crank, contour)")
            constraints.append(None)
            continue
        try:
            k = (Crank if kind == "crank" else Contour).model_validate(raw)
        except ValidationError as err:
            for p in _problems_of(err, path):
                c.add(*p)
            constraints.append(None)
            continue
        _check_name(c, f"{path}.name", k.name, names)
        if kind == "crank" and not planar:
            c.add(f"{path}.type", "a crank in a spatial mechanism (planar: false) is not supported yet: cranks "
                                  "are planar (axis +z, robots planar: true)")
            constraints.append(None)
            continue
        if kind == "crank":
            if [float(a) for a in k.axis] != [0.0, 0.0, 1.0]:
                c.add(f"{path}.axis", "a planar crank turns about +z ([0, 0, 1]); other axes are not supported yet")
            pivot = list(k.pivot) + [0] * (3 - len(k.pivot)) if len(k.pivot) in (2, 3) else None
            if pivot is None:
                c.add(f"{path}.pivot", f"expected 2 or 3 components, got {len(k.pivot)}")
                pivot = [0, 0, 0]
            pv = [known(f"{path}.pivot[{j}]", v) for j, v in enumerate(pivot)]
            if pv[2] is not None and abs(float_value(pv[2], constant_values)) > 0:
                c.add(f"{path}.pivot[2]", "a planar crank's pivot has z = 0")
            rad = known(f"{path}.radius", k.radius)
            if rad is not None and float_value(rad, constant_values) <= 0:
                c.add(f"{path}.radius", "must be > 0")
            inertia = physical(f"{path}.inertia", k.inertia)
            fv = physical(f"{path}.friction.viscous", k.friction.viscous)
            fc = physical(f"{path}.friction.coulomb", k.friction.coulomb)
            if len(k.first_moment) != 2:
                c.add(f"{path}.first_moment", f"expected 2 components [m*x_c, m*y_c], got {len(k.first_moment)}")
                fm = [None, None]
            else:
                fm = [physical(f"{path}.first_moment[{j}]", v, nonneg=False) for j, v in enumerate(k.first_moment)]
            if not 1 <= len(k.grips) <= 2:
                c.add(f"{path}.grips", f"a crank is gripped by one or two robots, got {len(k.grips)}")
            grips = [grip(f"{path}.grips[{j}]", g) for j, g in enumerate(k.grips)]
            if any(x is None for x in [*pv, rad, inertia, fv, fc, *fm, *grips]):
                constraints.append(None)
                continue
            constraints.append(CrankData(k.name, tuple(pv), rad, inertia, fv, fc, tuple(fm), grips))
            dof_terms.append((k.name, 1))
            dof_terms += [(f"grip {robots[g.robot].name}", -2) for g in grips]
        else:
            g = grip(f"{path}.grip", k.grip)
            mu = physical(f"{path}.friction", k.friction)
            if sum(x is not None for x in (k.line, k.curve, k.plane)) != 1:
                c.add(path, "a contour needs exactly one of 'line', 'curve' (planar) or 'plane' (spatial)")
                constraints.append(None)
                continue
            if planar and k.plane is not None:
                c.add(f"{path}.plane", "a plane in space needs a spatial mechanism (planar: false); a planar "
                                       "mechanism's contour is a 'line' or a 'curve'")
                constraints.append(None)
                continue
            if not planar and k.plane is None:
                c.add(f"{path}.{'line' if k.line is not None else 'curve'}", "a spatial mechanism's contour is a "
                      "'plane' (planar curves need planar: true)")
                constraints.append(None)
                continue
            data = ContourData(k.name, g, "line" if k.line else ("curve" if k.curve else "plane"), None, None, None,
                               None, 1 if k.free_side == "left" else -1, mu)
            if k.plane is not None:
                if "free_side" in raw:
                    c.add(f"{path}.free_side", "a plane's free side is given by its normal (it points into free "
                                               "space); free_side is for planar curves")
                data.plane = _plane(c, f"{path}.plane", k.plane, known, constant_values)
                if data.plane is None:
                    constraints.append(None)
                    continue
            elif k.line is not None:
                for key in ("point", "direction"):
                    vals = getattr(k.line, key)
                    if len(vals) not in (2, 3):
                        c.add(f"{path}.line.{key}", f"expected 2 components, got {len(vals)}")
                        continue
                    nodes = [known(f"{path}.line.{key}[{j}]", v) for j, v in enumerate(vals[:2])]
                    if len(vals) == 3 and abs(float(vals[2]) if not isinstance(vals[2], str) else 1) > 0:
                        c.add(f"{path}.line.{key}[2]", "a planar contour lies in the x-y plane (z must be 0)")
                    setattr(data, f"line_{key}", tuple(nodes) if all(x is not None for x in nodes) else None)
                if data.line_direction is not None and math.hypot(
                        *[float_value(x, constant_values) for x in data.line_direction]) == 0:
                    c.add(f"{path}.line.direction", "zero direction")
                    data.line_direction = None
                if data.line_point is None or data.line_direction is None:
                    constraints.append(None)
                    continue
            else:
                data.curve_x, data.curve_y = k.curve.x, k.curve.y   # parsed once the coordinate is known
            if g is None or mu is None:
                constraints.append(None)
                continue
            constraints.append(data)
            dof_terms.append((f"contact {robots[g.robot].name}", -1))

    # coordinates
    coords: list[CoordinateData] = []
    referenced = {co.of for co in d.coordinates}
    for i, co in enumerate(d.coordinates):
        path = f"coordinates[{i}]"
        _check_name(c, f"{path}.name", co.name, names)
        if co.of not in cnames:
            c.add(f"{path}.of", f"unknown constraint {co.of!r}")
            continue
        k = constraints[cnames[co.of]]
        if len(co.range) != 2:
            c.add(f"{path}.range", f"expected [lower, upper], got {len(co.range)} value(s)")
            continue
        rng = [known(f"{path}.range[{j}]", v) for j, v in enumerate(co.range)]
        if None in rng:
            continue
        lo, hi = (float_value(x, constant_values) for x in rng)
        if not lo < hi:
            c.add(f"{path}.range", "lower bound must be below the upper bound")
            continue
        if k is None:
            continue
        if k.kind == "contour" and k.shape == "plane":
            if k.coordinate2 >= 0:
                c.add(f"{path}.of", f"plane {co.of!r} already has its two coordinates "
                                    f"{coords[k.coordinate].name!r}, {coords[k.coordinate2].name!r}")
                continue
            if k.coordinate >= 0:
                k.coordinate2 = len(coords)
            else:
                k.coordinate = len(coords)
            coords.append(CoordinateData(co.name, cnames[co.of], (lo, hi), False))
            continue
        if k.coordinate >= 0:
            c.add(f"{path}.of", f"constraint {co.of!r} already has the coordinate {coords[k.coordinate].name!r}")
            continue
        k.coordinate = len(coords)
        angle = True
        if k.kind == "contour":
            if k.shape == "line":
                angle = False
            else:
                nodes = []
                for key in ("x", "y"):
                    nodes.append(c.parse(f"constraints[{cnames[co.of]}].curve.{key}",
                                         getattr(k, f"curve_{key}"), const_names + [co.name]))
                if None in nodes:
                    constraints[cnames[co.of]] = None
                    k.coordinate = -1
                    continue
                k.curve_x, k.curve_y = nodes
                angle = _enters_as_angle(nodes, co.name, constants)
        coords.append(CoordinateData(co.name, cnames[co.of], (lo, hi), angle))
    for i, k in enumerate(constraints):
        if k is not None and k.coordinate < 0 and k.name not in referenced:
            c.add(f"constraints[{i}]", f"no generalized coordinate is declared for {k.name!r} "
                                       "(add one to 'coordinates' with of: " + k.name + ")")

    # every robot held by exactly one constraint
    for k_i, k in enumerate(constraints):
        if k is None:
            continue
        for j, g in enumerate(k.grips if k.kind == "crank" else [k.grip]):
            pr = robots[g.robot]
            if pr.constraint >= 0:
                where = f"constraints[{k_i}]." + (f"grips[{j}]" if k.kind == "crank" else "grip")
                c.add(f"{where}.robot", f"robot {pr.name!r} is already held by constraint "
                                        f"{constraints[pr.constraint].name!r} (one constraint per robot)")
            else:
                pr.constraint = k_i
    if c.problems:
        raise DescriptionError(c.problems)
    for pr in robots:
        if pr.constraint < 0:
            c.add(f"robots[{pr.index}]", f"robot {pr.name!r} is not held by any constraint (free robots in a "
                                         "mechanism are not supported yet)")
        elif not planar:
            k = constraints[pr.constraint]
            if pr.robot.n != 3:
                c.add(f"robots[{pr.index}]", f"robot {pr.name!r} has {pr.robot.n} joint(s) but its plane contact "
                                             f"{k.name!r} determines exactly 3 (p(q) = r(σ1, σ2): 3 equations, "
                                             "position only): its joints would not follow from θ"
                                             + (" (redundant for this constraint)" if pr.robot.n > 3 else ""))
            elif k.coordinate2 < 0:
                c.add(f"constraints[{pr.constraint}]", f"the plane {k.name!r} needs two coordinates (σ1 along "
                                                       "axes[0], σ2 along axes[1]) in 'coordinates'")
        elif pr.robot.n != 2:
            k = constraints[pr.constraint]
            c.add(f"robots[{pr.index}]", f"robot {pr.name!r} has {pr.robot.n} joint(s) but its {k.kind} "
                                         f"{k.name!r} determines exactly 2 (planar closure p(q) = handle/curve "
                                         "point): its joints would not follow from θ"
                                         + (" (redundant for this constraint)" if pr.robot.n > 2 else ""))
    mech = Mechanism(d.name, d.title, gravity, constants, constant_values, params, robots, constraints, coords,
                     dof_terms, source, planar=planar)
    if mech.dof != mech.n1:
        c.add("coordinates", f"the mechanism has {mech.dof} degree(s) of freedom (Grübler–Kutzbach, "
                             f"{'planar' if planar else 'spatial, point contact on a plane: 1 equation'}: "
                             f"{mech.dof_statement()}) but {mech.n1} generalized coordinate(s) are declared")
    if c.problems:
        raise DescriptionError(c.problems)
    _scan(mech, c)
    if c.problems:
        raise DescriptionError(c.problems)
    return mech


#: in-plane axes must be orthogonal to the normal and to each other to this tolerance (cosines)
AXES_TOL = 1e-9


def default_plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The documented orthonormal completion of a plane's unit normal ν: a1 is the world x axis
    projected onto the plane and normalized (the world y axis when |ν·x| > 0.9), a2 = ν × a1, so
    that (a1, a2, ν) is a right-handed orthonormal frame."""
    e = np.array([1.0, 0, 0]) if abs(normal[0]) <= 0.9 else np.array([0, 1.0, 0])
    a1 = e - (e @ normal) * normal
    a1 = a1 / np.linalg.norm(a1)
    return a1, np.cross(normal, a1)


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v if abs(n - 1.0) < 1e-15 else v / n


def _plane(c: _Collector, path: str, pl: Plane, known, constant_values) -> dict | None:
    """Validate ``plane: {point, normal, axes}``: numeric point, unit normal ν (normalized; it points into
    free space), in-plane unit axes a1, a2 (normalized; orthogonal to ν and to each other)."""
    vals = {}
    for key in ("point", "normal"):
        raw = getattr(pl, key)
        if len(raw) != 3:
            c.add(f"{path}.{key}", f"expected 3 components [x, y, z], got {len(raw)}")
            return None
        nodes = [known(f"{path}.{key}[{j}]", v) for j, v in enumerate(raw)]
        if any(x is None for x in nodes):
            return None
        vals[key] = np.array([float_value(x, constant_values) for x in nodes])
    if not np.all(np.isfinite(vals["normal"])) or np.linalg.norm(vals["normal"]) == 0:
        c.add(f"{path}.normal", "zero normal")
        return None
    nu = _unit(vals["normal"])
    if pl.axes is None:
        a1, a2 = default_plane_axes(nu)
    else:
        if len(pl.axes) != 2:
            c.add(f"{path}.axes", f"expected two in-plane axes [[..], [..]], got {len(pl.axes)}")
            return None
        ax = []
        for j, raw in enumerate(pl.axes):
            if len(raw) != 3:
                c.add(f"{path}.axes[{j}]", f"expected 3 components, got {len(raw)}")
                return None
            nodes = [known(f"{path}.axes[{j}][{i}]", v) for i, v in enumerate(raw)]
            if any(x is None for x in nodes):
                return None
            v = np.array([float_value(x, constant_values) for x in nodes])
            if np.linalg.norm(v) == 0:
                c.add(f"{path}.axes[{j}]", "zero axis")
                return None
            v = _unit(v)
            if abs(v @ nu) > AXES_TOL:
                c.add(f"{path}.axes[{j}]", f"not in the plane: its cosine with the normal is {v @ nu:.3g}")
                return None
            ax.append(v)
        if abs(ax[0] @ ax[1]) > AXES_TOL:
            c.add(f"{path}.axes", f"the two axes are not orthogonal (cosine {ax[0] @ ax[1]:.3g})")
            return None
        a1, a2 = ax
    return {"point": vals["point"], "normal": nu, "axes": (a1, a2)}


def plane_point(k: ContourData, s1, s2, y=0.0):
    """r(σ1, σ2) + y ν = p0 + σ1 a1 + σ2 a2 + y ν (numbers or CasADi expressions)."""
    pl = k.plane
    return pl["point"] + s1 * pl["axes"][0] + s2 * pl["axes"][1] + y * pl["normal"]


def _enters_as_angle(nodes, sigma: str, constants) -> bool:
    """True if σ enters x(σ), y(σ) only through cos/sin of integer multiples of σ (so the exact
    checker treats σ as an angle); False if polynomially (a plain ring variable)."""
    import sympy as sp
    from .kinematics import SYMPY_FUNCS

    s = sp.Symbol(sigma)
    env = {"pi": sp.pi, sigma: s}
    for k, node in constants.items():
        env[k] = ex.evaluate(node, env, SYMPY_FUNCS, sp.Rational)
    exprs = [sp.expand(ex.evaluate(n, env, SYMPY_FUNCS, sp.Rational)) for n in nodes]
    if all(e.is_polynomial(s) for e in exprs):
        return False
    ok = True
    for e in exprs:
        for f in e.atoms(sp.Function):
            if s in f.free_symbols:
                if not isinstance(f, (sp.sin, sp.cos)):
                    ok = False
                else:
                    coeff = sp.expand(f.args[0]).coeff(s)
                    ok &= bool(coeff.is_integer) and sp.expand(f.args[0] - coeff * s).free_symbols.isdisjoint({s})
        ok &= e.subs({f: sp.Dummy() for f in e.atoms(sp.Function)}).free_symbols.isdisjoint({s})
    return ok


# ----------------------------------------------------------------------------- numeric geometry


def constraint_geometry(mech: Mechanism, k):
    """Numeric target point r(θ), dr/dθ and d²r/dθ² (world x-y) of a constraint's coordinate."""
    import casadi as ca
    from .kinematics import CASADI_FUNCS

    th = ca.SX.sym("th")
    env = {"pi": math.pi, **mech.constant_values}
    if k.kind == "crank":
        cx, cy = (float_value(x, mech.constant_values) for x in k.pivot[:2])
        r = float_value(k.radius, mech.constant_values)
        p = ca.vertcat(cx + r * ca.cos(th), cy + r * ca.sin(th))
    elif k.shape == "line":
        p0 = np.array([float_value(x, mech.constant_values) for x in k.line_point])
        u = np.array([float_value(x, mech.constant_values) for x in k.line_direction])
        u = u / np.linalg.norm(u)
        p = ca.vertcat(p0[0] + u[0] * th, p0[1] + u[1] * th)
    else:
        env[mech.coordinates[k.coordinate].name] = th
        p = ca.vertcat(*[ex.evaluate(n, env, CASADI_FUNCS, float) for n in (k.curve_x, k.curve_y)])
    dp = ca.jacobian(p, th)
    return ca.Function("r", [th], [p, dp, ca.jacobian(dp, th)])


def base_rotation(mech: Mechanism, pr: PlacedRobot) -> np.ndarray:
    """3 × 3 base orientation of a placed robot in the world (planar: a yaw about z)."""
    if mech.planar or not pr.rpy:
        R = np.eye(3)
        R[:2, :2] = _rot2(float_value(pr.yaw, mech.constant_values))
        return R
    return rot_rpy(*[float_value(x, mech.constant_values) for x in pr.rpy])


def grip_functions(mech: Mechanism, g: GripData):
    """Numeric world position of a grip point and its Jacobian in the robot's joints (x, y in a planar
    mechanism; x, y, z in a spatial one)."""
    pr = mech.robots[g.robot]
    if not mech.planar:
        f3 = robot_point_function(pr.robot, g.body, g.point, dims=3)
        t3 = np.array([float_value(x, mech.constant_values) for x in pr.xyz])
        R3 = base_rotation(mech, pr)

        def at3(q):
            p, J = f3(q)
            return R3 @ np.array(p).ravel() + t3, R3 @ np.array(J)
        return at3
    f = robot_point_function(pr.robot, g.body, g.point)
    t = np.array([float_value(x, mech.constant_values) for x in pr.xyz[:2]])
    R = _rot2(float_value(pr.yaw, mech.constant_values))

    def at(q):
        p, J = f(q)
        return R @ np.array(p).ravel() + t, R @ np.array(J)
    return at


def _scan(mech: Mechanism, c: _Collector):
    """Reachability, singular Z, branch jumps and zero-speed contours over the θ ranges."""
    grid = {}
    for ci, co in enumerate(mech.coordinates):
        k = mech.constraints[co.constraint]
        path = f"constraints[{co.constraint}]"
        if k.kind == "contour" and k.shape == "plane":
            if ci == k.coordinate:
                _scan_plane(mech, k, path, c, grid)
            continue
        ths = np.linspace(co.range[0], co.range[1], REACH_SAMPLES)
        geo = constraint_geometry(mech, k)
        r = [np.array(v) for v in zip(*[[np.array(x).ravel() for x in geo(t)] for t in ths])]
        pts, vel = np.array(r[0]), np.array(r[1])
        speed = np.linalg.norm(vel, axis=1)
        if k.kind == "contour":
            bad = np.nonzero(speed <= CUSP_TOL * max(float(speed.max()), 1e-300))[0]
            if bad.size:
                c.add(f"{path}.{k.shape}", f"zero-speed parametrization (a cusp or a stop) at "
                                           f"{co.name} = {ths[bad[0]]:.6g} in the declared range")
                continue
        grid[co.name] = ths
        for j, g in enumerate(k.grips if k.kind == "crank" else [k.grip]):
            pr = mech.robots[g.robot]
            at = grip_functions(mech, g)
            where = f"{path}." + (f"grips[{j}]" if k.kind == "crank" else "grip")
            q = pr.q_seed.copy()
            qs = []
            for idx, t in enumerate(ths):
                target = pts[idx]

                def res(qq, target=target):
                    p, J = at(qq)
                    return p - target, J
                q_new, ok, nr = newton(res, q)
                if not ok and idx == 0:   # try a few other seeds for the first sample
                    for s in np.random.default_rng(0).uniform(-math.pi, math.pi, (40, pr.robot.n)):
                        q_new, ok, nr = newton(res, s)
                        if ok:
                            break
                if not ok:
                    c.add(where, f"robot {pr.name!r} cannot reach the {k.kind} point at {co.name} = {t:.6g} "
                                 f"(closest residual {nr:.3g} m from the previous configuration)")
                    break
                if idx and np.max(np.abs(q_new - q)) > 0.5:
                    c.add(where, f"robot {pr.name!r} jumps to another assembly branch near {co.name} = {t:.6g} "
                                 "(the closure passes through or near a singular configuration)")
                    break
                _, J = at(q_new)
                scale = float(np.prod(np.linalg.norm(J, axis=0))) or 1.0
                if abs(float(np.linalg.det(J))) / scale < SINGULAR_TOL:
                    c.add(where, f"singular closure Jacobian (Z = dq/dθ undefined) for robot {pr.name!r} at "
                                 f"{co.name} = {t:.6g}: |det| / scale = {abs(float(np.linalg.det(J))) / scale:.2e}")
                    break
                bad = _within_limits(_wrap_into(q_new, pr.robot), pr.robot)
                if bad is not None:
                    c.add(where, f"robot {pr.name!r} needs {pr.robot.coordinates[bad].name} = "
                                 f"{_wrap_into(q_new, pr.robot)[bad]:.4g} outside its limits at {co.name} = {t:.6g}")
                    break
                q = q_new
                qs.append(q_new)
            else:
                grid[(pr.name, co.name)] = np.array(qs)
    mech.samples = grid


#: samples per in-plane coordinate of the plane-contact scan (a serpentine PLANE_SAMPLES² grid)
PLANE_SAMPLES = 41


def _scan_plane(mech: Mechanism, k: ContourData, path: str, c: _Collector, grid: dict):
    """The reachability / singular-Z / branch / joint-limit scan of a plane contact over the declared
    σ box: a serpentine grid of PLANE_SAMPLES² points (continuation: each sample seeds the next).
    Stores ``grid["plane:<name>"] = (σ points (N² × 2), q (N² × n))`` for seeding solve_q."""
    c1, c2 = mech.coordinates[k.coordinate], mech.coordinates[k.coordinate2]
    s1 = np.linspace(*c1.range, PLANE_SAMPLES)
    s2 = np.linspace(*c2.range, PLANE_SAMPLES)
    pts = [(a, b) for i, a in enumerate(s1) for b in (s2 if i % 2 == 0 else s2[::-1])]
    g = k.grip
    pr = mech.robots[g.robot]
    at = grip_functions(mech, g)
    where = f"{path}.grip"
    q = pr.q_seed.copy()
    qs = []
    step = max((c1.range[1] - c1.range[0]), (c2.range[1] - c2.range[0])) / (PLANE_SAMPLES - 1)
    for idx, (a, b) in enumerate(pts):
        target = plane_point(k, a, b)
        at_txt = f"{c1.name} = {a:.6g}, {c2.name} = {b:.6g}"

        def res(qq, target=target):
            p, J = at(qq)
            return p - target, J
        q_new, ok, nr = newton(res, q)
        if not ok and idx == 0:
            for sd in np.random.default_rng(0).uniform(-math.pi, math.pi, (40, pr.robot.n)):
                q_new, ok, nr = newton(res, sd)
                if ok:
                    break
        if not ok:
            c.add(where, f"robot {pr.name!r} cannot reach the plane point at {at_txt} (closest residual "
                         f"{nr:.3g} m from the previous configuration)")
            return
        if idx and np.max(np.abs(q_new - q)) > max(0.5, 20 * step):
            c.add(where, f"robot {pr.name!r} jumps to another assembly branch near {at_txt} (the closure "
                         "passes through or near a singular configuration)")
            return
        _, J = at(q_new)
        scale = float(np.prod(np.linalg.norm(J, axis=0))) or 1.0
        det = abs(float(np.linalg.det(J)))
        if det / scale < SINGULAR_TOL:
            c.add(where, f"singular closure Jacobian (Z = dq/dθ undefined) for robot {pr.name!r} at {at_txt}: "
                         f"|det| / scale = {det / scale:.2e}")
            return
        bad = _within_limits(_wrap_into(q_new, pr.robot), pr.robot)
        if bad is not None:
            c.add(where, f"robot {pr.name!r} needs {pr.robot.coordinates[bad].name} = "
                         f"{_wrap_into(q_new, pr.robot)[bad]:.4g} outside its limits at {at_txt}")
            return
        q = q_new
        qs.append(q_new)
    grid[c1.name], grid[c2.name] = s1, s2
    grid[f"plane:{k.name}"] = (np.array(pts), np.array(qs))


# ----------------------------------------------------------------------------- entry points


def load(path: str | Path) -> Mechanism:
    """Load and validate a mechanism file."""
    p = Path(path)
    doc = load_yaml(read_text(p), p.name)
    return validate(doc, str(p))


def is_mechanism_document(path: str | Path) -> bool:
    """True if the YAML file at ``path`` is a mechanism document (a top-level ``robots`` list and
    no ``bodies``/``urdf``), so that ``roboadapt check`` can dispatch on it.  Unreadable or
    non-YAML files are not mechanisms (the robot loader then reports them)."""
    try:
        doc = load_yaml(read_text(Path(path)), Path(path).name)
    except DescriptionError:
        return False
    return isinstance(doc, dict) and "robots" in doc and "bodies" not in doc and "urdf" not in doc
