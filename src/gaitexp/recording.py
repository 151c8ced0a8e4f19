"""Recording breaks: where a continuous recording restarts inside one trial's samples.

The engine hands estimators and smoothers one trial at a time, so no state crosses a trial
boundary whatever the timestamps say. Inside a trial a *recording break* is the first
sample, a timestamp not after the previous one, or a gap longer than ``MAX_GAP_S``; every
estimator's and smoother's batch path and streaming twin use these two functions.
"""
from __future__ import annotations

import numpy as np

#: a time step longer than this (s) starts a new recording
MAX_GAP_S = 0.5


def stream_breaks(time_s: np.ndarray, max_gap_s: float = MAX_GAP_S) -> np.ndarray:
    """True where a sample starts a new continuous recording (first sample, time going back, gap)."""
    t = np.asarray(time_s, dtype=float)
    brk = np.ones(len(t), dtype=bool)
    if len(t) > 1:
        dt = np.diff(t)
        brk[1:] = (dt <= 0) | (dt > max_gap_s)
    return brk


def is_break(prev_t_s: float, t_s: float, max_gap_s: float = MAX_GAP_S) -> bool:
    """Streaming twin of :func:`stream_breaks` for one sample (``prev_t_s`` NaN before the first)."""
    return not (t_s > prev_t_s and t_s - prev_t_s <= max_gap_s)
