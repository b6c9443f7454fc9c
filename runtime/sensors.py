"""Measurement non-idealities of the thesis experiments (§5.1).

* Encoder quantization: q_m = Δ·round(q/Δ), Δ = π / 2^bits (12 bits per 180°
  gives Δ = 0.044°).
* Tachometer: q̇ plus white noise of a given standard deviation, through a
  cascade of ``poles`` first-order low-pass filters of cutoff ``cutoff_hz``
  (four poles at 50 Hz in §5.1), each discretized exactly for an input held
  over the plant substep (x ← e^{−ωh}x + (1 − e^{−ωh})u).
"""
from __future__ import annotations

import numpy as np


class Encoder:
    def __init__(self, bits_per_pi: float | None):
        self.delta = None if not bits_per_pi else np.pi / 2.0 ** bits_per_pi

    def __call__(self, q):
        return q if self.delta is None else self.delta * np.round(q / self.delta)


class Tachometer:
    def __init__(self, n: int, noise_std: float = 0.0, poles: int = 0, cutoff_hz: float = 50.0,
                 rng: np.random.Generator | None = None):
        self.noise, self.poles, self.w = noise_std, poles, 2 * np.pi * cutoff_hz
        self.x = None
        self.n = n
        self.rng = rng or np.random.default_rng(0)

    def update(self, qd, h):
        """Advance the filter over a substep h with the true velocity qd."""
        u = qd + (self.rng.normal(0.0, self.noise, self.n) if self.noise > 0 else 0.0)
        if self.poles == 0:
            self.x = np.atleast_2d(u)
            return
        if self.x is None:
            self.x = np.tile(u, (self.poles, 1))  # start settled
        a = np.exp(-self.w * h)
        for i in range(self.poles):
            inp = u if i == 0 else self.x[i - 1]
            self.x[i] = a * self.x[i] + (1 - a) * inp

    def read(self):
        return self.x[-1].copy()
