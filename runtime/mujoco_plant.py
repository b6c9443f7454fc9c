"""MuJoCo as the plant: a physics engine that nobody here wrote simulates the robot.

The generated C plant (:mod:`roboadapt.codegen.plant_c`) integrates the controller's own
model. To test a controller against dynamics it does not share, :func:`mjcf` builds a MuJoCo
model (MJCF) of the same description from its *physical* data — the kinematic tree, the joint
axes, and each body's mass, centre of mass and inertia — and :class:`MujocoPlant` steps it
with the same interface as :class:`roboadapt.runtime.binding.Plant`. MuJoCo then forms its own
mass matrix, bias forces and, for closed chains, constraint forces.

How a description becomes MJCF (decisions):

* Each body's chain of elementary transforms (URDF origin, DH row) must hold at most one
  variable transform (a rotation about, or a translation along, an axis by its ``position``
  expression). The MJCF body frame sits at the constant transforms before it, the joint
  (hinge or slide) turns about / slides along the axis through that frame's origin, and the
  constant transforms after it are folded into the body's inertial frame and its children.
* A joint whose position is ``q_i + c`` is the **actuated joint** of coordinate q_i (the
  first such joint in tree order): the motor of q_i drives it, and the description's
  friction of q_i acts on it. The generalized force on q_i is then exactly the motor torque
  (virtual work: δφ = δq_i on that joint).
* A joint whose position is ``a q_i + c`` (one coordinate, any a) is coupled to the
  actuated joint of q_i by a joint equality constraint. A joint whose position mixes several
  coordinates (the four-bar's coupler, ``q1 − q2 − π``) is left **free**: the description's
  loop constraints, as MuJoCo ``connect`` equalities between two sites, close the chain, and
  MuJoCo computes the constraint forces. A free joint in a robot without loops has nothing
  to hold it and is refused. Non-affine joint relations are refused.
* Inertia: from the plant's standard parameters π (so payloads and true-parameter overrides
  of the scenario are included): mass m, centre of mass c = (m c)/m and the inertia about the
  centre of mass I_c = I_o − m(cᵀc·E − c cᵀ). A planar description has only I_zz; the MJCF body
  gets I_xx = I_yy = I_zz about its centre of mass, which the in-plane motion does not feel.
* Friction: viscous f_v becomes MuJoCo joint ``damping``; Coulomb f_c becomes MuJoCo's dry
  friction ``frictionloss``, a constraint that also holds a joint at rest (stiction) — a
  different, more physical model than the generated plant's f_c·sgn(q̇), so runs with
  Coulomb friction are not expected to agree with the generated plant to integration accuracy.
* Actuators: one ``motor`` per coordinate (gear 1), control limited to ±τ_max when the
  scenario saturates, with MuJoCo's first-order ``filter`` dynamics of time constant 1/ω_a
  when the scenario has an actuator bandwidth ω_a: the same sat-then-lag model as the
  generated plant.
* Integration: MuJoCo's RK4 with step T/nsub; no contacts (the model has no geometry that
  collides).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import sympy as sp

from roboadapt.symbolic import expressions as ex
from roboadapt.symbolic.description import DescriptionError, Robot
from roboadapt.symbolic.kinematics import SYMPY_FUNCS, sympy_constants

#: stiffness of MuJoCo's loop-closure constraints: solref time constant (s) and damping ratio.
#: MuJoCo needs the time constant to be at least two integration steps; see MujocoPlant.
LOOP_SOLREF = (0.001, 1.0)
#: impedance of those constraints (MuJoCo's solimp: d0, d_width, width): d close to 1 makes the
#: constraint nearly hard (MuJoCo's soft constraints satisfy a fraction d of the constraint
#: acceleration instantaneously and let the rest relax with the time constant above)
LOOP_SOLIMP = (0.9999, 0.9999, 0.001)


def _rot(axis, angle: float) -> np.ndarray:
    u = np.asarray(axis, dtype=float)
    u = u / np.linalg.norm(u)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _h(R=None, p=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def _quat(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method: divide by the
    largest of the four squared components, which is never small, so 180° turns are exact)."""
    t = np.trace(R)
    cand = [t, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(cand))
    if k == 0:
        w = math.sqrt(1 + t) / 2
        q = [w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)]
    elif k == 1:
        x = math.sqrt(1 + 2 * R[0, 0] - t) / 2
        q = [(R[2, 1] - R[1, 2]) / (4 * x), x, (R[0, 1] + R[1, 0]) / (4 * x), (R[0, 2] + R[2, 0]) / (4 * x)]
    elif k == 2:
        y = math.sqrt(1 + 2 * R[1, 1] - t) / 2
        q = [(R[0, 2] - R[2, 0]) / (4 * y), (R[0, 1] + R[1, 0]) / (4 * y), y, (R[1, 2] + R[2, 1]) / (4 * y)]
    else:
        z = math.sqrt(1 + 2 * R[2, 2] - t) / 2
        q = [(R[1, 0] - R[0, 1]) / (4 * z), (R[0, 2] + R[2, 0]) / (4 * z), (R[1, 2] + R[2, 1]) / (4 * z), z]
    q = np.array(q)
    return q / np.linalg.norm(q)


def _fmt(v) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(v))


def mjcf_root(name: str, gravity, timestep: float):
    """The MJCF document every roboadapt plant starts from: radians, MuJoCo's RK4 at ``timestep``,
    ``gravity``, and no collisions (geoms never collide). Returns (root, worldbody)."""
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep=repr(float(timestep)), integrator="RK4", gravity=_fmt(gravity))
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", contype="0", conaffinity="0")
    return root, ET.SubElement(root, "worldbody")


class _Joint:
    """One MJCF joint: its position as φ = Σ coeffs[i] q_i + offset."""

    def __init__(self, name, kind, axis, coeffs, offset):
        self.name, self.kind, self.axis = name, kind, axis
        self.coeffs, self.offset = coeffs, offset


def _affine(node, env, qsyms, path):
    expr = sp.expand(ex.evaluate(node, env, SYMPY_FUNCS, sp.Rational))
    coeffs = [expr.diff(s) for s in qsyms]
    if not all(c.is_number for c in coeffs):
        raise DescriptionError([(path, "the MuJoCo plant needs joint positions affine in the coordinates")])
    offset = expr.subs({s: 0 for s in qsyms})
    return np.array([float(c) for c in coeffs]), float(offset)


def mjcf(robot: Robot, pi, names, tau_max=None, actuator_bandwidth: float = 0.0,
         viscous=None, coulomb=None, timestep: float = 1e-3):
    """The MJCF text of ``robot`` with standard parameters ``pi`` (names ``names``; ``pi=None``:
    the structure only, with placeholder inertias, to validate a description for this plant),
    the list of joints (with their coordinate maps) and the actuated joint of each coordinate.

    ``viscous``/``coulomb``: extra (unmodelled) friction per coordinate, added to the
    description's own f_v, f_c in π. ``tau_max``: saturation per coordinate (≤ 0: none).
    """
    n = robot.n
    env = sympy_constants(robot)
    qsyms = [sp.Symbol(c) for c in robot.coordinate_names]
    env_q = {**env, **dict(zip(robot.coordinate_names, qsyms))}
    if pi is None:   # structure only (validation): unit masses, small inertias
        class _Unit(dict):
            def __missing__(self, key):
                return 1.0 if key.startswith("m_") else (0.01 if key[:3] in ("Ixx", "Iyy", "Izz") else 0.0)
        val = _Unit()
    else:
        val = {nm: float(v) for nm, v in zip(names, pi)}

    def num(node):
        return float(ex.evaluate(node, env, SYMPY_FUNCS, sp.Rational))

    root, world = mjcf_root(robot.name, robot.gravity, timestep)
    elem = {"base": world}
    suffix = {"base": np.eye(4)}       # roboadapt body frame = MJCF body frame · suffix
    joints: list[_Joint] = []
    actuated: dict[int, _Joint] = {}
    coupled: list[tuple[_Joint, _Joint]] = []
    free: list[_Joint] = []
    for bi, body in enumerate(robot.bodies):
        path = body.path or f"bodies[{bi}]"
        pre, post, var = np.eye(4), np.eye(4), None
        for t in body.transforms:
            if t.kind == "xyz":
                T = _h(p=[num(v) for v in t.values])
            elif t.kind == "rpy":
                r, p_, y = (num(v) for v in t.values)
                T = _h(R=_rot((0, 0, 1), y) @ _rot((0, 1, 0), p_) @ _rot((1, 0, 0), r))
            else:
                axis, node = t.values
                coeffs, offset = _affine(node, env_q, qsyms, f"{path}.joint.position")
                if not coeffs.any():     # a constant angle or offset
                    T = (_h(R=_rot(axis, offset)) if t.kind == "rot"
                         else _h(p=offset * np.asarray(axis, float) / np.linalg.norm(axis)))
                else:
                    if var is not None:
                        raise DescriptionError([(path, "the MuJoCo plant needs at most one moving joint "
                                                       "per body")])
                    var = _Joint(f"j_{body.name}", "hinge" if t.kind == "rot" else "slide",
                                 np.asarray(axis, float) / np.linalg.norm(axis), coeffs, offset)
                    continue
            if var is None:
                pre = pre @ T
            else:
                post = post @ T
        place = suffix[body.parent] @ pre
        b = ET.SubElement(elem[body.parent], "body", name=body.name, pos=_fmt(place[:3, 3]),
                          quat=_fmt(_quat(place[:3, :3])))
        if var is not None:
            ET.SubElement(b, "joint", name=var.name, type=var.kind, axis=_fmt(var.axis), pos="0 0 0",
                          limited="false")
            joints.append(var)
            nz = np.flatnonzero(var.coeffs)
            if len(nz) == 1 and var.coeffs[nz[0]] == 1.0 and nz[0] not in actuated:
                actuated[int(nz[0])] = var
            elif len(nz) == 1:
                coupled.append((var, None))
            else:
                free.append(var)
        # inertia from π, in the roboadapt body frame, then moved into the MJCF frame by `post`
        m = val[f"m_{body.name}"]
        if robot.planar:
            c = np.array([val[f"mx_{body.name}"], val[f"my_{body.name}"], 0.0]) / m
            izz = val[f"Izz_{body.name}"] - m * (c[0] ** 2 + c[1] ** 2)
            Ic = np.diag([izz, izz, izz])
        else:
            c = np.array([val[f"m{a}_{body.name}"] for a in "xyz"]) / m
            g = lambda k: val[f"I{k}_{body.name}"]  # noqa: E731
            Io = np.array([[g("xx"), g("xy"), g("xz")], [g("xy"), g("yy"), g("yz")], [g("xz"), g("yz"), g("zz")]])
            Ic = Io - m * (c @ c * np.eye(3) - np.outer(c, c))
        Rp = post[:3, :3]
        Im = Rp @ Ic @ Rp.T
        ET.SubElement(b, "inertial", pos=_fmt(post[:3, :3] @ c + post[:3, 3]), mass=repr(m),
                      fullinertia=_fmt([Im[0, 0], Im[1, 1], Im[2, 2], Im[0, 1], Im[0, 2], Im[1, 2]]))
        elem[body.name], suffix[body.name] = b, post
    missing = [robot.coordinate_names[i] for i in range(n) if i not in actuated]
    if missing:
        raise DescriptionError([("plant.engine", f"mujoco: no joint of position '{c} + constant' carries "
                                                 f"coordinate {c}") for c in missing])
    if free and not robot.loops:
        raise DescriptionError([("plant.engine", f"mujoco: joint of body {j.name[2:]} mixes coordinates and "
                                                 "no loop constraint closes the chain") for j in free])
    # loop closures: a site on each body, a connect equality between the sites
    eq = ET.SubElement(root, "equality")
    for k, lp in enumerate(robot.loops):
        sites = []
        for side, (bname, point) in enumerate(((lp.body_a, lp.point_a), (lp.body_b, lp.point_b))):
            S = suffix[bname]
            p = S[:3, :3] @ np.array([num(v) for v in point]) + S[:3, 3]
            nm = f"loop{k}_{'ab'[side]}"
            ET.SubElement(elem[bname], "site", name=nm, pos=_fmt(p))
            sites.append(nm)
        ET.SubElement(eq, "connect", name=lp.name, site1=sites[0], site2=sites[1],
                      solref=_fmt(LOOP_SOLREF), solimp=_fmt(LOOP_SOLIMP))
    for j, _ in coupled:
        i = int(np.flatnonzero(j.coeffs)[0])
        act = actuated[i]
        a = j.coeffs[i]
        # φ_j = a q_i + c_j and φ_act = q_i + c_act  ⇒  φ_j = (c_j − a c_act) + a φ_act
        ET.SubElement(eq, "joint", joint1=j.name, joint2=act.name,
                      polycoef=_fmt([j.offset - a * act.offset, a, 0, 0, 0]), solref=_fmt(LOOP_SOLREF),
                      solimp=_fmt(LOOP_SOLIMP))
    if not len(eq):
        root.remove(eq)
    fv = np.array([val.get(f"fv_{c}", 0.0) if pi is not None else 0.0 for c in robot.coordinate_names]) + (
        0.0 if viscous is None else np.asarray(viscous, float))
    fc = np.array([val.get(f"fc_{c}", 0.0) if pi is not None else 0.0 for c in robot.coordinate_names]) + (
        0.0 if coulomb is None else np.asarray(coulomb, float))
    for i, j in actuated.items():
        node = root.find(f".//joint[@name='{j.name}']")
        if fv[i] > 0:
            node.set("damping", repr(float(fv[i])))
        if fc[i] > 0:
            node.set("frictionloss", repr(float(fc[i])))
    act = ET.SubElement(root, "actuator")
    for i in range(n):
        attrs = {"name": f"motor_{robot.coordinate_names[i]}", "joint": actuated[i].name, "gear": "1"}
        if tau_max is not None and tau_max[i] > 0:
            attrs["ctrlrange"] = _fmt([-tau_max[i], tau_max[i]])
        if actuator_bandwidth > 0:
            ET.SubElement(act, "general", dyntype="filter", dynprm=_fmt([1.0 / actuator_bandwidth]),
                          gainprm="1", biasprm="0", **attrs)
        else:
            ET.SubElement(act, "motor", **attrs)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode"), joints, actuated


def engine_problems(robot: Robot, step: float | None = None) -> list[tuple[str, str]]:
    """Why ``plant: {engine: mujoco}`` cannot simulate ``robot`` with integration step ``step``
    (empty: it can)."""
    if robot.loops and step is not None and 2 * step > LOOP_SOLREF[0]:
        return [("rates.plant_substeps", f"mujoco: the step {step:g} s is too long for the loop constraints' "
                                         f"time constant {LOOP_SOLREF[0]:g} s; use at least "
                                         f"{math.ceil(2 * step / LOOP_SOLREF[0] * 1.000001)}× the substeps")]
    try:
        import mujoco  # noqa: F401  (installed?)
    except ImportError:
        return [("plant.engine", "mujoco is not installed (pip install 'roboadapt[mujoco]')")]
    try:
        mjcf(robot, None, None)
    except DescriptionError as err:
        return list(err.problems)
    return []


class MujocoPlant:
    """MuJoCo stepping the robot, with the interface of :class:`roboadapt.runtime.binding.Plant`.

    ``q``, ``qd``: the coordinates read from the actuated joints; ``tau_delivered``: what the
    motors apply (the filter state with actuator dynamics, else the saturated command).
    ``constraint_violation``: the largest loop-closure residual (m) seen so far.
    """

    def __init__(self, robot: Robot, pi, names, viscous=None, coulomb=None, tau_max=None,
                 actuator_bandwidth=0.0, q0=None, qd0=None, timestep: float = 1e-3):
        import mujoco

        self.mj = mujoco
        self.robot, self.n = robot, robot.n
        self.tau_max = np.zeros(self.n) if tau_max is None else np.asarray(tau_max, float)
        self.bandwidth = float(actuator_bandwidth or 0.0)
        self.xml, joints, actuated = mjcf(robot, pi, names, self.tau_max, self.bandwidth, viscous, coulomb,
                                          timestep)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self._qadr = [int(self.model.joint(j.name).qposadr[0]) for j in joints]
        self._vadr = [int(self.model.joint(j.name).dofadr[0]) for j in joints]
        self._joints = joints
        self._act = [joints.index(actuated[i]) for i in range(self.n)]
        self._offset = np.array([actuated[i].offset for i in range(self.n)])
        self._tau = np.zeros(self.n)
        self.constraint_violation = 0.0
        self.set_state(np.zeros(self.n) if q0 is None else q0, np.zeros(self.n) if qd0 is None else qd0)

    def set_state(self, q, qd):
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        for j, qa, va in zip(self._joints, self._qadr, self._vadr):
            self.data.qpos[qa] = j.coeffs @ q + j.offset
            self.data.qvel[va] = j.coeffs @ qd
        self.mj.mj_forward(self.model, self.data)

    @property
    def q(self):
        return np.array([self.data.qpos[self._qadr[k]] for k in self._act]) - self._offset

    @property
    def qd(self):
        return np.array([self.data.qvel[self._vadr[k]] for k in self._act])

    @property
    def tau_delivered(self):
        return self.data.act.copy() if self.bandwidth > 0 else self._tau.copy()

    def advance(self, tau_cmd, T: float, nsub: int):
        """Hold the commanded torque for T seconds, in nsub MuJoCo RK4 steps."""
        h = T / nsub
        if 2 * h > LOOP_SOLREF[0] and (self.robot.loops or len(self.model.eq_type)):
            raise ValueError(f"mujoco: step {h:g} s too long for the loop constraints' time constant "
                             f"{LOOP_SOLREF[0]:g} s (use more plant_substeps)")
        self.model.opt.timestep = h
        tau = np.asarray(tau_cmd, float)
        sat = np.where(self.tau_max > 0, np.clip(tau, -self.tau_max, self.tau_max), tau)
        self.data.ctrl[:] = tau
        self._tau = sat
        bad = [self.mj.mjtWarning.mjWARN_BADQPOS, self.mj.mjtWarning.mjWARN_BADQVEL,
               self.mj.mjtWarning.mjWARN_BADQACC, self.mj.mjtWarning.mjWARN_BADCTRL]
        for w in bad:
            self.data.warning[int(w)].number = 0
        for _ in range(nsub):
            self.mj.mj_step(self.model, self.data)
        hit = [w.name for w in bad if self.data.warning[int(w)].number > 0]
        if hit:    # MuJoCo resets the state (or drops the control) on these: a divergence, not a run
            raise RuntimeError(f"plant (mujoco): {', '.join(hit)} (MuJoCo reset the state or the control)")
        if self.robot.loops:
            self.constraint_violation = max(self.constraint_violation, self.loop_residual())
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise RuntimeError("plant (mujoco): the state is no longer finite")

    def loop_residual(self) -> float:
        """Largest distance (m) between the two sites of a loop constraint, now."""
        r = 0.0
        for k in range(len(self.robot.loops)):
            a = self.data.site(f"loop{k}_a").xpos
            b = self.data.site(f"loop{k}_b").xpos
            r = max(r, float(np.linalg.norm(a - b)))
        return r

    def accel(self, q, qd, tau):
        """q̈ of the coordinates at (q, q̇) under torque τ (no saturation, no actuator lag),
        evaluated on a scratch copy: the plant's own state is untouched."""
        d = self.mj.MjData(self.model)
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        for j, qa, va in zip(self._joints, self._qadr, self._vadr):
            d.qpos[qa] = j.coeffs @ q + j.offset
            d.qvel[va] = j.coeffs @ qd
        for i, k in enumerate(self._act):
            d.qfrc_applied[self._vadr[k]] = tau[i]
        self.mj.mj_forward(self.model, d)
        return np.array([d.qacc[self._vadr[k]] for k in self._act])

    def mass_matrix(self):
        """MuJoCo's mass matrix reduced to the coordinates, Aᵀ M_φ A with φ = A q + c (the MJCF
        joints' map), at the current state. Loop constraints are not part of it."""
        M = np.zeros((self.model.nv, self.model.nv))
        self.mj.mj_fullM(self.model, self.data, M)
        A = np.zeros((self.model.nv, self.n))
        for j, va in zip(self._joints, self._vadr):
            A[va] = j.coeffs
        return A.T @ M @ A
