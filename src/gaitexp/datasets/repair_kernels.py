"""Compiled passes of the flat-line and spike repairs over one recording's column.

A trial file is ~6k samples, so the NumPy versions of these checks were a few dozen small
array operations and, for a quantised signal, a Python loop over every run of equal
samples: ~0.2 ms per file each. These loops make the same decisions in one pass (the same
comparisons on the same float64 values, so the same samples are changed). Numba,
``cache=True`` (compiled once per machine).
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def flatline_runs_to_nan(x, min_run, where, use_where):
    """In ``x`` (modified in place; compared before any change), set every sample but the first
    of each run of >= ``min_run`` equal values to NaN when ``where`` holds at one of the set
    samples (or always, without ``use_where``); returns the number of samples set."""
    n = len(x)
    count = 0
    i = 1
    while i < n:
        if not x[i] - x[i - 1] == 0.0:  # as np.diff(x) == 0: never through a NaN or an inf
            i += 1
            continue
        a = i
        while i < n and x[i] - x[i - 1] == 0.0:
            i += 1
        b = i  # samples a - 1 .. b - 1 are equal
        if b - a + 1 >= min_run:
            hit = not use_where
            if use_where:
                for j in range(a, b):
                    if where[j]:
                        hit = True
                        break
            if hit:
                for j in range(a, b):
                    x[j] = np.nan
                count += b - a
    return count


@njit(cache=True, nogil=True)
def steps_within(x, max_lag, threshold):
    """True when ``|x[i + k] - x[i]| <= threshold`` for every lag k = 1..``max_lag`` and every i
    (a NaN difference is not within): then no sample is further than ``threshold`` from the
    median of a window of ``2 * max_lag + 1`` samples around it."""
    n = len(x)
    for k in range(1, max_lag + 1):
        for i in range(n - k):
            d = abs(x[i + k] - x[i])
            if not d <= threshold:
                return False
    return True


@njit(cache=True, nogil=True)
def _median_of(v, m):
    """Median of the first ``m`` (odd) values of ``v`` (sorted in place): one of them, exactly."""
    for i in range(1, m):
        key = v[i]
        j = i - 1
        while j >= 0 and v[j] > key:
            v[j + 1] = v[j]
            j -= 1
        v[j + 1] = key
    return v[m // 2]


@njit(cache=True, nogil=True)
def hampel_spikes(x, xf, med, half, threshold):
    """The spike repair's decisions, in place in ``x``: a finite sample further than
    ``max(threshold, 3 x 1.4826 x MAD)`` from ``med`` (its window's running median of ``xf``;
    the MAD: the median of ``|xf - med|`` over the same window, edges repeated) becomes
    ``med``. Only samples further than ``threshold`` from ``med`` are candidates (the bound is
    never below it). Returns the number replaced."""
    n = len(x)
    w = 2 * half + 1
    buf = np.empty(w)
    spikes = np.empty(n, dtype=np.int64)
    count = 0
    for i in range(n):  # decided on the unrepaired values (``xf`` may be ``x`` itself), then replaced
        xi = x[i]
        if not (np.isfinite(xi) and abs(xi - med[i]) > threshold):
            continue
        for k in range(w):
            j = min(max(i - half + k, 0), n - 1)
            buf[k] = abs(xf[j] - med[j])
        bound = max(threshold, 3.0 * 1.4826 * _median_of(buf, w))
        if abs(xi - med[i]) > bound:
            spikes[count] = i
            count += 1
    for k in range(count):
        x[spikes[k]] = med[spikes[k]]
    return count
