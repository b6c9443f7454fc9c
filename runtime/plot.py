"""Figures in the style of the thesis (e.g. Fig. 3-6): errors, torques, estimates."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def plot(log: dict, metrics: dict, path: str | Path, title: str = "", estimate_unit: str = "SI units") -> Path:
    """Errors (deg), commanded and, where they differ, delivered torques (N·m), and the estimates
    with their true values dotted.  ``estimate_unit`` labels the estimates' axis (the base
    parameters' units depend on the robot; the four-bar's a of eq. 3-20 are all kg·m²)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = log["t"]
    n = log["q"].shape[1]
    has_a = log["a_hat"].ndim == 2 and log["a_hat"].shape[1] > 0
    fig, axes = plt.subplots(3 if has_a else 2, 1, figsize=(7, 8 if has_a else 5.5), sharex=True)
    err = np.degrees(log["q"] - log["q_d"])
    styles = ["-", "--", ":", "-."]
    for j in range(n):
        axes[0].plot(t, err[:, j], styles[j % 4], color="k", lw=1, label=f"joint {j + 1}")
        axes[1].plot(t, log["tau"][:, j], styles[j % 4], color="k", lw=1, label=f"τ{j + 1} commanded")
    applied = log.get("tau_delivered")
    if applied is not None and np.shape(applied) == np.shape(log["tau"]) and \
            np.abs(np.asarray(applied) - log["tau"]).max() > 1e-9 * max(1.0, np.abs(log["tau"]).max()):
        for j in range(n):   # saturation or actuator dynamics: what the joints received
            axes[1].plot(t, np.asarray(applied)[:, j], styles[j % 4], color="tab:red", lw=0.8,
                         label=f"τ{j + 1} delivered")
    axes[0].set_ylabel("position error (deg)")
    axes[1].set_ylabel("joint torque (N·m)")
    axes[0].legend(loc="best", fontsize=8)
    axes[1].legend(loc="best", fontsize=8)
    if has_a:
        a_true = np.asarray(metrics.get("a_true", []))
        for i in range(log["a_hat"].shape[1]):
            line, = axes[2].plot(t, log["a_hat"][:, i], lw=1, label=metrics["base_parameters"][i])
            if a_true.size:
                axes[2].axhline(a_true[i], color=line.get_color(), lw=0.6, ls=":")
        axes[2].set_ylabel(f"estimates â ({estimate_unit})")
        axes[2].legend(loc="best", fontsize=7, ncol=4)
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title or f"{metrics['law']} / {metrics['adaptation']} on {metrics['robot']}")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
