"""Mid-stride anchor (``smoother.mid_stride_anchor: thigh_min``): a second timing correction per stride.

A restart at a detected heel strike can be off (a flat-topped or double thigh maximum moves the
peak time the restart is anchored at); the stride clock then carries that error to the next
restart. The thigh minimum (maximum extension, about 50-60 % of the cycle) is a second event
in every stride: the piecewise thigh estimators switch from stance to swing there, so their
phase first passes the mode's thigh-minimum phase just after it. At that sample (once per
stride) the filter's phase and its stride clock move by ``gain`` x the wrapped difference
between the phase the training strides had at that moment and the filter's phase, unless the
difference exceeds ``gate`` (a stage switch at the wrong time). A restart error then lasts
half a stride.

Learned in ``fit`` from the training profiles only, per noise key (mode):

* ``cross``: the phase of the mean thigh profile's minimum (searched in 20-90 % of the cycle,
  as ``estimator=piecewise_sigmoid`` places its stance end), the level the estimator's phase
  must exceed;
* ``phase``: the median true phase at which ``thigh_estimator``, run over the training cycles
  (restarted at their recorded heel strikes), first exceeds ``cross`` in a cycle (linear
  interpolation between grid points); without a thigh estimator, ``cross`` itself;
* ``var``: the mean squared deviation of those crossing phases from ``phase``: how far one
  stride's crossing strays from it (NaN without a thigh estimator: that row then takes the
  fixed gain).

Settings of ``smoother=kalman_fused`` (the same in batch, streaming and the exported C):

* ``mid_stride_anchor_every_stride``: the anchor acts in every stride, not only in those
  restarted from a thigh maximum (the recorded heel strikes of ``+experiment=best``);
* ``mid_stride_anchor_kalman``: the correction is a Kalman update with the anchor as a phase
  measurement of variance ``var``: the phase moves by K = P00 / (P00 + var) of the difference
  (the stride clock with it), P shrinks as for that measurement, the rate is left alone;
  otherwise by the fixed ``mid_stride_anchor_gain``;
* ``mid_stride_anchor_walker_prior_strides`` > 0: ``phase`` and ``var`` come from the walker's
  own finished strides too (:class:`WalkerAnchor`): a stride's crossing phase is known once it
  has ended (crossing time / duration), and its offset from the training ``phase`` is kept for
  the last ``n_strides`` strides the stride history accepted (reset at a recording break); the
  training values count as that many strides of offset 0.
"""
from __future__ import annotations

import copy
import math
from collections import deque

import numpy as np

MID_STRIDE_ANCHORS = ("none", "thigh_min")
#: the thigh-minimum search window (fraction of the cycle), as ``fit_piecewise``'s stance end
MIN_SEARCH = (0.2, 0.9)


def thigh_min_phase(profile) -> float:
    """Phase of the mean thigh profile's minimum within ``MIN_SEARCH`` (NaN without a thigh profile)."""
    if not profile.n_cycles or not profile.has("thigh_deg"):
        return float("nan")
    phi = np.asarray(profile.mean("thigh_deg"), dtype=float)
    n = len(phi)
    lo, hi = int(MIN_SEARCH[0] * (n - 1)), int(MIN_SEARCH[1] * (n - 1))
    win = phi[lo:hi + 1]
    if not np.isfinite(win).any():
        return float("nan")
    return float(profile.phase[lo + int(np.nanargmin(win))])


def crossing_phase(estimator, profile, key, cross: float, stream) -> tuple[float, float]:
    """(median, mean squared deviation from it) of the true phase at which ``estimator``'s phase
    first exceeds ``cross`` in each training cycle of ``profile`` (interpolated between grid
    points; NaN, NaN when no cycle crosses). ``stream``: the profile's cycles laid end to end
    (``kalman_fused.cycle_stream``)."""
    if getattr(estimator, "walker_calibration_strides", 0) > 0:  # as estimator_error_rms: no walker calibration
        estimator = copy.copy(estimator)
        estimator.walker_calibration_strides = 0
    t, x, phase, resets = stream
    labels = np.empty(len(t), dtype=object)
    labels.fill(key)
    s_hat = np.asarray(estimator.estimate(t, x, resets, labels).s_hat, dtype=float)
    g = len(profile.phase) - 1
    s_hat = s_hat.reshape(-1, g)
    grid = phase[:g]
    out = []
    for row in s_hat:
        above = np.flatnonzero(row > cross)
        if not len(above):
            continue
        k = int(above[0])
        if k == 0 or not np.isfinite(row[k - 1]):
            out.append(float(grid[k]))
            continue
        f = (cross - row[k - 1]) / (row[k] - row[k - 1])
        out.append(float(grid[k - 1] + f * (grid[k] - grid[k - 1])))
    if not out:
        return float("nan"), float("nan")
    o = np.asarray(out)
    med = float(np.median(o))
    return med, float(np.mean((o - med) ** 2))


class WalkerAnchor:
    """The walker's own crossing-phase offsets from the training anchor phase (last
    ``n_strides``); ``anchor`` blends them with the training phase and variance, which count as
    ``prior_strides`` strides of offset 0 (``prior_strides`` 0: off, the training values alone)."""

    def __init__(self, prior_strides: float, n_strides: int):
        self.prior = float(prior_strides)
        self.on = self.prior > 0
        self.buf: deque = deque(maxlen=max(int(n_strides), 1))

    def clear(self) -> None:
        self.buf.clear()

    def push(self, offset: float) -> None:
        self.buf.append(offset)

    def anchor(self, phase: float, var: float) -> tuple[float, float]:
        """(phase, variance) of the anchor for the next stride."""
        m = len(self.buf)
        if not self.on or m == 0:
            return phase, var
        mean = math.fsum(self.buf) / (m + self.prior)
        if m < 2:
            return phase + mean, var
        ss = math.fsum((o - mean) * (o - mean) for o in self.buf)
        return phase + mean, (ss + self.prior * var) / (m + self.prior)
