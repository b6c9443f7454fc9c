"""Figures in the style of the thesis (e.g. Fig. 3-6): errors, torques, estimates.

Decisions (the engineer reading the figure should not need the JSON next to it):

* one colour per coordinate (the same in the error and the torque panels) and one per
  estimate, from qualitative colour maps, so lines never share a colour within a panel;
* revolute coordinates: errors in degrees, torques in N·m; prismatic ones get their own
  panels, errors in mm and forces in N;
* each estimate is labelled with its physical expression (``a1 = m_load``; long
  expressions are shortened with "…"), its true value is a dotted line of the same colour,
  labelled "true a1" at its right end, with one legend entry explaining the dotted lines;
* legends sit to the right of the axes, never on the data;
* the delivered torque is drawn only for the coordinates where it differs from the command
  (saturation, actuator dynamics), in a lighter dashed line of the joint's colour.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

MAX_LABEL = 38


def _short(text: str, width: int = MAX_LABEL) -> str:
    return text if len(text) <= width else text[:width - 1].rstrip() + "…"


def _colours(k: int, plt):
    cmap = plt.get_cmap("tab10" if k <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(k)]


def estimate_labels(metrics: dict, log: dict | None = None) -> list[str]:
    """``a1 = <expression>`` for each base parameter (expressions from the metrics or the log's
    metadata, else the names alone)."""
    names = list(metrics.get("base_parameters", []))
    exprs = metrics.get("base_parameter_expressions")
    if exprs is None and log is not None and "parameter_expressions" in log:
        exprs = [str(x) for x in np.asarray(log["parameter_expressions"]).reshape(-1)]
    if exprs is None or len(exprs) != len(names):
        return names
    return [name if expr == name else f"{name} = {_short(expr)}" for name, expr in zip(names, exprs)]


def _differs(d: np.ndarray, ref: np.ndarray, shift: bool) -> bool:
    a, b = (d[1:], ref[:-1]) if shift else (d, ref)
    return bool(np.abs(a - b).max(initial=0.0) > 1e-9 * max(1.0, np.abs(ref).max(initial=0.0)))


def figure(log: dict, metrics: dict, title: str = "", estimate_unit: str = "SI units"):
    """The matplotlib figure (Agg); :func:`plot` saves it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    t = log["t"]
    n = log["q"].shape[1]
    names = list(metrics.get("joints", [f"joint {j + 1}" for j in range(n)]))
    units = list(metrics.get("joint_units", ["deg"] * n))
    pris = np.array([u == "m" for u in units])
    has_a = log["a_hat"].ndim == 2 and log["a_hat"].shape[1] > 0
    groups = [g for g in (("rev", ~pris), ("pris", pris)) if g[1].any()]
    rows = 2 * len(groups) + (1 if has_a else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(9.5, 2.6 * rows + 0.6), sharex=True, squeeze=False)
    axes = list(axes[:, 0])
    col = _colours(n, plt)
    err = log["q"] - log["q_d"]
    tau = log["tau"]
    delivered = log.get("tau_delivered")
    if delivered is not None and np.shape(delivered) != np.shape(tau):
        delivered = None
    # the delivered torque at t_k is what the plant holds from the command of t_(k-1) (ideal
    # actuators): compare it with the applied command one row earlier when every sample is logged
    ref = np.asarray(log.get("tau_applied", tau))
    shift = int(np.asarray(log.get("log_every", metrics.get("log_every", 1)))) == 1 and len(t) > 1
    r = 0
    for kind, mask in groups:
        ax_e, ax_t = axes[r], axes[r + 1]
        r += 2
        for j in np.flatnonzero(mask):
            scale = 1e3 if kind == "pris" else 180.0 / np.pi
            ax_e.plot(t, err[:, j] * scale, color=col[j], lw=1, label=names[j])
            ax_t.plot(t, tau[:, j], color=col[j], lw=1, label=f"{names[j]} commanded")
            if delivered is not None and _differs(np.asarray(delivered)[:, j], ref[:, j], shift):
                d = np.asarray(delivered)[:, j]
                ax_t.plot(t, d, color=col[j], lw=0.9, ls="--", alpha=0.7, label=f"{names[j]} delivered")
        ax_e.set_ylabel("position error (mm)" if kind == "pris" else "position error (deg)")
        ax_t.set_ylabel("joint force (N)" if kind == "pris" else "joint torque (N·m)")
        for ax in (ax_e, ax_t):
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0)
    if has_a:
        ax = axes[-1]
        labels = estimate_labels(metrics, log)
        m = log["a_hat"].shape[1]
        ac = _colours(m, plt)
        a_true = np.asarray(metrics.get("a_true", []), dtype=float)
        for i in range(m):
            ax.plot(t, log["a_hat"][:, i], color=ac[i], lw=1.1, label=labels[i] if i < len(labels) else f"a{i + 1}")
            if a_true.size == m:
                ax.axhline(a_true[i], color=ac[i], lw=0.8, ls=":")
                name = metrics["base_parameters"][i] if i < len(metrics.get("base_parameters", [])) else f"a{i + 1}"
                ax.annotate(f"true {name}", xy=(1.0, a_true[i]), xycoords=("axes fraction", "data"),
                            xytext=(2, 0), textcoords="offset points", fontsize=6, color=ac[i], va="center")
        handles, lab = ax.get_legend_handles_labels()
        if a_true.size == m:
            handles.append(Line2D([], [], color="0.3", ls=":", lw=0.8))
            lab.append("true values (dotted, same colour)")
        ax.set_ylabel(f"estimates â ({estimate_unit})")
        ax.legend(handles, lab, loc="upper left", bbox_to_anchor=(1.06, 1.0), fontsize=7, borderaxespad=0,
                  ncol=1 if m <= 12 else 2)
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title or f"{metrics['law']} / {metrics['adaptation']} on {metrics['robot']}")
    fig.tight_layout()
    return fig


def plot(log: dict, metrics: dict, path: str | Path, title: str = "", estimate_unit: str = "SI units") -> Path:
    """Errors (deg, or mm for prismatic coordinates), commanded and, where they differ, delivered
    torques (N·m, or N), and the estimates with their true values dotted.  ``estimate_unit`` labels
    the estimates' axis (the base parameters' units depend on the robot; the four-bar's a of
    eq. 3-20 are all kg·m²)."""
    import matplotlib.pyplot as plt
    fig = figure(log, metrics, title, estimate_unit)
    path = Path(path)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
