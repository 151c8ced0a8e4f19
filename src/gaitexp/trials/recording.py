"""Recording breaks: where a continuous recording restarts inside one trial's samples.

The engine hands estimators and smoothers one trial at a time, so no state crosses a trial
boundary whatever the timestamps say. Inside a trial a *recording break* is the first
sample, a timestamp not after the previous one, or a gap longer than ``MAX_GAP_S``; every
estimator's and smoother's batch path and streaming twin use these two functions.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

#: a time step longer than this (s) starts a new recording
MAX_GAP_S = 0.5


def stream_breaks(time_s: np.ndarray, max_gap_s: float = MAX_GAP_S) -> np.ndarray:
    """True where a sample starts a new continuous recording (first sample, time going back, gap)."""
    t = np.asarray(time_s, dtype=float)
    brk = np.ones(len(t), dtype=bool)
    if len(t) > 1:
        dt = np.subtract(t[1:], t[:-1])
        np.less_equal(dt, 0.0, out=brk[1:])
        brk[1:] |= dt > max_gap_s
    return brk


def is_break(prev_t_s: float, t_s: float, max_gap_s: float = MAX_GAP_S) -> bool:
    """Streaming twin of :func:`stream_breaks` for one sample (``prev_t_s`` NaN before the first)."""
    return not (t_s > prev_t_s and t_s - prev_t_s <= max_gap_s)


def segments_with_breaks(time_s: np.ndarray, reset_idx, max_gap_s: float = MAX_GAP_S) -> tuple[np.ndarray, np.ndarray]:
    """Segment starts (sample 0, every reset, every recording break) and, per segment, whether
    it starts at a recording break (:func:`stream_breaks`'s test). One compiled pass over the
    timestamps merging the sorted resets (no per-sample temporaries, no sort of the starts)."""
    t = np.asarray(time_s, dtype=float)
    n = len(t)
    if n == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=bool)
    r = np.asarray(reset_idx, dtype=np.int64).ravel()
    r = r[(r > 0) & (r < n)]
    if len(r) > 1 and not (r[1:] > r[:-1]).all():
        r = np.unique(r)
    return _breaks_kernel()(t, r, float(max_gap_s))


def _segments_with_breaks(t, r, max_gap_s):
    """Compiled body of :func:`segments_with_breaks` (``r``: sorted unique resets in 1..n-1):
    a branch-free pass counting the breaks, one collecting them, then a merge with the resets."""
    n = t.shape[0]
    n_brk = 0
    for i in range(1, n):
        d = t[i] - t[i - 1]
        n_brk += (d <= 0.0) | (d > max_gap_s)  # NaN: no break, as in stream_breaks
    at = np.empty(n_brk, dtype=np.int64)
    m = 0
    if n_brk:
        for i in range(1, n):
            d = t[i] - t[i - 1]
            if d <= 0.0 or d > max_gap_s:
                at[m] = i
                m += 1
    n_r = r.shape[0]
    starts = np.empty(1 + n_brk + n_r, dtype=np.int64)
    brk = np.empty(1 + n_brk + n_r, dtype=np.bool_)
    starts[0] = 0
    brk[0] = True
    m, i, k = 1, 0, 0
    while i < n_brk or k < n_r:
        if k == n_r or (i < n_brk and at[i] <= r[k]):
            starts[m] = at[i]
            brk[m] = True
            if k < n_r and r[k] == at[i]:
                k += 1
            i += 1
        else:
            starts[m] = r[k]
            brk[m] = False
            k += 1
        m += 1
    return starts[:m].copy(), brk[:m].copy()


_KERNEL = []


def _breaks_kernel():
    """:func:`_segments_with_breaks` compiled on first use (``cache=True``; NumPy-only import of this module)."""
    if not _KERNEL:
        from numba import njit

        _KERNEL.append(njit(cache=True, nogil=True)(_segments_with_breaks))
    return _KERNEL[0]


def segment_labels(labels, starts: np.ndarray):
    """The label at each segment's first sample (``None`` when there are no labels): an array or
    pandas categorical is indexed before it is converted (a block's label column of 10^7
    samples is never made an object array)."""
    if labels is None:
        return None
    starts = np.asarray(starts, dtype=np.int64)
    if isinstance(labels, (np.ndarray, pd.Categorical)):
        return np.asarray(labels[starts])
    return np.asarray(labels)[starts]


def label_codes(labels) -> tuple[np.ndarray, list]:
    """(code per element, distinct labels in order of first appearance): ``labels[i] ==
    distinct[codes[i]]``. One dict lookup per run of equal consecutive labels (a trial's
    segments share a few long runs), not per element."""
    lab = np.asarray(labels)
    n = len(lab)
    if n == 0:
        return np.zeros(0, dtype=np.int64), []
    heads = None
    if n > 1:
        try:
            chg = np.asarray(lab[1:] != lab[:-1], dtype=bool)
            if chg.shape == (n - 1,):
                heads = np.concatenate([np.zeros(1, dtype=np.int64), np.flatnonzero(chg) + 1])
        except (TypeError, ValueError):  # labels without an elementwise !=: one lookup each
            pass
    if heads is None:
        heads = np.arange(n, dtype=np.int64)
    cache: dict = {}
    distinct: list = []
    head_codes = np.empty(len(heads), dtype=np.int64)
    for k, h in enumerate(heads.tolist()):
        m = lab[h]
        if m in cache:
            head_codes[k] = cache[m]
        else:
            head_codes[k] = cache[m] = len(distinct)
            distinct.append(m)
    return np.repeat(head_codes, np.diff(np.append(heads, n))), distinct


def per_label(seg_labels, n_seg: int, value_of, dtype) -> np.ndarray:
    """``value_of(label)`` per segment, evaluated once per distinct label (``value_of(None)``
    for every segment when there are no labels)."""
    if seg_labels is None:
        return np.full(n_seg, value_of(None), dtype=dtype)
    codes, distinct = label_codes(seg_labels)
    return np.fromiter((value_of(m) for m in distinct), dtype=dtype, count=len(distinct))[codes]


def reset_starts(n: int, reset_idx) -> np.ndarray:
    """Segment starts between resets (sample 0 and every reset in 1..n-1, sorted, unique):
    ``batch.segment_starts`` without its sort when the resets are already increasing."""
    r = np.asarray(reset_idx, dtype=np.int64).ravel()
    r = r[(r > 0) & (r < n)]
    if len(r) > 1 and not (r[1:] > r[:-1]).all():
        r = np.unique(r)
    return np.concatenate([np.zeros(1, dtype=np.int64), r])
