"""Streaming API: one sample in, phase out, in O(1) time and memory (see docs/streaming.md).

    tracker = PhaseTracker(estimator, smoother, controller)      # all fitted (fit(profiles))
    for t_s, thigh_deg, hs in sensor_stream:
        ph = tracker.update(t_s, thigh_deg, heel_strike=hs, mode="LW")   # PhaseSample
        i_knee_a, i_ankle_a = tracker.step(t_s, knee_enc_deg, ankle_enc_deg)

``PhaseTracker`` chains the ``online()`` twins of the estimator and the smoother (the very
recursions the batch path vectorises, so batch and streaming agree to rounding) and,
optionally, the controller's ``OnlinePD``. A heel strike restarts both (the first sample
always does). With a ``trigger`` (the streaming twin of a segmenter, ``segmenter.online()``,
e.g. ``FootAccSegmenter(mark="crossing").online()``) the trigger decides from the sample
(thigh, foot acceleration; the ``heel_strike`` flag is its input, read only by the
``events`` twin, the recorded-event oracle) and passes its detection latency ``lag_s`` to a
smoother with ``reset_lag``; without a trigger the ``heel_strike`` flag is the reset.
With ``heel_strikes_from_phase`` (an estimator that keeps its own phase, e.g. ``phase_hmm``)
neither: a heel strike is where the estimator's phase wraps (:class:`PhaseWrap`), and the
smoother restarts there.
No state grows with the stream: every object keeps a fixed set of floats.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from ..trials.recording import MAX_GAP_S
from .phase_wrap import PhaseWrap


class PhaseSample(NamedTuple):
    s_hat: float  # estimator output, 0..1 (NaN when the thigh sample is NaN)
    s_tilde: float  # smoothed phase, 0..1
    rate_per_s: float  # smoothed phase rate, 1/s
    stage: int  # estimator stage code (0 stance, 1 swing, 2 retraction for piecewise_sigmoid)
    heel_strike: bool  # whether this sample restarted the cycle


_new_tuple = tuple.__new__  # builds a PhaseSample without the NamedTuple __new__ overhead


class PhaseTracker:
    """Estimator + smoother (+ controller) for one leg, one sample at a time."""

    __slots__ = ("est", "sm", "ctl", "trigger", "mode", "started", "last", "t_prev", "n_ignored", "estimator", "thigh_only",
                 "lag_reset", "wrap")

    def __init__(self, estimator, smoother, controller=None, trigger=None, mode=None, heel_strikes_from_phase=False):
        self.estimator = estimator
        self.wrap = None
        if heel_strikes_from_phase:
            if not getattr(estimator, "keeps_own_phase", False):
                raise ValueError(f"heel strikes from the phase: estimator={estimator.name} restarts its phase at heel strikes "
                                 "(only an estimator that keeps its own phase, e.g. phase_hmm, places them)")
            if trigger is not None:
                raise ValueError("heel strikes from the phase or from a trigger, not both")
            self.wrap = PhaseWrap(getattr(estimator, "max_gap_s", MAX_GAP_S))
        self.thigh_only = tuple(estimator.signals) == ("thigh_deg",)
        self.est = estimator.online(mode)
        self.sm = smoother.online(mode)
        self.ctl = controller.online(mode) if controller is not None else None
        self.trigger = trigger
        self.lag_reset = bool(getattr(smoother, "reset_lag", False))  # the smoother restarts at the trigger's lag_s
        self.mode = mode
        self.started = False
        self.last = PhaseSample(math.nan, math.nan, math.nan, 0, False)
        self.t_prev = -math.inf
        self.n_ignored = 0  # samples dropped for a timestamp not after the previous one

    def update(self, t_s: float, thigh_deg: float = math.nan, heel_strike=None, mode=None,
               foot_acc_up_mps2: float = math.nan, lag_s: float = 0.0, since_max_s: float = math.nan,
               **signals: float) -> PhaseSample:
        """Feed one thigh sample (and optionally its heel-strike flag / label / foot acceleration).

        With a ``trigger`` the trigger decides whether this sample is a heel strike (the flag is
        its input: the recorded event the ``events`` twin replays) and gives the detection
        latency; without one the flag is the heel strike and ``lag_s`` (``since_max_s``) its
        latency (time since the thigh maximum). With ``heel_strikes_from_phase`` the flag is
        ignored: the heel strikes are where the estimator's phase wraps.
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
        trig = self.trigger
        if trig is not None:
            heel_strike = trig.update(t_s, thigh_deg, foot_acc_up_mps2, heel_strike is True or bool(heel_strike))
        elif heel_strike is None:
            heel_strike = False
        since_max_s = math.nan
        if not heel_strike:
            lag_s = 0.0
        elif trig is not None:
            lag_s = trig.lag_s
            since_max_s = getattr(trig, "since_max_s", math.nan)
        first = not self.started
        if first:
            heel_strike = self.started = True
        elif self.wrap is not None:
            heel_strike = False
        x = thigh_deg if self.thigh_only else self.estimator.select_input({"thigh_deg": thigh_deg, **signals})
        s_hat, stage = self.est.update(t_s, x, heel_strike, mode)
        if self.wrap is not None:
            heel_strike = self.wrap.update(t_s, s_hat) or first
            lag_s = 0.0  # the phase says where the stride starts: nothing to bridge
        if self.lag_reset:
            s_tilde, rate = self.sm.update(t_s, s_hat, heel_strike, mode, lag_s, since_max_s)
        else:
            s_tilde, rate = self.sm.update(t_s, s_hat, heel_strike, mode)
        out = self.last = _new_tuple(PhaseSample, (s_hat, s_tilde, rate, stage, heel_strike is True or bool(heel_strike)))
        return out

    def step(self, t_s: float, knee_deg: float, ankle_deg: float, knee_rate_deg_s=None, ankle_rate_deg_s=None):
        """Controller tick on the latest phase: (knee_current_a, ankle_current_a)."""
        last = self.last
        return self.ctl.step(t_s, last.s_tilde, last.rate_per_s, knee_deg, ankle_deg, self.mode, knee_rate_deg_s, ankle_rate_deg_s)
