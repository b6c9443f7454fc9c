"""Desired trajectories q_d(t), q̇_d(t), q̈_d(t).

* ``sinusoid`` — q_d = offset + amplitude·(1 − cos ωt) per joint; the default
  offset/amplitude/ω are those of eq. 3-23 (π/4 + 2(1 − cos 3t), π/6 + (1 − cos 5t)).
* ``point-to-point`` — quintic moves q = q_A + Δq(10τ³ − 15τ⁴ + 6τ⁵), τ = t/T
  (eq. 3-24 with erratum 4: zero velocity and acceleration at both ends) through
  the waypoints and back, each move taking ``move_time`` and followed by a
  ``rest_time`` rest (0 gives the polynomial trajectory of §3.4.6C), repeated
  ``repeat`` times (the back-and-forth cycle of Fig. 3-12 is A→B, rest, B→A, rest);
  with ``closed: false`` the moves go through the waypoints once and then hold
  (the experiments' A→B in 0.5 s and a 0.5 s rest, §5.2C).
* ``expression`` — user-given q_d(t) per joint as expressions in ``t`` (whitelist
  grammar, :mod:`roboadapt.symbolic.expressions`); velocities and accelerations are the
  exact symbolic derivatives.
* ``fourier`` — a periodic finite Fourier series per joint,
  q_i(t) = c_i + Σ_k [S_ik sin(kω t) + C_ik cos(kω t)], k = 1..K, ω = 2π/period
  (what ``roboadapt excite`` designs, :mod:`roboadapt.runtime.excite`).
"""
from __future__ import annotations

import math

import numpy as np
import sympy as sp

from roboadapt.symbolic import expressions as ex
from roboadapt.symbolic.kinematics import SYMPY_FUNCS


class Sinusoid:
    def __init__(self, offset, amplitude, omega):
        self.o, self.A, self.w = (np.asarray(x, dtype=float) for x in (offset, amplitude, omega))
        self.duration = None

    def __call__(self, t):
        c, s = np.cos(self.w * t), np.sin(self.w * t)
        return self.o + self.A * (1 - c), self.A * self.w * s, self.A * self.w ** 2 * c


class PointToPoint:
    def __init__(self, waypoints, move_time, rest_time, repeat=1, closed=True):
        self.P = np.asarray(waypoints, dtype=float)
        self.T, self.R, self.repeat = float(move_time), float(rest_time), int(repeat)
        self.closed = closed
        legs = len(self.P) if closed else len(self.P) - 1  # closed: A→B→…→A; open: A→B→…, then hold
        self.cycle = legs * (self.T + self.R)
        self.duration = self.cycle * self.repeat

    def __call__(self, t):
        legs = len(self.P)
        if not self.closed:
            return self._open(t)
        tc = min(max(t, 0.0), self.duration - 1e-12) % self.cycle if self.duration > 0 else 0.0
        i = int(tc // (self.T + self.R))
        tl = tc - i * (self.T + self.R)
        a, b = self.P[i], self.P[(i + 1) % legs]
        if t >= self.duration:
            return self.P[0].copy(), np.zeros_like(a), np.zeros_like(a)
        if tl >= self.T:
            return b.copy(), np.zeros_like(a), np.zeros_like(a)
        return self._quintic(a, b, tl)

    def _open(self, t):
        i = min(int(max(t, 0.0) // (self.T + self.R)), len(self.P) - 2)
        tl = t - i * (self.T + self.R)
        a, b = self.P[i], self.P[i + 1]
        if tl >= self.T or t >= self.duration:
            end = self.P[-1] if t >= self.duration else b
            return end.copy(), np.zeros_like(a), np.zeros_like(a)
        return self._quintic(a, b, max(tl, 0.0))

    def _quintic(self, a, b, tl):
        tau = tl / self.T
        d = b - a
        s = 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5
        sd = (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4) / self.T
        sdd = (60 * tau - 180 * tau ** 2 + 120 * tau ** 3) / self.T ** 2
        return a + d * s, d * sd, d * sdd


class Expression:
    def __init__(self, texts, constants=None):
        t = sp.Symbol("t")
        env = {"pi": sp.pi, "t": t, **(constants or {})}
        exprs = [ex.evaluate(ex.parse(x, ["t", *(constants or {})]), env, SYMPY_FUNCS, sp.Rational)
                 for x in texts]
        self.f = [sp.lambdify(t, [e, sp.diff(e, t), sp.diff(e, t, 2)], "math") for e in exprs]
        self.duration = None

    def __call__(self, t):
        vals = np.array([f(t) for f in self.f], dtype=float)
        return vals[:, 0], vals[:, 1], vals[:, 2]


class Fourier:
    """q_i(t) = c_i + Σ_{k=1..K} [S_ik sin(kωt) + C_ik cos(kωt)], ω = 2π/period; exact derivatives."""

    def __init__(self, period, offset, sin, cos):
        self.period = float(period)
        self.w = 2 * math.pi / self.period
        self.c = np.asarray(offset, dtype=float)
        self.S, self.C = np.asarray(sin, dtype=float), np.asarray(cos, dtype=float)
        self.k = np.arange(1, self.S.shape[1] + 1, dtype=float)
        self.duration = None

    def __call__(self, t):
        kw = self.k * self.w
        s, c = np.sin(kw * t), np.cos(kw * t)
        q = self.c + self.S @ s + self.C @ c
        qd = self.S @ (kw * c) - self.C @ (kw * s)
        qdd = -(self.S @ (kw ** 2 * s) + self.C @ (kw ** 2 * c))
        return q, qd, qdd


def deg(x):
    return np.asarray(x, dtype=float) * math.pi / 180.0
