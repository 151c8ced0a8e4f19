"""`segmentation=foot_acc`: heel strike = impact peak of the foot (or shank) vertical acceleration.

Chen et al. 2022: "the beginning of the gait cycles is characterized by a large vertical
acceleration measured by the foot IMU". The trial column is ``foot_acc_up_mps2`` (+9.8 at
rest). A second peak of similar height comes at toe-off / swing onset (about 60 % of the
cycle on the real Xsens recordings), so candidates are gated by the thigh:

``gate: thigh_peak`` (default, causal)
    accept an impact only within ``after_s`` after the late-swing thigh maximum has been
    confirmed (the thigh rose ``min_swing_deg`` and then fell ``gate_drop_deg`` below its
    running maximum, :class:`gaitexp.segmentation.thigh.ThighMaxima`), or while the thigh is
    in the top ``1 - top_frac`` of the previous stride's range (stair ascent lands at the
    thigh maximum). No look-ahead.
``gate: thigh_level`` (causal, looser)
    accept an impact only while the thigh is in the upper ``1 - gate_frac`` part of the
    previous stride's range (late swing / contact, the thigh is flexed; at toe-off it is near
    its minimum). Before the first heel strike the range is that of everything seen.
``gate: thigh_max`` (offline)
    accept an impact only within ``[thigh max - before_s, thigh max + after_s]`` of a
    late-swing thigh maximum found with ``scipy.signal.find_peaks`` over the whole trial
    (needs the future: not for a device, no streaming twin).
``gate: none``
    threshold and refractory period only.

A candidate is a rising crossing of ``threshold_mps2`` that passes the
:class:`gaitexp.segmentation.base.StridePrior` (``refractory_s`` after the last heel strike,
optionally ``min_stride_phase`` of the running stride time) and, with ``min_jerk_mps3 > 0``,
rose that fast since the previous sample. ``mark: crossing`` (default) places the heel strike
on the crossing itself (no look-ahead): this is the streaming twin :class:`OnlineFootAcc`, and
``detect`` runs it over the trial. ``mark: peak`` moves each of the twin's events to the
largest sample within ``peak_window_s`` after it (a look-ahead of ``peak_window_s``, 30 ms by
default; refused for streaming). The impact lags a kinematic (shank-gyro) heel strike by
20-30 ms on the Xsens data; the twin reports ``lag_s = latency_s`` (0.02 s, the median
crossing latency on walk_4 and on walk_5).

Measured with the defaults on the Xsens recordings of ``shared/data/real`` (matched within
100 ms of the 226 recorded heel strikes): 98.7 % matched, 0.4 % false, latency median 20 ms,
p90 41 ms. ``threshold_mps2`` 15 was the best of 12-18 on walk_4 and on walk_5 separately.

A trial without the column raises :class:`gaitexp.trial.TrialError`, unless
``fallback: thigh`` runs :class:`gaitexp.segmentation.thigh.ThighSegmenter` instead
(counted in ``report_["n_fallback_thigh"]``).
"""
from __future__ import annotations

import copy
import math

import numpy as np

from ..schemas import stage
from ..trial import Trial, TrialError
from .base import Segmenter, StridePrior, run_online
from .thigh import ThighMaxima, ThighSegmenter


class OnlineFootAcc:
    """Streaming twin of ``segmentation=foot_acc`` (``mark: crossing``, a causal gate): O(1) state.

    A heel strike is reported at a rising crossing of ``threshold_mps2`` (the sample before
    was below it) that rose at least ``min_jerk_mps3`` since the previous sample (an impact,
    not a slow hump), passes the gate and the :class:`StridePrior` (``refractory_s``,
    ``min_stride_phase``). Gates: ``thigh_level`` -- the thigh above ``lo + gate_frac (hi -
    lo)`` of the previous stride's range (before the first event: of everything seen);
    ``thigh_peak`` -- within ``after_s`` after a confirmed late-swing thigh maximum
    (:class:`ThighMaxima` with ``min_swing_deg``, ``gate_drop_deg``) or with the thigh in the
    top ``1 - top_frac`` of that range; ``none``. ``lag_s`` = ``latency_s`` (the typical
    delay of the crossing after the heel strike, a setting).
    """

    __slots__ = ("seg", "prior", "maxima", "above", "prev_a", "prev_t", "lo", "hi", "cur_lo", "cur_hi", "open_until",
                 "lag_s", "n_events", "n_candidates", "n_rejected_gate", "n_rejected_refractory", "n_rejected_jerk")

    def __init__(self, seg: "FootAccSegmenter"):
        if seg.mark != "crossing":
            raise ValueError(f"segmentation.mark={seg.mark}: the peak is known only peak_window_s after the crossing "
                             "(look-ahead), not for streaming; use mark=crossing")
        if seg.gate == "thigh_max":
            raise ValueError("segmentation.gate=thigh_max needs the whole trial (look-ahead), not for streaming; "
                             "use thigh_peak, thigh_level or none")
        self.seg = seg
        self.prior = StridePrior(seg.refractory_s, seg.min_stride_phase, seg.stride_gain)
        self.maxima = ThighMaxima(seg.min_swing_deg, seg.gate_drop_deg)
        self.above = False
        self.prev_a = self.prev_t = math.nan
        self.lo = self.hi = math.nan
        self.cur_lo, self.cur_hi = math.inf, -math.inf
        self.open_until = -math.inf
        self.lag_s = seg.latency_s
        self.n_events = self.n_candidates = self.n_rejected_gate = self.n_rejected_refractory = self.n_rejected_jerk = 0

    def _gate(self, t_s: float, x: float) -> bool:
        g = self.seg.gate
        if g == "none":
            return True
        if g == "thigh_peak" and t_s <= self.open_until:
            return True
        lo, hi = (self.lo, self.hi) if self.lo == self.lo else (self.cur_lo, self.cur_hi)
        frac = self.seg.gate_frac if g == "thigh_level" else self.seg.top_frac
        return x == x and hi > lo and x >= lo + frac * (hi - lo)

    def update(self, t_s: float, thigh_deg: float, foot_acc_up_mps2: float = math.nan,
               heel_strike: bool = False) -> bool:
        x = thigh_deg
        if x == x:
            if x < self.cur_lo:
                self.cur_lo = x
            if x > self.cur_hi:
                self.cur_hi = x
            if self.maxima.update(t_s, x):
                self.open_until = t_s + self.seg.after_s
        a = foot_acc_up_mps2
        over = a >= self.seg.threshold_mps2  # False for NaN
        rising = over and not self.above
        self.above = over
        pa, pt = self.prev_a, self.prev_t
        self.prev_a, self.prev_t = a, t_s
        if not rising:
            return False
        self.n_candidates += 1
        if not self.prior.due(t_s):
            self.n_rejected_refractory += 1
            return False
        if self.seg.min_jerk_mps3 > 0 and pa == pa and (a - pa) < self.seg.min_jerk_mps3 * (t_s - pt):
            self.n_rejected_jerk += 1
            return False
        if not self._gate(t_s, x):
            self.n_rejected_gate += 1
            return False
        self.prior.accept(t_s)
        self.lo, self.hi = self.cur_lo, self.cur_hi
        self.cur_lo = self.cur_hi = x if x == x else math.inf
        if x != x:
            self.cur_hi = -math.inf
        self.n_events += 1
        return True

    def counts(self) -> dict:
        return {"n_candidates": self.n_candidates, "n_rejected_gate": self.n_rejected_gate,
                "n_rejected_refractory": self.n_rejected_refractory, "n_rejected_jerk": self.n_rejected_jerk}


@stage("segmentation", "foot_acc")
class FootAccSegmenter(Segmenter):
    name = "foot_acc"

    def __init__(
        self,
        column: str = "foot_acc_up_mps2",
        threshold_mps2: float = 15.0,  # impact: vertical acceleration above this (+9.8 at rest)
        refractory_s: float = 0.4,  # ignore crossings this soon after a heel strike
        mark: str = "crossing",  # crossing (no look-ahead) | peak (look-ahead peak_window_s)
        peak_window_s: float = 0.03,
        gate: str = "thigh_peak",  # thigh_peak (causal) | thigh_level (causal) | thigh_max (offline) | none
        gate_frac: float = 0.5,  # thigh_level: thigh above lo + gate_frac * (hi - lo) of the previous stride
        before_s: float = 0.05,  # thigh_max: window [max - before_s, max + after_s]
        after_s: float = 0.4,  # thigh_peak / thigh_max: gate open this long after the thigh maximum
        min_swing_deg: float = 15.0,  # thigh_peak: swing rise that arms the thigh-maximum detector
        gate_drop_deg: float = 1.0,  # thigh_peak: fall below the maximum that confirms it
        top_frac: float = 0.9,  # thigh_peak: also open while the thigh is in the top 10 % of its range
        min_jerk_mps3: float = 0.0,  # rise since the previous sample, per second, of an impact (0: off)
        min_stride_phase: float = 0.0,  # phase prior: reject a crossing before this fraction of the running stride time
        stride_gain: float = 0.25,  # running stride time: weight of each new stride
        latency_s: float = 0.02,  # typical delay of the crossing after the heel strike (the twin's lag_s)
        fallback: str | None = None,  # None: error without the column | thigh
    ) -> None:
        super().__init__()
        if mark not in ("peak", "crossing"):
            raise ValueError(f"segmentation.mark={mark!r}: use peak or crossing")
        if gate not in ("thigh_peak", "thigh_level", "thigh_max", "none"):
            raise ValueError(f"segmentation.gate={gate!r}: use thigh_peak, thigh_level, thigh_max or none")
        if fallback not in (None, "thigh"):
            raise ValueError(f"segmentation.fallback={fallback!r}: use null or thigh")
        self.column = column
        self.threshold_mps2 = float(threshold_mps2)
        self.refractory_s = float(refractory_s)
        self.mark = mark
        self.peak_window_s = float(peak_window_s)
        self.gate = gate
        self.gate_frac = float(gate_frac)
        self.before_s = float(before_s)
        self.after_s = float(after_s)
        self.min_swing_deg = float(min_swing_deg)
        self.gate_drop_deg = float(gate_drop_deg)
        self.top_frac = float(top_frac)
        self.min_jerk_mps3 = float(min_jerk_mps3)
        self.min_stride_phase = float(min_stride_phase)
        self.stride_gain = float(stride_gain)
        self.latency_s = float(latency_s)
        self.fallback = fallback

    def online(self, rate_hz: float | None = None) -> OnlineFootAcc:
        """The streaming twin (``mark: crossing`` and a causal gate only; else a one-line ValueError)."""
        return OnlineFootAcc(self)

    def _thigh_max_mask(self, trial: Trial) -> np.ndarray:
        from scipy.signal import find_peaks

        t, th = trial.time_s, trial.thigh_deg
        dt = float(np.median(np.diff(t)))
        finite = np.where(np.isfinite(th), th, np.nanmin(th) if np.isfinite(th).any() else 0.0)
        rom = float(np.nanpercentile(th, 95) - np.nanpercentile(th, 5)) if np.isfinite(th).any() else 0.0
        peaks, _ = find_peaks(finite, prominence=max(0.3 * rom, 5.0), distance=max(1, int(0.4 / dt)))
        mask = np.zeros(len(t), dtype=bool)
        for p in peaks:
            mask[(t >= t[p] - self.before_s) & (t <= t[p] + self.after_s)] = True
        return mask

    def _offline_crossings(self, trial: Trial, acc: np.ndarray) -> tuple[list[int], dict]:
        """``gate: thigh_max``: crossings gated by the thigh maxima of the whole trial (offline)."""
        t = trial.time_s
        gate = self._thigh_max_mask(trial)
        with np.errstate(invalid="ignore"):
            above = acc >= self.threshold_mps2
        crossings = np.flatnonzero(above & ~np.concatenate([[False], above[:-1]]))
        events: list[int] = []
        n_gate = n_refr = 0
        last_t = -np.inf
        for c in crossings:
            if t[c] - last_t < self.refractory_s:
                n_refr += 1
                continue
            if not gate[c]:
                n_gate += 1
                continue
            events.append(int(c))
            last_t = t[c]
        return events, {"n_candidates": int(len(crossings)), "n_rejected_gate": n_gate, "n_rejected_refractory": n_refr}

    def detect(self, trial: Trial) -> np.ndarray:
        """Causal gates: the streaming twin over the trial (``mark: peak`` then moves each event to
        the largest sample within ``peak_window_s``, the one look-ahead step); ``thigh_max``: offline."""
        acc = trial.column(self.column)
        if acc is None or not np.isfinite(acc).any():
            if self.fallback == "thigh":
                seg = ThighSegmenter()
                idx = seg.detect(trial)
                self.report_ = {**seg.report_, "n_fallback_thigh": 1}
                self.lookahead_s_ = dict(seg.lookahead_s_)
                self.lag_s_, self.since_max_s_ = seg.lag_s_, seg.since_max_s_
                return idx
            raise TrialError(
                f"{trial.path or trial.key}: column {self.column}: missing, needed by segmentation=foot_acc "
                "(set segmentation.fallback=thigh to use the thigh angle instead)"
            )
        if self.gate == "thigh_max":
            events, counts = self._offline_crossings(trial, acc)
        else:
            crossing = copy.copy(self)
            crossing.mark = "crossing"
            tw = crossing.online(trial.rate_hz)
            idx, _ = run_online(tw, trial, self.column)
            events, counts = idx.tolist(), tw.counts()
        t, n = trial.time_s, len(trial.time_s)
        if self.mark == "peak":
            for e, c in enumerate(events):
                j = int(np.searchsorted(t, t[c] + self.peak_window_s, side="right"))
                events[e] = min(c + int(np.nanargmax(acc[c:max(j, c + 1)])), n - 1)
        self.report_ = {"n_detected": len(events), "n_recorded": int(len(trial.heel_strike_idx)), **counts}
        self.lookahead_s_ = {"lookahead_s_max": self.peak_window_s if self.mark == "peak" else 0.0}
        self.lag_s_ = np.full(len(events), self.latency_s if self.mark == "crossing" else 0.0)
        self.since_max_s_ = None
        return np.asarray(events, dtype=int)
