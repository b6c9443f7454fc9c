"""MuJoCo as the plant of contour following (thesis §8.4.3): the robot and a rigid unilateral wall.

The controller (:mod:`roboadapt.runtime.contour_control`) assumes a rigid contact and the
robot's own model.  This plant is neither: MuJoCo integrates the robot's full joint state (built
by :func:`roboadapt.runtime.mujoco_plant.mjcf` from the physical data, as every roboadapt MuJoCo
plant) and enforces the wall as a soft unilateral constraint that can open (contact loss) and
close (impacts).  Decisions:

* **Tip.**  A sphere geom of radius ρ (default 5 mm) centred on the grip point, plus a site there.
  Both are placed from MuJoCo's own forward kinematics at one configuration (as the crank grips).
* **Line.**  A MuJoCo ``plane`` whose normal lies in the x-y plane (pointing into free space) and
  whose surface is the line shifted by ρ into the wall, so that sphere-plane contact (exact,
  analytic in MuJoCo) starts exactly when the grip point reaches the line.  Coulomb friction μ of
  the document, elliptic friction cone (``cone="elliptic"``: |f_t| ≤ μ f_n, the thesis's model,
  rather than MuJoCo's default pyramid), ``condim`` 3.
* **Circle** (a curve whose curvature is constant: checked on 64 points).  MuJoCo collides convex
  primitives only; the inside of a ring is concave, and a chain of capsules or boxes would replace
  the circle by chords (a sagitta error of R(1 − cos(π/N)) and double contacts with different
  normals where two segments meet).  We use an exact unilateral constraint instead: a spatial
  tendon from a site at the centre to the tip site, with the limit |p − c| ≤ R (inside of the
  ring) or ≥ R (outside).  A MuJoCo tendon limit is a unilateral constraint with the same
  solref/solimp impedance as a contact and the same open/close behaviour, but it has no
  tangential friction: a curved contour with friction is refused (``friction``: not supported
  by this plant).  Other curves are refused.
* **Stiffness.**  ``solref`` = (t_c, ζ) = (1 ms, 1) by default and ``solimp`` = (0.95, 0.99,
  1 mm) (the impedance d rises from 0.95 to 0.99 over the first millimetre of penetration).
  A resting contact under a normal force f settles at the penetration where the soft constraint's
  reference acceleration balances its regularization, δ = R f / k with R = (1 − d)/d · A
  (A = J H⁻¹Jᵀ along the normal, the inverse of the effective mass m_eff) and k = d/(d_w² t_c² ζ²):
  about 1e-8 to 1e-6 m for the 4–8 N of the studies, measured and reported.  Why not d closer to 1:
  MuJoCo enforces a contact at the velocity level (J q̈ = a_ref, without the J̇q̇ term a rigid
  model has), so while the tip slides the curvature of its motion acts on the contact as a small
  persistent disturbance that the contact's spring absorbs; with d = 0.99 at zero penetration the
  resting penetration (≈ 1.5e-8 m) is of the order of that drift and the plane contact "breathes"
  (nanometre separations, measured: 8 in 1 s on the line, and force errors of 3e-2 N at
  re-contact); with d = 0.95 it is 5× deeper and the force agrees to 7e-5 N.  The force error against a rigid model is
  bounded per sample by m_eff(k|δ| + b|δ̇|) + (1 − d)f (the reference acceleration the soft
  constraint admits, plus the fraction of the rigid force it lets through); ``run_contour``
  reports that bound with the force.  A damping ratio ζ < 1 makes impacts bounce: the restitution
  of the linear spring-damper is about exp(−πζ/√(1 − ζ²)); the bounce study uses it.
* **Friction** (line with μ > 0).  MuJoCo's contact is a convex (velocity-level) model: in a
  sliding contact the force sits on the cone's boundary and the solver's optimality condition puts
  the constraint residual in the *dual* cone, so the normal row's residual acceleration is μ times
  the friction rows' residual.  That residual is the friction rows' failure to reach their
  reference acceleration −b_f v_t; with MuJoCo's default b_f is the contact's own b = 2/(d t_c)
  ≈ 2100 1/s, so sliding at v_t = 0.2 m/s gives a ≈ 42 m/s² *separating* acceleration and a
  normal force far above the rigid one (measured at one sliding state: 26.3 N where the rigid model
  and the controller have 4.8 N), the tip leaves the wall and the contact chatters (opens 54 times
  in 0.6 s).  The cone type (elliptic or pyramidal), condim, impratio, noslip, the solver and its
  iterations/tolerance, the substep and the sample rate leave this unchanged (measured,
  docs/contour-control.md).  The only handle is the friction rows' own reference
  (``solreffriction`` of an explicit contact ``pair``): b_f = 2/(d t_f) makes the spurious normal
  force about m_n μ b_f |v_t| (m_n the effective mass along the normal), but also the time in which
  static friction removes a slip (≈ t_f/2: below the cone the tip creeps instead of sticking).
  There is no setting with both Coulomb's exact sticking and no normal artefact.  We choose
  t_f = 0.5 s, ζ = 1 (``CONTACT_SOLREFFRICTION``): the artefact at the studies' 0.2 m/s is below
  1 % of ε (0.1 · 0.5 kg · 4 1/s · 0.2 m/s ≈ 0.04 N) and a slip dies out in about 0.25 s;
  ``solreffriction=None`` restores MuJoCo's default.  The friction force stays at the cone's
  boundary |f_t| = μ f_n while sliding (measured).
* **Integration.**  RK4 at T/nsub, with nsub making the step at most t_c/2.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from roboadapt.runtime.contour_control import ContourConfigError, ContourController, ContourModel
from roboadapt.runtime.mujoco_plant import _fmt, mjcf, mjcf_root

#: default contact impedance (see the module docstring)
CONTACT_SOLREF = (0.001, 1.0)
CONTACT_SOLIMP = (0.95, 0.99, 0.001)
#: the friction rows' own reference (time constant t_f, damping ratio) on a frictional line; ``None`` in
#: the constructor gives MuJoCo's default (the friction rows use ``solref``): module docstring, "Friction"
CONTACT_SOLREFFRICTION = (0.5, 1.0)


def circle_of(cm: ContourModel, samples: int = 64):
    """(centre, radius) when the contour is a circle (constant curvature, fixed centre), else None."""
    grid = np.linspace(cm.range[0], cm.range[1], samples)
    cs, Rs = [], []
    for s in grid:
        r, d1, d2 = (np.array(v).ravel() for v in cm.geo(s))
        sp = float(np.linalg.norm(d1))
        kappa = (d1[0] * d2[1] - d1[1] * d2[0]) / sp ** 3
        if abs(kappa) < 1e-12:
            return None
        nl = np.array([-d1[1], d1[0]]) / sp          # left normal
        cs.append(r + nl / kappa)
        Rs.append(1.0 / abs(kappa))
    cs, Rs = np.array(cs), np.array(Rs)
    scale = max(1.0, float(np.abs(cs).max()))
    if np.ptp(Rs) > 1e-9 * Rs.mean() or np.ptp(cs, axis=0).max() > 1e-9 * scale:
        return None
    return cs.mean(axis=0), float(Rs.mean())



def checked_solreffriction(value):
    """``None`` or a (time constant, damping ratio) pair of positive finite numbers, else ValueError."""
    out = None if value is None else tuple(float(v) for v in value)
    if out is not None and (len(out) != 2 or not all(math.isfinite(v) and v > 0 for v in out)):
        raise ValueError(f"solreffriction: expected (time constant, damping ratio), both positive, got {value!r}")
    return out


def friction_pair(root, mu: float, solreffriction, imp: dict) -> None:
    """Give the ``tip``–``wall`` contact of the MJCF ``root`` its friction rows' own reference
    ``solreffriction`` (module docstring, *Friction*): MuJoCo has ``solreffriction`` on explicit
    contact pairs only, so the pair is added and the two geoms stop colliding by their bits (the
    contact is not doubled).  Nothing is changed without friction or with ``solreffriction=None``."""
    if solreffriction is None or mu <= 0:
        return
    root.find(".//geom[@name='tip']").set("contype", "0")
    root.find(".//geom[@name='wall']").set("conaffinity", "0")
    contact = root.find("contact")
    if contact is None:
        contact = ET.SubElement(root, "contact")
    ET.SubElement(contact, "pair", geom1="tip", geom2="wall", condim="3",
                  friction=_fmt([mu, mu, 0.005, 0.0001, 0.0001]), solreffriction=_fmt(solreffriction), **imp)

class MujocoContour:
    """MuJoCo stepping a robot whose grip point meets a rigid unilateral contour (module docstring).

    ``pi``: the plant's true standard parameters (default nominal); ``mu``: the wall's friction
    (default: the document's); ``solref``/``solimp``: the contact impedance; ``tip_radius``: ρ;
    ``solreffriction``: the friction rows' reference (t_f, ζ) on a frictional line, default
    :data:`CONTACT_SOLREFFRICTION`, ``None`` for MuJoCo's default (module docstring, "Friction")."""

    def __init__(self, cm: ContourModel, pi=None, mu=None, solref=CONTACT_SOLREF, solimp=CONTACT_SOLIMP,
                 timestep: float = 5e-4, tip_radius: float = 0.005, q_ref=None,
                 solreffriction=CONTACT_SOLREFFRICTION):
        im, k, pr = cm.im, cm.k, cm.pr
        mech = im.mech
        from roboadapt.symbolic.description import float_value
        x, y = (float_value(v, mech.constant_values) for v in pr.xyz[:2])
        yaw = float_value(pr.yaw, mech.constant_values)
        root, world = self._begin(cm, pi, mu, solref, solimp, timestep, tip_radius, solreffriction, "_contour",
                                  [x, y, 0], [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
        self.kind = "line" if k.shape == "line" else "circle"
        circ = None
        if k.shape != "line":
            circ = circle_of(cm)
            if circ is None:
                raise ContourConfigError(f"constraints[{k.coordinate}].curve", "the MuJoCo contour plant handles "
                                         "lines and circles only (this curve's curvature is not constant)")
            if self.mu > 0:
                raise ContourConfigError(f"constraints[{k.coordinate}].friction", "a curved wall with friction is "
                                         "not supported by the MuJoCo contour plant (its circle is a frictionless "
                                         "tendon limit)")
        # first pass: MuJoCo's own pose of the grip body, to place the tip
        sig0 = 0.5 * (cm.range[0] + cm.range[1])
        q0 = im.solve_q([sig0]) if q_ref is None else np.asarray(q_ref, float)
        p = np.array(cm.f_meas(q0, sig0)[1]).ravel()
        node, local = self._tip_site(root, k.grip.body, q0, [p[0], p[1], 0.0])
        imp = {"solref": _fmt(self.solref), "solimp": _fmt(self.solimp)}
        if self.kind == "line":
            self._tip_geom(node, local, imp)
            r0, d1, _ = (np.array(v).ravel() for v in cm.geo(sig0))
            nrm = np.array(cm.f_meas(q0, sig0)[3]).ravel()       # into the wall
            zax = -nrm
            ET.SubElement(world, "geom", name="wall", type="plane", size="0 0 1",
                          pos=_fmt([*(r0 + self.rho * nrm), 0.0]), zaxis=_fmt([zax[0], zax[1], 0.0]),
                          contype="0", conaffinity="2", condim="3", friction=_fmt([self.mu, 0.005, 0.0001]), **imp)
            friction_pair(root, self.mu, self.solreffriction, imp)
            self.normal, self.tangent = nrm, d1 / np.linalg.norm(d1)
        else:
            c, Rr = circ
            self.centre, self.radius = c, Rr
            nrm = np.array(cm.f_meas(q0, sig0)[3]).ravel()
            r0 = np.array(cm.geo(sig0)[0]).ravel()
            self.inside = float(nrm @ (r0 - c)) > 0          # the wall is outside the circle
            ET.SubElement(world, "site", name="centre", pos=_fmt([c[0], c[1], 0.0]))
            ten = ET.SubElement(root, "tendon")
            rng = f"0 {Rr!r}" if self.inside else f"{Rr!r} 1e6"
            sp = ET.SubElement(ten, "spatial", name="wall", limited="true", range=rng,
                               solreflimit=_fmt(self.solref), solimplimit=_fmt(self.solimp))
            ET.SubElement(sp, "site", site="centre")
            ET.SubElement(sp, "site", site="tip")
        self._finish(root, q0)

    # ------------------------------------------------------------------ building (shared with the plane plant)
    def _begin(self, cm, pi, mu, solref, solimp, timestep, tip_radius, solreffriction, suffix, base_pos, base_quat):
        """The plant's settings, and the MJCF root with the robot (:func:`mjcf`) on a base body at
        ``base_pos``/``base_quat``, an elliptic friction cone; returns (root, worldbody)."""
        import mujoco

        self.mj, self.cm = mujoco, cm
        pr, mech = cm.pr, cm.im.mech
        self.n = cm.n
        self.mu = cm.mu if mu is None else float(mu)
        self.solref, self.solimp, self.rho = tuple(solref), tuple(solimp), float(tip_radius)
        self.solreffriction = checked_solreffriction(solreffriction)
        pi = cm.pi_nominal if pi is None else np.asarray(pi, float)
        names = [p.name for p in cm.model.params]
        root, world = mjcf_root(mech.name + suffix, mech.gravity, timestep)
        root.find("option").set("cone", "elliptic")
        xml, joints, actuated = mjcf(pr.robot, pi, names, None)
        r = ET.fromstring(xml)
        base = ET.SubElement(world, "body", name="robot_base", pos=_fmt(base_pos), quat=_fmt(base_quat))
        for child in list(r.find("worldbody")):
            base.append(child)
        for tag in ("equality", "actuator"):
            if r.find(tag) is not None:
                sec = ET.SubElement(root, tag)
                for child in list(r.find(tag)):
                    sec.append(child)
        self._joints = [(j.name, j.coeffs, j.offset) for j in joints]
        self._act = [(actuated[i].name, actuated[i].offset) for i in range(self.n)]
        return root, world

    def _tip_site(self, root, body: str, q0, p_world):
        """First pass: MuJoCo's own pose of the grip body at ``q0``, to place the ``tip`` site at the
        world point ``p_world``; returns (the body's MJCF node, the site's position in it)."""
        m0 = self.mj.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
        d0 = self.mj.MjData(m0)
        self._write(m0, d0, q0, np.zeros(self.n))
        self.mj.mj_kinematics(m0, d0)
        bid = m0.body(body).id
        R = d0.xmat[bid].reshape(3, 3)
        local = R.T @ (np.asarray(p_world, float) - d0.xpos[bid])
        node = root.find(f".//body[@name='{body}']")
        ET.SubElement(node, "site", name="tip", pos=_fmt(local))
        return node, local

    def _tip_geom(self, node, local, imp: dict):
        """The tip sphere of radius ρ at the site (it collides with the wall's bits only)."""
        ET.SubElement(node, "geom", name="tip", type="sphere", size=repr(self.rho), pos=_fmt(local),
                      contype="2", conaffinity="0", condim="3", friction=_fmt([self.mu, 0.005, 0.0001]), **imp)

    def _finish(self, root, q0):
        """Compile the MJCF, find the actuated joints and the motors, and start at rest at ``q0``."""
        ET.indent(root)
        self.xml = ET.tostring(root, encoding="unicode")
        self.model = self.mj.MjModel.from_xml_string(self.xml)
        self.data = self.mj.MjData(self.model)
        self._ctrl = [self.model.actuator(f"motor_{c.name}").id for c in self.cm.pr.robot.coordinates]
        jq = [self.model.joint(nm) for nm, _ in self._act]
        self._qa = np.array([int(j.qposadr[0]) for j in jq])
        self._va = np.array([int(j.dofadr[0]) for j in jq])
        self._off = np.array([off for _, off in self._act])
        self.set_state(q0, np.zeros(self.n))

    # ------------------------------------------------------------------ state
    def _write(self, model, data, q, qd):
        for name, coeffs, offset in self._joints:
            j = model.joint(name)
            data.qpos[j.qposadr[0]] = coeffs @ q + offset
            data.qvel[j.dofadr[0]] = coeffs @ qd

    def set_state(self, q, qd):
        self._write(self.model, self.data, np.asarray(q, float), np.asarray(qd, float))
        self.data.ctrl[:] = 0.0
        self.mj.mj_forward(self.model, self.data)

    @property
    def q(self):
        return self.data.qpos[self._qa] - self._off

    @property
    def qd(self):
        return np.array(self.data.qvel[self._va])

    def _apply(self, tau):
        tau = np.asarray(tau, float)
        if tau.shape != (self.n,):
            raise ValueError(f"tau: expected {self.n} joint torques, got shape {tau.shape}")
        for i, a in enumerate(self._ctrl):
            self.data.ctrl[a] = tau[i]

    def forward(self, tau):
        """Apply τ and evaluate the dynamics at the current state (contact forces belong to (state, τ))."""
        self._apply(tau)
        self.mj.mj_forward(self.model, self.data)

    def advance(self, tau, T: float, nsub: int):
        h = T / nsub
        if 2 * h > self.solref[0] + 1e-15:
            raise ValueError(f"mujoco: step {h:g} s too long for the contact's time constant {self.solref[0]:g} s "
                             "(use more substeps)")
        self.model.opt.timestep = h
        self._apply(tau)
        self.touched = False            # a contact force at the end of any substep (impacts between samples)
        for _ in range(nsub):
            self.mj.mj_step(self.model, self.data)
            self.touched = self.touched or self._any_force()
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise RuntimeError("plant (mujoco contour): the state is no longer finite")

    # ------------------------------------------------------------------ measurements
    def _any_force(self) -> bool:
        d = self.data
        return bool(d.nefc) and bool(np.any(np.asarray(d.efc_force[:d.nefc]) != 0.0))

    def contact(self) -> dict:
        """The wall's contact now: ``normal`` (N, the force the robot exerts on the wall along the inward
        normal, ≥ 0), ``friction`` (N, the tangential force on the wall along the direction of increasing σ),
        ``active`` (a constraint row with a positive force), ``penetration`` (m, > 0 inside the wall),
        ``rows`` (the constraint's efc indices)."""
        d, mj = self.data, self.mj
        if self.kind == "line":
            gt, gw = self.model.geom("tip").id, self.model.geom("wall").id
            fn, ft, pen, rows = 0.0, 0.0, -math.inf, []
            tip = d.site("tip").xpos[:2]
            pen = float((tip - (np.array(self.model.geom("wall").pos[:2]) - self.rho * self.normal)) @ self.normal)
            for i in range(d.ncon):
                con = d.contact[i]
                if {int(con.geom1), int(con.geom2)} != {gt, gw}:
                    continue
                out = np.zeros(6)
                mj.mj_contactForce(self.model, d, i, out)
                frame = np.array(con.frame).reshape(3, 3)
                f_on_2 = frame.T @ out[:3]                   # force on geom2 (normal from geom1 to geom2)
                f_on_robot = f_on_2 if int(con.geom2) == gt else -f_on_2
                fw = -f_on_robot[:2]
                fn += float(fw @ self.normal)
                ft += float(fw @ self.tangent)
                rows += list(range(int(con.efc_address), int(con.efc_address) + int(con.dim)))
            return {"normal": fn, "friction": ft, "active": fn > 1e-9, "penetration": pen, "rows": rows}
        tid = self.model.tendon("wall").id
        length = float(d.ten_length[tid])
        pen = (length - self.radius) if self.inside else (self.radius - length)
        fn, rows = 0.0, []
        for i in range(d.nefc):
            if d.efc_type[i] == mj.mjtConstraint.mjCNSTR_LIMIT_TENDON and d.efc_id[i] == tid:
                fn += float(d.efc_force[i])
                rows.append(i)
        return {"normal": fn, "friction": 0.0, "active": fn > 1e-9, "penetration": pen, "rows": rows}

    def normal_bound(self, fn: float) -> float:
        """The force error a rigid-contact model may show against this soft contact at this sample:
        m_eff(k|δ| + b|δ̇|) + (1 − d)|f| (module docstring), from MuJoCo's own rows (A, R, aref)."""
        d = self.data
        c = self.contact()
        if not c["rows"]:
            return 0.0
        i = c["rows"][0]
        R = float(d.efc_R[i])
        Jrow = np.array(d.efc_J).reshape(d.nefc, self.model.nv)[i]
        Minv_J = np.zeros(self.model.nv)
        self.mj.mj_solveM(self.model, d, Minv_J.reshape(1, -1), Jrow.reshape(1, -1))
        A = float(Jrow @ Minv_J)
        aref = abs(float(d.efc_aref[i]))
        return aref / A + (R / (A + R)) * abs(fn)


@dataclass
class ContourRun:
    t: np.ndarray
    sig: np.ndarray
    y: np.ndarray
    e: np.ndarray
    tau: np.ndarray
    rn: np.ndarray            # the plant's normal force (N)
    rt: np.ndarray            # the plant's friction force on the wall along +σ (N)
    rn_model: np.ndarray      # the controller's own prediction ε_cmd
    rn_theory: np.ndarray     # eq. 8-32 (with the Coulomb correction): ε + d_y − M₂₁/M₁₁ d_x …
    bound: np.ndarray         # the soft contact's admissible force error per sample
    penetration: np.ndarray
    active: np.ndarray
    eps: np.ndarray
    m_y: np.ndarray
    pi_hat: np.ndarray
    delta_hat: np.ndarray
    metrics: dict = field(default_factory=dict)


def run_contour(cm: ContourModel, law: str, gains: dict, force: dict, traj, duration: float, rate: float = 500.0,
                nsub: int = 4, pi_true=None, pi_controller=None, sig0=None, y0: float = 0.0, yd0: float = 0.0,
                disturbance=None, plant_options: dict | None = None, gap_tol: float = 1e-6,
                controller=None) -> ContourRun:
    """The closed loop of §8.4.3 against MuJoCo.

    ``traj(t) -> (σ_d, σ̇_d, σ̈_d)``; the robot starts at rest (tangentially) at σ₀ (default σ_d(0)) a
    distance −y0 off the wall (y0 < 0: in free space) moving towards it at ẏ = yd0.  ``disturbance(t) ->
    (d_x, d_y)``: unmodelled generalized forces along σ and along the normal, added to the plant's
    torque as Jᵀ(d_x, d_y) (eq. 8-29/8-30).  Each sample: measure, τ, MuJoCo's contact force at that
    state and τ (``forward``), the sensor update, then the zero-order hold over T = 1/rate.

    Metrics: ``contact_losses_after_first`` counts openings of a gap wider than ``gap_tol`` (1 µm)
    after the first contact; samples with no contact force but a gap below it are
    ``micro_separations`` (the soft plane contact's breathing at the 1e-9 m scale, see the docs)."""
    T = 1.0 / rate
    pi_true = cm.pi_nominal if pi_true is None else np.asarray(pi_true, float)
    # ``controller``: an object with the ContourController interface (step, sense, last, pi, delta_hat),
    # e.g. the generated C controller (runtime/contour_binding.py); default the Python reference
    ctl = ContourController(cm, law, gains, force, T, pi_controller) if controller is None else controller
    s0 = float(traj(0.0)[0]) if sig0 is None else float(sig0)
    q_on = cm.im.solve_q([s0])
    q0 = cm.point_q(s0, y0, q_on) if y0 else q_on
    plant = MujocoContour(cm, pi_true, q_ref=q_on, **(plant_options or {}))
    _, _, J0, _ = cm.quantities(q0, np.zeros(cm.n), s0, y0, 0.0, 0.0, pi_true)
    plant.set_state(q0, np.linalg.solve(J0, [0.0, yd0]))
    N = int(round(duration * rate))
    rec = {k: [] for k in ("t", "sig", "y", "e", "tau", "rn", "rt", "rn_model", "rn_theory", "bound", "pen",
                           "active", "eps", "m_y", "pi_hat", "delta_hat", "touched")}
    for i in range(N):
        t = i * T
        xd = traj(t)
        tau = ctl.step(plant.q, plant.qd, float(xd[0]), float(xd[1]), float(xd[2]))
        L = ctl.last
        dx, dy = disturbance(t) if disturbance is not None else (0.0, 0.0)
        tau_plant = tau + L["J"].T @ np.array([dx, dy])
        plant.forward(tau_plant)
        c = plant.contact()
        ctl.sense(c["normal"])
        # eq. 8-32, plus the Coulomb term: the true friction is μ|r'| r_n sgn, the model's μ|r'| ε sgn
        ratio = L["ratio"]
        fr = L["r_f"] / L["eps"] if L["eps"] else 0.0          # μ|r'|sgn
        # (solving r_n(1 − ratio·fr) = ε_cmd − ε·ratio·fr + d_y − ratio·d_x: the model's friction uses ε)
        rn_th = (L["eps_cmd"] - L["eps"] * ratio * fr + dy - ratio * dx) / (1.0 - ratio * fr)
        rec["t"].append(t); rec["sig"].append(L["sig"]); rec["y"].append(L["y"]); rec["e"].append(L["e"])
        rec["tau"].append(tau); rec["rn"].append(c["normal"]); rec["rt"].append(c["friction"])
        rec["rn_model"].append(L["eps_cmd"]); rec["rn_theory"].append(rn_th)
        rec["bound"].append(plant.normal_bound(c["normal"])); rec["pen"].append(c["penetration"])
        rec["active"].append(c["active"]); rec["eps"].append(L["eps"]); rec["m_y"].append(L["m_y"])
        rec["pi_hat"].append(ctl.pi.copy()); rec["delta_hat"].append(ctl.delta_hat)
        plant.advance(tau_plant, T, nsub)
        rec["touched"].append(plant.touched)
    a = {k: np.array(v) for k, v in rec.items()}
    act = a["active"].astype(bool)
    first = 0 if y0 >= 0 else (int(np.argmax(act)) if act.any() else None)     # a run may start in contact
    # a contact loss: after first contact, the grip point leaves the wall by more than gap_tol (an open
    # gap, not the soft contact's nanometre-scale breathing, which is counted apart as micro-separations)
    opened = a["pen"] < -gap_tol
    after = np.arange(len(act)) > (first if first is not None else len(act))
    losses = np.nonzero(~opened[:-1] & opened[1:] & after[1:])[0]
    micro = int(np.sum(~act & ~opened & after))
    run = ContourRun(a["t"], a["sig"], a["y"], a["e"], a["tau"], a["rn"], a["rt"], a["rn_model"], a["rn_theory"],
                     a["bound"], a["pen"], act, a["eps"], a["m_y"], a["pi_hat"], a["delta_hat"])
    run.c_rejected = int(getattr(ctl, "rejected", 0))
    run.metrics = {
        "first_contact_time": None if first is None else float(a["t"][first]),
        "contact_losses_after_first": int(len(losses)),
        "contact_loss_times": [float(a["t"][i + 1]) for i in losses],
        "micro_separations": micro,
        "first_touch_time": float(a["t"][int(np.argmax(a["touched"]))] + T) if a["touched"].any() else None,
        "max_gap_after_first": float(max(0.0, -a["pen"][after].min())) if after.any() else 0.0,
        "max_penetration": float(a["pen"].max()),
        "max_abs_e": float(np.abs(a["e"]).max()),
        "tau_peak": np.abs(a["tau"]).max(axis=0).tolist(),
    }
    return run
