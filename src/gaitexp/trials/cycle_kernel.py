"""Compiled passes over one trial's cycles: their verdicts and true phase
(:func:`gaitexp.trials.cycles.cycles_from_heel_strikes`) and their resampling on the phase grid
(:func:`gaitexp.trials.profiles.resample_trial_cycles`).

The NumPy version was ~40 array calls per trial (~0.26 ms on the shared recordings' ~6k
samples and ~23 cycles): the verdict checks through ``np.searchsorted``, the true phase
through ``np.repeat`` index arrays. This loop makes the same comparisons and computes the
true phase with the same float operations (``(t[i] - t[a]) / (t[b] - t[a])``), so verdicts,
phases and cycle ids are the same bit for bit (``tests/test_cycle_verdicts.py``). Numba,
``cache=True`` (compiled once per machine). The resampling is Numba's ``np.interp``, the
same values as NumPy's (its algorithm, incl. the exact-hit and NaN rules; the same test).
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


@njit(cache=True, nogil=True)
def resample_cycles(columns, t, starts, ends, grid, out):
    """``out[j, c]``: signal ``columns[j]`` over cycle c (samples ``starts[c]`` .. ``ends[c]``,
    the next heel strike included so the grid closes at s = 1) on the phase ``grid``, by
    linear interpolation in the cycle's true phase ``(t - t[start]) / (t[end] - t[start])``
    (as :func:`gaitexp.trials.cycles.resample_cycle`)."""
    n = len(t)
    for c in range(len(starts)):
        start, end = starts[c], ends[c]
        stop = min(end, n - 1) + 1
        tc = t[start:stop]
        s = (tc - tc[0]) / (t[end] - tc[0])
        for j in range(columns.shape[0]):
            out[j, c] = np.interp(grid, s, columns[j, start:stop])
