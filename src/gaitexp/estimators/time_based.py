"""`estimator=time_based`: phase = time since heel strike / predicted stride duration.

The usual exoskeleton baseline: the predicted duration is the mean of the previous
``n_strides`` complete strides of the same continuous recording; without history (start
of a recording) it is the training prior, the mean stride duration of the cycle's mode.
With ``normalise_by_mode`` the history is kept as ratios to each stride's mode prior, so a
subject who walks 10 % slower than the training subjects is predicted 10 % slower in every
mode (the plain mean mixes e.g. 1.0 s SD strides into an LW prediction).

A stride enters the history only if it is complete (starts and ends at a heel strike of a
continuous recording; the piece before a recording's first heel strike is not a stride) and its duration lies within ``[min_ratio, max_ratio]`` x the
prediction made for it (a missed heel strike gives a double stride, which is skipped).
A recording restarts (history cleared) where time goes backwards or jumps by more than
``max_gap_s`` (:mod:`gaitexp.trials.recording`); the engine hands over one trial at a time, so
no history crosses a trial boundary.

``StrideHistory`` is shared with ``smoother=kalman_adaptive`` (the phase-rate prior).
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..trials.cycle_blocks import segment_starts
from ..trials.profiles import ModeProfile
from ..trials.recording import is_break, stream_breaks  # noqa: F401  (stream_breaks re-exported)
from ..schemas import stage
from .base import GLOBAL, EstimateResult, PhaseEstimator

DEFAULT_DURATION_S = 1.1


class StrideHistory:
    """Moving average of the last ``n_strides`` accepted strides (optionally mode-normalised)."""

    def __init__(self, priors_s: dict, n_strides: int = 3, normalise_by_mode: bool = True,
                 min_ratio: float = 0.6, max_ratio: float = 1.67):
        self.priors_s = priors_s
        self.n_strides = int(n_strides)
        self.normalise_by_mode = normalise_by_mode
        self.min_ratio = min_ratio
        self.max_ratio = max_ratio
        self.buf: deque = deque(maxlen=max(self.n_strides, 1))

    def prior(self, mode) -> float:
        p = self.priors_s.get(mode)
        if p is None:
            p = self.priors_s.get(GLOBAL, DEFAULT_DURATION_S)
        return float(p)

    def clear(self) -> None:
        self.buf.clear()

    def predict(self, mode) -> float:
        """Predicted duration (s) of a stride of ``mode`` starting now."""
        if self.n_strides <= 0 or not self.buf:
            return self.prior(mode)
        mean = sum(self.buf) / len(self.buf)
        return mean * self.prior(mode) if self.normalise_by_mode else mean

    def accepts(self, duration_s: float, predicted_s: float) -> bool:
        """Whether a finished stride of that duration enters the history (within min_ratio..max_ratio
        of its prediction)."""
        return self.min_ratio * predicted_s <= duration_s <= self.max_ratio * predicted_s

    def push(self, duration_s: float, mode, predicted_s: float) -> bool:
        """Offer a finished stride; returns whether it entered the history."""
        if not self.accepts(duration_s, predicted_s):
            return False
        self.buf.append(duration_s / self.prior(mode) if self.normalise_by_mode else duration_s)
        return True


def starts_with_breaks(time_s, reset_idx, max_gap_s: float) -> np.ndarray:
    """Segment starts: every reset plus every recording break (the streaming twins restart there too)."""
    brk = np.flatnonzero(stream_breaks(time_s, max_gap_s))
    return segment_starts(len(time_s), np.union1d(np.asarray(reset_idx, dtype=np.int64), brk))


def predicted_durations(time_s, reset_idx, mode_labels, history: StrideHistory, max_gap_s: float):
    """Per segment (resets and breaks): start index and the stride duration predicted at its start.

    Runs the very same ``StrideHistory`` calls, in the same order, as the streaming twins.
    """
    t = np.asarray(time_s, dtype=float)
    starts = starts_with_breaks(t, reset_idx, max_gap_s)
    brk = stream_breaks(t, max_gap_s)
    labels = None if mode_labels is None else np.asarray(mode_labels, dtype=object)
    pred = np.empty(len(starts))
    history.clear()
    prev = None  # (start time, mode, prediction) of the running segment if it began at a heel strike
    for j, a in enumerate(starts):
        mode = None if labels is None else labels[a]
        if brk[a]:
            history.clear()
        elif prev is not None:
            history.push(t[a] - prev[0], prev[1], prev[2])
        pred[j] = history.predict(mode)
        prev = None if brk[a] else (t[a], mode, pred[j])
    return starts, pred


class OnlineStrideClock:
    """Streaming bookkeeping shared by the time-based twins: heel strikes, breaks, prediction."""

    def __init__(self, history: StrideHistory, max_gap_s: float, mode=None):
        self.history = history
        self.max_gap_s = max_gap_s
        self.mode = mode
        self.prev_t = math.nan
        self.t_start = math.nan
        self.pred_s = math.nan
        self.seg_mode = mode
        self.from_heel_strike = False

    def step(self, t_s: float, heel_strike: bool, mode=None) -> bool:
        """Advance to sample time ``t_s``; returns True when a new segment starts here."""
        prev_t, self.prev_t = self.prev_t, t_s
        if mode is not None:
            self.mode = mode
        brk = not (t_s > prev_t and t_s - prev_t <= self.max_gap_s)  # is_break, inlined: every sample
        if not (heel_strike or brk):
            return False
        if brk:
            self.history.clear()
        elif self.from_heel_strike:
            self.history.push(t_s - self.t_start, self.seg_mode, self.pred_s)
        self.from_heel_strike = not brk  # a recording's first segment is no complete stride
        self.seg_mode = self.mode
        self.t_start = t_s
        self.pred_s = self.history.predict(self.seg_mode)
        return True


@stage("estimator", "time_based")
class TimeBasedEstimator(PhaseEstimator):
    name = "time_based"

    def __init__(self, n_strides: int = 3, normalise_by_mode: bool = True, min_ratio: float = 0.6,
                 max_ratio: float = 1.67, max_phase: float = 0.999, max_gap_s: float = 0.5,
                 model_by: str = "mode"):
        super().__init__(model_by=model_by)
        self.n_strides = n_strides
        self.normalise_by_mode = normalise_by_mode
        self.min_ratio = min_ratio
        self.max_ratio = max_ratio
        self.max_phase = max_phase
        self.max_gap_s = max_gap_s
        self.priors_s_: dict[str, float] = {}

    def fit(self, profiles: dict[str, ModeProfile]) -> "TimeBasedEstimator":
        super().fit(profiles)
        self.priors_s_ = dict(self.models_)
        return self

    def fit_mode(self, profile: ModeProfile) -> float:
        return profile.mean_duration_s

    def history(self) -> StrideHistory:
        return StrideHistory(self.priors_s_, self.n_strides, self.normalise_by_mode and self.model_by == "mode",
                             self.min_ratio, self.max_ratio)

    def _labels(self, mode_labels):
        return None if self.model_by == "global" else mode_labels

    _labels_one = _labels

    def estimate(self, time_s, thigh_deg, reset_idx, mode_labels=None) -> EstimateResult:
        t = np.asarray(time_s, dtype=float)
        n = len(t)
        starts, pred = predicted_durations(t, reset_idx, self._labels(mode_labels), self.history(), self.max_gap_s)
        seg = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, n)))
        s = np.clip((t - t[starts][seg]) / pred[seg], 0.0, self.max_phase)
        return EstimateResult(s_hat=s, extra={"predicted_duration_s": pred[seg]})

    def online(self, mode=None) -> "OnlineTimeBased":
        return OnlineTimeBased(self, mode)


class OnlineTimeBased:
    """Streaming twin of ``TimeBasedEstimator.estimate``."""

    def __init__(self, estimator: TimeBasedEstimator, mode=None):
        self.est = estimator
        self.clock = OnlineStrideClock(estimator.history(), estimator.max_gap_s, estimator._labels_one(mode))

    def update(self, t_s: float, thigh_deg: float = math.nan, heel_strike: bool = False, mode=None) -> tuple[float, int]:
        """Feed one sample; returns (s_hat, stage) with stage always 0."""
        self.clock.step(t_s, heel_strike, self.est._labels_one(mode))
        s = (t_s - self.clock.t_start) / self.clock.pred_s
        return (0.0 if s < 0.0 else self.est.max_phase if s > self.est.max_phase else s), 0
