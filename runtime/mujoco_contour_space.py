"""MuJoCo as the plant of a plane contact in space (thesis §8.4.3 on a plane): a spatial robot and
a rigid, unilateral table.

The controller (:mod:`roboadapt.runtime.contour_plane`) assumes a rigid contact and the robot's
own model; this plant is neither.  MuJoCo integrates the robot's full joint state (the MJCF of
:func:`roboadapt.runtime.mujoco_plant.mjcf`, as every roboadapt MuJoCo plant) and enforces the
table as a soft unilateral contact that can open (contact loss) and close (impacts).  Decisions
(the planar plant's, :mod:`roboadapt.runtime.mujoco_contour`, whose state and force-bound methods
this class inherits):

* **Robot.**  Placed at its base pose (xyz, and the rpy of the mechanism document as a quaternion).
* **Tip.**  A sphere geom of radius ρ (default 5 mm) centred on the grip point, plus a site there,
  placed from MuJoCo's own forward kinematics at one configuration.
* **Table.**  A static ``box`` geom whose top face is the plane shifted by ρ into the wall (so that
  sphere–box contact starts exactly when the grip point reaches the plane); its local z axis is the
  plane's normal ν (into free space), x the first in-plane axis a₁; it extends 0.25 m beyond the
  declared σ box on every side and is 4 cm thick.  Coulomb friction μ of the document, elliptic
  friction cone, ``condim`` 3 (sliding friction in both in-plane directions).
* **Stiffness and integration**: the planar plant's defaults (``CONTACT_SOLREF``, ``CONTACT_SOLIMP``,
  RK4 at T/nsub with the substep at most t_c/2), for the same reasons.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from roboadapt.runtime.contour_plane import PlaneContourController, PlaneContourModel
from roboadapt.runtime.mujoco_contour import (CONTACT_SOLIMP, CONTACT_SOLREF, CONTACT_SOLREFFRICTION, MujocoContour,
                                              friction_pair)
from roboadapt.runtime.mujoco_plant import _fmt, _quat
from roboadapt.symbolic.description import float_value
from roboadapt.symbolic.mechanism import base_rotation

#: the table's margin beyond the declared σ box (m) and its half thickness (m)
TABLE_MARGIN = 0.25
TABLE_HALF_THICKNESS = 0.02


class MujocoPlaneContour(MujocoContour):
    """MuJoCo stepping a spatial robot whose grip point meets a rigid unilateral plane (module docstring).

    ``pi``: the plant's true standard parameters (default nominal); ``mu``: the table's friction
    (default: the document's); ``solref``/``solimp``: the contact impedance; ``tip_radius``: ρ;
    ``solreffriction``: the friction rows' own reference on a frictional table, as on the planar
    line (:mod:`roboadapt.runtime.mujoco_contour`, *Friction*; ``None``: MuJoCo's default)."""

    def __init__(self, cm: PlaneContourModel, pi=None, mu=None, solref=CONTACT_SOLREF, solimp=CONTACT_SOLIMP,
                 timestep: float = 5e-4, tip_radius: float = 0.005, q_ref=None,
                 solreffriction=CONTACT_SOLREFFRICTION):
        im, k, pr = cm.im, cm.k, cm.pr
        mech = im.mech
        xyz = [float_value(v, mech.constant_values) for v in pr.xyz]
        root, world = self._begin(cm, pi, mu, solref, solimp, timestep, tip_radius, solreffriction, "_plane",
                                  xyz, _quat(base_rotation(mech, pr)))
        self.kind = "plane"
        centre = np.array([0.5 * (lo + hi) for lo, hi in cm.ranges])
        q0 = im.solve_q(centre) if q_ref is None else np.asarray(q_ref, float)
        node, local = self._tip_site(root, k.grip.body, q0, np.array(cm.f_grip(q0)[0]).ravel())
        imp = {"solref": _fmt(self.solref), "solimp": _fmt(self.solimp)}
        fr = _fmt([self.mu, 0.005, 0.0001])
        self._tip_geom(node, local, imp)
        a1, a2, nu = cm.A[:, 0], cm.A[:, 1], -cm.A[:, 2]
        Rt = np.column_stack([a1, np.cross(nu, a1), nu])               # box frame: z = ν, x = a₁
        half = [0.5 * (hi - lo) + TABLE_MARGIN for lo, hi in cm.ranges]
        mid = cm.p0 + centre[0] * a1 + centre[1] * a2
        h = TABLE_HALF_THICKNESS
        ET.SubElement(world, "geom", name="wall", type="box", size=_fmt([max(half), max(half), h]),
                      pos=_fmt(mid - (self.rho + h) * nu), quat=_fmt(_quat(Rt)),
                      contype="0", conaffinity="2", condim="3", friction=fr, **imp)
        friction_pair(root, self.mu, self.solreffriction, imp)
        self.normal = -nu                     # into the wall
        self.axes = np.column_stack([a1, a2])
        self._finish(root, q0)

    def contact(self) -> dict:
        """The table's contact now: ``normal`` (N, the force the robot exerts on the table along the inward
        normal, ≥ 0), ``friction`` (2: the tangential force on the table along a₁, a₂), ``active``,
        ``penetration`` (m, > 0 inside the table: the grip point's y), ``rows`` (efc indices)."""
        d, mj = self.data, self.mj
        gt, gw = self.model.geom("tip").id, self.model.geom("wall").id
        fn, ft, rows = 0.0, np.zeros(2), []
        tip = np.array(d.site("tip").xpos)
        pen = float((tip - self.cm.p0) @ self.normal)
        for i in range(d.ncon):
            con = d.contact[i]
            if {int(con.geom1), int(con.geom2)} != {gt, gw}:
                continue
            out = np.zeros(6)
            mj.mj_contactForce(self.model, d, i, out)
            frame = np.array(con.frame).reshape(3, 3)
            f_on_2 = frame.T @ out[:3]
            f_on_robot = f_on_2 if int(con.geom2) == gt else -f_on_2
            fw = -f_on_robot
            fn += float(fw @ self.normal)
            ft += self.axes.T @ fw
            rows += list(range(int(con.efc_address), int(con.efc_address) + int(con.dim)))
        return {"normal": fn, "friction": ft, "active": fn > 1e-9, "penetration": pen, "rows": rows}


@dataclass
class PlaneRun:
    t: np.ndarray
    sig: np.ndarray           # (N, 2)
    y: np.ndarray
    e: np.ndarray             # (N, 2) σ − σ_d
    tau: np.ndarray
    rn: np.ndarray            # the plant's normal force (N)
    rt: np.ndarray            # (N, 2) the plant's friction force on the table along a₁, a₂ (N)
    rn_model: np.ndarray      # the controller's prediction ε_cmd
    rn_theory: np.ndarray     # eq. 8-32 with partitions (and the Coulomb correction)
    bound: np.ndarray
    penetration: np.ndarray
    active: np.ndarray
    eps: np.ndarray
    m_y: np.ndarray
    pi_hat: np.ndarray
    delta_hat: np.ndarray
    metrics: dict = field(default_factory=dict)


def predicted_normal_force(last: dict, dx, dy) -> float:
    """Eq. 8-32 on a plane, with the Coulomb correction, for the controller's last sample ``last``
    (:attr:`PlaneContourController.last`) under the unmodelled generalized forces (d_x (2), d_y):
    the model's friction μεv̂ uses ε, the true one μ r_n v̂, so r_n(1 − w·μv̂) = ε_cmd − ε w·μv̂ + d_y − w·d_x
    with w = M₁₁⁻¹M₁₂ and μv̂ = r_f/ε."""
    w = np.asarray(last["ratio"])
    fr = np.asarray(last["r_f"]) / last["eps"] if last["eps"] else np.zeros(2)
    dx = np.asarray(dx, float)
    return (last["eps_cmd"] - last["eps"] * float(w @ fr) + float(dy) - float(w @ dx)) / (1.0 - float(w @ fr))


def run_plane_contour(cm: PlaneContourModel, law: str, gains: dict, force: dict, traj, duration: float,
                      rate: float = 500.0, nsub: int = 4, pi_true=None, pi_controller=None, sig0=None,
                      y0: float = 0.0, disturbance=None, plant_options: dict | None = None,
                      gap_tol: float = 1e-6, controller=None) -> PlaneRun:
    """The closed loop of §8.4.3 on a plane against MuJoCo (the planar ``run_contour`` with x ∈ R²).

    ``traj(t) -> (σ_d, σ̇_d, σ̈_d)`` (2-vectors); the robot starts at rest at σ₀ (default σ_d(0)) a
    distance −y0 off the table (y0 < 0: in free space).  ``disturbance(t) -> (d_x (2), d_y)``:
    unmodelled generalized forces added to the plant's torque as Jᵀ(d_x, d_y).  The predicted contact
    force (eq. 8-32) is r_n = (ε_cmd − ε w·μv̂ + d_y − w·d_x)/(1 − w·μv̂), w = M₁₁⁻¹M₁₂, μv̂ = r_f/ε (the true
    friction is μ r_n v̂, the model's μ ε v̂).  Metrics as ``run_contour``'s."""
    T = 1.0 / rate
    pi_true = cm.pi_nominal if pi_true is None else np.asarray(pi_true, float)
    ctl = PlaneContourController(cm, law, gains, force, T, pi_controller) if controller is None else controller
    s0 = np.asarray(traj(0.0)[0], float) if sig0 is None else np.asarray(sig0, float)
    q_on = cm.im.solve_q(s0)
    q0 = cm.point_q(s0, y0, q_on) if y0 else q_on
    plant = MujocoPlaneContour(cm, pi_true, q_ref=q_on, **(plant_options or {}))
    plant.set_state(q0, np.zeros(cm.n))
    N = int(round(duration * rate))
    rec = {k: [] for k in ("t", "sig", "y", "e", "tau", "rn", "rt", "rn_model", "rn_theory", "bound", "pen",
                           "active", "eps", "m_y", "pi_hat", "delta_hat", "touched")}
    for i in range(N):
        t = i * T
        xd = traj(t)
        tau = ctl.step(plant.q, plant.qd, *(np.asarray(v, float) for v in xd))
        L = ctl.last
        dx, dy = disturbance(t) if disturbance is not None else (np.zeros(2), 0.0)
        dx = np.asarray(dx, float)
        tau_plant = tau + L["J"].T @ np.array([dx[0], dx[1], float(dy)])
        plant.forward(tau_plant)
        c = plant.contact()
        ctl.sense(c["normal"])
        rn_th = predicted_normal_force(L, dx, dy)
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
    first = 0 if y0 >= 0 else (int(np.argmax(act)) if act.any() else None)
    opened = a["pen"] < -gap_tol
    after = np.arange(len(act)) > (first if first is not None else len(act))
    losses = np.nonzero(~opened[:-1] & opened[1:] & after[1:])[0]
    micro = int(np.sum(~act & ~opened & after))
    run = PlaneRun(a["t"], a["sig"], a["y"], a["e"], a["tau"], a["rn"], a["rt"], a["rn_model"], a["rn_theory"],
                   a["bound"], a["pen"], act, a["eps"], a["m_y"], a["pi_hat"], a["delta_hat"])
    run.c_rejected = int(getattr(ctl, "rejected", 0))
    en = np.linalg.norm(a["e"], axis=1)
    run.metrics = {
        "first_contact_time": None if first is None else float(a["t"][first]),
        "contact_losses_after_first": int(len(losses)),
        "contact_loss_times": [float(a["t"][i + 1]) for i in losses],
        "micro_separations": micro,
        "first_touch_time": float(a["t"][int(np.argmax(a["touched"]))] + T) if a["touched"].any() else None,
        "max_gap_after_first": float(max(0.0, -a["pen"][after].min())) if after.any() else 0.0,
        "max_penetration": float(a["pen"].max()),
        "max_abs_e": float(en.max()),
        "tau_peak": np.abs(a["tau"]).max(axis=0).tolist(),
    }
    return run
