"""Heel strikes where a self-timed phase wraps (``plant.heel_strike_from: phase``).

An estimator that keeps its own phase (``keeps_own_phase``, e.g. ``estimator=phase_hmm``)
needs no trigger: a heel strike is where its phase passes 1. :class:`PhaseWrap` reports one at
the first sample whose phase is more than half a cycle below the previous sample's (a
forward wrap), once the phase has been in the middle of the stride (``ARM_LO``-``ARM_HI``)
since the last report, so a phase that dithers around 0 / 1 reports one heel strike, and
a phase that runs backwards over the wrap reports none. A recording break (a gap over the
estimator's ``max_gap_s``, where it restarts) or a NaN phase disarms it. O(1) state, plain
floats; the C tracker runs the same comparisons (``gaitexp.export.c_trigger``).
"""
from __future__ import annotations

import math

from ..trials.recording import is_break

ARM_LO, ARM_HI = 0.25, 0.75  # phase window that arms the next report (mid-stride)
WRAP_DROP = 0.5  # a drop of more than half a cycle between two samples is a wrap


class PhaseWrap:
    """Streaming heel-strike detector on a self-timed phase: ``update(t_s, s_hat) -> bool``."""

    __slots__ = ("max_gap_s", "armed", "prev_s", "prev_t")

    def __init__(self, max_gap_s: float):
        self.max_gap_s = float(max_gap_s)
        self.armed = False
        self.prev_s = math.nan
        self.prev_t = math.nan

    def update(self, t_s: float, s_hat: float) -> bool:
        if is_break(self.prev_t, t_s, self.max_gap_s):
            self.armed = False
            self.prev_s = math.nan
        self.prev_t = t_s
        fired = self.armed and self.prev_s - s_hat > WRAP_DROP  # False when either is NaN
        if fired:
            self.armed = False
        if ARM_LO <= s_hat <= ARM_HI:
            self.armed = True
        elif s_hat != s_hat:
            self.armed = False
        self.prev_s = s_hat
        return fired
