"""§8.4.3 (contour following) as a computed study of ``roboadapt reproduce``.

The thesis gives no numbers for §8.4.3; it states properties.  Each is measured here on the
bundled two-link arm against the MuJoCo contact plant (:mod:`roboadapt.runtime.mujoco_contour`)
and reported as holds / does not hold with its numbers.  Runs (all computed torque, K₁ = 20,
K₂ = 100, 500 Hz, 4 RK4 substeps, the exact model unless said otherwise):

* ``bounce``: the circle, the tip starting 1 cm off the wall at rest, ε₀ = 10 N/kg, k₀ = 5 1/s,
  the default contact (t_c = 1 ms, ζ = 1: the impact rebounds once, by 0.07 mm); every flight phase is compared
  with the solution of ÿ + k₀ẏ = ε₀ (eq. 8-28) started at its own lift-off state;
* ``exact``: the circle, in contact from the start, φ_d = 0.5 sin t;
* ``disturbed`` / ``sensor``: the same with constant unmodelled forces d_x = 0.5, d_y = −1.0 (the
  plant gets τ + Jᵀ(d_x, d_y)), without and with the §8.3.2 force-sensor option;
* ``below`` / ``above``: regulation at φ = 0 with d_x = +D_x = 1, d_y = −D_y = −1.5 and a constant
  ε at 0.95 and 1.05 times the threshold ε* = D_y + M₁₁⁻¹M₂₁D_x at that point;
* ``line`` / ``line_friction``: the straight wall, frictionless and with the document's μ = 0.1 (the
  plant's friction reference t_f = 0.5 s; also once with MuJoCo's default reference, which chatters,
  and one sliding state probed for the cause: :func:`sliding_probe`);
* ``adaptive_cause``: why the adapted model's normal force misses ε (:func:`adaptive_force_cause`).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from roboadapt.runtime.verdicts import Claim, Study

LINE = "robots/mechanisms/two_link_line.yaml"
CIRCLE = "robots/mechanisms/two_link_circle.yaml"
CT = {"K1": 20.0, "K2": 100.0}
#: the unknown payload of the adaptive runs: link 2 doubled in mass, centre of mass at 0.75 m, inertia 1.2
PAYLOAD = {"m_link2": 2.0, "mx_link2": 1.5, "Izz_link2": 1.2}
ADAPT = {"Lambda": 10.0, "Kd": 2.0, "Gamma": 20.0}


def _root() -> Path:
    return Path(__file__).resolve().parent.parent


def _cm(path):
    from roboadapt.runtime.contour_control import ContourModel
    from roboadapt.runtime.mechanism_sim import integrated
    return ContourModel(integrated(str(_root() / path)))


def sinus(amp, omega=1.0, centre=0.0):
    return lambda t: (centre + amp * math.sin(omega * t), amp * omega * math.cos(omega * t),
                      -amp * omega ** 2 * math.sin(omega * t))


def ode_y(y0, v0, k0, e0, t):
    """ÿ + k₀ẏ = ε₀ (eq. 8-28) from (y0, v0): y(t) = y0 + (ε₀/k₀)t + (v0 − ε₀/k₀)(1 − e^{−k₀t})/k₀."""
    vinf = e0 / k0
    return y0 + vinf * t + (v0 - vinf) * (1 - np.exp(-k0 * t)) / k0


def flight_phases(run):
    """Index ranges [a, b) of the samples without contact force (flights)."""
    act = run.active
    out, i = [], 0
    while i < len(act):
        if not act[i]:
            j = i
            while j < len(act) and not act[j]:
                j += 1
            out.append((i, j))
            i = j
        else:
            i += 1
    return out


def bounce_metrics(run, k0, e0, T):
    """Compare every flight phase of a run (≥ 3 samples) with eq. 8-28 from its first two samples."""
    errs, scale, phases = [], [], []
    for a, b in flight_phases(run):
        if b - a < 3:
            continue
        tt = run.t[a:b] - run.t[a]
        # the lift-off velocity v0 from the first two samples: y(T) of the ODE is affine in v0
        base = ode_y(run.y[a], 0.0, k0, e0, T)
        v0 = (run.y[a + 1] - base) / ((1 - math.exp(-k0 * T)) / k0)
        pred = ode_y(run.y[a], v0, k0, e0, tt)
        errs.append(float(np.abs(run.y[a:b] - pred).max()))
        scale.append(float(np.abs(run.y[a:b]).max()))
        phases.append((float(run.t[a]), float(run.t[b - 1]), float(np.abs(run.y[a:b]).max())))
    return {"phase_err": errs, "phase_height": scale, "phases": phases}


def sliding_probe(cm, v_t: float, solreffriction, y: float = 2e-7) -> dict:
    """One sliding state of the frictional line in MuJoCo: the grip point ``y`` (m) inside the wall at
    σ = 0, moving along it at ``v_t`` (m/s), the computed-torque law's τ (σ̇_d = v_t, ε₀ = 10).  Returns
    MuJoCo's normal and friction forces, the controller's ε, the constraint residuals
    jar = J q̈ − a_ref of the normal row and of the friction row along the slip, the effective mass
    along the normal m_n = 1/(J H⁻¹ Jᵀ), and the friction rows' reference acceleration, and λ = jar + R f (the residual plus the
    regularization's share).  In a sliding contact the convex model puts λ on the dual cone's
    boundary, λ_n = μ |λ_t| (module docstring of ``mujoco_contour``, "Friction")."""
    from roboadapt.runtime.contour_control import ContourController
    from roboadapt.runtime.mujoco_contour import MujocoContour

    q_on = cm.im.solve_q([0.0])
    plant = MujocoContour(cm, None, q_ref=q_on, solreffriction=solreffriction)
    ctl = ContourController(cm, "computed-torque", CT, {"epsilon0": 10.0, "k0": 20.0}, 1 / 500.0)
    Z = np.array(cm.im.function("Z")(q_on, [0.0])).ravel()
    plant.set_state(cm.point_q(0.0, y, q_on), Z * v_t)
    plant.forward(ctl.step(plant.q, plant.qd, 0.0, v_t, 0.0))
    d, c = plant.data, plant.contact()
    rows = c["rows"]
    J = np.array(d.efc_J).reshape(d.nefc, plant.model.nv)
    jar = J[rows] @ d.qacc - d.efc_aref[rows]
    lam = jar + d.efc_R[rows] * d.efc_force[rows]          # the dual variable: jar plus the regularization's share
    Minv_J = np.zeros(plant.model.nv)
    plant.mj.mj_solveM(plant.model, d, Minv_J.reshape(1, -1), J[rows[0]].reshape(1, -1))
    return {"normal": c["normal"], "friction": c["friction"], "eps": ctl.last["eps"], "jar_n": float(jar[0]),
            "mu_jar_t": float(cm.mu * np.linalg.norm(jar[1:3])),
            "lam_n": float(lam[0]), "mu_lam_t": float(cm.mu * np.linalg.norm(lam[1:3])), "m_n": float(1.0 / (J[rows[0]] @ Minv_J)),
            "aref_t": float(np.linalg.norm(d.efc_aref[rows[1:3]])), "acc_n": float(J[rows[0]] @ d.qacc)}


def exciting_from_rest(t):
    """φ_d = 0.8(1 − cos 1.3t) − 0.5(1 − cos 3.7t): two frequencies, at rest at t = 0."""
    return (0.8 * (1 - math.cos(1.3 * t)) - 0.5 * (1 - math.cos(3.7 * t)),
            0.8 * 1.3 * math.sin(1.3 * t) - 0.5 * 3.7 * math.sin(3.7 * t),
            0.8 * 1.69 * math.cos(1.3 * t) - 0.5 * 13.69 * math.cos(3.7 * t))


def tangential_identifiable(cm, samples: int = 200, seed: int = 1):
    """The parameter combinations the motion along the contour identifies, and whether the normal row
    depends on others.  On the surface (y = ẏ = 0) at random (σ, σ̇, σ̇_r, σ̈_r): the adaptive law's
    rows Y_U stacked into A; the normal row's model part b₂ + M₂₁σ̈ (eq. 8-19, linear in π) as a
    gradient g_U per state.  Returns the rank of A, its singular values (relative), the projector P on
    its row space, and max ‖(1 − P)g‖/‖g‖ (0: the normal row needs only identifiable combinations)."""
    U = cm.unknown
    n = len(cm.pi_nominal)
    rng = np.random.default_rng(seed)
    A, G = [], []
    for _ in range(samples):
        s = float(rng.uniform(*cm.range))
        sd, sdr, sddr = rng.normal(size=3)
        q = cm.im.solve_q([s])
        qd = np.array(cm.im.function("Z")(q, [s])).ravel() * sd
        A.append(cm.regressor(q, qd, s, 0.0, sd, 0.0, sdr, sddr)[U])

        def nrow(pi):
            M, b, _, _ = cm.quantities(q, qd, s, 0.0, sd, 0.0, pi)
            return b[1] + M[1, 0] * sddr
        base = nrow(np.zeros(n))
        G.append([nrow(np.eye(n)[i]) - base for i in U])
    A, G = np.array(A), np.array(G)
    _, sv, Vt = np.linalg.svd(A)
    r = int(np.sum(sv > 1e-9 * sv[0]))
    P = Vt[:r].T @ Vt[:r]
    res = np.linalg.norm(G - G @ P, axis=1) / np.maximum(np.linalg.norm(G, axis=1), 1e-300)
    return {"rank": r, "n_unknown": len(U), "sv_rel": (sv / sv[0]).tolist(), "P": P, "normal_outside": float(res.max())}


def adaptive_force_cause(cm, pi_true, traj, duration, traj_exc, duration_exc):
    """Why the adapted model's normal force misses ε: (1) the rigid normal force of the controller's own τ
    with the *true* model, r_n* = F_y − b₂ − M₂₁(F_x − b₁)/M₁₁ (μ = 0), against MuJoCo's; (2) its error split
    into b₂ − b̂₂ and the inertial part; (3) the estimate error on the identifiable combinations
    ‖P(π̂ − π)‖ (``tangential_identifiable``) at the start and the end, on the study's path and on an
    exciting path from rest."""
    from roboadapt.runtime.contour_control import ContourController
    from roboadapt.runtime.mujoco_contour import run_contour

    ident = tangential_identifiable(cm)
    P, U = ident["P"], cm.unknown

    class Recording(ContourController):
        def step(self, q, qd, *a):
            tau = super().step(q, qd, *a)
            L = self.last
            M, b, _, _ = self.cm.quantities(q, qd, L["sig"], L["y"], L["sigd"], L["yd"], pi_true)
            sdd = (L["Fx"] - b[0]) / M[0, 0]
            self.rec.append((L["Fy"] - b[1] - M[1, 0] * sdd, b[1] - L["b"][1]))
            return tau

    out = {"rank": ident["rank"], "n_unknown": ident["n_unknown"], "sv_min_rel": ident["sv_rel"][ident["rank"] - 1],
           "normal_outside": ident["normal_outside"]}
    for name, tr, dur in (("study", traj, duration), ("exciting", traj_exc, duration_exc)):
        ctl = Recording(cm, "adaptive", ADAPT, {"epsilon0": 10.0, "k0": 20.0}, 1 / 500.0)
        ctl.rec = []
        r = run_contour(cm, "adaptive", ADAPT, {"epsilon0": 10.0, "k0": 20.0}, tr, dur, pi_true=pi_true,
                        controller=ctl)
        a = np.array(ctl.rec)
        w = r.t > dur - 0.5
        out[name] = {"force_err": float(np.abs(r.rn - r.eps)[w].mean()),
                     "rigid_vs_mujoco": float(np.abs(a[:, 0] - r.rn)[w].max()),
                     "b2_part": float(np.abs(a[w, 1]).mean()),
                     "ident_err_start": float(np.linalg.norm(P @ (r.pi_hat[0][U] - pi_true[U]))),
                     "ident_err_end": float(np.linalg.norm(P @ (r.pi_hat[-1][U] - pi_true[U]))),
                     "e_tail": float(np.abs(r.e[w]).max()), "duration": dur}
    return out


def compute(out, figures, say):
    from roboadapt.runtime.mujoco_contour import CONTACT_SOLREFFRICTION, run_contour

    out = Path(out)
    R = {}
    circ = _cm(CIRCLE)
    T = 1 / 500.0
    # ---------------------------------------------------------------- bounce
    k0, e0, y0 = 5.0, 10.0, -0.01
    rb = run_contour(circ, "computed-torque", CT, {"epsilon0": e0, "k0": k0}, sinus(0.5), 1.5, y0=y0)
    bm = bounce_metrics(rb, k0, e0, T)
    first = rb.metrics["first_contact_time"]
    n0 = int(round(rb.metrics["first_touch_time"] / T))
    approach = ode_y(y0, 0.0, k0, e0, rb.t[:n0])
    settle = rb.metrics["contact_loss_times"][-1] if rb.metrics["contact_loss_times"] else first
    R["bounce"] = {"first_contact": first, "approach_err": float(np.abs(rb.y[:n0] - approach).max()),
                   "n_flights": len(bm["phases"]), "phase_err_rel": max(e / max(h, 1e-12) for e, h in
                                                                         zip(bm["phase_err"], bm["phase_height"])),
                   "heights": [p[2] for p in bm["phases"]], "settle": settle,
                   "e_bounce": float(np.abs(rb.e[rb.t <= settle]).max()),
                   "e_tail": float(np.abs(rb.e[rb.t > 1.2]).max()),
                   "final_active": bool(rb.active[-50:].all())}
    say("§8.4.3: bounce run done")
    # ---------------------------------------------------------------- exact model
    rx = run_contour(circ, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.5), 1.0)
    w = rx.t > 0.02
    R["exact"] = {"err": float(np.abs(rx.rn - rx.rn_model)[w].max()), "bound": float(rx.bound[w].max()),
                  "within": bool(np.all(np.abs(rx.rn - rx.rn_model)[w] <= rx.bound[w])),
                  "eps_range": (float(rx.eps.min()), float(rx.eps.max())),
                  "e_tail": float(np.abs(rx.e[rx.t > 0.5]).max()), "pen_max": float(rx.penetration.max()),
                  "losses": rx.metrics["contact_losses_after_first"] + rx.metrics["micro_separations"]}
    # ---------------------------------------------------------------- disturbances, sensor
    dist = lambda t: (0.5, -1.0)          # noqa: E731
    rd = run_contour(circ, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.5), 1.0, disturbance=dist)
    rs = run_contour(circ, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0, "sensor": {"period": 10, "alpha": 0.5}},
                     sinus(0.5), 1.0, disturbance=dist)
    w = rd.t > 0.02
    ws = rs.t > 0.2
    R["disturbed"] = {"err_832": float(np.abs(rd.rn - rd.rn_theory)[w].max()),
                      "shift": float(np.abs(rd.rn - rd.eps)[w].mean()),
                      "bound": float(rd.bound[w].max()),
                      "sensor_err": float(np.abs(rs.rn - rs.eps)[ws].mean()),
                      "nosensor_err": float(np.abs(rd.rn - rd.eps)[ws].mean())}
    say("§8.4.3: disturbance runs done")
    # ---------------------------------------------------------------- contact guarantee threshold
    q0 = circ.im.solve_q([0.0])
    _, ratio = circ.shaping_mass(q0, 0.0)
    Dx, Dy = 1.0, 1.5
    eps_star = Dy + abs(ratio) * Dx
    dsgn = math.copysign(1.0, ratio)
    thr = {}
    for name, f in (("below", 0.95), ("above", 1.05), ("margin", 1.5)):
        r = run_contour(circ, "computed-torque", CT, {"epsilon": f * eps_star, "k0": 20.0}, lambda t: (0.0, 0.0, 0.0),
                        0.5, disturbance=lambda t: (dsgn * Dx, -Dy))
        neg = np.nonzero(r.rn_theory <= 0)[0]
        lost = np.nonzero(~r.active[1:])[0] + 1      # sample 0 sits exactly on the surface (no force yet)
        thr[name] = {"eps": f * eps_star, "t_pred": float(r.t[neg[0]]) if neg.size else None,
                     "t_loss": float(r.t[lost[0]]) if lost.size else None,
                     "max_gap": r.metrics["max_gap_after_first"], "rn_min": float(r.rn.min()),
                     "sig_end": float(r.sig[-1])}
    R["threshold"] = {"eps_star": eps_star, "ratio": ratio, **thr}
    say("§8.4.3: threshold runs done")
    # ---------------------------------------------------------------- unknown payload: the adaptive law
    pt = circ.pi_nominal.copy()
    names = [p.name for p in circ.model.params]
    for k, v in PAYLOAD.items():
        pt[names.index(k)] = v
    tr = sinus(0.5, 2.0)
    ad = {}
    for name, law, gains, extra in (("ct_nominal", "computed-torque", CT, {}),
                                    ("adaptive_g0", "adaptive", dict(ADAPT, Gamma=0.0), {}),
                                    ("adaptive", "adaptive", ADAPT, {}),
                                    ("adaptive_sensor", "adaptive", ADAPT, {"sensor": {"period": 10, "alpha": 0.5}})):
        r = run_contour(circ, law, gains, {"epsilon0": e0, "k0": 20.0, **extra}, tr, 2.0, pi_true=pt)
        w = r.t > 1.5
        ad[name] = {"e_tail": float(np.abs(r.e[w]).max()), "force_err": float(np.abs(r.rn - r.eps)[w].mean()),
                    "eps": float(r.eps[w].mean()), "losses": r.metrics["contact_losses_after_first"]}
    R["adaptive"] = ad
    R["adaptive_cause"] = adaptive_force_cause(circ, pt, tr, 2.0, exciting_from_rest, 20.0)
    say("§8.4.3: adaptive runs done")
    # ---------------------------------------------------------------- the line
    line = _cm(LINE)
    mu = line.mu
    line.mu = 0.0
    rl = run_contour(line, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.2), 1.0,
                     plant_options={"mu": 0.0})
    line.mu = mu
    rlf = run_contour(line, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.2), 1.0)
    wl = (rl.t > 0.02) & rl.active & np.r_[False, rl.active[:-1]]
    R["line"] = {"err_median": float(np.median(np.abs(rl.rn - rl.rn_model)[wl])),
                 "within_frac": float(np.mean(np.abs(rl.rn - rl.rn_model)[wl] <= rl.bound[wl] + 1e-9)),
                 "micro": rl.metrics["micro_separations"], "losses": rl.metrics["contact_losses_after_first"],
                 "max_gap": rl.metrics["max_gap_after_first"], "e_tail": float(np.abs(rl.e[rl.t > 0.5]).max())}
    # the line with friction: the plant's friction reference (mujoco_contour.CONTACT_SOLREFFRICTION) and
    # MuJoCo's default (the friction rows use the contact's solref), which chatters
    wf = (rlf.t > 0.02) & rlf.active & np.r_[False, rlf.active[:-1]]
    ef = np.abs(rlf.rn - rlf.rn_model)
    sd = np.gradient(rlf.sig, rlf.t)
    sl = (rlf.t > 0.02) & rlf.active & (np.abs(sd) > 0.02)
    R["line_friction"] = {"mu": mu, "losses": rlf.metrics["contact_losses_after_first"],
                          "micro": rlf.metrics["micro_separations"],
                          "max_gap": rlf.metrics["max_gap_after_first"],
                          "no_force_frac": float(np.mean(~rlf.active[rlf.t > 0.02])),
                          "err_median": float(np.median(ef[wf])),
                          "within_frac": float(np.mean(ef[wf] <= rlf.bound[wf] + 1e-9)),
                          "err_p99": float(np.quantile(ef[wf], 0.99)),
                          "err_median_early": float(np.median(ef[wf & (rlf.t < 0.2)])),
                          "err_median_late": float(np.median(ef[wf & (rlf.t > 0.5)])),
                          "within_late": float(np.mean((ef <= rlf.bound + 1e-9)[wf & (rlf.t > 0.5)])),
                          "cone_ratio_min": float((np.abs(rlf.rt[sl]) / (mu * rlf.rn[sl])).min()),
                          "rn_peak": float(rlf.rn.max()), "eps": float(rlf.eps.mean()),
                          "e_tail": float(np.abs(rlf.e[rlf.t > 0.5]).max())}
    dflt = run_contour(line, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.2), 1.0,
                       plant_options={"solreffriction": None})
    R["line_friction"].update({"default_losses": dflt.metrics["contact_losses_after_first"],
                               "default_no_force_frac": float(np.mean(~dflt.active[dflt.t > 0.02])),
                               "default_rn_peak": float(dflt.rn.max()),
                               "default_max_gap": dflt.metrics["max_gap_after_first"]})
    R["line_friction"]["probe"] = {name: sliding_probe(line, 0.2, sf) for name, sf in
                                   (("default", None), ("chosen", CONTACT_SOLREFFRICTION))}
    rest = run_contour(line, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.0), 0.6)
    line.mu = 0.0
    nocomp = run_contour(line, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.2), 0.6,
                         plant_options={"mu": mu, "solreffriction": None})
    line.mu = mu
    wr = rest.t > 0.02
    R["line_friction"].update({"rest_err": float(np.abs(rest.rn - rest.rn_model)[wr].max()),
                               "rest_e": float(np.abs(rest.e[wr]).max()),
                               "rest_losses": (rest.metrics["contact_losses_after_first"]
                                               + rest.metrics["micro_separations"]),
                               "nocomp_losses": nocomp.metrics["contact_losses_after_first"]})
    say("§8.4.3: line runs done")
    figs = []
    if figures:
        figs = _figures(out, rb, (y0, k0, e0), rd, rs, rlf)
    return {"contour": R, "_metrics": _jsonable(R), "_figures": figs}


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return x


def _figures(out, rb, ode, rd, rs, rlf):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    y0, k0, e0 = ode
    files = []
    fig, ax = plt.subplots(4, 1, figsize=(6.5, 9), sharex=True)
    ax[0].plot(rb.t, rb.y * 1e3, "k-", label="y (MuJoCo)")
    n0 = int(np.argmax(rb.active))
    ax[0].plot(rb.t[:n0], ode_y(y0, 0.0, k0, e0, rb.t[:n0]) * 1e3, "r--", label="ÿ + k₀ẏ = ε₀")
    ax[0].set_ylabel("y (mm)")
    ax[0].legend(fontsize=8)
    ax[1].plot(rb.t, rb.e * 1e3, "k-")
    ax[1].set_ylabel("x̃ = φ − φ_d (mrad)")
    ax[2].plot(rb.t, rb.tau[:, 0], "k-", label="τ₁")
    ax[2].plot(rb.t, rb.tau[:, 1], "k--", label="τ₂")
    ax[2].set_ylabel("τ (N·m)")
    ax[2].legend(fontsize=8)
    ax[3].plot(rb.t, rb.rn, "k-", label="r_n (MuJoCo)")
    ax[3].plot(rb.t, rb.eps, "r--", label="ε")
    ax[3].set_ylabel("contact force (N)")
    ax[3].set_ylim(0, max(3 * float(rb.eps.max()), 1.0))
    ax[3].legend(fontsize=8)
    ax[3].set_xlabel("t (s)")
    fig.suptitle("§8.4.3: circle, initial impact from 1 cm (ε₀ = 10, k₀ = 5; MuJoCo contact t_c = 1 ms, ζ = 1)")
    fig.tight_layout()
    fig.savefig(out / "s8_4_3_bounce.png", dpi=110)
    plt.close(fig)
    files.append(("§8.4.3 bounce: y, x̃, τ per joint, contact force", "s8_4_3_bounce.png"))
    fig, ax = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True)
    ax[0].plot(rd.t, rd.rn, "k-", label="r_n, no sensor")
    ax[0].plot(rd.t, rd.rn_theory, "r--", label="ε + d_y − M₂₁/M₁₁ d_x (eq. 8-32)")
    ax[0].plot(rs.t, rs.rn, "b-", label="r_n, §8.3.2 sensor option")
    ax[0].plot(rd.t, rd.eps, "g:", label="ε")
    ax[0].set_ylabel("contact force (N)")
    ax[0].legend(fontsize=8)
    ax[1].plot(rlf.t, rlf.rn, "k-", label="line, μ = 0.1: r_n")
    ax[1].plot(rlf.t, rlf.eps, "r--", label="ε")
    ax[1].set_ylabel("contact force (N)")
    ax[1].set_xlabel("t (s)")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "s8_4_3_forces.png", dpi=110)
    plt.close(fig)
    files.append(("§8.4.3 contact force under disturbances; the line with friction", "s8_4_3_forces.png"))
    return files


def _t(t):
    return "never" if t is None else f"{t:.3f} s"


def _c(R):
    return R["contour"]


def _lf(R):
    return R["contour"]["line_friction"]


CLAIMS = [
    Claim("Off the surface the normal motion obeys ÿ + k₀ẏ = ε₀ (eq. 8-28): the approach from 1 cm and every later "
          "flight phase match the ODE to 2 % of their height (the controller's zero-order hold at 500 Hz is the "
          "difference: the ODE is continuous-time)",
          lambda R: _c(R)["bounce"]["approach_err"] < 0.02 * 0.01 and _c(R)["bounce"]["phase_err_rel"] < 0.02,
          measure=lambda R: (f"approach error {_c(R)['bounce']['approach_err']:.2e} m (first contact at "
                             f"{_c(R)['bounce']['first_contact']:.3f} s); {_c(R)['bounce']['n_flights']} flights, "
                             f"worst relative error {_c(R)['bounce']['phase_err_rel']:.3f}")),
    Claim("The bounce settles: after the last lift-off the contact is held to the end of the run",
          lambda R: _c(R)["bounce"]["final_active"] and _c(R)["bounce"]["settle"] < 1.0,
          measure=lambda R: (f"last lift-off at {_c(R)['bounce']['settle']:.3f} s; bounce heights "
                             + ", ".join(f"{h * 1e3:.3g}" for h in _c(R)['bounce']['heights'][:8]) + " mm")),
    Claim("x̃ stays bounded during the bounce and converges once the contact holds",
          lambda R: _c(R)["bounce"]["e_bounce"] < 0.1 and _c(R)["bounce"]["e_tail"] < 0.1 * _c(R)["bounce"]["e_bounce"],
          measure=lambda R: (f"max |x̃| {_c(R)['bounce']['e_bounce']:.2e} rad until the last lift-off, "
                             f"{_c(R)['bounce']['e_tail']:.2e} rad over the last 0.3 s")),
    Claim("With the exact model r_n = ε (within the soft contact's admissible error, every sample after 20 ms)",
          lambda R: _c(R)["exact"]["within"] and _c(R)["exact"]["losses"] == 0,
          measure=lambda R: (f"max |r_n − ε| {_c(R)['exact']['err']:.2e} N (bound ≤ {_c(R)['exact']['bound']:.2e} N), "
                             f"ε in [{_c(R)['exact']['eps_range'][0]:.2f}, {_c(R)['exact']['eps_range'][1]:.2f}] N, "
                             f"penetration ≤ {_c(R)['exact']['pen_max']:.1e} m")),
    Claim("Under unmodelled forces r_n = ε + d_y − M₁₁⁻¹M₂₁d_x (eq. 8-32)",
          lambda R: _c(R)["disturbed"]["err_832"] < 0.01 * _c(R)["disturbed"]["shift"] + _c(R)["disturbed"]["bound"],
          measure=lambda R: (f"max |r_n − eq. 8-32| {_c(R)['disturbed']['err_832']:.2e} N for a mean shift "
                             f"|r_n − ε| of {_c(R)['disturbed']['shift']:.3f} N")),
    Claim("Contact is lost exactly when ε falls below the disturbance terms of eq. 8-32 (ε + d_y − M₁₁⁻¹M₂₁d_x ≤ 0): "
          "with the worst-case constant d_x = ±D_x, d_y = −D_y and ε = 0.95, 1.05, 1.5 × (D_y + |M₁₁⁻¹M₂₁|D_x) at "
          "the start, the contact opens in the sample where eq. 8-32 crosses zero (±10 ms), and never if it does not",
          lambda R: all((v["t_pred"] is None) == (v["t_loss"] is None) and
                        (v["t_pred"] is None or abs(v["t_pred"] - v["t_loss"]) <= 0.010)
                        for k, v in _c(R)["threshold"].items() if isinstance(v, dict)),
          measure=lambda R: "; ".join(f"ε = {v['eps']:.3f} N: eq. 8-32 reaches zero at {_t(v['t_pred'])}, "
                                      f"contact opens at {_t(v['t_loss'])}"
                                      for k, v in _c(R)["threshold"].items() if isinstance(v, dict))),
    Claim("The §8.3.2 force-sensor option cancels the disturbance: the mean force error falls by at least 90 %",
          lambda R: _c(R)["disturbed"]["sensor_err"] < 0.1 * _c(R)["disturbed"]["nosensor_err"],
          measure=lambda R: (f"mean |r_n − ε| after 0.2 s: {_c(R)['disturbed']['nosensor_err']:.3f} N without, "
                             f"{_c(R)['disturbed']['sensor_err']:.2e} N with the sensor option")),
    Claim("With an unknown payload the adaptive law along the contour (eq. 8-8–8-10 in σ) tracks: |x̃| over the last "
          "0.5 s at least 100 times smaller than without adaptation (Γ = 0) and than computed torque with the "
          "nominal model",
          lambda R: _c(R)["adaptive"]["adaptive"]["e_tail"] * 100 < min(_c(R)["adaptive"]["adaptive_g0"]["e_tail"],
                                                                      _c(R)["adaptive"]["ct_nominal"]["e_tail"]),
          measure=lambda R: (f"|x̃| tail: adaptive {_c(R)['adaptive']['adaptive']['e_tail']:.2e}, Γ = 0 "
                             f"{_c(R)['adaptive']['adaptive_g0']['e_tail']:.2e}, nominal computed torque "
                             f"{_c(R)['adaptive']['ct_nominal']['e_tail']:.2e} rad")),
    Claim("With an unknown payload the force specification from the adapted model still gives r_n = ε (within 5 %)",
          lambda R: _c(R)["adaptive"]["adaptive"]["force_err"] < 0.05 * _c(R)["adaptive"]["adaptive"]["eps"],
          why_not=lambda R: (lambda A: (
              "adaptation makes the motion along the contour converge, not the estimates. The normal row needs only "
              f"combinations the tangential motion identifies ({A['rank']} of {A['n_unknown']} unknowns; its "
              f"gradient lies in the tangential regressor's row space to {A['normal_outside']:.0e}), but the "
              "gradient law does not converge them in the run: the estimate error on those combinations goes "
              f"from {A['study']['ident_err_start']:.2f} to {A['study']['ident_err_end']:.2f} in "
              f"{A['study']['duration']:g} s (weakest direction {A['sv_min_rel']:.3f} of the strongest). The rigid "
              f"force of the controller's own τ with the true model equals MuJoCo's to "
              f"{A['study']['rigid_vs_mujoco']:.0e} N, and b₂ − b̂₂ makes {A['study']['b2_part']:.2f} N of it. On "
              f"an exciting path from rest ({A['exciting']['duration']:g} s) the error on the identifiable "
              f"combinations only falls from {A['exciting']['ident_err_start']:.2f} to "
              f"{A['exciting']['ident_err_end']:.2f} and |r_n − ε| stays {A['exciting']['force_err']:.2f} N. "
              f"The §8.3.2 sensor option brings it to {_c(R)['adaptive']['adaptive_sensor']['force_err']:.3f} N"))(
              _c(R)["adaptive_cause"]),
          measure=lambda R: (f"mean |r_n − ε| over the last 0.5 s: {_c(R)['adaptive']['adaptive']['force_err']:.2f} N "
                             f"(with the sensor option {_c(R)['adaptive']['adaptive_sensor']['force_err']:.3f} N)")),
    Claim("On the frictionless line r_n = ε as well, within the soft contact's admissible error at ≥ 99 % of the "
          "samples in contact (the sample after a re-contact excluded)",
          lambda R: _c(R)["line"]["within_frac"] > 0.99 and _c(R)["line"]["losses"] == 0,
          why_not=lambda R: ("the plane contact breathes: the grip point separates by nanometres "
                             f"({_c(R)['line']['micro']} samples without force), and each re-contact is a transient "
                             "the rigid model does not have; the circle's tendon limit does not do this"),
          measure=lambda R: (f"median |r_n − ε| {_c(R)['line']['err_median']:.2e} N, "
                             f"{100 * _c(R)['line']['within_frac']:.1f} % "
                             f"of the contact samples within the bound; {_c(R)['line']['micro']} micro-separations "
                             f"(gap ≤ {_c(R)['line']['max_gap']:.1e} m)")),
    Claim("MuJoCo's sliding friction with its default friction reference chatters for a cause of the plant, not "
          "of the controller: at a sliding state its convex contact model puts the residual on the dual cone's "
          "boundary (λ_n = μ|λ_t| to 1e-6 relative), so the normal row is pushed apart by μ times the friction rows' "
          "unmet reference −b v_t; with the plant's friction reference (t_f = 0.5 s) the same state has r_n within "
          "5 % of ε",
          lambda R: (abs(_lf(R)["probe"]["default"]["lam_n"] - _lf(R)["probe"]["default"]["mu_lam_t"])
                     <= 1e-6 * _lf(R)["probe"]["default"]["lam_n"]
                     and _lf(R)["probe"]["default"]["normal"] > 2 * _lf(R)["probe"]["default"]["eps"]
                     and abs(_lf(R)["probe"]["chosen"]["normal"] - _lf(R)["probe"]["chosen"]["eps"])
                     < 0.05 * _lf(R)["probe"]["chosen"]["eps"]),
          measure=lambda R: (f"at 0.2 m/s: MuJoCo's default λ_n = {_lf(R)['probe']['default']['lam_n']:.3f} m/s², "
                             f"μ|λ_t| = {_lf(R)['probe']['default']['mu_lam_t']:.3f} m/s² (reference "
                             f"{_lf(R)['probe']['default']['aref_t']:.0f} m/s²), r_n = "
                             f"{_lf(R)['probe']['default']['normal']:.2f} N for ε = "
                             f"{_lf(R)['probe']['default']['eps']:.2f} N (m_n λ_n = "
                             f"{_lf(R)['probe']['default']['m_n'] * _lf(R)['probe']['default']['lam_n']:.1f} N); "
                             f"t_f = 0.5 s: r_n = {_lf(R)['probe']['chosen']['normal']:.3f} N. In the 1 s run "
                             f"MuJoCo's default opens {_lf(R)['default_losses']} times "
                             f"(without friction compensation {_lf(R)['nocomp_losses']} times in 0.6 s), peaks "
                             f"{_lf(R)['default_rn_peak']:.1f} N")),
    Claim("On the line with the document's Coulomb friction μ = 0.1 the contact is held at r_n = ε (no opening, "
          "force on ≥ 99 % of the samples, r_n = ε within the soft contact's admissible error at ≥ 99 % of the "
          "samples in contact)",
          lambda R: (_lf(R)["losses"] == 0 and _lf(R)["no_force_frac"] < 0.01 and _lf(R)["within_frac"] > 0.99),
          why_not=lambda R: ("the same plant artefact, made smaller, not removed: the friction rows' residual "
                             "λ_t also holds the tip's tangential acceleration, so while the tracking loop's start "
                             "transient accelerates the tip along the wall the normal row still gets μ|λ_t| (median "
                             f"|r_n − ε| {_lf(R)['err_median_early']:.1e} N before 0.2 s, "
                             f"{_lf(R)['err_median_late']:.1e} N after 0.5 s with {100 * _lf(R)['within_late']:.0f} % "
                             "within the bound); a slower friction reference shrinks it further but lets a slip "
                             "creep instead of sticking (docs/contour-control.md). No MuJoCo setting gives both "
                             "Coulomb's exact sticking and no normal artefact; the rigid Lagrange-multiplier solution "
                             "with Coulomb friction (tests) has r_n = ε"),
          measure=lambda R: (f"{_lf(R)['losses']} openings in 1 s, no force on {100 * _lf(R)['no_force_frac']:.1f} % "
                             f"of the samples, median |r_n − ε| {_lf(R)['err_median']:.1e} N, 99th percentile "
                             f"{_lf(R)['err_p99']:.2f} N, {100 * _lf(R)['within_frac']:.1f} % within the bound; "
                             f"|f_t|/(μ r_n) ≥ {_lf(R)['cone_ratio_min']:.3f} while sliding; at rest r_n = ε to "
                             f"{_lf(R)['rest_err']:.1e} N (|x̃| ≤ {_lf(R)['rest_e']:.1e} rad); peak "
                             f"{_lf(R)['rn_peak']:.2f} N")),
]

STUDIES = [Study("8.4.3", "Following a contour: force specification, bounce, disturbances (MuJoCo contact plant)",
                 [], {}, claims=CLAIMS,
                 readings=["x is the document's coordinate (φ on the circle, x = Rφ); y points into the wall, so "
                           "ε₀ > 0 drives the tip onto it; the damping −k₃ẏ enters z₂ᵀτ with the sign that gives "
                           "eq. 8-27 (docs/contour-control.md)"],
                 compute=compute)]
