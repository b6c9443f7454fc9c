"""Thesis-style figure of a mechanism run (ch. 8): θ̃, τ per arm, Î_c, handle force.

Decisions (as :mod:`roboadapt.runtime.plot` for free motion):

* one row per quantity, shared time axis: the tracking error θ̃ in degrees; one row per robot
  with its joint torques in N·m and each joint's limit cᵢ (eq. 8-12's weight) as a dotted line
  of the same colour at ±cᵢ when it is within five times the plotted range (a limit far above the
  torques would only flatten them); the estimates â with the plant's true value dotted (the crank
  inertia Î_c for the bundled cranks); the magnitude of each grip's handle force (the force the
  robot exerts on the crank, from the plant's constraint force) in N;
* legends sit to the right of the axes, never on the data.
"""
from __future__ import annotations

import numpy as np


def figure(log: dict, metrics: dict, title: str = ""):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(log["t"])
    joints = list(metrics.get("joints", [f"joint {j + 1}" for j in range(log["tau"].shape[1])]))
    robots = []
    for j, name in enumerate(joints):
        r = name.split(".")[0]
        if not robots or robots[-1][0] != r:
            robots.append((r, []))
        robots[-1][1].append(j)
    a = np.asarray(log["a_hat"])
    rows = 1 + len(robots) + (1 if a.size else 0) + 1
    fig, axes = plt.subplots(rows, 1, figsize=(8.5, 1.9 * rows + 0.6), sharex=True, squeeze=False)
    axes = axes[:, 0]
    cmap = plt.get_cmap("tab10")
    ax = axes[0]
    err = np.degrees(np.asarray(log["theta_err"]))
    for i in range(err.shape[1]):
        ax.plot(t, err[:, i], color=cmap(i), lw=1.0, label=f"θ̃{i + 1}" if err.shape[1] > 1 else "θ̃")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_ylabel("θ̃ (deg)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    c = np.asarray(log.get("torque_limits", metrics.get("torque_limits", [])), float)
    tau = np.asarray(log["tau"])
    for k, (rname, idx) in enumerate(robots):
        ax = axes[1 + k]
        span = max(np.abs(tau[:, idx]).max(), 1e-12)
        for n_, j in enumerate(idx):
            col = cmap(n_)
            ax.plot(t, tau[:, j], color=col, lw=1.0, label=joints[j].split(".", 1)[-1])
            if c.size and c[j] <= 5 * span:
                ax.axhline(c[j], color=col, ls=":", lw=0.8)
                ax.axhline(-c[j], color=col, ls=":", lw=0.8, label=f"±c ({joints[j].split('.', 1)[-1]})")
        ax.set_ylabel(f"τ {rname} (N·m)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    row = 1 + len(robots)
    if a.size:
        ax = axes[row]
        names = metrics.get("base_parameters", [f"a{i + 1}" for i in range(a.shape[1])])
        for i in range(a.shape[1]):
            ax.plot(t, a[:, i], color=cmap(i), lw=1.0, label=f"{names[i]} (estimate)")
        if "I_c_true" in metrics:
            ax.axhline(metrics["I_c_true"], color=cmap(0), ls=":", lw=1.0, label="true I_c")
        ax.set_ylabel("â (kg·m²)")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
        row += 1
    ax = axes[row]
    hf = np.linalg.norm(np.asarray(log["handle_force"]), axis=2)
    grips = metrics.get("grips", [f"grip {k + 1}" for k in range(hf.shape[1])])
    for k in range(hf.shape[1]):
        ax.plot(t, hf[:, k], color=cmap(k), lw=1.0, label=grips[k])
    if "internal_force" in log:
        ax.plot(t, np.linalg.norm(np.asarray(log["internal_force"]), axis=1), color="0.3", ls="--", lw=1.0,
                label="internal ½|f₁ − f₂|")
    ax.set_ylabel("handle force (N)")
    ax.set_xlabel("t (s)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def plot(log: dict, metrics: dict, path, title: str = "") -> None:
    """Write the figure of a mechanism run as PNG to ``path``."""
    import matplotlib.pyplot as plt
    fig = figure(log, metrics, title)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
