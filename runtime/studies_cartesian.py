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
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

from roboadapt.symbolic.cartesian import CartesianModel, parse_task
from roboadapt.symbolic.description import load
from roboadapt.symbolic.model import build_model

from .cartesian_control import Circle, CompiledCartesian, build_library, closed_loop, default_config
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


def run_panda(duration: float = 10.0):
    cm = panda_model()
    lib = build_library(cm, laws=("cartesian-a",))
    kin = cm.kinematics()
    x0 = np.array(kin(PANDA_Q0, np.zeros(7))[0]).ravel()
    r = 0.1
    traj = Circle(x0 - np.array([r, 0, 0]), r, 1.5)       # starts at x0 (phase 0 → centre + r e₁)
    cfg = default_config(cm, "cartesian-a", dt=1e-3, lam=5.0, kd=10.0, gamma=PANDA_GAMMA, mu0=0.02, w_min=0.01,
                         k_null=2.0, q_null=PANDA_Q0)
    ctl = CompiledCartesian(lib, cm, "cartesian-a", cfg, cm.model.base.nominal)
    log = closed_loop(cm, ctl, traj, panda_plant(cm), duration, 1e-3, q0=PANDA_Q0, every=10)
    log.extra["posture_dev_max"] = float(np.max(np.linalg.norm(log.q - PANDA_Q0, axis=1)))
    return log


def figure(log, path: Path, title: str, names=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    for j in range(log.x_err.shape[1]):
        ax[0].plot(log.t, 1e3 * log.x_err[:, j], label="xyz"[j])
    ax[0].set_ylabel("x̃ (mm)")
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
            panda: bool = True, planar_gamma=(2.0, 5.0, 5.0, 5.0)) -> dict:
    """The study's runs (durations reduced in the tests), their summaries and figures."""
    say = progress or (lambda line: None)
    logs = {"planar_a": run_planar("cartesian-a", planar_duration, planar_gamma)}
    say("§3.7: planar variant A done")
    logs["planar_b"] = run_planar("cartesian-b", planar_duration, planar_gamma)
    say("§3.7: planar variant B done")
    if panda:
        logs["panda_a"] = run_panda(panda_duration)
        say("§3.7: Panda variant A done")
    R = {k: summarize(v) for k, v in logs.items()}
    if "panda_a" in logs:
        R["panda_a"]["posture_dev_max"] = logs["panda_a"].extra["posture_dev_max"]
        R["panda_a"]["mass_end"] = float(logs["panda_a"].a_hat[-1][_mass_index(panda_model())])
    figs = []
    if figures:
        labels = {"planar_a": "§3.7 variant A (two-link, circle, unknown payload)",
                  "planar_b": "§3.7 variant B (two-link, circle, unknown payload)",
                  "panda_a": "§3.7 variant A + null space (Panda, circle, unknown 4 kg payload)"}
        for k, log in logs.items():
            fn = f"cartesian_{k}.png"
            cm = planar_model() if k.startswith("planar") else panda_model()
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
assert all(c.rule in WORDING for c in CLAIMS if c.rule)

STUDIES = [Study("3.7", "Cartesian-space adaptive control (two variants; a redundant arm)", [], {},
                 claims=CLAIMS, compute=compute,
                 readings=["The thesis gives no numbers for §3.7; every claim is measured here on our own setup "
                           "(see docs/cartesian.md).  Plant: the joint-space dynamics with the true payload, RK4; "
                           "controller: the generated C of each variant."])]
