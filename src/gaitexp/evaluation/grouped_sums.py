"""Compiled grouped sums of the metrics and phase-bin tables: one pass over the samples per sum set.

``compute_metrics`` and ``phase_bin_errors`` sum per cell (mode x subject, or mode x phase
bin) over the finite (estimate, reference) pairs. These loops add every sample to its cell in
sample order, chunk by chunk, exactly as the ``np.bincount`` / ``np.add.at`` calls they
replace did (a chunk's sums from zero, then added to the totals; ``np.add.at`` straight into
the totals), so every sum is the same float, bit for bit, without gathering the finite pairs
or materialising the per-sample products. Numba, ``cache=True`` (compiled once per machine).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def pair_sums(est, ref, keep, cell, n_cells, scale, chunk, circular):
    """Per cell over the finite pairs where ``keep``: count, sum of est * scale, sum of ref * scale
    and, with ``circular``, the sum and sum of squares of the circular error
    ``(e - r + 0.5) % 1 - 0.5`` (unscaled; zeros otherwise)."""
    out = np.zeros((5, n_cells))
    loc = np.zeros((5, n_cells))
    total = len(cell)
    for a in range(0, total, chunk):
        loc[:, :] = 0.0
        for i in range(a, min(a + chunk, total)):
            e, r = est[i], ref[i]
            if keep[i] and math.isfinite(e) and math.isfinite(r):
                c = cell[i]
                loc[0, c] += 1.0
                loc[1, c] += e * scale
                loc[2, c] += r * scale
                if circular:
                    dv = (e - r + 0.5) % 1.0 - 0.5
                    loc[3, c] += dv
                    loc[4, c] += dv * dv
        out += loc
    return out[0], out[1], out[2], out[3], out[4]


@njit(cache=True, nogil=True)
def centred_sums(est, ref, keep, cell, me, mr, scale, chunk):
    """Per cell over the finite pairs where ``keep`` (scaled; ``me``/``mr`` the cell means): sums of
    (e - me)^2, (r - mr)^2, (e - me)(r - mr), d and d^2 with d = e - r."""
    n_cells = len(me)
    out = np.zeros((5, n_cells))
    loc = np.zeros((5, n_cells))
    total = len(cell)
    for a in range(0, total, chunk):
        loc[:, :] = 0.0
        for i in range(a, min(a + chunk, total)):
            e0, r0 = est[i], ref[i]
            if keep[i] and math.isfinite(e0) and math.isfinite(r0):
                c = cell[i]
                e, r = e0 * scale, r0 * scale
                ec, rc, d = e - me[c], r - mr[c], e - r
                loc[0, c] += ec * ec
                loc[1, c] += rc * rc
                loc[2, c] += ec * rc
                loc[3, c] += d
                loc[4, c] += d * d
        out += loc
    return out[0], out[1], out[2], out[3], out[4]


@njit(cache=True, nogil=True)
def phase_bin_sums(est, s_true, mode_codes, n_bins, size):
    """Per cell (pooled bin b, and mode bin ``b + n_bins * (mode + 1)``) over the finite pairs:
    count, and sums of d, d^2, dc, dc^2 with d = (e - s) * 100 and dc its circular twin."""
    n = np.zeros(size, dtype=np.int64)
    sums = np.zeros((4, size))
    for i in range(len(est)):
        e, r = est[i], s_true[i]
        if math.isfinite(e) and math.isfinite(r):
            b = int(r * n_bins)
            b = 0 if b < 0 else n_bins - 1 if b > n_bins - 1 else b
            m = b + n_bins * (mode_codes[i] + 1)
            d = (e - r) * 100.0
            dc = ((e - r + 0.5) % 1.0 - 0.5) * 100.0
            for k in (b, m):
                n[k] += 1
                sums[0, k] += d
                sums[1, k] += d * d
                sums[2, k] += dc
                sums[3, k] += dc * dc
    return n, sums


@njit(cache=True, nogil=True)
def cell_codes(m_raw, m_remap, s_raw, s_remap, n_s, out):
    """``out[i] = m_remap[m_raw[i]] * n_s + s_remap[s_raw[i]]``: the mode x subject cell of every sample."""
    for i in range(len(out)):
        out[i] = m_remap[m_raw[i]] * n_s + s_remap[s_raw[i]]
