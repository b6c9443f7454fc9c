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
* ``line`` / ``line_friction``: the straight wall, frictionless and with the document's μ = 0.1.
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


def compute(out, figures, say):
    from roboadapt.runtime.mujoco_contour import run_contour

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
    R["line_friction"] = {"mu": mu, "losses": rlf.metrics["contact_losses_after_first"],
                          "max_gap": rlf.metrics["max_gap_after_first"],
                          "no_force_frac": float(np.mean(~rlf.active[rlf.t > 0.02])),
                          "rn_peak": float(rlf.rn.max()), "eps": float(rlf.eps.mean())}
    rest = run_contour(line, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.0), 0.6)
    line.mu = 0.0
    nocomp = run_contour(line, "computed-torque", CT, {"epsilon0": e0, "k0": 20.0}, sinus(0.2), 0.6,
                         plant_options={"mu": mu})
    line.mu = mu
    wr = rest.t > 0.02
    R["line_friction"].update({"rest_err": float(np.abs(rest.rn - rest.rn_model)[wr].max()),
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
          why_not=lambda R: ("adaptation makes the motion along the contour converge, not the estimates: the normal "
                             "row uses M̂₂₁, b̂₂ of parameters that the tangential error does not identify; mean "
                             f"|r_n − ε| {_c(R)['adaptive']['adaptive']['force_err']:.2f} N. The §8.3.2 sensor option "
                             f"brings it to {_c(R)['adaptive']['adaptive_sensor']['force_err']:.3f} N"),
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
    Claim("On the line with the document's Coulomb friction μ = 0.1 the contact is held at r_n = ε",
          lambda R: _c(R)["line_friction"]["losses"] == 0 and _c(R)["line_friction"]["no_force_frac"] < 0.01,
          why_not=lambda R: ("against MuJoCo's sliding soft contact the tip chatters: the contact opens "
                             f"{_c(R)['line_friction']['losses']} times in 1 s (gaps up to "
                             f"{_c(R)['line_friction']['max_gap'] * 1e6:.1f} µm), no force on "
                             f"{100 * _c(R)['line_friction']['no_force_frac']:.0f} % of the samples, peaks of "
                             f"{_c(R)['line_friction']['rn_peak']:.1f} N for ε = "
                             f"{_c(R)['line_friction']['eps']:.2f} N. "
                             "Not the controller's friction model: without friction compensation it opens "
                             f"{_c(R)['line_friction']['nocomp_losses']} times in 0.6 s as well, while at rest (σ_d "
                             f"constant, same μ) r_n = ε to {_c(R)['line_friction']['rest_err']:.1e} N with "
                             f"{_c(R)['line_friction']['rest_losses']} separations; only sliding friction against "
                             "MuJoCo's soft contact does it (docs/contour-control.md)"),
          measure=lambda R: f"{_c(R)['line_friction']['losses']} openings in 1 s"),
]

STUDIES = [Study("8.4.3", "Following a contour: force specification, bounce, disturbances (MuJoCo contact plant)",
                 [], {}, claims=CLAIMS,
                 readings=["x is the document's coordinate (φ on the circle, x = Rφ); y points into the wall, so "
                           "ε₀ > 0 drives the tip onto it; the damping −k₃ẏ enters z₂ᵀτ with the sign that gives "
                           "eq. 8-27 (docs/contour-control.md)"],
                 compute=compute)]
