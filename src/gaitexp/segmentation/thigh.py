"""`segmentation=thigh`: heel strikes from the thigh angle alone (no foot sensor).

The thigh reaches its maximum flexion in late swing (about 80-90 % of the cycle in level
walking, at contact in stair ascent, Bovi et al. 2011) and then retracts; the heel strike
follows during that retraction. On the real recordings the labelled heel strike comes
0.03-0.06 s (ramp/stair ascent) to 0.18-0.25 s (level walking, descents) after the thigh
maximum, so a thigh-only detector has a mode-dependent lag of about +-0.1 s; this is what
the benchmark ``benchmarks/segmentation_accuracy.py`` measures.

Detector (a causal state machine, one pass over the samples)

1. *armed* once the thigh has risen ``min_swing_deg`` above its lowest value since the
   last event (swing flexion; this also rejects small bumps in stance);
2. while armed, track the running maximum (sample ``i_max``);
3. the maximum is *confirmed* when the thigh has fallen ``drop_deg`` below it;
4. the heel strike is placed ``delay`` after the maximum, ``delay = max(0, delay_s -
   delay_s_per_deg * (swing - ref_swing_deg))`` with swing = maximum - the minimum before it
   (known at confirmation): small swings (descents, 25-30 deg; their labelled heel strike
   comes 0.2-0.35 s after the maximum) get 0.35-0.4 s, large ones (ascents, 60-65 deg) 0. With ``turn_deg > 0`` it comes earlier
   where the thigh, after the confirmation, has risen ``turn_deg`` above its running minimum
   (the retraction ended: in stair descent the foot lands and the thigh bounces back). With
   ``causal: true`` (default) it is never placed before the confirmation sample, so the
   detector needs **no look-ahead**: a device knows the event at the sample it is reported
   (the retraction-end test reads samples only up to the one it marks): the streaming twin
   :class:`OnlineThigh` (O(1) state) reports it at that sample, and ``detect`` runs the twin
   over the trial. With ``causal: false`` the event may lie before its confirmation (offline
   use, no twin);
   ``lookahead_s_["lookahead_s_max"]`` says by how much. ``report_`` holds counts only (the
   job sums them over trials). ``delay_s_per_deg: 0, turn_deg: 0, delay_s: 0.14`` is the
   earlier fixed-delay detector.
5. events closer than ``refractory_s`` to the previous one (or, with ``min_stride_phase``,
   before that fraction of the running stride time) are dropped.
6. with ``stance_bump_swing_deg > 0`` (streaming twin only, default off) a confirmed maximum
   whose swing is below it and that comes before ``stance_bump_phase`` of the running stride
   time after the last heel strike is ignored: in stair descent the thigh flexes 15-20 deg again
   in early stance while the body is lowered, which arms the detector and restarts the phase
   mid-stride (``benchmarks/thigh_restart_errors.py``; docs/results/realtime_tracking.md).
   ``delay_max_s > 0`` (streaming twin only, default off) caps the swing-dependent delay.
   ``+experiment=realtime`` turns both on for the device (``trigger_preset=realtime``:
   ``conf/trigger_settings/thigh_realtime.yaml``); offline jobs keep these defaults.

Peak time (``since_max_s``, what ``smoother.reset_anchor=thigh_max`` restarts from): the
maximum's first sample is a coarse peak time on a flat or skewed peak, so the twin reports
the time since ``t_max + peak_offset_s + peak_fall_gain x fall_s + peak_rise_gain x rise_s +
peak_rise5_gain x rise5_s`` (:class:`PeakShape`: fall_s from the maximum until the thigh is
1 deg below it, rise_s / rise5_s from its last samples 1 / 5 deg below it to the maximum; all
known at the confirmation, from a fixed 128-sample ring). The heel-strike samples and
``lag_s`` do not depend on it. The defaults are a robust regression (per-mode intercepts,
shared gains) of the recorded heel strike's time after the maximum on these three features,
over the detections of AB01-AB03 only; all ``peak_*`` 0 reports the maximum itself.

Optional ``lowpass_hz`` applies a causal 2nd-order Butterworth first (adds its group delay).

Defaults (delay_s 0.2, delay_s_per_deg 0.01, ref_swing_deg 45, turn_deg 1) were chosen on
AB01-AB03 only. Measured on all of ``shared/data/real`` (``benchmarks/segmentation_accuracy.py``,
hit window +-0.2 s, lag = detection - label, median [IQR] ms; fixed-delay detector in
brackets): HipExo LW 97.7 % hits, -5 [-45, 40] (98.5 %, -45); RA 96.5 %, +40 [0, 85] (95.2 %,
+105); RD 99.1 %, +10 [-25, 45] (99.3 %, -75); SA 100 %, +30 [-5, 60] (100 %, +85); SD 95.9 %,
+80 [10, 120] (88.1 %, -95); Xsens LW 99.1 %, -72 [-122, -51] (99.1 %, -82). The median lags
are closer to 0 in every mode but the level-walking lag spreads more (IQR 85 vs 35 ms) and
there are more mid-stride detections (3.4 vs 2.6 per 100 steady strides); see
docs/results/thigh_segmentation.md.
"""
from __future__ import annotations

import math

import numpy as np

from ..schemas import stage
from ..trials.trial import Trial
from .base import Segmenter, StridePrior, run_online


def causal_lowpass(x: np.ndarray, rate_hz: float, cutoff_hz: float | None) -> np.ndarray:
    """Causal 2nd-order Butterworth low-pass (NaN-tolerant: NaN samples are held)."""
    if not cutoff_hz or cutoff_hz <= 0 or cutoff_hz >= rate_hz / 2:
        return np.asarray(x, dtype=float)
    from scipy.signal import butter, lfilter, lfilter_zi

    b, a = butter(2, cutoff_hz / (rate_hz / 2))
    xf = np.asarray(x, dtype=float).copy()
    bad = ~np.isfinite(xf)
    if bad.all():
        return xf
    if bad.any():  # hold the last finite value through NaN for the filter only
        idx = np.where(~bad, np.arange(len(xf)), 0)
        np.maximum.accumulate(idx, out=idx)
        first = int(np.argmax(~bad))
        idx[:first] = first
        xf = xf[idx]
    y, _ = lfilter(b, a, xf, zi=lfilter_zi(b, a) * xf[0])
    y[bad] = np.nan
    return y


def retraction_end(x: np.ndarray, start: int, stop: int, turn_deg: float) -> int:
    """First sample in [start, stop) where x has risen ``turn_deg`` above its running minimum
    since ``start`` (the retraction is over); ``stop`` when it never does. Reads no sample
    after the one it returns."""
    lo = np.inf
    for j in range(start, min(stop, len(x))):
        v = x[j]
        if not np.isfinite(v):
            continue
        if v < lo:
            lo = v
        elif v - lo >= turn_deg:
            return j
    return stop


class ScalarLowpass:
    """Causal 2nd-order Butterworth, one sample at a time (the arithmetic of ``scipy.signal.lfilter``,
    transposed direct form II, started at rest on the first finite sample; NaN in, NaN out, the
    filter holds the last finite value), O(1) state: the twin of :func:`causal_lowpass`."""

    __slots__ = ("b0", "b1", "b2", "a1", "a2", "zi0", "zi1", "z0", "z1", "x_last", "on")

    def __init__(self, rate_hz: float, cutoff_hz: float | None):
        self.on = bool(cutoff_hz and 0 < cutoff_hz < rate_hz / 2)
        if self.on:
            from scipy.signal import butter, lfilter_zi

            b, a = butter(2, cutoff_hz / (rate_hz / 2))
            self.b0, self.b1, self.b2 = (float(v / a[0]) for v in b)
            self.a1, self.a2 = float(a[1] / a[0]), float(a[2] / a[0])
            self.zi0, self.zi1 = (float(v) for v in lfilter_zi(b, a))
        self.x_last = math.nan

    def __call__(self, x: float) -> float:
        if not self.on:
            return x
        bad = x != x
        if bad:
            if self.x_last != self.x_last:
                return math.nan
            x = self.x_last
        elif self.x_last != self.x_last:  # first finite sample: steady state on it
            self.z0, self.z1 = self.zi0 * x, self.zi1 * x
        self.x_last = x
        y = self.b0 * x + self.z0
        self.z0 = self.b1 * x - self.a1 * y + self.z1
        self.z1 = self.b2 * x - self.a2 * y
        return math.nan if bad else y


class ThighMaxima:
    """Steps 1-3 of the detector (arm on a swing rise, track the maximum, confirm it by a
    drop), one finite sample at a time; ``update`` returns True at a confirmation, then
    ``t_max`` and ``swing_deg`` (maximum - the minimum before it) describe it. A hole of
    more than ``max_nan_s`` between finite samples starts over. O(1) state."""

    __slots__ = ("min_swing_deg", "drop_deg", "max_nan_s", "armed", "run_min", "run_max", "t_max", "swing_min",
                 "swing_deg", "last_finite_t", "n_confirmed", "n_resets")

    def __init__(self, min_swing_deg: float, drop_deg: float, max_nan_s: float = 0.1):
        self.min_swing_deg = float(min_swing_deg)
        self.drop_deg = float(drop_deg)
        self.max_nan_s = float(max_nan_s)
        self.armed = False
        self.run_min = math.inf
        self.run_max = -math.inf
        self.t_max = self.swing_min = self.swing_deg = math.nan
        self.last_finite_t = math.nan
        self.n_confirmed = self.n_resets = 0

    def update(self, t_s: float, x: float) -> bool:
        """Feed one finite thigh sample."""
        if t_s - self.last_finite_t > self.max_nan_s and (self.armed or self.run_min != math.inf):  # long hole
            self.armed, self.run_min = False, math.inf
            self.n_resets += 1
        self.last_finite_t = t_s
        if not self.armed:
            if x < self.run_min:
                self.run_min = x
            if x - self.run_min >= self.min_swing_deg:
                self.armed, self.run_max, self.t_max, self.swing_min = True, x, t_s, self.run_min
            return False
        if x > self.run_max:
            self.run_max, self.t_max = x, t_s
            return False
        if self.run_max - x >= self.drop_deg:
            self.n_confirmed += 1
            self.swing_deg = self.run_max - self.swing_min
            self.armed, self.run_min = False, x
            return True
        return False


#: finite thigh samples the peak-shape ring keeps (O(1) state; 0.64 s at 200 Hz)
PEAK_RING = 128
#: levels below the running maximum of the peak-shape features (deg): the fall after it, the two rise crossings before it
PEAK_FALL_DEG, PEAK_RISE_DEG, PEAK_RISE5_DEG = 1.0, 1.0, 5.0


class PeakShape:
    """The shape of the running thigh maximum, for a peak time finer than its first sample
    (``peak_*`` settings): the time from the maximum until the thigh is ``PEAK_FALL_DEG`` below it
    (``fall_s``) and from its last samples ``PEAK_RISE_DEG`` / ``PEAK_RISE5_DEG`` below it to the
    maximum (``rise_s``, ``rise5_s``). Keeps the last ``PEAK_RING`` finite samples in a ring
    (a rise crossing older than the ring is clipped to its oldest sample). O(1) state.

    ``feed`` sees every finite sample before :meth:`ThighMaxima.update` (``armed`` and ``run_max``
    are the maxima's state before it); ``features`` is read at a confirmation."""

    __slots__ = ("ring_t", "ring_x", "n", "n_max", "t_fall")

    def __init__(self):
        self.ring_t = [math.nan] * PEAK_RING
        self.ring_x = [math.nan] * PEAK_RING
        self.n = 0  # finite samples fed
        self.n_max = -1  # index (in fed samples) of the running maximum's first sample
        self.t_fall = math.nan

    def feed(self, t_s: float, x: float, armed: bool, run_max: float) -> None:
        j = self.n % PEAK_RING
        self.ring_t[j], self.ring_x[j] = t_s, x
        if not armed or x > run_max:  # this sample is the (candidate) maximum
            self.n_max, self.t_fall = self.n, math.nan
        elif self.t_fall != self.t_fall and run_max - x > PEAK_FALL_DEG:
            self.t_fall = t_s
        self.n += 1

    def rise_time(self, level: float, t_max: float) -> float:
        """Time of the last sample before the maximum below ``level`` (the oldest kept sample if none is)."""
        lo = max(self.n - PEAK_RING, 0)
        k = self.n_max - 1
        while k >= lo:
            j = k % PEAK_RING
            if self.ring_x[j] < level:
                return self.ring_t[j]
            k -= 1
        return self.ring_t[lo % PEAK_RING] if self.n_max > lo else t_max

    def features(self, t_s: float, t_max: float, run_max: float) -> tuple[float, float, float]:
        """(fall_s, rise_s, rise5_s) of the maximum confirmed at ``t_s``."""
        t_fall = self.t_fall if self.t_fall == self.t_fall else t_s
        return (t_fall - t_max, t_max - self.rise_time(run_max - PEAK_RISE_DEG, t_max),
                t_max - self.rise_time(run_max - PEAK_RISE5_DEG, t_max))


class OnlineThigh:
    """Streaming twin of ``segmentation=thigh`` (causal): O(1) state, no look-ahead.

    At a confirmed thigh maximum the heel strike is *due* at ``t_max + delay`` (step 4),
    never before the confirmation; it is reported at the first sample at or after that
    time, or earlier where the thigh rises ``turn_deg`` above its running minimum since the
    confirmation (end of the retraction). A second confirmation while one is pending is
    ignored (``n_rejected_pending``). The :class:`StridePrior` (``refractory_s``,
    ``min_stride_phase``) then accepts or rejects it. ``lag_s``: time from ``t_max + delay``
    (the estimated heel strike) to the reporting sample (negative when it is reported before,
    at the end of the retraction); ``since_max_s``: from the peak time (the maximum shifted by
    its :class:`PeakShape` with any ``peak_*`` setting non-zero) to the reporting sample.
    """

    __slots__ = ("seg", "lowpass", "maxima", "prior", "shape", "pending", "pend_t", "pend_est_t", "pend_lo", "pend_t_max",
                 "lag_s", "since_max_s",
                 "n_events", "n_rejected_refractory", "n_rejected_pending", "n_rejected_bump")

    def __init__(self, seg: "ThighSegmenter", rate_hz: float | None = None):
        if not seg.causal:
            raise ValueError("segmentation.causal=false places heel strikes before they are confirmed (look-ahead): "
                             "not for streaming, use causal=true")
        if seg.lowpass_hz and not rate_hz:
            raise ValueError("segmentation.lowpass_hz: the streaming twin needs the sensor rate (online(rate_hz))")
        self.seg = seg
        self.lowpass = ScalarLowpass(float(rate_hz or 1.0), seg.lowpass_hz)
        self.maxima = ThighMaxima(seg.min_swing_deg, seg.drop_deg)
        self.prior = StridePrior(seg.refractory_s, seg.min_stride_phase, seg.stride_gain)
        self.shape = PeakShape() if seg.peak_shape else None
        self.pending = False
        self.pend_t = self.pend_est_t = self.pend_lo = self.pend_t_max = math.nan
        self.lag_s = self.since_max_s = 0.0
        self.n_events = self.n_rejected_refractory = self.n_rejected_pending = self.n_rejected_bump = 0

    def stance_bump(self) -> bool:
        """Whether the maximum just confirmed is a stance bump (``stance_bump_swing_deg`` > 0): a swing below
        that many deg whose maximum comes before ``stance_bump_phase`` of the running stride time after the
        last reported heel strike (no stride time yet: never)."""
        seg, m = self.seg, self.maxima
        return (seg.stance_bump_swing_deg > 0.0 and m.swing_deg < seg.stance_bump_swing_deg
                and m.t_max - self.prior.last_t < seg.stance_bump_phase * self.prior.stride_s)

    def update(self, t_s: float, thigh_deg: float, foot_acc_up_mps2: float = math.nan,
               heel_strike: bool = False) -> bool:
        x = self.lowpass(thigh_deg)
        fire = False
        if self.pending:
            if t_s >= self.pend_t - 1e-9:
                fire = True
            elif self.seg.turn_deg > 0 and x == x:
                if x < self.pend_lo:
                    self.pend_lo = x
                elif x - self.pend_lo >= self.seg.turn_deg:
                    fire = True
        if x == x and self.shape is not None:
            self.shape.feed(t_s, x, self.maxima.armed, self.maxima.run_max)
        if x == x and self.maxima.update(t_s, x):
            if self.pending and not fire:
                self.n_rejected_pending += 1
            elif not fire and self.stance_bump():
                self.n_rejected_bump += 1
            elif not fire:
                seg, m = self.seg, self.maxima
                delay = max(0.0, seg.delay_s - seg.delay_s_per_deg * (m.swing_deg - seg.ref_swing_deg))
                if seg.delay_max_s > 0.0 and delay > seg.delay_max_s:
                    delay = seg.delay_max_s
                self.pend_t_max = m.t_max
                if self.shape is not None:  # the peak time: the maximum shifted by its shape
                    f, r1, r5 = self.shape.features(t_s, m.t_max, m.run_max)
                    self.pend_t_max = m.t_max + (seg.peak_offset_s + seg.peak_fall_gain * f + seg.peak_rise_gain * r1
                                                 + seg.peak_rise5_gain * r5)
                self.pend_est_t = m.t_max + delay
                self.pend_t = max(self.pend_est_t, t_s)
                self.pend_lo = x
                self.pending = True
                fire = t_s >= self.pend_t - 1e-9
        if not fire:
            return False
        self.pending = False
        if not self.prior.due(t_s):
            self.n_rejected_refractory += 1
            return False
        self.prior.accept(t_s)
        self.lag_s = t_s - self.pend_est_t
        self.since_max_s = t_s - self.pend_t_max
        self.n_events += 1
        return True

    def counts(self) -> dict:
        return {"n_confirmed_maxima": self.maxima.n_confirmed, "n_rejected_refractory": self.n_rejected_refractory,
                "n_rejected_pending": self.n_rejected_pending, "n_resets_at_nan": self.maxima.n_resets,
                **({"n_rejected_bump": self.n_rejected_bump} if self.seg.stance_bump_swing_deg > 0 else {})}


def thigh_events(
    t: np.ndarray,
    x: np.ndarray,
    *,
    min_swing_deg: float,
    drop_deg: float,
    delay_s: float,
    refractory_s: float,
    causal: bool,
    max_nan_s: float = 0.1,
    delay_s_per_deg: float = 0.0,
    ref_swing_deg: float = 45.0,
    turn_deg: float = 0.0,
    min_stride_phase: float = 0.0,
) -> tuple[np.ndarray, dict]:
    """Run the detector over arrays; returns (event indices, counts). Causal: the streaming
    twin :class:`OnlineThigh` sample by sample; ``causal=False``: the offline pass."""
    if causal:
        seg = ThighSegmenter(min_swing_deg=min_swing_deg, drop_deg=drop_deg, delay_s=delay_s, refractory_s=refractory_s,
                             delay_s_per_deg=delay_s_per_deg, ref_swing_deg=ref_swing_deg, turn_deg=turn_deg,
                             min_stride_phase=min_stride_phase)
        tw = OnlineThigh(seg)
        tw.maxima.max_nan_s = float(max_nan_s)
        tl, xl = np.asarray(t, dtype=float).tolist(), np.asarray(x, dtype=float).tolist()
        update = tw.update
        idx, lag = [], []
        for i in range(len(tl)):
            if update(tl[i], xl[i]):
                idx.append(i)
                lag.append(tw.lag_s)
        info = {**tw.counts(), "lookahead_s_max": 0.0, "lookahead_s_median": 0.0, "lag_s": np.asarray(lag, dtype=float)}
        return np.asarray(idx, dtype=int), info
    return _offline_thigh_events(t, x, min_swing_deg=min_swing_deg, drop_deg=drop_deg, delay_s=delay_s,
                                 refractory_s=refractory_s, max_nan_s=max_nan_s, delay_s_per_deg=delay_s_per_deg,
                                 ref_swing_deg=ref_swing_deg, turn_deg=turn_deg)


def _offline_thigh_events(t, x, *, min_swing_deg, drop_deg, delay_s, refractory_s, max_nan_s, delay_s_per_deg,
                          ref_swing_deg, turn_deg) -> tuple[np.ndarray, dict]:
    """``causal=False``: events may lie before their confirmation (``lookahead_s_max`` says by how much)."""
    causal = False
    n = len(x)
    events: list[int] = []
    lookahead: list[float] = []
    n_confirmed = n_refractory = n_resets = 0
    armed = False
    run_min = np.inf
    run_max = -np.inf
    i_max = 0
    swing_min = np.inf
    last_t = -np.inf
    last_finite_t = t[0] if n else 0.0
    for i in range(n):
        xi = x[i]
        if not np.isfinite(xi):
            continue
        if t[i] - last_finite_t > max_nan_s and (armed or np.isfinite(run_min)):  # long hole: start over
            armed, run_min, n_resets = False, np.inf, n_resets + 1
        last_finite_t = t[i]
        if not armed:
            if xi < run_min:
                run_min = xi
            if xi - run_min >= min_swing_deg:
                armed, run_max, i_max, swing_min = True, xi, i, run_min
            continue
        if xi > run_max:
            run_max, i_max = xi, i
            continue
        if run_max - xi >= drop_deg:
            n_confirmed += 1
            # the swing (maximum - preceding minimum) is known here: small swings (descents)
            # strike later after their maximum than large ones (ascents)
            delay = max(0.0, delay_s - delay_s_per_deg * (run_max - swing_min - ref_swing_deg))
            t_event = t[i_max] + delay
            if causal:
                t_event = max(t_event, t[i])
            k = int(np.searchsorted(t, t_event - 1e-9))
            if turn_deg > 0 and k > i:  # end of retraction (thigh turning up again) before that
                k = min(k, retraction_end(x, i, k, turn_deg))
            if k >= n:  # the event would fall after the end of the recording
                armed, run_min = False, xi
                continue
            if t[k] - last_t >= refractory_s:
                events.append(k)
                lookahead.append(float(t[i] - t[k]))
                last_t = t[k]
            else:
                n_refractory += 1
            armed, run_min = False, xi
    info = {
        "n_confirmed_maxima": n_confirmed,
        "n_rejected_refractory": n_refractory,
        "n_resets_at_nan": n_resets,
        "lookahead_s_max": float(max(lookahead)) if lookahead else 0.0,
        "lookahead_s_median": float(np.median(lookahead)) if lookahead else 0.0,
    }
    return np.asarray(events, dtype=int), info


@stage("segmentation", "thigh")
class ThighSegmenter(Segmenter):
    """Heel strike = thigh swing maximum + ``delay_s`` (causal: not before its confirmation)."""

    name = "thigh"

    def __init__(
        self,
        min_swing_deg: float = 15.0,  # rise above the last minimum that arms the detector (swing)
        drop_deg: float = 2.0,  # fall below the running maximum that confirms it
        delay_s: float = 0.2,  # heel strike = thigh maximum + delay_s (for a swing of ref_swing_deg)
        refractory_s: float = 0.4,  # minimum time between two heel strikes of one leg
        causal: bool = True,  # never place an event before its confirmation (no look-ahead)
        lowpass_hz: float | None = None,  # causal 2nd-order Butterworth before detection
        delay_s_per_deg: float = 0.01,  # delay shortened by this per deg of swing above ref_swing_deg
        ref_swing_deg: float = 45.0,  # swing (maximum - preceding minimum) at which the delay is delay_s
        turn_deg: float = 1.0,  # earlier event where the thigh rises this much after its maximum (0: off)
        min_stride_phase: float = 0.0,  # phase prior: reject a heel strike before this fraction of the running stride time
        stride_gain: float = 0.25,  # running stride time: weight of each new stride
        # peak time reported to the smoother (since_max_s) = maximum + peak_offset_s + the gains x the peak's
        # shape (PeakShape: fall_s, rise_s, rise5_s); all 0: the maximum's first sample
        peak_offset_s: float = 0.007,
        peak_fall_gain: float = 0.86,
        peak_rise_gain: float = 0.77,
        peak_rise5_gain: float = -0.90,
        # stance bump (streaming twin only): ignore a confirmed maximum whose swing is below this (deg) and that
        # comes before stance_bump_phase of the running stride time after the last heel strike (0: off)
        stance_bump_swing_deg: float = 0.0,
        stance_bump_phase: float = 0.5,
        delay_max_s: float = 0.0,  # streaming twin only: the swing-dependent delay is at most this (0: no cap)
    ) -> None:
        super().__init__()
        self.min_swing_deg = float(min_swing_deg)
        self.drop_deg = float(drop_deg)
        self.delay_s = float(delay_s)
        self.refractory_s = float(refractory_s)
        self.causal = bool(causal)
        self.lowpass_hz = lowpass_hz
        self.delay_s_per_deg = float(delay_s_per_deg)
        self.ref_swing_deg = float(ref_swing_deg)
        self.turn_deg = float(turn_deg)
        self.min_stride_phase = float(min_stride_phase)
        self.stride_gain = float(stride_gain)
        self.peak_offset_s = float(peak_offset_s)
        self.peak_fall_gain = float(peak_fall_gain)
        self.peak_rise_gain = float(peak_rise_gain)
        self.peak_rise5_gain = float(peak_rise5_gain)
        self.stance_bump_swing_deg = float(stance_bump_swing_deg)
        self.stance_bump_phase = float(stance_bump_phase)
        self.delay_max_s = float(delay_max_s)
        if self.delay_max_s > 0 and not self.causal:
            raise ValueError("segmentation.delay_max_s: the delay cap is in the streaming twin only (causal: true)")
        if self.stance_bump_swing_deg > 0 and not self.causal:
            raise ValueError("segmentation.stance_bump_swing_deg: the stance-bump test is in the streaming twin only "
                             "(causal: true)")

    @property
    def peak_shape(self) -> bool:
        """Whether the reported peak time is shifted by the peak's shape (any ``peak_*`` setting non-zero)."""
        return any((self.peak_offset_s, self.peak_fall_gain, self.peak_rise_gain, self.peak_rise5_gain))

    def online(self, rate_hz: float | None = None) -> OnlineThigh:
        return OnlineThigh(self, rate_hz)

    def detect(self, trial: Trial) -> np.ndarray:
        """Causal: the streaming twin run over the trial (the same samples); else the offline pass."""
        if self.causal:
            tw = self.online(trial.rate_hz)
            idx, self.lag_s_, self.since_max_s_ = run_online(tw, trial, extra="since_max_s")
            info = tw.counts()
            self.lookahead_s_ = {"lookahead_s_max": 0.0, "lookahead_s_median": 0.0}
        else:
            x = causal_lowpass(trial.thigh_deg, trial.rate_hz, self.lowpass_hz)
            idx, info = _offline_thigh_events(
                trial.time_s, x, min_swing_deg=self.min_swing_deg, drop_deg=self.drop_deg, delay_s=self.delay_s,
                refractory_s=self.refractory_s, max_nan_s=0.1, delay_s_per_deg=self.delay_s_per_deg,
                ref_swing_deg=self.ref_swing_deg, turn_deg=self.turn_deg)
            self.lookahead_s_ = {k: info.pop(k) for k in ("lookahead_s_max", "lookahead_s_median")}
            self.lag_s_ = np.zeros(len(idx))
            self.since_max_s_ = np.full(len(idx), np.nan)
        self.report_ = {"n_detected": int(len(idx)), "n_recorded": int(len(trial.heel_strike_idx)), **info}
        return idx
