"""The 2-state phase filter's predict and update steps, as plain float arithmetic.

State [s_tilde, rate] with covariance (p00, p01, p11). The streaming twins of
``smoother=kalman`` / ``kalman_adaptive`` / ``kalman_fused`` call these per sample; the batch
paths run the same functions compiled over a whole trial (``kalman_kernel``).
"""
from __future__ import annotations

import math


def kf_predict(x0, x1, p00, p01, p11, dt, q):
    return x0 + dt * x1, x1, p00 + 2.0 * dt * p01 + dt * dt * p11, p01 + dt * p11, p11 + q * dt


def kf_update(x0, x1, p00, p01, p11, y0, y1, r0, r1):
    s00, s01, s11 = p00 + r0, p01, p11 + r1
    inv_det = 1.0 / (s00 * s11 - s01 * s01)  # one division, four products: shorter chain
    k00 = (p00 * s11 - p01 * s01) * inv_det
    k01 = (p01 * s00 - p00 * s01) * inv_det
    k10 = (p01 * s11 - p11 * s01) * inv_det
    k11 = (p11 * s00 - p01 * s01) * inv_det
    e0, e1 = y0 - x0, y1 - x1
    return (
        x0 + k00 * e0 + k01 * e1,
        x1 + k10 * e0 + k11 * e1,
        (1.0 - k00) * p00 - k01 * p01,
        (1.0 - k00) * p01 - k01 * p11,
        (1.0 - k11) * p11 - k10 * p01,
    )


def kf_anchor_shift(x0, p00, p01, p11, mid, mvar, gain, gate):
    """The mid-stride anchor's correction (``smoothers/mid_stride_anchor.py``) of phase ``x0``
    towards ``mid``: (applied, phase shift d, p00, p01, p11). Not applied when the wrapped
    difference exceeds ``gate``; d is ``gain`` x it, or with a finite ``mvar`` the Kalman
    fraction P00 / (P00 + mvar) of it, P updated as for a phase measurement of that variance
    (the rate is left alone)."""
    d = mid - x0
    d = d - math.floor(d + 0.5)
    if not abs(d) <= gate:  # (a NaN difference too)
        return False, 0.0, p00, p01, p11
    if mvar == mvar:
        k0, k1 = p00 / (p00 + mvar), p01 / (p00 + mvar)
        p11 = p11 - k1 * p01
        p01 = (1.0 - k0) * p01
        p00 = (1.0 - k0) * p00
        return True, k0 * d, p00, p01, p11
    return True, gain * d, p00, p01, p11


#: variance standing in for "no rate measurement" on the first sample of a cycle
NO_RATE_VAR = 1e12


def wrap_phase(x0):
    """Output of a smoother that keeps integrating past s = 1 until the next heel strike: the
    state modulo 1 (1.03 -> 0.03: a late heel strike does not hold the phase at 1 while the
    true one has restarted; -0.02 -> 0.98: a heel strike reported before it is estimated to
    have happened leaves the phase at the end of the cycle until then)."""
    return x0 - math.floor(x0)
