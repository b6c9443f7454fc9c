"""Chapter 8 studies of ``roboadapt reproduce``: §8.4.1 (one arm on a crank) and §8.4.2 (two arms).

The thesis gives no numbers for these examples, so each study states the claims of its section,
measures them on closed loops against MuJoCo (the bundled scenarios of
``robots/scenarios/mechanisms/``, run by :mod:`roboadapt.runtime.mechanism_scenario`) and reports
*holds* / *does not hold* with the numbers.  Each study is a :class:`~.verdicts.Study` with
``compute``; ``compute_841``/``compute_842`` take a ``duration`` (the tests use shorter runs).

How the claims are measured (decisions):

* **θ̃ → 0**: the largest |θ̃| over the last ``tail`` second is below 1 % of the initial offset.
* **Î_c → I_c**: the largest relative error of Î_c over the last third of the run is below 1 %
  (θ_d = sin 2t: θ̈_r, the crank's whole regressor, is nonzero most of the time).
* **τ is the weighted minimum-norm solution of Zᵀτ = F (eq. 8-12)**: at every sample the
  commanded τ equals a second formula for a single coordinate, τᵢ = cᵢ²zᵢF / Σⱼcⱼ²zⱼ², with Z
  re-evaluated at the logged joint positions (relative difference below 1e-10); the
  run's certificates (every 5th sample) show Zᵀτ = F and NᵀQτ = 0, which proves optimality; 16
  random null-space perturbations τ + Nw per certified sample all cost more.
* **Limits**: the same motion input F, at the same states, resolved otherwise (the unweighted
  minimum-norm solution Q = I, and each joint alone) is compared sample by sample with eq. 8-12:
  the fraction of samples at which some joint exceeds its limit cᵢ.  Eq. 8-12 minimizes
  Σ(τᵢ/cᵢ)², not the largest τᵢ/cᵢ, so "never beyond a limit where another solution is within"
  is a measured claim, not a theorem (the 2-norm only bounds the largest ratio within √n).
* **Internal force (§8.4.2)**: both hands hold the same handle point; the force of the two on the
  crank is f₁ + f₂ and the internal (squeezing) part is f_int = ½(f₁ − f₂), from MuJoCo's constraint
  forces.  "Bounded": its peak over the second half of the run (the second period of θ_d) is no
  larger than 1.1 × its peak over the first half, and finite.
* **Load share (§8.4.2, eq. 8-12)**: arm k's share of the motion input is zₖᵀτₖ / F.  Eq. 8-12 predicts
  it in closed form, sₖ = Σ_{i∈k} cᵢ²zᵢ² / Σᵢ cᵢ²zᵢ² (the configuration alone, not F).  Computed:
  zₖᵀτₖ / F with the commanded joint torques (the plant applies them unchanged: no saturation in
  these runs) and Z at the measured joint positions, at samples where |F| is above 5 % of its peak.
  Since the controller resolves τ at those same positions, the equality is eq. 8-12's algebra (an
  implementation check of the resolution in the loop, labelled so in the report); the physical side
  is each arm's share of the torque the handle forces put on the crank, from MuJoCo's constraint
  forces — a different quantity (it includes the arms' own weight and inertia carried through the
  handle).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .mechanism_control import ThetaModel, resolve_torque
from .verdicts import Claim, Study

SCENARIOS = Path(__file__).resolve().parents[1] / "robots" / "scenarios" / "mechanisms"


def _scn(name: str, duration):
    from . import mechanism_scenario as ms
    return ms.load(SCENARIOS / f"{name}.yaml", overrides={"duration": float(duration)} if duration else None)


def ms_load_rate(name: str, duration, rate: float):
    """A bundled scenario with its sample rate (and optionally its duration) overridden."""
    from . import mechanism_scenario as ms
    ov = {"rate": float(rate)}
    if duration:
        ov["duration"] = float(duration)
    return ms.load(SCENARIOS / f"{name}.yaml", overrides=ov)


class ReducedThetaPlant:
    """A rigid plant without MuJoCo: the reduced model M(θ)θ̈ + C_θθ̇ + g_θ + F_θ = Zᵀτ (eq. 8-3, 8-4) with
    the true parameters, RK4 under the zero-order hold, q = Q(θ) by Newton on the closure (eq. 8-1) and
    q̇ = Zθ̇ (eq. 8-2).  It has :class:`~roboadapt.runtime.mujoco_mechanism.MujocoMechanism`'s interface
    for ``run_mechanism(plant_class=…)``; it has no grip compliance, so its handle forces and joint
    accelerations are not measured (NaN) and its violations are 0.  Used once: to tell the sampled
    loop's error from the MuJoCo grip's compliance (§8.4.2, the Î_c ripple)."""

    def __init__(self, im, theta0=None, thetad0=None, env=None, tau_max=None):
        from .mechanism_control import ThetaModel
        if tau_max is not None:
            raise ValueError("tau_max: the reduced plant does not saturate")
        self.im, self.tm = im, ThetaModel(im)
        self.pi = im.pi_nominal.copy()
        for k, v in (env or {}).items():
            if k in im.param_names:
                self.pi[im.param_names.index(k)] = float(v)
        self.th = np.atleast_1d(np.asarray(theta0, float)).copy()
        self.thd = np.atleast_1d(np.asarray(thetad0, float)).copy()
        self._qs, self._key = im.solve_q(self.th), None
        self.max_violation = 0.0

    def _q(self, th):
        key = tuple(np.atleast_1d(th))
        if key != self._key:
            q, ok, _ = self.tm.project(self._qs, np.atleast_1d(th), 30, 1e-13)
            if not ok:
                raise RuntimeError(f"reduced plant: closure not solved at theta = {th}")
            self._qs, self._key = q, key
        return self._qs

    @property
    def q(self):
        return self._q(self.th).copy()

    @property
    def qd(self):
        return self.tm.Z(self._q(self.th), self.th) @ self.thd

    @property
    def theta(self):
        return self.th.copy()

    @property
    def qdd(self):
        return np.full(self.tm.n, np.nan)

    def forward(self, tau):
        pass

    def handle_forces(self):
        return [np.full(3, np.nan) for _ in self.im.mech.robots]

    def grip_violation(self) -> float:
        return 0.0

    def loop_violation(self) -> float:
        return 0.0

    def _acc(self, th, thd, tau):
        return self.tm.accel(self._q(th), th, thd, tau, self.pi)

    def advance(self, tau, T: float, nsub: int):
        h, tau = T / nsub, np.asarray(tau, float)
        for _ in range(nsub):
            x, v = self.th, self.thd
            a1 = self._acc(x, v, tau)
            a2 = self._acc(x + h / 2 * v, v + h / 2 * a1, tau)
            a3 = self._acc(x + h / 2 * (v + h / 2 * a1), v + h / 2 * a2, tau)
            a4 = self._acc(x + h * (v + h / 2 * a2), v + h * a3, tau)
            self.th = x + h * v + h * h / 6 * (a1 + a2 + a3)
            self.thd = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


def _run(scn, progress, plant_class=None):
    from . import mechanism_scenario as ms
    r = ms.run(scn, certify_every=5, plant_class=plant_class)
    (progress or (lambda line: None))(f"run {scn.name}: {scn.doc.duration:g} s against MuJoCo")
    return r


def _Z(scn, r) -> np.ndarray:
    tm = ThetaModel(scn.im)
    return np.array([tm.Z(q, th) for q, th in zip(r.q, r.theta)])       # (samples, n, n1)


def _figure(scn, r, out, figures, extra=None) -> list:
    if not figures:
        return []
    from . import mechanism_scenario as ms
    from .mechanism_plot import plot
    log = ms.log_arrays(scn, r)
    log.update(extra or {})
    fn = f"{scn.name}.png"
    plot(log, r.metrics, Path(out) / fn, title=f"{scn.name}: {scn.law} in θ against MuJoCo")
    return [(f"{scn.name}: θ̃, τ per arm, Î_c, handle force", fn)]


def _common(scn, r) -> dict:
    m = r.metrics
    last = r.t >= r.t[-1] - (r.t[-1] - r.t[0]) / 3.0
    Ic = m.get("I_c_true")
    a = np.asarray(r.a_hat)[:, 0]
    return {"theta_err_initial": m["theta_err_initial"], "theta_err_tail_max": m["theta_err_tail_max"],
            "tail_s": scn.doc.tail, "I_c_true": Ic, "I_c_hat_final": m.get("I_c_hat_final"),
            "I_c_rel_err_last_third": float(np.abs(a[last] / Ic - 1).max()) if Ic else None,
            "tau_peak": m["tau_peak"], "tau_peak_over_limit": m["tau_peak_over_limit"],
            "torque_limits": scn.c.tolist(), "handle_force_max": m["handle_force_max"],
            "violation_max": m["violation_max"], "duration": scn.doc.duration}


# ----------------------------------------------------------------------------- §8.4.1


def compute_841(out, figures=True, progress=None, duration=None) -> dict:
    """§8.4.1: the four-bar arm on a crank with unknown I_c (``fourbar_crank_adaptive``)."""
    scn = _scn("fourbar_crank_adaptive", duration)
    r = _run(scn, progress)
    Z = _Z(scn, r)[:, :, 0]                        # (samples, n): one coordinate
    F = np.asarray(r.F)[:, 0]
    c = scn.c
    tau = np.asarray(r.tau)
    # a second formula for eq. 8-12 with one coordinate
    closed = (c ** 2 * Z) * (F / np.sum((c * Z) ** 2, axis=1))[:, None]
    scale = np.maximum(np.abs(tau).max(axis=1), 1e-12)
    rel = float((np.abs(closed - tau).max(axis=1) / scale).max())
    # random null-space perturbations (an independent sampled illustration)
    rng = np.random.default_rng(841)
    inc_min, n_pert = np.inf, 0
    for k in range(0, len(F), 5):
        z = Z[k] / np.linalg.norm(Z[k])
        N = np.array([-z[1], z[0]])                # basis of ker zᵀ (two joints)
        cost = float(np.sum((tau[k] / c) ** 2))
        for w in rng.normal(size=16) * np.linalg.norm(tau[k]) * 10 ** rng.uniform(-3, 0, 16):
            t2 = tau[k] + w * N
            inc_min = min(inc_min, (float(np.sum((t2 / c) ** 2)) - cost) / max(cost, 1e-300))
            n_pert += 1
    # other resolutions of the same F at the same states
    alts = {"unweighted (Q = I)": np.array([resolve_torque(Z[k][:, None], [F[k]], np.ones(len(c)))
                                            for k in range(len(F))])}
    for j, name in enumerate(r.metrics["joints"]):
        t_j = np.zeros_like(tau)
        t_j[:, j] = F / Z[:, j]
        alts[f"{name} alone"] = t_j
    util = lambda T: np.abs(T / c).max(axis=1)  # noqa: E731
    u_w = util(tau)
    over_w = u_w > 1.0
    alt_rows = {}
    for name, T in alts.items():
        u = util(T)
        nz = np.abs(F) > 1e-9
        ratio = np.sum((T / c) ** 2, axis=1)[nz] / np.sum((tau / c) ** 2, axis=1)[nz]
        over = u > 1.0
        alt_rows[name] = {"peak_utilization": float(u.max()), "fraction_over_limit": float(over.mean()),
                          "samples_over_where_eq812_within": int(np.sum(over & ~over_w)),
                          "samples_eq812_over_where_this_within": int(np.sum(over_w & ~over)),
                          "cost_ratio_min": float(ratio.min()), "cost_ratio_median": float(np.median(ratio))}
    # the contrast: a θ_d that does not excite I_c (constant; only the initial offset's transient)
    from . import mechanism_scenario as ms
    still = ms.load(SCENARIOS / "fourbar_crank_adaptive.yaml",
                    overrides={"duration": min(float(duration or 6.0), 3.0), "name": "fourbar_crank_constant_theta_d",
                               "trajectory": {"type": "sinusoid", "center": 0.0, "amplitude": 0.0}})
    rs = _run(still, progress)
    certs = r.certificates
    res = _common(scn, r)
    res["constant_theta_d"] = {"duration": still.doc.duration, "I_c_hat_final": rs.metrics["I_c_hat_final"],
                               "I_c_rel_err_final": abs(rs.metrics["I_c_hat_final"] / rs.metrics["I_c_true"] - 1),
                               "theta_err_tail_max": rs.metrics["theta_err_tail_max"]}
    res.update({"closed_form_rel_diff_max": rel, "residual_max": r.metrics["min_norm_residual_max"],
                "kkt_max": r.metrics["min_norm_kkt_max"], "perturbations": n_pert,
                "perturbation_increase_min": float(inc_min), "certified_samples": len(certs),
                "eq812_peak_utilization": float(u_w.max()), "eq812_fraction_over_limit": float(over_w.mean()),
                "alternatives": alt_rows})
    return {"c841": res, "_metrics": res, "_figures": _figure(scn, r, out, figures)}


def _alt(R, name):
    return R["c841"]["alternatives"][name]


def _others_over(R):
    return {k: v for k, v in R["c841"]["alternatives"].items() if v["fraction_over_limit"] > 0}


CLAIMS_841 = [
    Claim("θ̃ → 0: the adaptive law in θ (eq. 8-8–8-10) makes the crank track θ_d despite the unknown I_c "
          "*(ours: tail |θ̃| < 1 % of the initial offset)*",
          lambda R: R["c841"]["theta_err_tail_max"] < 0.01 * R["c841"]["theta_err_initial"],
          measure=lambda R: (f"|θ̃| {R['c841']['theta_err_initial']:.3g} rad at t = 0, max "
                             f"{R['c841']['theta_err_tail_max']:.3g} rad over the last {R['c841']['tail_s']:g} s")),
    Claim("Î_c → I_c on an exciting θ_d (θ_d = sin 2t) *(ours: within 1 % over the last third of the run)*",
          lambda R: R["c841"]["I_c_rel_err_last_third"] < 0.01,
          measure=lambda R: (f"Î_c {R['c841']['I_c_hat_final']:.5g} at the end, true {R['c841']['I_c_true']:g}; "
                             f"worst over the last third {100 * R['c841']['I_c_rel_err_last_third']:.2f} %")),
    Claim("*(ours)* the qualifier \"on an exciting θ_d\" matters: with θ_d constant (only the initial offset's "
          "transient excites I_c) θ̃ → 0 still, but Î_c stays more than 5 % from I_c",
          lambda R: (R["c841"]["constant_theta_d"]["I_c_rel_err_final"] > 0.05
                     and R["c841"]["constant_theta_d"]["theta_err_tail_max"] < 0.01 * R["c841"]["theta_err_initial"]),
          measure=lambda R: (f"θ_d = 0 for {R['c841']['constant_theta_d']['duration']:g} s: Î_c ends at "
                             f"{R['c841']['constant_theta_d']['I_c_hat_final']:.4g} "
                             f"({100 * R['c841']['constant_theta_d']['I_c_rel_err_final']:.1f} % off), tail |θ̃| "
                             f"{R['c841']['constant_theta_d']['theta_err_tail_max']:.2g} rad")),
    Claim("τ is the weighted minimum-norm solution of Zᵀτ = F, τ = Q⁻¹Z[ZᵀQ⁻¹Z]⁻¹F, Q = diag(1/cᵢ²) (eq. 8-12)",
          lambda R: (R["c841"]["closed_form_rel_diff_max"] < 1e-10 and R["c841"]["residual_max"] < 1e-12
                     and R["c841"]["kkt_max"] < 1e-12),
          measure=lambda R: (f"vs. the closed form cᵢ²zᵢF/Σcⱼ²zⱼ²: ≤ {R['c841']['closed_form_rel_diff_max']:.1e} "
                             f"relative; ‖Zᵀτ − F‖ ≤ {R['c841']['residual_max']:.1e}, KKT ‖NᵀQτ‖/‖τ‖ ≤ "
                             f"{R['c841']['kkt_max']:.1e} at {R['c841']['certified_samples']} samples")),
    Claim("any other solution of Zᵀτ = F costs more (τᵀQτ) *(ours: every random null-space perturbation; the "
          "other resolutions at every sample, up to rounding where they coincide with eq. 8-12)*",
          lambda R: (R["c841"]["perturbation_increase_min"] > 0
                     and all(v["cost_ratio_min"] >= 1 - 1e-12 for v in R["c841"]["alternatives"].values())),
          rule="smaller",
          measure=lambda R: (f"{R['c841']['perturbations']} random null-space perturbations: smallest relative "
                             f"increase {R['c841']['perturbation_increase_min']:.2e}; cost of the other resolutions "
                             "over eq. 8-12's, min / median over the samples: "
                             + ", ".join(f"{v['cost_ratio_min']:.6f} / {v['cost_ratio_median']:.4g} ({k})"
                                         for k, v in R["c841"]["alternatives"].items())
                             + " (a minimum of 1 where a component of Z crosses zero: there the unweighted and a one-joint "
                               "solutions are eq. 8-12's)")),
    Claim("with eq. 8-12 no actuator exceeds its limit (limits 9 and 1.2 N·m: joint 2 is the weak one)",
          lambda R: R["c841"]["eq812_fraction_over_limit"] == 0,
          measure=lambda R: (f"peak max|τᵢ|/cᵢ {R['c841']['eq812_peak_utilization']:.3f}; per joint "
                             + ", ".join(f"{100 * u:.0f} %" for u in R["c841"]["tau_peak_over_limit"]))),
    Claim("no actuator exceeds its limit under eq. 8-12 where another solution of the same Zᵀτ = F keeps "
          "every actuator within its limit (and some other solution does exceed one)",
          lambda R: (all(v["samples_eq812_over_where_this_within"] == 0 for v in R["c841"]["alternatives"].values())
                     and bool(_others_over(R))),
          measure=lambda R: "; ".join(f"{k}: peak {v['peak_utilization']:.2f} of its limit, beyond a limit at "
                                      f"{100 * v['fraction_over_limit']:.0f} % of the samples"
                                      for k, v in R["c841"]["alternatives"].items())),
]

STUDY_841 = Study(
    "8.4.1", "One arm turning a crank with unknown inertia (adaptive control in θ, torque minimization)",
    [], {}, claims=CLAIMS_841, compute=compute_841,
    readings=["The thesis gives no numbers for §8.4.1: every claim is ours to measure.  The plant is MuJoCo "
              "(every joint of the four-bar arm and the crank, the grip as a constraint), not the controller's "
              "model; scenario `robots/scenarios/mechanisms/fourbar_crank_adaptive.yaml` (I_c 0.05 nominal, "
              "0.08 true; θ_d = sin 2t; θ̃(0) = 0.1 rad; Λ 10, K_d 1, Γ 1; 500 Hz).",
              "The other resolutions are evaluated for the same motion input F at the logged states; they are "
              "what another resolution would command, not separate closed loops (the same F gives the same "
              "motion, eq. 8-5)."])


# ----------------------------------------------------------------------------- §8.4.2


def _two_arm_numbers(scn, r) -> dict:
    Z = _Z(scn, r)[:, :, 0]                        # (samples, 4)
    tau, F, c = np.asarray(r.tau), np.asarray(r.F)[:, 0], scn.c
    n_left = len(scn.im.mech.robots[0].robot.coordinates)
    L, Rr = slice(0, n_left), slice(n_left, None)
    w = (c * Z) ** 2
    pred_right = w[:, Rr].sum(axis=1) / w.sum(axis=1)
    big = np.abs(F) > 0.05 * np.abs(F).max()
    meas_right = np.sum(Z[:, Rr] * tau[:, Rr], axis=1)[big] / F[big]
    meas_left = np.sum(Z[:, L] * tau[:, L], axis=1)[big] / F[big]
    from .mechanism_scenario import crank_torques
    tc = crank_torques(scn, r)                     # (samples, 2): each grip's torque on the crank
    T = tc.sum(axis=1)
    f = np.asarray(r.handle_force)[:, :, :2]
    f_int = 0.5 * (f[:, 0] - f[:, 1])
    f_net = f[:, 0] + f[:, 1]
    half = r.t >= r.t[-1] / 2
    fi = np.linalg.norm(f_int, axis=1)
    return {"share_right_predicted_mean": float(pred_right[big].mean()),
            "share_right_measured_mean": float(meas_right.mean()),
            "share_left_measured_mean": float(meas_left.mean()),
            "share_right_max_diff": float(np.abs(meas_right - pred_right[big]).max()),
            "crank_torque_share_right": float(np.sum(tc[:, 1] * T) / np.sum(T * T)),
            "internal_force_peak_first_half": float(fi[~half].max()),
            "internal_force_peak_second_half": float(fi[half].max()),
            "net_force_peak": float(np.linalg.norm(f_net, axis=1).max()),
            "internal_force_finite": bool(np.all(np.isfinite(fi))),
            "_f_int": f_int}


def compute_842(out, figures=True, progress=None, duration=None) -> dict:
    """§8.4.2: two two-link arms on one crank, equal limits and the right arm's limits cut tenfold."""
    res, figs = {}, []
    for key, name in (("equal", "two_arms_crank_adaptive"), ("weak", "two_arms_crank_weak_right")):
        scn = _scn(name, duration)
        r = _run(scn, progress)
        nums = _two_arm_numbers(scn, r)
        f_int = nums.pop("_f_int")
        res[key] = {**_common(scn, r), **nums}
        figs += _figure(scn, r, out, figures, {"internal_force": f_int})
        if key == "equal":
            a_equal = np.asarray(r.a_hat)[:, 0]
    # the Î_c ripple against the sample period: the same equal-limits run at 1 and 2 kHz (a first-order
    # discretization error halves with T; the grip's compliance and an unexcited direction would not)
    res["equal"]["ripple_by_rate"] = {500.0: res["equal"]["I_c_rel_err_last_third"]}
    for rate in (1000.0, 2000.0):
        scn = ms_load_rate("two_arms_crank_adaptive", duration, rate)
        res["equal"]["ripple_by_rate"][rate] = _common(scn, _run(scn, progress))["I_c_rel_err_last_third"]
    # the same 500 Hz loop on the rigid reduced model (no MuJoCo, no grip compliance)
    scn = _scn("two_arms_crank_adaptive", duration)
    rr = _run(scn, progress, plant_class=ReducedThetaPlant)
    res["equal"]["ripple_rigid_plant"] = _common(scn, rr)["I_c_rel_err_last_third"]
    res["equal"]["I_c_hat_rigid_vs_mujoco"] = float(np.abs(np.asarray(rr.a_hat)[:, 0] - a_equal).max())
    return {"c842": res, "_metrics": res, "_figures": figs}


def _e(R):
    return R["c842"]["equal"]


def _w(R):
    return R["c842"]["weak"]


CLAIMS_842 = [
    Claim("with two arms on one crank, θ̃ → 0 as with one (the same law, M = I_c + z₁ᵀH₁z₁ + z₂ᵀH₂z₂) "
          "*(ours: tail |θ̃| < 1 % of the initial offset, both runs)*",
          lambda R: all(x["theta_err_tail_max"] < 0.01 * x["theta_err_initial"] for x in (_e(R), _w(R))),
          measure=lambda R: "; ".join(f"{k}: |θ̃| {x['theta_err_initial']:.2g} rad at t = 0, max "
                                      f"{x['theta_err_tail_max']:.2g} rad over the last {x['tail_s']:g} s"
                                      for k, x in (("equal limits", _e(R)), ("weak right", _w(R))))),
    Claim("with two arms, Î_c → I_c as with one *(ours: the same test as §8.4.1, within 1 % over the last third of "
          "the run, both runs)*",
          lambda R: all(x["I_c_rel_err_last_third"] < 0.01 for x in (_e(R), _w(R))),
          why_not=lambda R: ("Î_c does not settle: it ripples about I_c with θ_d's period (it ends within "
                             + " and ".join(f"{100 * abs(x['I_c_hat_final'] / x['I_c_true'] - 1):.2f} %"
                                            for x in (_e(R), _w(R)))
                             + "). The ripple is the sampled loop's first-order error (the zero-order hold of τ "
                               "and the forward-Euler update): over the last third of the equal-limits run it is "
                             + ", ".join(f"{100 * v:.3f} % at {k:g} Hz" for k, v in
                                         sorted(_e(R)["ripple_by_rate"].items()))
                             + ", proportional to the period, so it tends to 0 (no unexcited direction); on "
                               "the rigid reduced model instead of MuJoCo (no grip compliance) the 500 Hz run gives "
                             + f"{100 * _e(R)['ripple_rigid_plant']:.3f} % and the same Î_c to "
                             + f"{_e(R)['I_c_hat_rigid_vs_mujoco']:.0e}, so it is not the grip"),
          measure=lambda R: "; ".join(f"{k}: Î_c {x['I_c_hat_final']:.4g} at the end (true {x['I_c_true']:g}), worst "
                                      f"{100 * x['I_c_rel_err_last_third']:.2f} % over the last third"
                                      for k, x in (("equal limits", _e(R)), ("weak right", _w(R))))),
    Claim("the internal force between the two arms stays bounded *(ours: ½|f₁ − f₂| from MuJoCo, its peak over the "
          "second half ≤ 1.1 × the first half's)*",
          lambda R: all(x["internal_force_finite"] and x["internal_force_peak_second_half"]
                        <= 1.1 * x["internal_force_peak_first_half"] for x in (_e(R), _w(R))),
          measure=lambda R: "; ".join(f"{k}: peak {x['internal_force_peak_first_half']:.3g} N then "
                                      f"{x['internal_force_peak_second_half']:.3g} N (net force on the crank peaks at "
                                      f"{x['net_force_peak']:.3g} N)"
                                      for k, x in (("equal limits", _e(R)), ("weak right", _w(R))))),
    Claim("dropping one arm's torque limits shifts the load to the other as eq. 8-12 predicts: the right arm's share "
          "zᵀτ/F of the motion input equals Σcᵢ²zᵢ²(right)/Σcᵢ²zᵢ² at every sample, and falls when its limits fall "
          "*(an implementation check: the commanded τ at the measured q, so the equality is eq. 8-12's algebra; the "
          "next claim is the plant's side)*",
          lambda R: (all(x["share_right_max_diff"] < 1e-9 for x in (_e(R), _w(R)))
                     and _w(R)["share_right_measured_mean"] < _e(R)["share_right_measured_mean"]
                     and _w(R)["share_left_measured_mean"] > _e(R)["share_left_measured_mean"]),
          measure=lambda R: (f"right arm's mean share {_e(R)['share_right_measured_mean']:.3f} → "
                             f"{_w(R)['share_right_measured_mean']:.4f} (predicted {_e(R)['share_right_predicted_mean']:.3f}"
                             f" → {_w(R)['share_right_predicted_mean']:.4f}; largest difference "
                             f"{max(_e(R)['share_right_max_diff'], _w(R)['share_right_max_diff']):.1e}); left arm's "
                             f"{_e(R)['share_left_measured_mean']:.3f} → {_w(R)['share_left_measured_mean']:.3f}")),
    Claim("*(ours)* the right arm's share of the torque the handle forces put on the crank (MuJoCo) falls too",
          lambda R: _w(R)["crank_torque_share_right"] < _e(R)["crank_torque_share_right"],
          why_not="the handle share includes each arm's own weight and inertia carried through the handle",
          measure=lambda R: (f"right grip's share of the crank torque {_e(R)['crank_torque_share_right']:.3f} → "
                             f"{_w(R)['crank_torque_share_right']:.3f}")),
]

STUDY_842 = Study(
    "8.4.2", "Two arms turning one crank (adaptive control in θ, torque minimization over both arms)",
    [], {}, claims=CLAIMS_842, compute=compute_842,
    readings=["The thesis gives no numbers for §8.4.2: every claim is ours to measure.  Scenarios "
              "`two_arms_crank_adaptive.yaml` (limits 50 N·m on every joint) and `two_arms_crank_weak_right.yaml` "
              "(the right arm's cut to 5 N·m) of `robots/scenarios/mechanisms/`: two two-link arms with gravity, "
              "I_c 0.2 nominal, 0.4 true, θ_d = 0.5 + sin 2t over two periods, Λ 10, K_d 5, Γ 5, 500 Hz.",
              "The internal force is the part of the two hands' forces that cancels on the crank; torque "
              "minimization does not minimize it, so only its boundedness is claimed."])

STUDIES = [STUDY_841, STUDY_842]
