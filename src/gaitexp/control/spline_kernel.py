"""Compiled evaluation of the virtual constraints over a whole stream (batch path).

``spline_values`` evaluates, per sample, the cubic spline its label code selects, with
SciPy's own arithmetic (``PPoly.__call__``: periodic splines map x into their period first;
the interval is the one with ``x[j] <= x < x[j + 1]``, the last one closed; the local
polynomial is summed term by term in the power basis): the same values bit for bit, in one
pass instead of one masked pass per label (``cache=True``: compiled once per machine).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

EXTRAPOLATE, PERIODIC, NO_EXTRAPOLATION = 0, 1, 2  # a spline's ``extrapolate``: True, "periodic", False


@njit(cache=True, inline="always")
def _interval(xk, nk, xv, extrapolate, per_width):
    """SciPy's ``find_interval``: j with xk[j] <= xv < xk[j + 1] (nk - 2 at the right end), -1
    outside without extrapolation. The search starts at the guess of evenly spaced breakpoints
    (``per_width`` = (nk - 1) / (xk[nk - 1] - xk[0])) and steps to the interval by SciPy's
    comparisons (the interval is unique: any start finds it)."""
    a, b = xk[0], xk[nk - 1]
    if not (a <= xv <= b):
        if xv < a and extrapolate:
            return 0
        if xv > b and extrapolate:
            return nk - 2
        return -1
    if xv == b:
        return nk - 2
    j = int((xv - a) * per_width)
    j = 0 if j < 0 else nk - 2 if j > nk - 2 else j
    while xv < xk[j]:
        j -= 1
    while xv >= xk[j + 1]:
        j += 1
    return j


@njit(cache=True, inline="always")
def _poly(ck, j, s, nu):
    """SciPy's ``evaluate_poly1``: derivative ``nu`` of sum_m ck[order - m, j] s^m, term by term
    (a cubic's value and slope written out: the same operations in the same order)."""
    order = ck.shape[0]
    if order == 4 and nu == 0:
        z2 = s * s
        return ((0.0 + ck[3, j] * 1.0 * 1.0) + ck[2, j] * s * 1.0) + ck[1, j] * z2 * 1.0 + ck[0, j] * (z2 * s) * 1.0
    if order == 4 and nu == 1:
        return ((0.0 + ck[2, j] * 1.0 * 1.0) + ck[1, j] * s * 2.0) + ck[0, j] * (s * s) * 3.0
    res = 0.0
    z = 1.0
    for kp in range(order):
        if kp < nu:
            continue
        prefactor = 1.0
        for k in range(kp, kp - nu, -1):
            prefactor *= k
        res = res + ck[order - kp - 1, j] * z * prefactor
        if kp < order - 1 and kp >= nu:
            z *= s
    return res


@njit(cache=True, nogil=True)
def spline_values(s, codes, knots, n_knots, coefs, extrapolation, nu, out):
    """out[i] = derivative ``nu`` of spline ``codes[i]`` at clip(s[i], 0, 1); NaN where s[i]
    is not finite or codes[i] < 0. Spline k: breakpoints ``knots[k, :n_knots[k]]``, coefficients
    ``coefs[k, :, :n_knots[k] - 1]`` (highest order first), ``extrapolation[k]``: one of
    ``EXTRAPOLATE``, ``PERIODIC``, ``NO_EXTRAPOLATION`` (the spline's ``extrapolate``)."""
    k_prev = -1
    nk, xk, ck, per_width = n_knots[0], knots[0], coefs[0], 1.0
    for i in range(s.shape[0]):
        k = codes[i]
        x = s[i]
        if k < 0 or not math.isfinite(x):
            out[i] = math.nan
            continue
        x = 0.0 if x < 0.0 else 1.0 if x > 1.0 else x
        if k != k_prev:  # labels come in runs: the spline's arrays once per run
            nk, xk, ck, k_prev = n_knots[k], knots[k], coefs[k], k
            per_width = (nk - 1) / (xk[nk - 1] - xk[0])
        if extrapolation[k] == PERIODIC:  # x0 + (x - x0) % period; the remainder of 0 <= d < period is d itself
            x0 = xk[0]
            d, period = x - x0, xk[nk - 1] - x0
            x = x0 + (d if 0.0 <= d < period else d % period)
        j = _interval(xk, nk, x, extrapolation[k] == EXTRAPOLATE, per_width)
        if j < 0:
            out[i] = math.nan
            continue
        out[i] = _poly(ck, j, x - xk[j], nu)


def pack_splines(splines: list) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(knots, n_knots, coefs, extrapolation) of SciPy piecewise polynomials (e.g. cubic
    splines) for :func:`spline_values`, padded to the longest."""
    n_knots = np.array([len(sp.x) for sp in splines], dtype=np.int64)
    order = max((sp.c.shape[0] for sp in splines), default=4)
    width = int(n_knots.max(initial=2))
    knots = np.zeros((len(splines), width))
    coefs = np.zeros((len(splines), order, width - 1))
    for k, sp in enumerate(splines):
        knots[k, : n_knots[k]] = sp.x
        c = np.asarray(sp.c, dtype=float).reshape(sp.c.shape[0], sp.c.shape[1])
        coefs[k, order - c.shape[0] :, : c.shape[1]] = c
    extrapolation = np.array([PERIODIC if isinstance(sp.extrapolate, str) and sp.extrapolate == "periodic"
                              else EXTRAPOLATE if sp.extrapolate else NO_EXTRAPOLATION for sp in splines], dtype=np.int8)
    return knots, n_knots, coefs, extrapolation
