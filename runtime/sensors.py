"""Measurement non-idealities of the thesis experiments (§5.1).

* Encoder quantization: q_m = Δ·round(q/Δ), Δ = π / 2^bits (12 bits per 180°
  gives Δ = 0.044°).
* Tachometer: q̇ plus white noise of a given standard deviation, through a
  cascade of ``poles`` identical first-order low-pass filters of cutoff
  ``cutoff_hz`` (§5.1: four passive first-order stages of nominal cutoff 50 Hz,
  docs/thesis-notes.md note 18).

Discretization of the filter (docs/tachometer.md).  Over one plant substep of
length h the cascade ẋ = ω(−x₁ + u), ẋᵢ = ω(−xᵢ + xᵢ₋₁) is advanced *exactly*
for an input that is the true velocity interpolated linearly between the two
ends of the substep (first-order hold; the plant's q̇ is smooth, so the only
error is the O(h²) of that interpolation) plus the velocity noise held constant
over the substep:

    x⁺ = Φ x + (Γ₀ − Γ₁) q̇(t) + Γ₁ q̇(t + h) + Γ₀ ν

with Φ = e^{Ah} (lower-triangular Toeplitz, φₖ = e^{−x} xᵏ/k!, x = ωh), Γ₀ the
response of each stage to a unit step held over h from rest, Γ₁ its response to
the ramp s/h.  Both are computed from their positive tail series, so nothing
cancels when ωh is small.  The former scheme (each stage taking the end-of-step
value of the stage before it, x ← e^{−ωh}x + (1 − e^{−ωh})u) lost about two
substeps of lag and made the chapter 5 runs depend on the substep.

The noise is a property of the sensor, not of the integrator: a new value is
drawn every ``noise_hold`` substeps and held (``noise_hold = 1`` is one draw per
substep of the scenario as written; halving the substep with ``noise_hold = 2``
keeps the same realization).
"""
from __future__ import annotations

import math

import numpy as np


def noise_hold(doc) -> int:
    """Plant substeps per velocity-noise draw for a scenario document: 1 without
    ``sensors.velocity_noise_hz``, else controller_hz·plant_substeps / velocity_noise_hz, which
    must be a whole number (ValueError with the reason otherwise)."""
    hz = doc.sensors.velocity_noise_hz
    if hz is None:
        return 1
    if not (isinstance(hz, (int, float)) and math.isfinite(hz) and hz > 0):
        raise ValueError("must be a positive number")
    ratio = doc.rates.controller_hz * doc.rates.plant_substeps / hz
    k = round(ratio)
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise ValueError(f"must be controller_hz × plant_substeps ({doc.rates.controller_hz * doc.rates.plant_substeps:g} Hz) "
                         "divided by a whole number")
    return int(k)


class Encoder:
    def __init__(self, bits_per_pi: float | None):
        self.delta = None if not bits_per_pi else np.pi / 2.0 ** bits_per_pi

    def __call__(self, q):
        return q if self.delta is None else self.delta * np.round(q / self.delta)


def tachometer_coefficients(poles: int, omega: float, h: float) -> np.ndarray:
    """The exact discretization of ``poles`` identical first-order stages (rad/s ``omega``)
    over a step ``h``, input linear over the step (velocity) plus held (noise).

    Returns a (4, poles) array, rows ``phi, g_prev, g_new, g_noise``:
    x⁺ᵢ = Σ_{j≤i} phi[i−j] xⱼ + g_prev[i] u(t) + g_new[i] u(t+h) + g_noise[i] ν.
    With x = ωh and stage i (0-based) the (i+1)-th order:
    phi[k] = e^{−x} xᵏ/k!;  g_noise[i] = Γ₀ = e^{−x} Σ_{j≥i+1} xʲ/j!  (held unit step);
    g_new[i] = Γ₁ = e^{−x} Σ_{j≥i+2} (j−i−1) xʲ⁻¹/j!  (ramp s/h);  g_prev = Γ₀ − Γ₁.
    """
    if poles < 1:
        raise ValueError("tachometer_coefficients: poles must be at least 1")
    x = float(omega) * float(h)
    if not (x > 0 and math.isfinite(x)):
        raise ValueError("tachometer_coefficients: omega·h must be positive and finite")
    e = math.exp(-x)
    phi = [e * x ** k / math.factorial(k) for k in range(poles)]
    g0, g1 = [], []
    for i in range(poles):
        m = i + 1
        # tail sums, terms t_j = x^j / j!, until they no longer change the sum
        s0 = s1 = 0.0
        j = m
        term = x ** j / math.factorial(j)
        while True:
            s0 += term
            if j >= m + 1:
                s1 += (j - m) * term / x
            if term < 1e-18 * s0 and j > m + 2:
                break
            j += 1
            term *= x / j
        g0.append(e * s0)
        g1.append(e * s1)
    g0, g1 = np.array(g0), np.array(g1)
    return np.array([phi, g0 - g1, g1, g0])


class Tachometer:
    """The §5.1 tachometer (module docstring): ``update(qd, h)`` after each plant substep with
    the plant's velocity at its end; ``read()`` the filtered velocity."""

    def __init__(self, n: int, noise_std: float = 0.0, poles: int = 0, cutoff_hz: float = 50.0,
                 rng: np.random.Generator | None = None, noise_hold: int = 1):
        self.noise, self.poles, self.w = noise_std, poles, 2 * np.pi * cutoff_hz
        self.hold = int(noise_hold)
        self.x = None
        self.n = n
        self.rng = rng or np.random.default_rng(0)
        self._coef = None
        self._qd_prev = None
        self._nu = np.zeros(n)
        self._count = 0

    def _draw(self):
        return self.rng.normal(0.0, self.noise, self.n) if self.noise > 0 else np.zeros(self.n)

    def update(self, qd, h):
        """Advance the filter over a substep h ending with the true velocity qd (the first call
        starts it settled at qd plus one noise draw)."""
        qd = np.array(qd, dtype=float)
        if self.x is None:                       # start settled
            u = qd + self._draw()
            self.x = np.tile(u, (max(self.poles, 1), 1))
            self._qd_prev = qd
            return
        if self._count % self.hold == 0:
            self._nu = self._draw()
        self._count += 1
        if self.poles == 0:
            self.x = np.atleast_2d(qd + self._nu)
            self._qd_prev = qd
            return
        if self._coef is None:
            self._coef = tachometer_coefficients(self.poles, self.w, h)
        phi, gp, gn, gz = self._coef
        x = self.x
        for i in range(self.poles - 1, -1, -1):   # top down: stage i uses the old x_j, j ≤ i
            acc = np.zeros(self.n)
            for j in range(i + 1):
                acc = acc + phi[i - j] * x[j]
            acc = acc + gp[i] * self._qd_prev
            acc = acc + gn[i] * qd
            acc = acc + gz[i] * self._nu
            x[i] = acc
        self._qd_prev = qd

    def read(self):
        return self.x[-1].copy()
