"""Segmenter interface: detect(trial) -> heel-strike sample indices (sorted, unique).

Every segmenter has a streaming twin, ``online(rate_hz)``: an object with O(1) state whose
``update(t_s, thigh_deg, foot_acc_up_mps2=nan, heel_strike=False) -> bool`` says, at each
sample, whether a heel strike is reported at that very sample (no look-ahead; plain floats).
After a ``True``, ``lag_s`` holds how long before that sample the heel strike is estimated to
have happened (detection latency; 0 when unknown); a thigh twin also gives ``since_max_s``,
the time since the peak time of the thigh maximum it confirmed (the maximum shifted by its
shape, ``segmentation.peak_*``). The batch ``detect`` of a causal
configuration is that twin run over the trial (:func:`run_online`), so both report the same
samples. Options that need the future raise a one-line ``ValueError`` from ``online``.
"""
from __future__ import annotations

import math

import numpy as np

from ..trials.trial import Trial


class Segmenter:
    """Detects heel strikes of one trial.

    The ground-truth phase always comes from the trial's *recorded* heel strikes; what a
    segmenter returns is what the estimator and smoother reset on, so its detection
    errors show up in the phase error. After ``detect``, ``report_`` holds counts and
    ``lag_s_`` the twin's latency estimate of every detected heel strike (s).
    """

    name = "base"

    def __init__(self) -> None:
        self.report_: dict[str, float] = {}
        self.lag_s_: np.ndarray = np.zeros(0)

    def detect(self, trial: Trial) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def online(self, rate_hz: float | None = None):  # pragma: no cover - interface
        """The streaming twin (fresh state); ``rate_hz`` is the sensor rate (for filters)."""
        raise NotImplementedError


def trial_signals(trial: Trial, column: str = "foot_acc_up_mps2") -> tuple[list, list, list, list]:
    """(time_s, thigh_deg, foot acceleration, recorded heel strike) of a trial as float/bool lists."""
    n = len(trial.time_s)
    acc = trial.column(column)
    hs = np.zeros(n, dtype=bool)
    hs[trial.heel_strike_idx] = True
    return (np.asarray(trial.time_s, dtype=float).tolist(), np.asarray(trial.thigh_deg, dtype=float).tolist(),
            [math.nan] * n if acc is None else np.asarray(acc, dtype=float).tolist(), hs.tolist())


def run_online(twin, trial: Trial, column: str = "foot_acc_up_mps2", extra: str | None = None):
    """Run a streaming twin over a whole trial: (heel-strike indices, their ``lag_s``[, their ``extra``])."""
    t, x, a, hs = trial_signals(trial, column)
    update = twin.update
    idx, lag, more = [], [], []
    for i in range(len(t)):
        if update(t[i], x[i], a[i], hs[i]):
            idx.append(i)
            lag.append(twin.lag_s)
            if extra:
                more.append(getattr(twin, extra))
    out = (np.asarray(idx, dtype=int), np.asarray(lag, dtype=float))
    return out + (np.asarray(more, dtype=float),) if extra else out


class StridePrior:
    """A segmenter twin's own phase prior: accept a heel strike only where one is due.

    ``phase = (t - t_last) / stride_s`` with ``stride_s`` a running average of the accepted
    stride times (``gain`` per stride; strides outside ``[0.5, 1.5] x stride_s`` -- a miss,
    a stop -- are not averaged in). A candidate is rejected while ``t - t_last <
    refractory_s`` or ``phase < min_phase`` (``min_phase = 0``: refractory only; before the
    second heel strike there is no stride time yet). O(1) state.
    """

    __slots__ = ("refractory_s", "min_phase", "gain", "last_t", "stride_s")

    def __init__(self, refractory_s: float = 0.4, min_phase: float = 0.0, gain: float = 0.25):
        self.refractory_s = float(refractory_s)
        self.min_phase = float(min_phase)
        self.gain = float(gain)
        self.last_t = -math.inf
        self.stride_s = math.nan

    def due(self, t_s: float) -> bool:
        d = t_s - self.last_t
        if d < self.refractory_s:
            return False
        return not (self.min_phase > 0.0 and d < self.min_phase * self.stride_s)  # NaN stride: always due

    def accept(self, t_s: float) -> None:
        d, T = t_s - self.last_t, self.stride_s
        if T != T:
            if d < 2.5:
                self.stride_s = d
        elif 0.5 * T <= d <= 1.5 * T:
            self.stride_s = T + self.gain * (d - T)
        self.last_t = t_s
