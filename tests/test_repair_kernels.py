"""The spike and flat-line repairs' kernels against plain reference versions (SciPy's median filter)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.ndimage import median_filter

from gaitexp.datasets.repair import flatline_to_nan, repair_spikes, running_median


def reference_spikes(x: np.ndarray, window: int, threshold: float) -> tuple[np.ndarray, int]:
    """The Hampel repair written out: SciPy's running median and MAD over every sample."""
    x = np.array(x, dtype=float)
    finite = np.isfinite(x)
    xf = x if finite.all() else pd.Series(x).ffill().bfill().to_numpy()
    med = median_filter(xf, size=window, mode="nearest")
    mad = median_filter(np.abs(xf - med), size=window, mode="nearest")
    spikes = np.flatnonzero(finite & (np.abs(x - med) > np.maximum(threshold, 3.0 * 1.4826 * mad)))
    x[spikes] = med[spikes]
    return x, len(spikes)


@pytest.mark.parametrize("window", [3, 5, 7])
def test_running_median_is_scipys(window):
    rng = np.random.default_rng(window)
    for _ in range(300):
        x = rng.normal(size=int(rng.integers(window, 80)))
        if rng.random() < 0.5:
            x = np.round(x, 1)  # ties
        x[rng.random(len(x)) < 0.1] = np.inf
        x[rng.random(len(x)) < 0.1] = -np.inf
        np.testing.assert_array_equal(running_median(x, window), median_filter(x, size=window, mode="nearest"))


@pytest.mark.parametrize("window", [3, 5, 7])
def test_spike_repair_is_the_hampel_reference(window):
    """Smooth signals (no median needed), near-threshold steps, isolated spikes, NaN gaps."""
    rng = np.random.default_rng(10 + window)
    repaired = 0
    for case in range(400):
        n = int(rng.integers(window, 300))
        x = 30 * np.sin(np.linspace(0, rng.uniform(1, 20), n)) + rng.normal(0, rng.choice([0.01, 1.0, 3.0]), n)
        for i in rng.integers(0, n, rng.integers(0, 4)):
            x[i] += rng.choice([-1, 1]) * rng.uniform(2, 40)  # spikes, some below the threshold
        if case % 5 == 0:
            x[rng.integers(0, n, 3)] = np.nan
        got, want = repair_spikes(x, window, 5.0), reference_spikes(x, window, 5.0)
        np.testing.assert_array_equal(got[0], want[0])
        assert got[1] == want[1]
        repaired += got[1]
    assert repaired > 50  # the cases do have spikes to repair


def test_flatline_runs_become_nan_but_the_first_sample():
    x = np.array([0.0, 1, 2, 2, 2, 2, 3, 4, 4, 5])
    out, n = flatline_to_nan(x, 3)
    assert n == 3 and np.isnan(out[3:6]).all() and out[2] == 2 and out[8] == 4
    out, n = flatline_to_nan(np.arange(10.0), 3)
    assert n == 0 and (out == np.arange(10.0)).all()


def reference_flatline(x: np.ndarray, min_run: int, where: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """The flat-line repair written out in NumPy: runs of equal pairs from ``np.diff(x) == 0``."""
    x = np.array(x, dtype=float)
    with np.errstate(invalid="ignore"):  # inf - inf
        same = np.concatenate([[False], np.diff(x) == 0])
    edges = np.flatnonzero(np.diff(np.concatenate([[0], same.astype(np.int8), [0]])))
    n = 0
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a + 1 >= min_run and (where is None or where[a:b].any()):
            x[a:b] = np.nan
            n += b - a
    return x, n


@pytest.mark.parametrize("min_run", [2, 3, 8])
def test_flatline_kernel_is_the_numpy_reference(min_run):
    """Quantised signals (many short runs), long frozen runs, NaN and inf inside runs, a walking mask."""
    rng = np.random.default_rng(min_run)
    hits = 0
    for case in range(400):
        n = int(rng.integers(min_run, 400))
        x = np.round(20 * np.sin(np.linspace(0, rng.uniform(1, 20), n)), int(rng.integers(0, 3)))
        for a in rng.integers(0, n, rng.integers(0, 3)):
            x[a : a + int(rng.integers(2, 20))] = x[a]  # a frozen sensor
        if case % 4 == 0:
            x[rng.integers(0, n, 3)] = rng.choice([np.nan, np.inf, -np.inf])
        where = rng.random(n) < 0.7 if case % 2 else None
        got, want = flatline_to_nan(x, min_run, where), reference_flatline(x, min_run, where)
        np.testing.assert_array_equal(got[0], want[0])
        assert got[1] == want[1]
        hits += got[1] > 0
    assert 100 < hits < 400  # both outcomes are exercised
