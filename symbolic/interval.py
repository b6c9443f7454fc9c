"""Rigorous interval bounds of trigonometric polynomials, for proving H(q) > 0.

A polynomial in (sᵢ, cᵢ, x_j) (a normal form from :mod:`roboadapt.symbolic.trigpoly`) is
bounded over a box of coordinates by interval arithmetic on numpy arrays (many
boxes at once), rounding every bound outward by one ulp after each operation
(two ulps for libm's sin/cos).  Branch and bound splits boxes until the lower
bound is positive everywhere (proved), a point value is ≤ 0 (disproved), or the
budget is spent (undecided).
"""
from __future__ import annotations

import time

import numpy as np


def _down(x):
    return np.nextafter(x, -np.inf)


def _up(x):
    return np.nextafter(x, np.inf)


def _mul(alo, ahi, blo, bhi):
    c = np.stack([alo * blo, alo * bhi, ahi * blo, ahi * bhi])
    return _down(c.min(axis=0)), _up(c.max(axis=0))


def _cos_interval(lo, hi):
    """Enclosure of cos over [lo, hi] (vectorised)."""
    clo = np.minimum(np.cos(lo), np.cos(hi))
    chi = np.maximum(np.cos(lo), np.cos(hi))
    # interior maxima at 2kπ, minima at (2k+1)π
    kmax = np.ceil(lo / (2 * np.pi))
    chi = np.where(2 * np.pi * kmax <= hi, 1.0, chi)
    kmin = np.ceil((lo - np.pi) / (2 * np.pi))
    clo = np.where(2 * np.pi * kmin + np.pi <= hi, -1.0, clo)
    return np.maximum(_down(_down(clo)), -1.0), np.minimum(_up(_up(chi)), 1.0)


def bound(poly_terms, var_kinds, lo, hi):
    """Lower/upper bounds of Σ coeff·monomial over boxes.

    ``poly_terms``: list of (exponent tuple, coefficient as Fraction);
    ``var_kinds[v]``: ("s", i) / ("c", i) for sin/cos of box coordinate i,
    ("x", i) for the coordinate itself, or ("const", value).
    ``lo``, ``hi``: arrays (boxes × coordinates).
    """
    nb = lo.shape[0]
    vals = []
    for kind, i in var_kinds:
        if kind == "c":
            vals.append(_cos_interval(lo[:, i], hi[:, i]))
        elif kind == "s":
            vals.append(_cos_interval(lo[:, i] - np.pi / 2, hi[:, i] - np.pi / 2))
        elif kind == "x":
            vals.append((lo[:, i].copy(), hi[:, i].copy()))
        else:
            vals.append((np.full(nb, _down(float(i))), np.full(nb, _up(float(i)))))
    tlo, thi = np.zeros(nb), np.zeros(nb)
    for monom, coeff in poly_terms:
        c = float(coeff)
        mlo, mhi = np.full(nb, _down(c)), np.full(nb, _up(c))
        for v, e in enumerate(monom):
            for _ in range(e):
                mlo, mhi = _mul(mlo, mhi, *vals[v])
        tlo, thi = _down(tlo + mlo), _up(thi + mhi)
    return tlo, thi


def point_value(poly_terms, var_kinds, x):
    """Float value at points x (boxes × coordinates)."""
    tot = np.zeros(x.shape[0])
    for monom, coeff in poly_terms:
        term = np.full(x.shape[0], float(coeff))
        for v, e in enumerate(monom):
            if e:
                kind, i = var_kinds[v]
                base = (np.sin(x[:, i]) if kind == "s" else np.cos(x[:, i]) if kind == "c"
                        else x[:, i] if kind == "x" else np.full(x.shape[0], float(i)))
                term = term * base ** e
        tot += term
    return tot


def prove_positive(poly_terms, var_kinds, lo, hi, max_boxes: int = 200_000, deadline: float | None = None):
    """Branch and bound: returns ("proved" | "disproved" | "undecided", boxes used).

    ``deadline`` (a ``time.monotonic()`` value): past it, "undecided" — tested after every
    round of splitting, each of which bounds at most ``max_boxes`` boxes."""
    boxes_lo, boxes_hi = np.atleast_2d(lo).astype(float), np.atleast_2d(hi).astype(float)
    # split only along coordinates the polynomial depends on
    active = np.zeros(boxes_lo.shape[1], dtype=bool)
    for monom, _ in poly_terms:
        for v, e in enumerate(monom):
            if e and var_kinds[v][0] in ("s", "c", "x"):
                active[var_kinds[v][1]] = True
    used = 0
    while boxes_lo.shape[0]:
        used += boxes_lo.shape[0]
        if used > max_boxes or (deadline is not None and time.monotonic() > deadline):
            return "undecided", used
        blo, _ = bound(poly_terms, var_kinds, boxes_lo, boxes_hi)
        mid = 0.5 * (boxes_lo + boxes_hi)
        if np.any(point_value(poly_terms, var_kinds, mid) <= 0):
            return "disproved", used
        open_ = blo <= 0
        boxes_lo, boxes_hi = boxes_lo[open_], boxes_hi[open_]
        if not boxes_lo.shape[0]:
            break
        # split every open box along its widest side
        width = np.where(active, boxes_hi - boxes_lo, -1.0)
        k = np.argmax(width, axis=1)
        m = 0.5 * (boxes_lo + boxes_hi)[np.arange(len(k)), k]
        left_hi, right_lo = boxes_hi.copy(), boxes_lo.copy()
        left_hi[np.arange(len(k)), k] = m
        right_lo[np.arange(len(k)), k] = m
        boxes_lo = np.vstack([boxes_lo, right_lo])
        boxes_hi = np.vstack([left_hi, boxes_hi])
    return "proved", used
