"""Compiled sample loops of ``smoother=kalman`` and ``smoother=kalman_adaptive`` (batch paths).

Each loop runs the streaming twin's per-sample arithmetic (``kf_predict`` / ``kf_update`` of
:mod:`gaitexp.smoothers.kalman_filter`, compiled from the very same Python functions, with fused
multiply-adds) over a whole trial in one Numba pass (``cache=True``: compiled once per machine, loaded from
``__pycache__`` afterwards): O(n) with a small constant, no per-cycle Python work.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kalman_filter import NO_RATE_VAR, kf_anchor_shift, kf_predict, kf_update, wrap_phase as _wrap_phase_py

#: the one fast-math flag used: fuse a*b+c into one rounding (FMA); no NaN/inf assumptions,
#: no reassociation. It shortens the filter's dependency chain (~20 % faster); the phases
#: move from the Python streaming twin's by rounding only (2.2e-16 on the 10^6-sample stream
#: of ``benchmarks/batch_estimation.py``; tests hold batch == streaming to 1e-12).
FMA = {"contract"}

_predict = njit(cache=True, inline="always")(kf_predict)
_update = njit(cache=True, inline="always")(kf_update)
_anchor_shift = njit(cache=True, inline="always")(kf_anchor_shift)
wrap_phase = njit(cache=True, inline="always")(_wrap_phase_py)


@njit(cache=True, inline="always")
def _phase0(phase0, j):
    return 0.0 if phase0 is None else phase0[j]


@njit(cache=True, inline="always")
def _output(x0, wrap):
    if wrap:
        return wrap_phase(x0)
    return 0.0 if x0 < 0.0 else 1.0 if x0 > 1.0 else x0


@njit(cache=True, inline="always")
def _lane_split(starts, n):
    """(first segment of lane B, its first sample): the segment start nearest the middle of
    the samples; (n_seg, n) when there is no second lane (one segment)."""
    n_seg = starts.shape[0]
    half = (starts[0] + n) // 2
    jb = int(np.searchsorted(starts, half))
    if jb >= n_seg or (jb > 0 and half - starts[jb - 1] < starts[jb] - half):
        jb -= 1
    if jb <= 0:
        jb = n_seg
    return jb, starts[jb] if jb < n_seg else n


@njit(cache=True, inline="always", fastmath=FMA)
def _kalman_measure(tk, yk, x0, x1, p00, p01, p11, prev_y, prev_yt, r0, r1):
    """The measurement half of one sample of ``kalman_loop`` (after the predict)."""
    if yk == yk:  # a finite measurement (batch input is never inf)
        if prev_y == prev_y and tk > prev_yt:
            y1, r1k = (yk - prev_y) / (tk - prev_yt), r1
        else:
            y1, r1k = x1, NO_RATE_VAR
        x0, x1, p00, p01, p11 = _update(x0, x1, p00, p01, p11, yk, y1, r0, r1k)
        prev_y, prev_yt = yk, tk
    return x0, x1, p00, p01, p11, prev_y, prev_yt


@njit(cache=True, nogil=True, fastmath=FMA)
def kalman_loop(t, y, starts, rate0, p00_0, p11_0, q, r0, r1, s_out, rate_out, phase0=None, wrap=False):
    """Paper smoother: restart at every segment start at [phase0[j] (0 without), rate0[j]]; s_out
    clipped to 0..1, or with ``wrap`` the state past 1 wrapped (``wrap_phase``).

    Two lanes interleaved, as in ``adaptive_loop`` (the segments before / from the segment
    start nearest n/2; the longer lane's rest alone): each lane the same values."""
    n = t.shape[0]
    n_seg = starts.shape[0]
    if n_seg == 0:
        return
    jb, mid = _lane_split(starts, n)
    x0a, x1a, p00a, p01a, p11a, pta, pya, pyta = 0.0, 0.0, p00_0, 0.0, p11_0, 0.0, math.nan, math.nan
    x0b, x1b, p00b, p01b, p11b, ptb, pyb, pytb = x0a, x1a, p00a, p01a, p11a, pta, pya, pyta
    ia, ja, ea = starts[0], -1, starts[0]  # lane sample, its segment, the segment's end (reached: restart)
    ib, jb, eb = mid, jb - 1, mid
    for _ in range(min(mid - ia, n - mid)):
        if ia == ea:
            ja += 1
            ea = starts[ja + 1] if ja + 1 < n_seg else n
            x0a, x1a, p00a, p01a, p11a, pta, pya, pyta = _phase0(phase0, ja), rate0[ja], p00_0, 0.0, p11_0, t[ia], math.nan, math.nan
        else:
            x0a, x1a, p00a, p01a, p11a = _predict(x0a, x1a, p00a, p01a, p11a, t[ia] - pta, q)
            pta = t[ia]
        if ib == eb:
            jb += 1
            eb = starts[jb + 1] if jb + 1 < n_seg else n
            x0b, x1b, p00b, p01b, p11b, ptb, pyb, pytb = _phase0(phase0, jb), rate0[jb], p00_0, 0.0, p11_0, t[ib], math.nan, math.nan
        else:
            x0b, x1b, p00b, p01b, p11b = _predict(x0b, x1b, p00b, p01b, p11b, t[ib] - ptb, q)
            ptb = t[ib]
        x0a, x1a, p00a, p01a, p11a, pya, pyta = _kalman_measure(t[ia], y[ia], x0a, x1a, p00a, p01a, p11a, pya, pyta,
                                                                r0, r1)
        x0b, x1b, p00b, p01b, p11b, pyb, pytb = _kalman_measure(t[ib], y[ib], x0b, x1b, p00b, p01b, p11b, pyb, pytb,
                                                                r0, r1)
        s_out[ia] = _output(x0a, wrap)
        rate_out[ia] = x1a
        s_out[ib] = _output(x0b, wrap)
        rate_out[ib] = x1b
        ia += 1
        ib += 1
    end = mid
    if ib < n:  # lane B is the longer one: its rest runs in lane A's variables
        ia, ja, ea, end = ib, jb, eb, n
        x0a, x1a, p00a, p01a, p11a, pta, pya, pyta = x0b, x1b, p00b, p01b, p11b, ptb, pyb, pytb
    while ia < end:
        if ia == ea:
            ja += 1
            ea = starts[ja + 1] if ja + 1 < n_seg else n
            x0a, x1a, p00a, p01a, p11a, pta, pya, pyta = _phase0(phase0, ja), rate0[ja], p00_0, 0.0, p11_0, t[ia], math.nan, math.nan
        else:
            x0a, x1a, p00a, p01a, p11a = _predict(x0a, x1a, p00a, p01a, p11a, t[ia] - pta, q)
            pta = t[ia]
        x0a, x1a, p00a, p01a, p11a, pya, pyta = _kalman_measure(t[ia], y[ia], x0a, x1a, p00a, p01a, p11a, pya, pyta,
                                                                r0, r1)
        s_out[ia] = _output(x0a, wrap)
        rate_out[ia] = x1a
        ia += 1


@njit(cache=True, inline="always")
def _row_value(values, row):
    return math.nan if values is None else values[row]


@njit(cache=True, inline="always")
def _adaptive_segment(j, t, starts, pred_s, rows, row_const, table, rtable, time_slope, sigma_time0, p00_0, p11_0,
                      lag0, mid_cross=None, mid_phase=None, mid_var=None):
    """(constants, initial state) of segment j of ``adaptive_loop``: the restart at its first sample
    (``lag0[j]`` after the heel strike: the stride clock starts then, the phase at lag / T).
    The state ends with the stride clock's heel strike and whether the mid-stride anchor is
    still due (its row has a crossing phase)."""
    n = t.shape[0]
    a = starts[j]
    e = starts[j + 1] if j + 1 < starts.shape[0] else n
    lag = _phase0(lag0, j)
    t_hs, T, row = t[a] - lag, pred_s[j], rows[j]
    const, c_sd1, c_sd2 = row_const[row], table[row, 0], rtable[row, 0]
    slope = time_slope[row]
    fixed = const and slope == 0.0  # both noises constant: weights precomputed (same values)
    w_t0 = 1.0 / (sigma_time0 * sigma_time0)
    w_hat0 = 1.0 / (c_sd1 * c_sd1 * 1.0)
    rs0 = 1.0 / (w_hat0 + w_t0)
    cross, mid, mvar = _row_value(mid_cross, j), _row_value(mid_phase, j), _row_value(mid_var, j)
    seg = (e, t_hs, T, row, const, c_sd1, c_sd2, slope, fixed, w_hat0, rs0, cross, mid, mvar)
    # x0, x1, p00, p01, p11, prev_t, prev_y, prev_yt, top, t_hs, mid_due
    return seg, (lag / T, 1.0 / T, p00_0, 0.0, p11_0, t[a], math.nan, math.nan, 0.0, t_hs, cross == cross)


@njit(cache=True, inline="always", fastmath=FMA)
def _adaptive_measure(tk, yk, x0, x1, p00, p01, p11, prev_y, prev_yt, top, t_hs, mid_due, seg, w_t0, sigma_time0,
                      table, rtable, g_last, gate, rate_gate, max_phase, monotone, wrap, mid_gain, mid_gate, mid_on=None):
    """The measurement half of one sample of ``adaptive_loop`` (after the predict): the
    mid-stride anchor (``kalman_filter.kf_anchor_shift``), noise, Huber gates, stride-time
    fusion, update, clipped monotone output ``c``."""
    _, _, T, row, const, c_sd1, c_sd2, slope, fixed, w_hat0, rs0, cross, mid, mvar = seg
    if mid_on is not None:  # (pruned at compile time when the anchor is off)
        if mid_due and yk > cross:  # the estimator's phase passed the thigh minimum: once per stride
            mid_due = False
            applied, d, p00, p01, p11 = _anchor_shift(x0, p00, p01, p11, mid, mvar, mid_gain, mid_gate)
            if applied:
                x0 = x0 + d
                t_hs = t_hs - d * T
                top = 0.0
    y_t = (tk - t_hs) / T
    if slope == 0.0:
        w_t = w_t0
    else:
        sdt = sigma_time0 + slope * y_t
        w_t = 1.0 / (sdt * sdt)
    if yk == yk:
        if const:
            sd1, sd2 = c_sd1, c_sd2
        else:
            xc = 0.0 if x0 < 0.0 else 1.0 if x0 > 1.0 else x0
            gi = int(math.floor(xc * g_last + 0.5))
            sd1, sd2 = table[row, gi], rtable[row, gi]
        ae, lim = abs(yk - x0), gate * sd1
        if fixed and not ae > lim:
            w_hat, rs = w_hat0, rs0
        else:
            r0k = sd1 * sd1 * (ae / lim if ae > lim else 1.0)
            w_hat = 1.0 / r0k
            rs = 1.0 / (w_hat + w_t)
        ys = (yk * w_hat + y_t * w_t) * rs
        if prev_y == prev_y:
            y1 = (yk - prev_y) / (tk - prev_yt)
            ae, lim = abs(y1 - x1), rate_gate * sd2
            r1k = sd2 * sd2 * (ae / lim if ae > lim else 1.0)
        else:
            y1, r1k = x1, NO_RATE_VAR
        prev_y, prev_yt = yk, tk
    else:
        rs = 1.0 / (0.0 + w_t)
        ys = (0.0 * 0.0 + y_t * w_t) * rs
        y1, r1k = x1, NO_RATE_VAR
    x0, x1, p00, p01, p11 = _update(x0, x1, p00, p01, p11, ys, y1, rs, r1k)
    c = 0.0 if x0 < 0.0 else max_phase if x0 > max_phase else x0
    if monotone:
        if c > top:
            top = c
        c = top
    if wrap and (x0 < 0.0 or x0 >= 1.0):  # before the heel strike / past the end of the cycle
        c = wrap_phase(x0)
    return x0, x1, p00, p01, p11, prev_y, prev_yt, top, t_hs, mid_due, c


@njit(cache=True, nogil=True, fastmath=FMA)
def adaptive_loop(t, y, starts, pred_s, rows, table, rtable, time_slope, sigma_time0, p00_0, p11_0, q, gate,
                  rate_gate, max_phase, monotone, s_out, rate_out, lag0=None, wrap=False, mid_cross=None,
                  mid_phase=None, mid_gain=0.0, mid_gate=0.0, mid_var=None):
    """Stride-time seeding + fusion, per-mode per-phase noise tables (phase ``table``, rate
    ``rtable``), stride-time std ``sigma_time0 + time_slope[row] * phase``, Huber gates,
    monotone output: the streaming twins' per-sample arithmetic (``smoother=kalman_adaptive``
    with constant rate noise and slope, ``smoother=kalman_fused`` with learned ones).

    A table row that is constant along the phase is not looked up per sample (the same
    values): that takes the state out of the noise computation's dependency chain.

    Two lanes: the segments are independent, so lane A (segments before the segment start
    nearest n/2) and lane B (the rest) run interleaved, one sample of each per iteration,
    each lane restarting at its own segment starts; the longer lane's rest then runs alone.
    The loop is bound by the latency of the covariance recursion (predict -> the update's
    division -> next predict, ~40 cycles a sample), which two independent chains overlap.
    Each lane runs the single-lane arithmetic unchanged (the same values).

    ``lag0`` (per segment, or None): the heel strike was that long before the segment start
    (the trigger's latency): the stride clock starts then, the phase at lag / T. ``wrap``:
    a state before 0 or past 1 is output modulo 1 (``wrap_phase``). ``mid_cross``, ``mid_phase``
    (per noise row, NaN: none; None: off): the mid-stride anchor (``smoother.mid_stride_anchor``),
    at the first sample of a stride whose phase measurement exceeds ``mid_cross`` the phase
    and the stride clock move by ``mid_gain`` x the wrapped ``mid_phase - x0`` if that is
    within ``mid_gate``; with ``mid_var`` (per segment, NaN: the fixed gain) by
    K = P00 / (P00 + mid_var) of it, the covariance updated as for a phase measurement of that
    variance (the rate itself is left alone)."""
    n = t.shape[0]
    n_seg = starts.shape[0]
    if n_seg == 0:
        return
    g_last = table.shape[1] - 1
    n_rows = table.shape[0]
    row_const = np.empty(n_rows, dtype=np.bool_)
    for r in range(n_rows):
        row_const[r] = True
        for g in range(g_last + 1):
            if table[r, g] != table[r, 0] or rtable[r, g] != rtable[r, 0]:
                row_const[r] = False
                break
    w_t0 = 1.0 / (sigma_time0 * sigma_time0)
    jb, mid = _lane_split(starts, n)
    # each lane: sample ia, its segment ja ending at ea (ia == ea: restart with segment ja + 1)
    seg_a, st = _adaptive_segment(0, t, starts, pred_s, rows, row_const, table, rtable, time_slope, sigma_time0,
                                  p00_0, p11_0, lag0, mid_cross, mid_phase, mid_var)
    x0a, x1a, p00a, p01a, p11a, pta, pya, pyta, topa, tha, mda = st
    seg_b, x0b, x1b, p00b, p01b, p11b, ptb, pyb, pytb, topb, thb, mdb = (seg_a, x0a, x1a, p00a, p01a, p11a, pta, pya, pyta,
                                                                          topa, tha, mda)
    ia, ja, ea = starts[0], -1, starts[0]
    ib, jb, eb = mid, jb - 1, mid
    for _ in range(min(mid - ia, n - mid)):
        if ia == ea:
            ja += 1
            seg_a, st = _adaptive_segment(ja, t, starts, pred_s, rows, row_const, table, rtable, time_slope,
                                          sigma_time0, p00_0, p11_0, lag0, mid_cross, mid_phase, mid_var)
            x0a, x1a, p00a, p01a, p11a, pta, pya, pyta, topa, tha, mda = st
            ea = seg_a[0]
        else:
            x0a, x1a, p00a, p01a, p11a = _predict(x0a, x1a, p00a, p01a, p11a, t[ia] - pta, q)
            pta = t[ia]
        if ib == eb:
            jb += 1
            seg_b, st = _adaptive_segment(jb, t, starts, pred_s, rows, row_const, table, rtable, time_slope,
                                          sigma_time0, p00_0, p11_0, lag0, mid_cross, mid_phase, mid_var)
            x0b, x1b, p00b, p01b, p11b, ptb, pyb, pytb, topb, thb, mdb = st
            eb = seg_b[0]
        else:
            x0b, x1b, p00b, p01b, p11b = _predict(x0b, x1b, p00b, p01b, p11b, t[ib] - ptb, q)
            ptb = t[ib]
        x0a, x1a, p00a, p01a, p11a, pya, pyta, topa, tha, mda, ca = _adaptive_measure(
            t[ia], y[ia], x0a, x1a, p00a, p01a, p11a, pya, pyta, topa, tha, mda, seg_a, w_t0, sigma_time0, table,
            rtable, g_last, gate, rate_gate, max_phase, monotone, wrap, mid_gain, mid_gate, mid_cross)
        x0b, x1b, p00b, p01b, p11b, pyb, pytb, topb, thb, mdb, cb = _adaptive_measure(
            t[ib], y[ib], x0b, x1b, p00b, p01b, p11b, pyb, pytb, topb, thb, mdb, seg_b, w_t0, sigma_time0, table,
            rtable, g_last, gate, rate_gate, max_phase, monotone, wrap, mid_gain, mid_gate, mid_cross)
        s_out[ia] = ca
        rate_out[ia] = x1a
        s_out[ib] = cb
        rate_out[ib] = x1b
        ia += 1
        ib += 1
    end = mid
    if ib < n:  # lane B is the longer one: its rest runs in lane A's variables
        ia, ja, ea, end = ib, jb, eb, n
        seg_a, x0a, x1a, p00a, p01a, p11a, pta, pya, pyta, topa, tha, mda = (seg_b, x0b, x1b, p00b, p01b, p11b, ptb, pyb,
                                                                              pytb, topb, thb, mdb)
    while ia < end:
        if ia == ea:
            ja += 1
            seg_a, st = _adaptive_segment(ja, t, starts, pred_s, rows, row_const, table, rtable, time_slope,
                                          sigma_time0, p00_0, p11_0, lag0, mid_cross, mid_phase, mid_var)
            x0a, x1a, p00a, p01a, p11a, pta, pya, pyta, topa, tha, mda = st
            ea = seg_a[0]
        else:
            x0a, x1a, p00a, p01a, p11a = _predict(x0a, x1a, p00a, p01a, p11a, t[ia] - pta, q)
            pta = t[ia]
        x0a, x1a, p00a, p01a, p11a, pya, pyta, topa, tha, mda, ca = _adaptive_measure(
            t[ia], y[ia], x0a, x1a, p00a, p01a, p11a, pya, pyta, topa, tha, mda, seg_a, w_t0, sigma_time0, table,
            rtable, g_last, gate, rate_gate, max_phase, monotone, wrap, mid_gain, mid_gate, mid_cross)
        s_out[ia] = ca
        rate_out[ia] = x1a
        ia += 1


@njit(cache=True, nogil=True)
def stride_predictions(seg_t, seg_break, seg_prior_s, n_strides, normalise, min_ratio, max_ratio):
    """Compiled twin of ``time_based.predicted_durations`` given per-segment start time, break
    flag and mode prior: the same ``StrideHistory`` pushes and predictions, in the same order
    (a ring buffer of the last ``n_strides`` accepted strides, summed oldest first)."""
    n_seg = seg_t.shape[0]
    cap = max(n_strides, 1)
    buf = np.empty(cap)
    head, size = 0, 0  # oldest entry at buf[head]
    pred = np.empty(n_seg)
    have_prev = False
    for j in range(n_seg):
        if seg_break[j]:
            size = 0
            head = 0
        elif have_prev:
            dur, p_prev = seg_t[j] - seg_t[j - 1], pred[j - 1]
            if min_ratio * p_prev <= dur <= max_ratio * p_prev:
                v = dur / seg_prior_s[j - 1] if normalise else dur
                if size < cap:
                    buf[(head + size) % cap] = v
                    size += 1
                else:
                    buf[head] = v
                    head = (head + 1) % cap
        if n_strides <= 0 or size == 0:
            pred[j] = seg_prior_s[j]
        else:
            acc = 0.0
            for k in range(size):
                acc += buf[(head + k) % cap]
            mean = acc / size
            pred[j] = mean * seg_prior_s[j] if normalise else mean
        have_prev = not seg_break[j]
    return pred

