"""Compiled pass of :func:`gaitexp.cycles.cycles_from_heel_strikes` over one trial's samples.

The NumPy version was ~40 array calls per trial (~0.26 ms on the shared recordings' ~6k
samples and ~23 cycles): the verdict checks through ``np.searchsorted``, the true phase
through ``np.repeat`` index arrays. This loop makes the same comparisons and computes the
true phase with the same float operations (``(t[i] - t[a]) / (t[b] - t[a])``), so verdicts,
phases and cycle ids are the same bit for bit (``tests/test_cycle_verdicts.py``). Numba,
``cache=True`` (compiled once per machine).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def judge_cycles(t, hs, codes, finite, long_step, min_dur_s, max_dur_s, s_true, cycle_id):
    """Verdict code per cycle hs[k] .. hs[k + 1] (index into ``cycles.VERDICTS``: 0 ok, then
    the first of too_short, too_long, gap, nan, mode_change that holds); fills ``s_true`` and
    ``cycle_id`` (k) over the samples of every ok cycle. ``finite``: the thigh angle is finite
    per sample (empty: all are); ``long_step``: per time step, longer than the gap factor x
    the median step (empty: none is)."""
    n_cycles = len(hs) - 1
    verdict = np.zeros(n_cycles, dtype=np.intp)
    check_nan = len(finite) > 0
    check_gap = len(long_step) > 0
    for k in range(n_cycles):
        a, b = hs[k], hs[k + 1]
        dur = t[b] - t[a]
        if dur < min_dur_s:
            verdict[k] = 1
            continue
        if dur > max_dur_s:
            verdict[k] = 2
            continue
        gap = False
        if check_gap:
            for i in range(a, b):  # the steps t[i] -> t[i + 1] inside the cycle
                if long_step[i]:
                    gap = True
                    break
        if gap:
            verdict[k] = 3
            continue
        nan = False
        if check_nan:
            for i in range(a, b):
                if not finite[i]:
                    nan = True
                    break
        if nan:
            verdict[k] = 4
            continue
        change = False
        for i in range(a, b - 1):  # a label differs inside samples a .. b - 1
            if codes[i + 1] != codes[i]:
                change = True
                break
        if change:
            verdict[k] = 5
            continue
        t0 = t[a]
        for i in range(a, b):
            s_true[i] = (t[i] - t0) / dur
            cycle_id[i] = k
    return verdict
