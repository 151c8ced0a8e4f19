"""Walker-level calibration of the thigh angle onto the training range (mounting offset, amplitude).

A thigh model fitted on one lab's walkers reads another walker's thigh angle through a
different sensor mounting (offset) and a different swing amplitude (gain). The walker's own
finished strides measure both: a stride of mode m with thigh minimum lo and maximum hi,
against the training cycles' mean minimum lo_m and maximum hi_m of that mode, gives

    gain g = (hi - lo) / (hi_m - lo_m),   offset o = lo - g lo_m   (thigh = o + g x_training).

The next stride's thigh angle is mapped back, x = (thigh - o) / (g), with o and g the means
over the last ``n_strides`` accepted strides, the identity (o = 0, g = 1) counting as
``prior_strides`` strides. A stride counts when it runs from one heel strike to the next
without a recording break (:func:`gaitexp.trials.recording.stream_breaks`), has at least
``MIN_SAMPLES`` finite samples and a gain within [``MIN_GAIN``, ``MAX_GAIN``]; a recording
break empties the buffer. O(1) state (a ring buffer of ``n_strides`` pairs); the batch
function and the streaming class run the same arithmetic in the same order.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..trials.recording import is_break, segments_with_breaks

MIN_SAMPLES = 10  # a stride with fewer finite thigh samples gives no calibration
MIN_GAIN, MAX_GAIN = 0.5, 2.0  # a stride whose range is off by more is not a stride of that mode


def training_ranges(profiles) -> dict[str, tuple[float, float]]:
    """Per profile key: the mean over its training cycles of each cycle's thigh minimum and maximum (deg)."""
    out = {}
    for key, prof in profiles.items():
        if prof.n_cycles and prof.has("thigh_deg"):
            curves = prof.curves["thigh_deg"]
            lo, hi = float(np.nanmean(np.nanmin(curves, axis=1))), float(np.nanmean(np.nanmax(curves, axis=1)))
            if hi > lo:
                out[str(key)] = (lo, hi)
    return out


class WalkerCalibration:
    """The ring buffer of the walker's recent strides' (offset, gain) and the map it gives."""

    def __init__(self, n_strides: int, prior_strides: float):
        self.prior = float(prior_strides)
        self.buf: deque = deque(maxlen=max(int(n_strides), 1))
        self.offset, self.gain = 0.0, 1.0

    def clear(self) -> None:
        self.buf.clear()
        self.offset, self.gain = 0.0, 1.0

    def push(self, lo: float, hi: float, n_finite: int, ref) -> None:
        """Offer a finished stride (its thigh min/max, finite sample count, the training (lo, hi) of its mode)."""
        if ref is not None and n_finite >= MIN_SAMPLES:
            g = (hi - lo) / (ref[1] - ref[0])
            if MIN_GAIN <= g <= MAX_GAIN:
                self.buf.append((lo - g * ref[0], g))
        m = len(self.buf)
        if m:
            self.offset = math.fsum(b[0] for b in self.buf) / (m + self.prior)
            self.gain = (math.fsum(b[1] for b in self.buf) + self.prior) / (m + self.prior)

    def apply(self, x):
        return (x - self.offset) / self.gain


def calibrate_batch(time_s, thigh_deg, reset_idx, ref_of_segment, n_strides: int, prior_strides: float,
                    max_gap_s: float) -> np.ndarray:
    """The calibrated thigh angle of a stream; ``ref_of_segment(start_index)``: the training
    (lo, hi) of the mode at that segment start (None: no calibration from that stride)."""
    t = np.asarray(time_s, dtype=float)
    x = np.asarray(thigh_deg, dtype=float)
    n = len(x)
    out = np.empty(n)
    if n == 0:
        return out
    starts, brk = segments_with_breaks(t, reset_idx, max_gap_s)
    cal = WalkerCalibration(n_strides, prior_strides)
    for j, a in enumerate(starts):
        e = int(starts[j + 1]) if j + 1 < len(starts) else n
        if brk[j]:
            cal.clear()
        elif j > 0 and not brk[j - 1]:  # the previous segment was a stride from heel strike to heel strike
            seg = x[int(starts[j - 1]):a]
            ok = np.isfinite(seg)
            k = int(ok.sum())
            if k:
                cal.push(float(seg[ok].min()), float(seg[ok].max()), k, ref_of_segment(int(starts[j - 1])))
        out[a:e] = cal.apply(x[a:e])
    return out


class OnlineWalkerCalibration:
    """Streaming twin of :func:`calibrate_batch`: O(1) per sample."""

    def __init__(self, n_strides: int, prior_strides: float, max_gap_s: float):
        self.cal = WalkerCalibration(n_strides, prior_strides)
        self.max_gap_s = max_gap_s
        self.prev_t = math.nan
        self.from_heel_strike = False
        self.ref = None
        self._clear_stride()

    def _clear_stride(self) -> None:
        self.lo, self.hi, self.count = math.inf, -math.inf, 0

    def update(self, t_s: float, thigh_deg: float, heel_strike: bool, ref) -> float:
        """The calibrated thigh angle of one sample (``ref``: the training (lo, hi) of the stride's mode)."""
        brk = is_break(self.prev_t, t_s, self.max_gap_s)
        self.prev_t = t_s
        if brk:
            self.cal.clear()
            self.from_heel_strike = False
            self._clear_stride()
            self.ref = ref
        elif heel_strike:
            if self.from_heel_strike and self.count:
                self.cal.push(self.lo, self.hi, self.count, self.ref)
            self.from_heel_strike = True
            self._clear_stride()
            self.ref = ref
        x = float(thigh_deg)
        if x == x and not math.isinf(x):
            self.count += 1
            if x < self.lo:
                self.lo = x
            if x > self.hi:
                self.hi = x
        return self.cal.apply(x)
