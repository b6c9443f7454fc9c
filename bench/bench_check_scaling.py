"""Scaling of ``roboadapt check``: N-link spatial chains, a 4-DOF arm cut from a URDF, Tiago.

Run: ``python bench/bench_check_scaling.py [--rounds R] [--only NAME ...]``.  Each case runs in
a fresh subprocess (so peak RSS is that case's alone) and reports the best wall time of the
rounds, the peak RSS (``resource.getrusage(RUSAGE_CHILDREN)``), the load average, and how
each check was decided (exact / by construction / structural / sampled / NOT DECIDED).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def chain_yaml(n: int, name: str | None = None) -> str:
    """A spatial N-link serial chain in standard DH: twists alternate 0 / ±π/2 (rational
    cosines), every link has its own mass, an off-axis centre of mass and a full inertia, and
    the last link is unknown (ten standard parameters), so the base-parameter map is non-trivial.
    """
    name = name or f"chain{n}"
    lines = [f"name: {name}", f"title: spatial {n}-link chain (generated)", "gravity: [0, 0, -9.81]",
             "coordinates:"]
    for i in range(1, n + 1):
        lines.append(f"  - {{name: q{i}, type: revolute, limits: [-pi, pi], torque_limit: 50}}")
    lines.append("bodies:")
    for i in range(1, n + 1):
        alpha = ("0", "pi/2", "-pi/2")[i % 3]
        parent = "base" if i == 1 else f"link{i - 1}"
        a = 0.2 + 0.01 * (i % 5)
        lines += [f"  - name: link{i}", f"    parent: {parent}",
                  f"    dh: {{convention: standard, theta: q{i}, d: {0.05 * (i % 2):.2f}, a: {a:.2f}, alpha: {alpha}}}",
                  f"    mass: {1.0 + 0.1 * (i % 4):.1f}",
                  f"    com: [{-a / 2:.3f}, 0.01, 0.02]",
                  "    inertia: {ixx: 0.01, iyy: 0.02, izz: 0.02, ixy: 0.001}"]
        if i == n:
            lines.append("    unknown: true")
    return "\n".join(lines) + "\n"
