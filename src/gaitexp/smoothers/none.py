"""`smoother=none`: s_tilde = s_hat; the rate is the finite difference within a cycle."""
from __future__ import annotations

import math

import numpy as np

from ..trials.cycle_blocks import segment_starts
from ..trials.recording import per_label, segment_labels
from ..schemas import stage
from .base import PhaseSmoother, SmoothResult


@stage("smoother", "none")
class NoSmoother(PhaseSmoother):
    name = "none"
    segment_local = True  # the rate at a reset is the prior

    def smooth(self, time_s, s_hat, reset_idx, mode_labels=None) -> SmoothResult:
        t = np.asarray(time_s, dtype=float)
        s = np.asarray(s_hat, dtype=float)
        rate = np.zeros_like(s)
        rate[1:] = np.diff(s) / np.diff(t)
        starts = segment_starts(len(s), reset_idx)
        rate[starts] = per_label(segment_labels(mode_labels, starts), len(starts), self.prior_rate, dtype=float)
        return SmoothResult(s_tilde=s.copy(), rate_per_s=rate)

    def online(self, mode=None) -> "OnlineNoSmoother":
        return OnlineNoSmoother(self, mode)


class OnlineNoSmoother:
    def __init__(self, smoother: NoSmoother, mode=None):
        self.smoother = smoother
        self.mode = mode
        self.prev_t = math.nan
        self.prev_s = math.nan

    def update(self, t_s: float, s_hat: float, heel_strike: bool = False, mode=None) -> tuple[float, float]:
        if heel_strike or self.prev_t != self.prev_t:
            rate = self.smoother.prior_rate(mode if mode is not None else self.mode)
        else:
            rate = (s_hat - self.prev_s) / (t_s - self.prev_t)
        self.prev_t, self.prev_s = t_s, s_hat
        return s_hat, rate
