"""Smoother interface: fit(profiles) stores per-mode stride-time priors, smooth(...) runs it.

``smooth(time_s, s_hat, reset_idx, mode_labels)`` restarts at each detected heel strike and
returns the smoothed phase s_tilde (0..1) and the phase rate (1/s).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..estimators.base import GLOBAL
from ..profiles import ModeProfile


RESET_ANCHORS = ("trigger", "thigh_max")


def thigh_max_phase(profiles: dict[str, ModeProfile]) -> dict[str, float]:
    """Per mode, the phase of the late-swing thigh maximum of the mean profile (modes whose
    maximum is not in the second half of the cycle, e.g. the stride after an ascent, have none)."""
    out = {}
    for k, p in profiles.items():
        if not p.n_cycles or not p.has("thigh_deg"):
            continue
        m = np.asarray(p.mean("thigh_deg"), dtype=float)
        if not np.isfinite(m).any():
            continue
        s_max = float(p.phase[int(np.nanargmax(m))])
        if s_max >= 0.5:
            out[k] = s_max
    return out


@dataclass
class SmoothResult:
    s_tilde: np.ndarray
    rate_per_s: np.ndarray


class PhaseSmoother:
    name = "base"
    #: as ``PhaseEstimator.segment_local``: ``smooth`` keeps nothing across a reset, so a block
    #: of trials is smoothed in one call. Subclasses that carry anything across resets set it False.
    segment_local: bool = False

    #: restart at the trigger's latency (``reset_lag``) from ``reset_anchor`` (set by the Kalman smoothers)
    reset_lag: bool = False
    reset_anchor: str = "trigger"

    def __init__(self, model_by: str = "mode"):
        self.model_by = model_by
        self.prior_rate_per_s_: dict[str, float] = {}
        self.thigh_max_phase_: dict[str, float] = {}

    def fit(self, profiles: dict[str, ModeProfile]) -> "PhaseSmoother":
        self.prior_rate_per_s_ = {k: 1.0 / p.mean_duration_s for k, p in profiles.items() if p.n_cycles}
        self.thigh_max_phase_ = thigh_max_phase(profiles)
        return self

    def restart_lag(self, lag_s: float, since_max_s: float, label, stride_s: float) -> float:
        """Time (s) from the heel strike to the sample reporting it: the trigger's own ``lag_s``,
        or with ``reset_anchor: thigh_max`` (and a trigger that saw the thigh maximum
        ``since_max_s`` before) that time minus the mode's thigh-maximum-to-heel-strike time,
        ``(1 - phase of the mean thigh maximum) x stride_s`` (the stride time the smoother expects)."""
        if self.reset_anchor != "thigh_max" or since_max_s != since_max_s:
            return lag_s
        table = self.thigh_max_phase_
        if self.model_by == "global" or label not in table:
            label = GLOBAL
        s_max = table.get(label)
        return lag_s if s_max is None else since_max_s - (1.0 - s_max) * stride_s

    def restart_lags(self, starts, reset_lag_s, reset_since_max_s, labels, stride_s) -> np.ndarray:
        """``restart_lag`` of every segment start (zeros without lags); ``stride_s`` per segment."""
        out = np.zeros(len(starts))
        if reset_lag_s is None:
            return out
        lag = np.asarray(reset_lag_s, dtype=float)
        since = np.full(len(lag), np.nan) if reset_since_max_s is None else np.asarray(reset_since_max_s, dtype=float)
        for j, a in enumerate(np.asarray(starts).tolist()):
            out[j] = self.restart_lag(float(lag[a]), float(since[a]), None if labels is None else labels[a],
                                      float(stride_s[j]))
        return out

    def prior_rate(self, label=None) -> float:
        if self.model_by == "global" or label not in self.prior_rate_per_s_:
            label = GLOBAL
        return self.prior_rate_per_s_.get(label, 1.0 / 1.1)

    def smooth(self, time_s, s_hat, reset_idx, mode_labels=None) -> SmoothResult:  # pragma: no cover
        raise NotImplementedError

    def online(self, mode=None):  # pragma: no cover - interface
        raise NotImplementedError
