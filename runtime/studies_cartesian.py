"""§3.7 in ``roboadapt reproduce``: Cartesian-space adaptive control drawing a circle.

The thesis gives no numbers for §3.7 ("their detailed examination is not carried out"), so the
claims are its qualitative statements — x̃ → 0 (eq. 3-41 and the end of variant B) — plus checks
of our own setup: â → a on an exciting circle, the two variants comparable, and the redundant
Panda (beyond the thesis) tracking with its unknown 4 kg payload.

Runs (all: the *generated C* Cartesian controller, compiled with the strict flags, against the
robot's joint-space dynamics with the true parameters — the model's ``plant_H``/``plant_bias``,
the expressions of the generated C plant — integrated by RK4, 4 substeps per 1 ms sample, see
:func:`roboadapt.runtime.cartesian_control.closed_loop`):

* ``planar_a`` / ``planar_b``: the two-link arm of ``robots/cartesian/two_link_payload.yaml``
  (links known) with an unknown tip payload: true 1.5 kg, centre of mass (5, 2) cm from the tip,
  4·10⁻³ kg·m² about it; the controller starts from the description's nominal 0.2 kg.  Circle of
  radius 0.4 m about (1.0, 0.6) m, 3 rad/s (2.1 s per turn), 20 s, zero initial error.  Λ = 10 I,
  Γ = diag(2, 5, 5, 5) (a₁ = Izz_load about the tip, a₂, a₃ = first moments, a₄ = mass).  Variant A:
  K_d = 20 I (joint space); variant B: K_d = J₀⁻ᵀ(20 I)J₀⁻¹ with J₀ the Jacobian at the circle's
  centre — the thesis's equivalence K_d1 = JᵀK_d2J frozen at one configuration, so that the two
  variants differ only by how J moves around the circle.
* ``panda_a``: the Panda (7 DOF) with its unknown payload (the plant of
  ``robots/scenarios/panda_payload_adaptive.yaml``: 4 kg, the controller's guess 1.5 kg), variant
  A with the null-space posture term, the point ``load`` (the payload frame) drawing a horizontal
  circle of radius 0.1 m at 1.5 rad/s, 10 s, Λ = 5 I, K_d = 10 I, Γ of that scenario, k_null = 2/s
  towards the initial posture.
* ``panda_a_mujoco``: the same Panda run with MuJoCo as the plant (the MJCF of
  :mod:`roboadapt.runtime.mujoco_plant`, built from the description's physical data and the
  true payload; MuJoCo's RK4, 4 steps per sample): a cross-check of the generated controller
  against dynamics nobody here wrote.
* ``ur5_b``: the UR5 pose task (``load:pose``, 6 DOF), variant B in twist form (beyond the thesis:
  v = (ṗ, ω) = Jq̇ with the geometric J, v_r = v_d − Λ(p − p_d, e_o)), the payload mass unknown
  (true 3 kg, guess 2 kg): a 10 cm horizontal circle at 1.5 rad/s while the tool rocks
  ±0.3 rad about the vertical at 0.5 rad/s, 10 s, Λ = 5 I, K_d = 20 I (task space), Γ = 2 I.
* ``planar_a_composite``: the planar circle of ``planar_a`` with variant A and the composite BGF
  law of the joint-space controller (eq. 3-41 with eq. 7-1, 7-4/7-5: λ_f = 20 rad/s, λ₀ = 0.5/s,
  k₀ = 50, P(0) = Γ of ``planar_a``), through ``<robot>_cartesian_a_composite_bgf``.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from roboadapt.symbolic.cartesian import CartesianModel, parse_task
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

from .cartesian_control import (Circle, CompiledCartesian, CompiledCartesianJoint, TimedController, build_joint_library,
                                build_library, closed_loop, default_config, joint_config)
from .verdicts import WORDING, Claim, Study

ROBOTS = Path(__file__).resolve().parents[1] / "robots"
PLANAR_PAYLOAD = {"m": 1.5, "c": (0.05, 0.02), "Izz_c": 0.004}
PANDA_PLANT = {"m_load": 4.0, "mx_load": 0.16, "my_load": 0.08, "mz_load": 0.24, "Ixx_load": 0.036,
               "Ixy_load": -0.0032, "Ixz_load": -0.0096, "Iyy_load": 0.0408, "Iyz_load": -0.0048, "Izz_load": 0.018}
PANDA_GAMMA = [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 2, 2, 2, 20]
PANDA_Q0 = np.array([0, -0.5, 0, -2.0, 0, 1.6, 0.8])


@lru_cache(maxsize=None)
def planar_model() -> CartesianModel:
    r = load(ROBOTS / "cartesian" / "two_link_payload.yaml")
    return CartesianModel(build_model(r), parse_task(r, "link2:1,0"))


@lru_cache(maxsize=None)
def ur5_model() -> CartesianModel:
    r = load(ROBOTS / "ur5.yaml")
    return CartesianModel(build_model(r), parse_task(r, "load:pose"))


UR5_Q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.3])


@lru_cache(maxsize=None)
def panda_model() -> CartesianModel:
    r = load(ROBOTS / "panda.yaml")
    return CartesianModel(build_model(r), parse_task(r, "load"))


def planar_plant(cm: CartesianModel) -> np.ndarray:
    """True standard parameters: the payload of PLANAR_PAYLOAD (about the payload frame origin)."""
    m, (cx, cy), Ic = PLANAR_PAYLOAD["m"], PLANAR_PAYLOAD["c"], PLANAR_PAYLOAD["Izz_c"]
    names = [p.name for p in cm.model.params]
    pi = cm.model.pi_nominal.copy()
    for nm, v in {"m_load": m, "mx_load": m * cx, "my_load": m * cy, "Izz_load": Ic + m * (cx * cx + cy * cy)}.items():
        pi[names.index(nm)] = v
    return pi


def panda_plant(cm: CartesianModel) -> np.ndarray:
    names = [p.name for p in cm.model.params]
    pi = cm.model.pi_nominal.copy()
    for nm, v in PANDA_PLANT.items():
        pi[names.index(nm)] = v
    return pi


def _rms(v):
    return float(np.sqrt(np.mean(np.sum(np.atleast_2d(v) ** 2, axis=1)))) if len(v) else float("nan")


def summarize(log, window: float = 2.0) -> dict:
    """The numbers the claims read: task-error RMS over the first and last ``window`` s, peak error,
    peak torque, relative parameter error at the start and the end, status counts."""
    t, e = log.t, log.x_err
    first, last = t <= window, t >= t[-1] - window
    a_err = np.linalg.norm(log.a_hat - log.a_true, axis=1) / max(np.linalg.norm(log.a_true), 1e-300)
    return {"rms_first": _rms(e[first]), "rms_last": _rms(e[last]), "rms_all": _rms(e),
            "peak": float(np.max(np.linalg.norm(e, axis=1))), "tau_peak": float(np.max(np.abs(log.tau))),
            "a_err_start": float(a_err[0]), "a_err_end": float(a_err[-1]),
            "a_end": log.a_hat[-1].tolist(), "a_true": log.a_true.tolist(),
            "damped_samples": int(np.sum(log.status == 1)), "error_samples": int(np.sum(log.status < 0)),
            "min_manipulability": float(np.min(log.manip))}


def run_planar(law: str, duration: float = 20.0, gamma=(2.0, 5.0, 5.0, 5.0)):
    cm = planar_model()
    lib = build_library(cm)
    traj = Circle(np.array([1.0, 0.6]), 0.4, 3.0)
    if law == "cartesian-a":
        Kd = 20.0 * np.eye(2)
    else:
        from .cartesian_control import inverse_kinematics
        qc = inverse_kinematics(cm, traj.center, [0.3, 1.2])
        J0 = np.array(cm.kinematics()(qc, np.zeros(2))[1])
        J0i = np.linalg.inv(J0)
        Kd = J0i.T @ (20.0 * np.eye(2)) @ J0i
        Kd = 0.5 * (Kd + Kd.T)
    cfg = default_config(cm, law, dt=1e-3, lam=10.0, gamma=list(gamma), mu0=0.05, w_min=0.05)
    cfg["Kd"] = Kd
    ctl = CompiledCartesian(lib, cm, law, cfg, cm.model.base.nominal)
    return closed_loop(cm, ctl, traj, planar_plant(cm), duration, 1e-3, q0=[0.3, 1.2], every=10)


def _rod(u, th):
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def run_ur5_b(duration: float = 10.0):
    """UR5 pose tracking, variant B in twist form (see the module docstring)."""
    cm = ur5_model()
    m = cm.model
    lib = build_library(cm, laws=("cartesian-b",))
    kin = cm.kinematics()
    x0 = np.array(kin(UR5_Q0, np.zeros(6))[0]).ravel()
    R0, c0, z = x0[3:].reshape(3, 3), x0[:3], np.array([0.0, 0.0, 1.0])

    def traj(t):
        ph, th = 1.5 * t, 0.3 * np.sin(0.5 * t)
        p = c0 + 0.1 * np.array([np.cos(ph) - 1, np.sin(ph), 0])
        v = 0.15 * np.array([-np.sin(ph), np.cos(ph), 0])
        acc = -0.225 * np.array([np.cos(ph), np.sin(ph), 0])
        return (np.concatenate([p, (_rod(z, th) @ R0).ravel()]),
                np.concatenate([v, z * 0.15 * np.cos(0.5 * t)]), np.concatenate([acc, -z * 0.075 * np.sin(0.5 * t)]))
    pi = m.pi_nominal.copy()
    pi[[p.name for p in m.params].index("m_load")] = 3.0
    cfg = default_config(cm, "cartesian-b", lam=5.0, kd=20.0, gamma=2.0, mu0=0.02, w_min=0.005)
    ctl = CompiledCartesian(lib, cm, "cartesian-b", cfg, m.base.nominal)
    return closed_loop(cm, ctl, traj, pi, duration, 1e-3, q0=UR5_Q0, every=10)


def run_planar_composite(duration: float = 20.0, gamma=(2.0, 5.0, 5.0, 5.0)):
    cm = planar_model()
    lib = build_joint_library(cm, ("composite-bgf",))
    joint = {"Kd": 20.0 * np.eye(2), "Gamma": np.diag(gamma), "lambda_f": 20.0, "lambda0": 0.5, "k0": 50.0}
    cfg = joint_config(cm, "composite-bgf", dt=1e-3, lam=10.0, mu0=0.05, w_min=0.05, joint=joint)
    ctl = TimedController(CompiledCartesianJoint(lib, cm, "composite-bgf", cfg, cm.model.base.nominal), 1e-3)
    return closed_loop(cm, ctl, Circle(np.array([1.0, 0.6]), 0.4, 3.0), planar_plant(cm), duration, 1e-3,
                       q0=[0.3, 1.2], every=10)


def panda_summary(log, builtin=None) -> dict:
    """:func:`summarize` plus the posture deviation and the mass estimate; with ``builtin`` (the run on
    our plant) also the RMS difference of the task errors and the largest torque difference."""
    out = summarize(log)
    out["posture_dev_max"] = log.extra["posture_dev_max"]
    out["mass_end"] = float(log.a_hat[-1][_mass_index(panda_model())])
    if builtin is not None:
        out["x_err_diff_rms"] = _rms(log.x_err - builtin.x_err)
        out["tau_diff_max"] = float(np.abs(log.tau - builtin.tau).max())
    return out


def run_panda(duration: float = 10.0, engine: str = "builtin", pi=None):
    cm = panda_model()
    lib = build_library(cm, laws=("cartesian-a",))
    kin = cm.kinematics()
    x0 = np.array(kin(PANDA_Q0, np.zeros(7))[0]).ravel()
    r = 0.1
    traj = Circle(x0 - np.array([r, 0, 0]), r, 1.5)       # starts at x0 (phase 0 → centre + r e₁)
    cfg = default_config(cm, "cartesian-a", dt=1e-3, lam=5.0, kd=10.0, gamma=PANDA_GAMMA, mu0=0.02, w_min=0.01,
                         k_null=2.0, q_null=PANDA_Q0)
    ctl = CompiledCartesian(lib, cm, "cartesian-a", cfg, cm.model.base.nominal)
    log = closed_loop(cm, ctl, traj, panda_plant(cm) if pi is None else pi, duration, 1e-3, q0=PANDA_Q0, every=10,
                      engine=engine)
    log.extra["posture_dev_max"] = float(np.max(np.linalg.norm(log.q - PANDA_Q0, axis=1)))
    return log


def figure(log, path: Path, title: str, names=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for j in range(log.x_err.shape[1]):
        ax[0].plot(log.t, 1e3 * log.x_err[:, j], label=("x", "y", "z", "e_o,x", "e_o,y", "e_o,z")[j])
    ax[0].set_ylabel("x̃ (mm)" if log.x_err.shape[1] <= 3 else "x̃ (mm), e_o (10⁻³)")
    ax[0].legend(loc="upper right")
    for j in range(log.tau.shape[1]):
        ax[1].plot(log.t, log.tau[:, j], label=f"τ{j + 1}")
    ax[1].set_ylabel("τ (N·m)")
    ax[1].legend(loc="upper right", ncol=4, fontsize="small")
    for j in range(log.a_hat.shape[1]):
        line, = ax[2].plot(log.t, log.a_hat[:, j], label=(names[j] if names else f"â{j + 1}"))
        ax[2].axhline(log.a_true[j], color=line.get_color(), ls=":", lw=0.8)
    ax[2].set_ylabel("â (dotted: a)")
    ax[2].set_xlabel("t (s)")
    ax[2].legend(loc="upper right", ncol=5, fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def compute(out: Path, figures: bool, progress=None, planar_duration: float = 20.0, panda_duration: float = 10.0,
            panda: bool = True, planar_gamma=(2.0, 5.0, 5.0, 5.0), ur5: bool = True, ur5_duration: float = 10.0,
            mujoco: bool = True, composite: bool = True) -> dict:
    """The study's runs (durations reduced in the tests), their summaries and figures."""
    say = progress or (lambda line: None)
    logs = {"planar_a": run_planar("cartesian-a", planar_duration, planar_gamma)}
    say("§3.7: planar variant A done")
    logs["planar_b"] = run_planar("cartesian-b", planar_duration, planar_gamma)
    say("§3.7: planar variant B done")
    if composite:
        logs["planar_a_composite"] = run_planar_composite(planar_duration, planar_gamma)
        say("§3.7: planar variant A, composite BGF done")
    if panda:
        logs["panda_a"] = run_panda(panda_duration)
        say("§3.7: Panda variant A done")
        if mujoco:
            try:
                import mujoco as _mj  # noqa: F401
            except ImportError:
                say("§3.7: mujoco is not installed: the MuJoCo cross-check is not run")
            else:
                logs["panda_a_mujoco"] = run_panda(panda_duration, engine="mujoco")
                say("§3.7: Panda variant A on MuJoCo done")
    if ur5:
        logs["ur5_b"] = run_ur5_b(ur5_duration)
        say("§3.7: UR5 pose task, variant B done")
    R = {k: summarize(v) for k, v in logs.items()}
    for k in ("panda_a", "panda_a_mujoco"):
        if k in logs:
            R[k] = panda_summary(logs[k], logs["panda_a"] if k == "panda_a_mujoco" else None)
    if "ur5_b" in logs:
        lg = logs["ur5_b"]
        t, e = lg.t, lg.x_err
        first, last = t <= 2.0, t >= t[-1] - 2.0
        R["ur5_b"].update({"pos_rms_first": _rms(e[first, :3]), "pos_rms_last": _rms(e[last, :3]),
                           "ori_max_last": float(np.max(np.linalg.norm(e[last, 3:], axis=1))),
                           "mass_end": float(lg.a_hat[-1][_mass_index(ur5_model())])})
    figs = []
    if figures:
        labels = {"planar_a": "§3.7 variant A (two-link, circle, unknown payload)",
                  "planar_b": "§3.7 variant B (two-link, circle, unknown payload)",
                  "planar_a_composite": "§3.7 variant A, composite BGF (two-link, circle, unknown payload)",
                  "panda_a": "§3.7 variant A + null space (Panda, circle, unknown 4 kg payload)",
                  "panda_a_mujoco": "§3.7 variant A + null space (Panda on MuJoCo, circle, unknown 4 kg payload)",
                  "ur5_b": "§3.7 variant B, twist form (UR5 pose task, unknown payload mass)"}
        for k, log in logs.items():
            fn = f"cartesian_{k}.png"
            cm = (planar_model() if k.startswith("planar") else ur5_model() if k.startswith("ur5")
                  else panda_model())
            figure(log, Path(out) / fn, labels[k], [str(e) for e in cm.model.base.expressions])
            figs.append((labels[k], fn))
    return {"cartesian": R, "_figures": figs, "_metrics": R}


def _mass_index(cm: CartesianModel) -> int:
    exprs = [str(e) for e in cm.model.base.expressions]
    return exprs.index("m_load")


def _ratio(a, b):
    return max(a, b) / min(a, b) if min(a, b) > 0 else float("inf")


def _similar(R) -> bool:
    """WORDING['similar']: within 25 % of each other (the whole-run RMS task errors)."""
    c = R["cartesian"]
    return _ratio(c["planar_a"]["rms_all"], c["planar_b"]["rms_all"]) <= 1.25


def _fmt_mm(x):
    return f"{1e3 * x:.3g} mm"


CLAIMS = [
    Claim("x̃ → 0 (eq. 3-41): variant A on the circle with the unknown payload — the RMS task error over "
          "the last 2 s is below 1 mm and below 5 % of the first 2 s's",
          lambda R: R["cartesian"]["planar_a"]["rms_last"] < min(1e-3, 0.05 * R["cartesian"]["planar_a"]["rms_first"]),
          measure=lambda R: (f"first 2 s {_fmt_mm(R['cartesian']['planar_a']['rms_first'])}, last 2 s "
                             f"{_fmt_mm(R['cartesian']['planar_a']['rms_last'])}, peak "
                             f"{_fmt_mm(R['cartesian']['planar_a']['peak'])}")),
    Claim("s → 0, x̃ → 0 (end of §3.7B): variant B, the same circle and payload — same test",
          lambda R: R["cartesian"]["planar_b"]["rms_last"] < min(1e-3, 0.05 * R["cartesian"]["planar_b"]["rms_first"]),
          measure=lambda R: (f"first 2 s {_fmt_mm(R['cartesian']['planar_b']['rms_first'])}, last 2 s "
                             f"{_fmt_mm(R['cartesian']['planar_b']['rms_last'])}, peak "
                             f"{_fmt_mm(R['cartesian']['planar_b']['peak'])}")),
    Claim("*(ours)* â → a on the exciting circle, both variants: ‖â − a‖/‖a‖ at 20 s below 10 % "
          "(from the nominal guess's error)",
          lambda R: all(R["cartesian"][k]["a_err_end"] < 0.10 for k in ("planar_a", "planar_b")),
          measure=lambda R: "; ".join(f"{k[-1].upper()}: {100 * R['cartesian'][k]['a_err_start']:.0f} % → "
                                      f"{100 * R['cartesian'][k]['a_err_end']:.1f} %, â = "
                                      + ", ".join(f"{v:.4g}" for v in R['cartesian'][k]['a_end'])
                                      for k in ("planar_a", "planar_b"))
          + " (a = " + ", ".join(f"{v:.4g}" for v in R["cartesian"]["planar_a"]["a_true"]) + ")"),
    Claim("*(ours)* the two variants track comparably (K_d2 = J₀⁻ᵀK_d1J₀⁻¹ at the centre): whole-run RMS task errors",
          _similar, rule="similar",
          measure=lambda R: (f"A {_fmt_mm(R['cartesian']['planar_a']['rms_all'])}, B "
                             f"{_fmt_mm(R['cartesian']['planar_b']['rms_all'])} (ratio "
                             f"{_ratio(R['cartesian']['planar_a']['rms_all'], R['cartesian']['planar_b']['rms_all']):.2f})"),
          why_not=lambda R: ("the two laws coincide only where J = J₀; around the circle J⁻ᵀ(20 I)J⁻¹ differs "
                             "from the frozen K_d2, so their PD terms differ")),
    Claim("*(ours, beyond the thesis)* the redundant Panda (variant A, weighted pseudo-inverse + null-space "
          "posture) draws its circle with the unknown 4 kg payload: last-2 s RMS task error below 1 mm and below "
          "5 % of the first 2 s's, no damped or rejected sample",
          lambda R: ("panda_a" in R["cartesian"] and R["cartesian"]["panda_a"]["rms_last"]
                     < min(1e-3, 0.05 * R["cartesian"]["panda_a"]["rms_first"])
                     and R["cartesian"]["panda_a"]["damped_samples"] == 0
                     and R["cartesian"]["panda_a"]["error_samples"] == 0),
          measure=lambda R: (f"first 2 s {_fmt_mm(R['cartesian']['panda_a']['rms_first'])}, last 2 s "
                             f"{_fmt_mm(R['cartesian']['panda_a']['rms_last'])}; payload mass estimate "
                             f"{R['cartesian']['panda_a']['mass_end']:.2f} kg (true 4, guess 1.5); posture "
                             f"deviation ≤ {R['cartesian']['panda_a']['posture_dev_max']:.3f} rad; damped samples "
                             f"{R['cartesian']['panda_a']['damped_samples']}")
          if "panda_a" in R["cartesian"] else "not run"),
]


def _c(R, k):
    return R["cartesian"].get(k)


CLAIMS += [
    Claim("*(ours)* variant A with the composite BGF law of the joint-space controller (eq. 3-41 with 7-1, "
          "7-4/7-5) identifies the payload better than with the gradient law, on the same circle: "
          "‖â − a‖/‖a‖ at the end smaller, and x̃ → 0 as before (last-2 s RMS below 1 mm)",
          lambda R: (_c(R, "planar_a_composite") is not None
                     and _c(R, "planar_a_composite")["a_err_end"] < _c(R, "planar_a")["a_err_end"]
                     and _c(R, "planar_a_composite")["rms_last"] < 1e-3),
          rule="smaller",
          measure=lambda R: (f"composite BGF {100 * _c(R, 'planar_a_composite')['a_err_end']:.2g} %, gradient "
                             f"{100 * _c(R, 'planar_a')['a_err_end']:.2g} %; last-2 s RMS x̃ "
                             f"{_fmt_mm(_c(R, 'planar_a_composite')['rms_last'])}")
          if _c(R, "planar_a_composite") else "not run"),
    Claim("*(cross-check)* the Panda circle run on MuJoCo (a plant nobody here wrote) instead of our joint-space "
          "plant: the same test as above holds, and the two task-error histories differ by less than 1 % of the "
          "first 2 s's RMS error",
          lambda R: (_c(R, "panda_a_mujoco") is not None
                     and _c(R, "panda_a_mujoco")["rms_last"] < min(1e-3, 0.05 * _c(R, "panda_a_mujoco")["rms_first"])
                     and _c(R, "panda_a_mujoco")["error_samples"] == 0
                     and _c(R, "panda_a_mujoco")["x_err_diff_rms"] < 0.01 * _c(R, "panda_a")["rms_first"]),
          measure=lambda R: (f"MuJoCo: first 2 s {_fmt_mm(_c(R, 'panda_a_mujoco')['rms_first'])}, last 2 s "
                             f"{_fmt_mm(_c(R, 'panda_a_mujoco')['rms_last'])}, mass estimate "
                             f"{_c(R, 'panda_a_mujoco')['mass_end']:.3f} kg; RMS difference of x̃ between the plants "
                             f"{_c(R, 'panda_a_mujoco')['x_err_diff_rms']:.2e} m, max τ difference "
                             f"{_c(R, 'panda_a_mujoco')['tau_diff_max']:.2e} N·m")
          if _c(R, "panda_a_mujoco") else "not run (mujoco not installed, or the Panda runs were skipped)"),
    Claim("*(ours, beyond the thesis)* variant B in twist form tracks a 6-DOF pose on the UR5 with the unknown payload "
          "mass: last-2 s RMS position error below 1 mm and below 5 % of the first 2 s's, orientation error "
          "|e_o| below 10⁻⁴ over the last 2 s, no damped or rejected sample",
          lambda R: (_c(R, "ur5_b") is not None
                     and _c(R, "ur5_b")["pos_rms_last"] < min(1e-3, 0.05 * _c(R, "ur5_b")["pos_rms_first"])
                     and _c(R, "ur5_b")["ori_max_last"] < 1e-4
                     and _c(R, "ur5_b")["damped_samples"] == 0 and _c(R, "ur5_b")["error_samples"] == 0),
          measure=lambda R: (f"position: first 2 s {_fmt_mm(_c(R, 'ur5_b')['pos_rms_first'])}, last 2 s "
                             f"{_fmt_mm(_c(R, 'ur5_b')['pos_rms_last'])}; max |e_o| last 2 s "
                             f"{_c(R, 'ur5_b')['ori_max_last']:.2e}; mass estimate {_c(R, 'ur5_b')['mass_end']:.3f} kg "
                             "(true 3, guess 2)")
          if _c(R, "ur5_b") else "not run"),
]
assert all(c.rule in WORDING for c in CLAIMS if c.rule)

STUDIES = [Study("3.7", "Cartesian-space adaptive control (two variants; a redundant arm)", [], {},
                 claims=CLAIMS, compute=compute,
                 readings=["The thesis gives no numbers for §3.7; every claim is measured here on our own setup "
                           "(see docs/cartesian.md).  Plant: the joint-space dynamics with the true payload, RK4; "
                           "controller: the generated C of each variant."])]
