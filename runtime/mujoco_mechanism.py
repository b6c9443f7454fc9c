"""MuJoCo as the plant of an integrated mechanism (thesis §8.1): robots + crank + grips.

The controllers of :mod:`roboadapt.runtime.mechanism_control` work on the reduced model in θ
(:mod:`roboadapt.symbolic.integrated`).  This plant is *not* that model: MuJoCo integrates the
full joint state of every robot and of the crank, and enforces the grips as constraints.

How a mechanism document becomes MJCF (decisions):

* **Robots.**  Each robot is built by :func:`roboadapt.runtime.mujoco_plant.mjcf` from its
  physical data and standard parameters π (the description's nominal values unless overridden),
  exactly as the free-motion MuJoCo plant builds it: same joints, same internal loop
  equalities (the four-bar's coupler), same motors (gear 1 on the actuated joint of every
  coordinate).  Its bodies are placed under a body ``<robot>_base`` at the base pose (x, y, yaw)
  of the document; every name (bodies, joints, sites, equalities, actuators) is prefixed by
  ``<robot>_``.  Joint damping / frictionloss carry the robot's friction.
* **Crank.**  A body ``env_<crank>`` at the pivot with a hinge about +z whose angle is θ (the
  body's x axis is the handle direction, as the crank frame of the document).  Its inertia
  about the pivot is I_c (the plant's *true* value, which may differ from the controller's
  nominal), its first moment (m·x_c, m·y_c) is realised by a mass m and a centre of mass
  c = (m·x_c, m·y_c)/m with I_zz about c = I_c − m|c|² (m = 1 kg unless a larger mass is needed
  to keep that positive; on a fixed hinge only I_c and the first moment act).  Viscous friction
  is the hinge ``damping`` (the same model as the controller's f_v θ̇); Coulomb friction is
  MuJoCo's ``frictionloss`` (a dry-friction constraint with stiction: a different model from
  f_c sgn θ̇).
* **Grip** (a revolute joint, position only): a ``connect`` equality between the site
  ``<robot>_grip_<crank>`` on the robot's grip body at the grip point and the site
  ``env_<crank>_handle`` on the crank at (radius, 0, 0).  Both sites lie in the plane z = 0.
  The site on the robot is placed from the controller-independent forward kinematics of the
  compiled MuJoCo model at one consistent configuration (the grip point's world position
  from the description, expressed in the MuJoCo body frame there), so no frame convention of
  the MJCF builder is assumed.
* **Constraint softness.**  MuJoCo's equality constraints are soft.  The grips use the same
  ``solref`` = (0.001 s, 1) and ``solimp`` = (0.9999, 0.9999, 0.001) as the robots' loop
  constraints (:data:`~roboadapt.runtime.mujoco_plant.LOOP_SOLREF`/``LOOP_SOLIMP``): a fraction
  d = 0.9999 of the constraint acceleration is enforced instantaneously, the rest relaxes with
  a critically damped time constant of 1 ms.  The measured violation (distance between the two
  sites) is returned by :meth:`MujocoMechanism.grip_violation` and tracked by ``advance``.
* **Handle force** (:meth:`MujocoMechanism.handle_forces`): from MuJoCo's constraint force
  ``efc_force`` on the three rows of the grip's connect equality.  Those rows are the world
  x, y, z components of the residual p_robot-site − p_handle-site, with Jacobian
  J_robot − J_handle; so ``efc_force`` is the world-frame force *on the robot* at the grip, and
  the force the robot exerts on the crank handle is its negative.  That is what is reported
  (the thesis's sign: Jᵀf = τ − Hq̈ − Cq̇ − g for the arm alone).  Call :meth:`forward` first so
  that ``efc_force`` and ``qacc`` belong to the current state and torque.
* **Integration**: MuJoCo's RK4 with step T/nsub; nsub must make the step at most half the
  constraints' time constant.  No geometry collides.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from roboadapt.runtime.mujoco_plant import LOOP_SOLIMP, LOOP_SOLREF, _fmt, mjcf, mjcf_root
from roboadapt.symbolic.description import float_value
from roboadapt.symbolic.integrated import IntegratedModel
from roboadapt.symbolic.mechanism import grip_functions

_NAME_ATTRS = ("name", "joint", "joint1", "joint2", "site1", "site2", "body1", "body2", "site", "body")


def _prefix(elem: ET.Element, pre: str):
    for e in elem.iter():
        for a in _NAME_ATTRS:
            if a in e.attrib:
                e.set(a, pre + e.get(a))


def env_values(im: IntegratedModel, overrides: dict | None = None) -> dict:
    """The environment's parameters (I_<crank>, mx_, my_, fv_, fc_) by name: nominal values of the
    document, zero where absent, then ``overrides`` (e.g. {"I_crank": 0.08}: the true inertia)."""
    out = {p.name: float(p.nominal) for p in im.env_params}
    for k, v in (overrides or {}).items():
        known = {f"{kind}_{c.name}" for c in im.mech.constraints if c.kind == "crank"
                 for kind in ("I", "mx", "my", "fv", "fc")}
        if k not in known:
            raise ValueError(f"plant parameter {k!r}: not a crank parameter of this mechanism "
                             f"(one of {sorted(known)})")
        out[k] = float(v)
    return out


class MujocoMechanism:
    """MuJoCo stepping a crank mechanism: every robot's full joint state and the crank's angle.

    ``pi``: the plant's stacked standard parameters in ``im.param_names`` order (default: the
    document's nominal values), ``env``: overrides of the crank's parameters (e.g. the true I_c).
    ``tau_max``: per stacked joint, a saturation (≤ 0 or None: none).  ``solimp``: override of
    every equality's impedance (grips and the robots' loops; default LOOP_SOLIMP).
    """

    def __init__(self, im: IntegratedModel, theta0=None, thetad0=None, pi=None, env: dict | None = None,
                 tau_max=None, timestep: float = 5e-4, solimp=None):
        import mujoco

        self.mj, self.im = mujoco, im
        mech = im.mech
        for k in mech.constraints:
            if k.kind != "crank":
                raise ValueError(f"constraints: the MuJoCo mechanism plant handles cranks only ({k.name!r} is a "
                                 f"{k.kind})")
        pi = im.pi_nominal if pi is None else np.asarray(pi, float)
        self.env = env_values(im, env)
        self.n = sum(t.model.n for t in im.terms)
        tau_max = np.zeros(self.n) if tau_max is None else np.asarray(tau_max, float)
        self.tau_max = tau_max
        root, world = mjcf_root(mech.name, mech.gravity, timestep)
        eq = ET.SubElement(root, "equality")
        act = ET.SubElement(root, "actuator")
        self._robot_joints = []     # per robot: (prefixed joint name, coeffs, offset)
        self._actuated = []         # per robot: list of prefixed joint names per coordinate, offsets
        off = 0
        for t, pr in zip(im.terms, mech.robots):
            names = [p.name for p in t.model.params]
            pi_r = pi[off:off + len(names)]
            off += len(names)
            k0 = sum(x.model.n for x in im.terms[:pr.index])
            xml, joints, actuated = mjcf(pr.robot, pi_r, names, tau_max[k0:k0 + t.model.n])
            r = ET.fromstring(xml)
            pre = f"{pr.name}_"
            _prefix(r, pre)
            x, y = (float_value(v, mech.constant_values) for v in pr.xyz[:2])
            yaw = float_value(pr.yaw, mech.constant_values)
            base = ET.SubElement(world, "body", name=f"{pr.name}_base", pos=_fmt([x, y, 0]),
                                 quat=_fmt([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]))
            for child in list(r.find("worldbody")):
                base.append(child)
            if r.find("equality") is not None:
                for child in list(r.find("equality")):
                    eq.append(child)
            for child in list(r.find("actuator")):
                act.append(child)
            self._robot_joints.append([(pre + j.name, j.coeffs, j.offset) for j in joints])
            self._actuated.append([(pre + actuated[i].name, actuated[i].offset) for i in range(t.model.n)])
        self._grips = []            # (crank index, robot index, site names, equality name)
        for ci, k in enumerate(mech.constraints):
            c = np.array([float_value(v, mech.constant_values) for v in k.pivot[:2]])
            rad = float_value(k.radius, mech.constant_values)
            I = self.env.get(f"I_{k.name}", 0.0)
            fm = np.array([self.env.get(f"mx_{k.name}", 0.0), self.env.get(f"my_{k.name}", 0.0)])
            if I <= 0:
                raise ValueError(f"constraints[{ci}].inertia: the MuJoCo plant needs a positive crank inertia")
            m = max(1.0, 2.0 * float(fm @ fm) / I)
            com = fm / m
            izz = I - m * float(com @ com)
            body = ET.SubElement(world, "body", name=f"env_{k.name}", pos=_fmt([c[0], c[1], 0]))
            jn = ET.SubElement(body, "joint", name=f"env_{k.name}", type="hinge", axis="0 0 1", pos="0 0 0",
                               limited="false")
            if self.env.get(f"fv_{k.name}", 0.0) > 0:
                jn.set("damping", repr(self.env[f"fv_{k.name}"]))
            if self.env.get(f"fc_{k.name}", 0.0) > 0:
                jn.set("frictionloss", repr(self.env[f"fc_{k.name}"]))
            ET.SubElement(body, "inertial", pos=_fmt([com[0], com[1], 0]), mass=repr(m),
                          diaginertia=_fmt([izz, izz, izz]))
            ET.SubElement(body, "site", name=f"env_{k.name}_handle", pos=_fmt([rad, 0, 0]))
            for g in k.grips:
                pr = mech.robots[g.robot]
                self._grips.append((ci, g.robot, g, f"{pr.name}_grip_{k.name}", f"env_{k.name}_handle",
                                    f"grip_{pr.name}_{k.name}", f"{pr.name}_{g.body}"))
        # first pass: the robots' body poses at a consistent configuration, to place the grip sites
        th0 = np.array([0.5 * (co.range[0] + co.range[1]) for co in mech.coordinates]) if theta0 is None else \
            np.atleast_1d(np.asarray(theta0, float))
        q0 = im.solve_q(th0)
        model0 = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
        data0 = mujoco.MjData(model0)
        self._write_state(model0, data0, q0, np.zeros(self.n), th0, np.zeros(im.n1))
        mujoco.mj_kinematics(model0, data0)
        offs = self._offsets()
        for ci, ri, g, s_robot, s_handle, eq_name, body_name in self._grips:
            p = grip_functions(mech, g)(q0[offs[ri]:offs[ri + 1]])[0]
            bid = model0.body(body_name).id
            R = data0.xmat[bid].reshape(3, 3)
            local = R.T @ (np.array([p[0], p[1], 0.0]) - data0.xpos[bid])
            node = root.find(f".//body[@name='{body_name}']")
            ET.SubElement(node, "site", name=s_robot, pos=_fmt(local))
            ET.SubElement(eq, "connect", name=eq_name, site1=s_robot, site2=s_handle, solref=_fmt(LOOP_SOLREF),
                          solimp=_fmt(LOOP_SOLIMP))
        if solimp is not None:      # a different impedance for every equality (to show the softness's effect)
            for e in eq:
                e.set("solimp", _fmt(solimp))
        ET.indent(root)
        self.xml = ET.tostring(root, encoding="unicode")
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self._eq_ids = [self.model.equality(gr[5]).id for gr in self._grips]
        self._ctrl_idx = [self.model.actuator(f"{pr.name}_motor_{c.name}").id
                          for pr in mech.robots for c in pr.robot.coordinates]
        self.max_violation = 0.0
        self.set_state(th0, np.zeros(im.n1) if thetad0 is None else thetad0, q=q0)

    # ------------------------------------------------------------------ state
    def _offsets(self):
        return np.cumsum([0] + [t.model.n for t in self.im.terms])

    def _write_state(self, model, data, q, qd, th, thd):
        offs = self._offsets()
        for ri, joints in enumerate(self._robot_joints):
            qi, qdi = q[offs[ri]:offs[ri + 1]], qd[offs[ri]:offs[ri + 1]]
            for name, coeffs, offset in joints:
                j = model.joint(name)
                data.qpos[j.qposadr[0]] = coeffs @ qi + offset
                data.qvel[j.dofadr[0]] = coeffs @ qdi
        for co, k in ((co, self.im.mech.constraints[co.constraint]) for co in self.im.mech.coordinates):
            j = model.joint(f"env_{k.name}")
            ci = self.im.mech.coordinates.index(co)
            data.qpos[j.qposadr[0]] = th[ci]
            data.qvel[j.dofadr[0]] = thd[ci]

    def set_state(self, theta, thetad, q=None):
        """A consistent state: q = Q(θ) (eq. 8-1, by Newton, or the given q), q̇ = Zθ̇ (eq. 8-2)."""
        th = np.atleast_1d(np.asarray(theta, float))
        thd = np.atleast_1d(np.asarray(thetad, float))
        q = self.im.solve_q(th) if q is None else np.asarray(q, float)
        Z = np.array(self.im.function("Z")(q, th)).reshape(self.n, self.im.n1)
        self._write_state(self.model, self.data, q, Z @ thd, th, thd)
        self.data.ctrl[:] = 0.0
        self.mj.mj_forward(self.model, self.data)

    def _addresses(self):
        if not hasattr(self, "_adr"):
            jq = [self.model.joint(name) for joints in self._actuated for name, _ in joints]
            je = [self.model.joint(f"env_{self.im.mech.constraints[co.constraint].name}")
                  for co in self.im.mech.coordinates]
            self._adr = (np.array([int(j.qposadr[0]) for j in jq]), np.array([int(j.dofadr[0]) for j in jq]),
                         np.array([off for joints in self._actuated for _, off in joints]),
                         np.array([int(j.qposadr[0]) for j in je]), np.array([int(j.dofadr[0]) for j in je]))
        return self._adr

    def _read(self, field):
        qa, va, off, _, _ = self._addresses()
        if field == "qpos":
            return self.data.qpos[qa] - off
        return np.array(getattr(self.data, field)[va])

    def _read_env(self, field):
        _, _, _, qa, va = self._addresses()
        return np.array(self.data.qpos[qa] if field == "qpos" else getattr(self.data, field)[va])

    @property
    def q(self):
        """Joint positions of every robot, stacked as the integrated model's q (what encoders measure)."""
        return self._read("qpos")

    @property
    def qd(self):
        return self._read("qvel")

    @property
    def qdd(self):
        """Joint accelerations (MuJoCo's qacc of the last :meth:`forward` or step)."""
        return self._read("qacc")

    @property
    def theta(self):
        """The crank hinges' angles (the plant's own θ, not seen by the controller)."""
        return self._read_env("qpos")

    @property
    def thetad(self):
        return self._read_env("qvel")

    @property
    def thetadd(self):
        return self._read_env("qacc")

    # ------------------------------------------------------------------ stepping
    def _apply(self, tau):
        tau = np.asarray(tau, float)
        if tau.shape != (self.n,):
            raise ValueError(f"tau: expected {self.n} joint torques, got shape {tau.shape}")
        for i, a in enumerate(self._ctrl_idx):
            self.data.ctrl[a] = tau[i]

    def forward(self, tau):
        """Apply τ and evaluate MuJoCo's dynamics at the current state (no time advance): qacc,
        efc_force and the handle forces then belong to (state, τ)."""
        self._apply(tau)
        self.mj.mj_forward(self.model, self.data)

    def advance(self, tau, T: float, nsub: int):
        """Hold τ (zero-order hold) for T seconds in nsub RK4 steps; tracks the grip violation."""
        h = T / nsub
        if 2 * h > LOOP_SOLREF[0] + 1e-15:
            raise ValueError(f"mujoco: step {h:g} s too long for the constraints' time constant "
                             f"{LOOP_SOLREF[0]:g} s (use more substeps)")
        self.model.opt.timestep = h
        self._apply(tau)
        for _ in range(nsub):
            self.mj.mj_step(self.model, self.data)
            self.max_violation = max(self.max_violation, self.grip_violation())
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise RuntimeError("plant (mujoco mechanism): the state is no longer finite")

    # ------------------------------------------------------------------ measurements
    def grip_violation(self) -> float:
        """Largest distance (m) between a robot's grip site and the crank's handle site, now."""
        r = 0.0
        for gr in self._grips:
            r = max(r, float(np.linalg.norm(self.data.site(gr[3]).xpos - self.data.site(gr[4]).xpos)))
        return r

    def loop_violation(self) -> float:
        """Largest residual (m) of the robots' own loop constraints (e.g. the four-bar's coupler pin)."""
        r = 0.0
        for pr in self.im.mech.robots:
            for k in range(len(pr.robot.loops)):
                a = self.data.site(f"{pr.name}_loop{k}_a").xpos
                b = self.data.site(f"{pr.name}_loop{k}_b").xpos
                r = max(r, float(np.linalg.norm(a - b)))
        return r

    def handle_forces(self) -> list[np.ndarray]:
        """Per grip (document order), the world-frame force (N, x y z) the robot exerts on the crank
        handle: minus ``efc_force`` of the grip's connect rows (see the module docstring)."""
        d = self.data
        out = []
        for eid in self._eq_ids:
            rows = [i for i in range(d.nefc) if d.efc_type[i] == self.mj.mjtConstraint.mjCNSTR_EQUALITY
                    and d.efc_id[i] == eid]
            out.append(-np.array(d.efc_force[rows]) if len(rows) == 3 else np.full(3, np.nan))
        return out

    def grip_rows(self, k: int = 0):
        """(efc_J rows, efc_force rows) of grip k's connect equality (for checks of the convention)."""
        d = self.data
        rows = [i for i in range(d.nefc) if d.efc_type[i] == self.mj.mjtConstraint.mjCNSTR_EQUALITY
                and d.efc_id[i] == self._eq_ids[k]]
        J = np.array(d.efc_J).reshape(d.nefc, self.model.nv)[rows] if d.nefc else np.zeros((0, self.model.nv))
        return J, np.array(d.efc_force[rows])
