"""Streaming API: one sample in, phase out, in O(1) time and memory (see docs/streaming.md).

    tracker = PhaseTracker(estimator, smoother, controller)      # all fitted (fit(profiles))
    for t_s, thigh_deg, hs in sensor_stream:
        ph = tracker.update(t_s, thigh_deg, heel_strike=hs, mode="LW")   # PhaseSample
        i_knee_a, i_ankle_a = tracker.step(t_s, knee_enc_deg, ankle_enc_deg)

``PhaseTracker`` chains the ``online()`` twins of the estimator and the smoother (the very
recursions the batch path vectorises, so batch and streaming agree to rounding) and,
optionally, the controller's ``OnlinePD``. A heel strike restarts both (the first sample
always does). With ``heel_strike=None`` a ``trigger`` (e.g. :class:`FootImpactTrigger`)
decides from the sample's foot acceleration; without a trigger no heel strike is assumed.
No state grows with the stream: every object keeps a fixed set of floats.
"""
from __future__ import annotations

import math
from typing import NamedTuple


class PhaseSample(NamedTuple):
    s_hat: float  # estimator output, 0..1 (NaN when the thigh sample is NaN)
    s_tilde: float  # smoothed phase, 0..1
    rate_per_s: float  # smoothed phase rate, 1/s
    stage: int  # estimator stage code (0 stance, 1 swing, 2 retraction for piecewise_sigmoid)
    heel_strike: bool  # whether this sample restarted the cycle


_new_tuple = tuple.__new__  # builds a PhaseSample without the NamedTuple __new__ overhead


class FootImpactTrigger:
    """Causal heel-strike detector on the foot (or shank) vertical acceleration, O(1) state.

    A heel strike is the first sample at which ``foot_acc_up_mps2`` rises above
    ``threshold_mps2`` with an impact-like slope (rise since the previous sample of at
    least ``min_jerk_mps3``; a slow late-swing hump is not an impact), no look-ahead (the
    crossing, not the later peak), at least ``refractory_s`` after the previous one, while
    the thigh is flexed: above ``lo + gate_frac (hi - lo)`` of the thigh range (lo, hi) of
    the previous stride (before the first event: of everything seen so far). The toe-off
    impact comes with the thigh near its minimum and is rejected by that gate. This is the
    online counterpart of ``segmentation=foot_acc`` with ``mark: crossing``.
    """

    __slots__ = ("threshold", "refractory_s", "gate_frac", "min_jerk", "last_t", "above", "prev_a", "prev_t",
                 "lo", "hi", "cur_lo", "cur_hi", "n_events")

    def __init__(self, threshold_mps2: float = 18.0, refractory_s: float = 0.4, gate_frac: float = 0.3,
                 min_jerk_mps3: float = 300.0):
        self.threshold = float(threshold_mps2)
        self.refractory_s = float(refractory_s)
        self.gate_frac = float(gate_frac)
        self.min_jerk = float(min_jerk_mps3)
        self.reset()

    def reset(self) -> None:
        self.last_t = -math.inf
        self.above = False
        self.prev_a = self.prev_t = math.nan
        self.lo = self.hi = math.nan
        self.cur_lo, self.cur_hi = math.inf, -math.inf
        self.n_events = 0

    def update(self, t_s: float, thigh_deg: float, foot_acc_up_mps2: float) -> bool:
        x = thigh_deg
        if x == x:
            if x < self.cur_lo:
                self.cur_lo = x
            if x > self.cur_hi:
                self.cur_hi = x
        a = foot_acc_up_mps2
        over = a == a and a >= self.threshold
        rising = over and not self.above
        self.above = over
        pa, pt = self.prev_a, self.prev_t
        self.prev_a, self.prev_t = a, t_s
        if not rising or t_s - self.last_t < self.refractory_s:
            return False
        if pa == pa and t_s > pt and (a - pa) / (t_s - pt) < self.min_jerk:
            return False
        lo, hi = (self.lo, self.hi) if self.lo == self.lo else (self.cur_lo, self.cur_hi)
        if not (x == x and hi > lo and x >= lo + self.gate_frac * (hi - lo)):
            return False
        self.last_t = t_s
        self.lo, self.hi = self.cur_lo, self.cur_hi
        self.cur_lo, self.cur_hi = x, x
        self.n_events += 1
        return True


class PhaseTracker:
    """Estimator + smoother (+ controller) for one leg, one sample at a time."""

    __slots__ = ("est", "sm", "ctl", "trigger", "mode", "started", "last", "t_prev", "n_ignored", "estimator", "thigh_only")

    def __init__(self, estimator, smoother, controller=None, trigger=None, mode=None):
        self.estimator = estimator
        self.thigh_only = tuple(estimator.signals) == ("thigh_deg",)
        self.est = estimator.online(mode)
        self.sm = smoother.online(mode)
        self.ctl = controller.online(mode) if controller is not None else None
        self.trigger = trigger
        self.mode = mode
        self.started = False
        self.last = PhaseSample(math.nan, math.nan, math.nan, 0, False)
        self.t_prev = -math.inf
        self.n_ignored = 0  # samples dropped for a timestamp not after the previous one

    def update(self, t_s: float, thigh_deg: float = math.nan, heel_strike=None, mode=None,
               foot_acc_up_mps2: float = math.nan, **signals: float) -> PhaseSample:
        """Feed one thigh sample (and optionally its heel-strike flag / label / foot acceleration).

        An estimator reading other signals (``estimator.signals``) gets them by name, e.g.
        ``update(t_s, heel_strike=hs, knee_deg=k)``.

        A sample whose timestamp is not after the previous one is ignored (counted in
        ``n_ignored``) and the previous output is returned: the recursions need dt > 0.
        """
        if not t_s > self.t_prev:
            self.n_ignored += 1
            return self.last
        self.t_prev = t_s
        if mode is None:
            mode = self.mode
        else:
            self.mode = mode
        if heel_strike is None:
            heel_strike = self.trigger.update(t_s, thigh_deg, foot_acc_up_mps2) if self.trigger is not None else False
        if not self.started:
            heel_strike = self.started = True
        x = thigh_deg if self.thigh_only else self.estimator.select_input({"thigh_deg": thigh_deg, **signals})
        s_hat, stage = self.est.update(t_s, x, heel_strike, mode)
        s_tilde, rate = self.sm.update(t_s, s_hat, heel_strike, mode)
        out = self.last = _new_tuple(PhaseSample, (s_hat, s_tilde, rate, stage, heel_strike is True or bool(heel_strike)))
        return out

    def step(self, t_s: float, knee_deg: float, ankle_deg: float, knee_rate_deg_s=None, ankle_rate_deg_s=None):
        """Controller tick on the latest phase: (knee_current_a, ankle_current_a)."""
        last = self.last
        return self.ctl.step(t_s, last.s_tilde, last.rate_per_s, knee_deg, ankle_deg, self.mode, knee_rate_deg_s, ankle_rate_deg_s)
