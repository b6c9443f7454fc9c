"""Closed loop of a crank mechanism: the θ-space controller against the MuJoCo plant (thesis §8.4.1).

:func:`run_mechanism` samples the plant's joint encoders at a fixed rate, runs one controller
step of :mod:`roboadapt.runtime.mechanism_control` (θ from q, motion input F, torque
minimization, eq. 8-12), holds τ (zero-order hold) while MuJoCo integrates the full joint state
of every robot and the crank with the grips as constraints
(:mod:`roboadapt.runtime.mujoco_mechanism`), and records the metrics of §8.4.1.

At every sample, after τ is computed, the plant is evaluated at the *same* state and torque
(``mj_forward``): the handle forces (from ``efc_force``), the joint accelerations and θ̈ are read
there, so the recorded force belongs to the recorded τ.  The controller never sees them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from roboadapt.runtime.mechanism_control import (AdaptiveTheta, ComputedTorqueTheta, MechanismController, ThetaModel,
                                                 min_norm_certificate)
from roboadapt.runtime.mujoco_mechanism import MujocoMechanism
from roboadapt.runtime.mujoco_plant import LOOP_SOLREF

_CACHE: dict = {}


def integrated(mech_path):
    """The integrated model of a mechanism file (built once per path and process)."""
    from roboadapt.symbolic.integrated import build_integrated
    from roboadapt.symbolic.mechanism import load

    key = str(Path(mech_path).resolve())
    if key not in _CACHE:
        _CACHE[key] = build_integrated(load(mech_path))
    return _CACHE[key]


def sinusoid(center: float, amplitude: float, omega: float):
    """θ_d(t) = center + amplitude·sin(ωt), returning (θ_d, θ̇_d, θ̈_d)."""
    def f(t):
        return (np.array([center + amplitude * math.sin(omega * t)]),
                np.array([amplitude * omega * math.cos(omega * t)]),
                np.array([-amplitude * omega ** 2 * math.sin(omega * t)]))
    return f


def crank_inertia_index(im) -> int:
    """Index in â of the base parameter that is the first crank's inertia I_<crank> alone."""
    name = next(f"I_{k.name}" for k in im.mech.constraints if k.kind == "crank")
    exprs = im.base["expressions"]
    if name not in exprs:
        raise ValueError(f"{name} is not a base parameter of its own (base parameters: {exprs}); "
                         "its estimate is not defined")
    return exprs.index(name)


@dataclass
class MechanismRun:
    t: np.ndarray
    theta: np.ndarray          # θ the controller measured (from q)
    theta_plant: np.ndarray    # the plant's crank hinge angle
    theta_d: np.ndarray
    tau: np.ndarray
    F: np.ndarray
    a_hat: np.ndarray
    handle_force: np.ndarray   # (samples, grips, 3), force of each robot on the handle, world frame
    qdd: np.ndarray            # plant joint accelerations at each sample (same state and τ)
    q: np.ndarray
    qd: np.ndarray
    violation: np.ndarray      # grip violation (m) at each sample
    certificates: list = field(default_factory=list)
    metrics: dict = field(default_factory=dict)


def run_mechanism(mech_path, law: str, gains: dict, theta_d, I_c_true=None, duration: float = 10.0,
                  rate: float = 500.0, substeps: int | None = None, theta0=None, thetad0=None,
                  pi_controller=None, env_true: dict | None = None, c=None, tail: float = 1.0,
                  certify_every: int = 10, plant_options: dict | None = None, engine: str = "python",
                  controller_options: dict | None = None, plant_class=None) -> MechanismRun:
    """Closed loop of the θ-space ``law`` against MuJoCo (module docstring).

    ``law``: "adaptive" (gains Lambda, Kd, Gamma, optional a0, a_min, a_max, deadzone, and lambda_f
    for composite adaptation; eq. 8-8–8-10) or
    "computed-torque" (gains K1, K2; eq. 8-7/8-17; the model is ``pi_controller``, default the
    plant's true parameters, i.e. the exact model).  ``theta_d(t)`` → (θ_d, θ̇_d, θ̈_d).
    ``I_c_true``: the plant's crank inertia (default: the document's nominal value);
    ``env_true``: other true crank parameters.  The plant starts at θ0 (default θ_d(0)) with
    velocity θ̇0 (default θ̇_d(0)), on the constraint.  ``substeps``: MuJoCo steps per sample
    (default: the fewest that keep the step at most half the constraints' 1 ms time constant).
    ``plant_options``: passed to :class:`MujocoMechanism` (e.g. ``solimp``).  ``plant_class``: another
    plant with MujocoMechanism's interface (default MujocoMechanism; e.g. the rigid reduced-model plant
    ``studies_ch8.ReducedThetaPlant`` used to tell the sampled loop's error from the grip's compliance).
    ``engine``: "python" (the reference :class:`MechanismController`) or "c" (the generated C
    of :mod:`roboadapt.codegen.mechanism_c` through :class:`MechanismControllerC`, the same law
    and gains; a rejected C sample holds the last good torque, ``metrics["c_rejected"]`` counts
    them).  ``controller_options``: passed to the controller (e.g. ``project=True``).

    Metrics (``run.metrics``): θ̃ peak / RMS / final and max |θ̃| over the last ``tail`` seconds,
    the final estimate Î_c, the peak |τᵢ| per joint and peak |τᵢ|/cᵢ, the max handle force, the
    max grip violation (every MuJoCo step) and the robots' own loop residual (every sample), and over every ``certify_every``-th sample the minimum-norm certificate
    (max ‖Zᵀτ − F‖, max KKT residual, min cost increase of random null-space perturbations).
    """
    im = integrated(mech_path)
    tm = ThetaModel(im)
    T = 1.0 / float(rate)
    nsub = substeps or max(1, math.ceil(T / (0.5 * LOOP_SOLREF[0]) - 1e-9))
    env = dict(env_true or {})
    kname = next(k.name for k in im.mech.constraints if k.kind == "crank")
    if I_c_true is not None:
        env[f"I_{kname}"] = float(I_c_true)
    pi_true = im.pi_nominal.copy()
    names = im.param_names
    for k, v in env.items():
        if k in names:
            pi_true[names.index(k)] = v
    th_d0, thd_d0, _ = theta_d(0.0)
    th0 = np.atleast_1d(th_d0 if theta0 is None else theta0).astype(float)
    thd0 = np.atleast_1d(thd_d0 if thetad0 is None else thetad0).astype(float)
    if engine not in ("python", "c"):
        raise ValueError(f"engine: {engine!r} is not one of 'python', 'c'")
    if law not in ("adaptive", "computed-torque"):
        raise ValueError(f"law: {law!r} is not one of 'adaptive', 'computed-torque'")
    plant = (plant_class or MujocoMechanism)(im, theta0=th0, thetad0=thd0, env=env, **(plant_options or {}))
    copts = dict(controller_options or {})
    if engine == "c":
        from roboadapt.runtime.mechanism_binding import MechanismControllerC
        ctl = MechanismControllerC(im, law, gains, T, c,
                                   pi=(pi_true if pi_controller is None else pi_controller), **copts)
        ctl_law = ctl.law
    elif law == "adaptive":
        ctl_law = AdaptiveTheta(tm, gains["Lambda"], gains["Kd"], gains["Gamma"], gains.get("a0"),
                                gains.get("a_min"), gains.get("a_max"), gains.get("deadzone"),
                                gains.get("lambda_f"))
    else:
        ctl_law = ComputedTorqueTheta(tm, gains["K1"], gains["K2"], pi_true if pi_controller is None else pi_controller)
    if engine == "python":
        ctl = MechanismController(tm, ctl_law, T, c, **copts)
    rejected = 0
    steps = int(round(duration * rate))
    rec = {k: [] for k in ("t", "theta", "theta_plant", "theta_d", "tau", "F", "a", "hf", "qdd", "q", "qd", "viol", "loop")}
    certs = []
    for k in range(steps + 1):
        t = k * T
        q, qd = plant.q, plant.qd
        thd_, thdd_d, thddd = theta_d(t)
        tau = ctl.step(q, qd, thd_, thdd_d, thddd)
        if engine == "c" and ctl.status < 0:
            rejected += 1
            if ctl.theta is None:
                raise RuntimeError(f"the generated controller rejected the first sample ({ctl.status})")
        plant.forward(tau)
        rec["t"].append(t)
        rec["theta"].append(ctl.theta.copy())
        rec["theta_plant"].append(plant.theta)
        rec["theta_d"].append(np.atleast_1d(thd_).copy())
        rec["tau"].append(tau)
        rec["F"].append(ctl.F.copy())
        rec["a"].append(np.array(ctl_law.a, float).copy())
        rec["hf"].append(np.array(plant.handle_forces()))
        rec["qdd"].append(plant.qdd)
        rec["q"].append(q)
        rec["qd"].append(qd)
        rec["viol"].append(plant.grip_violation())
        rec["loop"].append(plant.loop_violation())
        if k % certify_every == 0:
            certs.append(min_norm_certificate(ctl.Z, ctl.F, tau, ctl.c, trials=8, rng=np.random.default_rng(k)))
        if k < steps:
            plant.advance(tau, T, nsub)
    A = {k: np.array(v) for k, v in rec.items()}
    run = MechanismRun(A["t"], A["theta"], A["theta_plant"], A["theta_d"], A["tau"], A["F"], A["a"], A["hf"],
                       A["qdd"], A["q"], A["qd"], A["viol"], certs)
    err = (run.theta - run.theta_d)[:, 0]
    last = run.t >= run.t[-1] - tail
    m = {"theta_err_peak": float(np.abs(err).max()), "theta_err_rms": float(np.sqrt(np.mean(err ** 2))),
         "theta_err_final": float(abs(err[-1])), "theta_err_tail_max": float(np.abs(err[last]).max()),
         "tau_peak": np.abs(run.tau).max(axis=0).tolist(),
         "tau_peak_over_limit": (np.abs(run.tau).max(axis=0) / ctl.c).tolist(),
         "handle_force_max": float(np.linalg.norm(run.handle_force, axis=2).max()),
         "violation_max": float(max(plant.max_violation, run.violation.max())),
         "loop_violation_max": float(A["loop"].max()),
         "min_norm_residual_max": max(c_["residual"] for c_ in certs),
         "min_norm_kkt_max": max(c_["kkt"] for c_ in certs),
         "min_norm_increase_min": min(c_["min_increase"] for c_ in certs),
         "substeps": nsub, "rate": rate, "engine": engine}
    if engine == "c":
        m["c_rejected"] = rejected
    if law == "adaptive" and run.a_hat.shape[1]:
        try:
            j = crank_inertia_index(im)
            m["I_c_hat_final"] = float(run.a_hat[-1, j])
            m["I_c_true"] = float(env.get(f"I_{kname}", pi_true[names.index(f"I_{kname}")]))
        except ValueError:
            pass
    run.metrics = m
    return run
