"""Smoother interface: fit(profiles) stores per-mode stride-time priors, smooth(...) runs it.

``smooth(time_s, s_hat, reset_idx, mode_labels)`` restarts at each detected heel strike and
returns the smoothed phase s_tilde (0..1) and the phase rate (1/s).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ..estimators.base import GLOBAL
from ..trials.profiles import ModeProfile


RESET_ANCHORS = ("trigger", "thigh_max")


def thigh_max_phase(profiles: dict[str, ModeProfile]) -> dict[str, float]:
    """Per mode, the phase of the late-swing thigh maximum of the mean profile: its largest value
    in the second half of the cycle (the stride after an ascent peaks early, at its start)."""
    out = {}
    for k, p in profiles.items():
        if not p.n_cycles or not p.has("thigh_deg"):
            continue
        m = np.asarray(p.mean("thigh_deg"), dtype=float)
        if not np.isfinite(m).any():
            continue
        late = np.asarray(p.phase) >= 0.5
        if not np.isfinite(m[late]).any():
            continue
        out[k] = float(p.phase[late][int(np.nanargmax(m[late]))])
    return out


#: a mode change counts as after the thigh maximum only this much (s) after it (rounding of t - since_max)
MAX_LABEL_TOL_S = 1e-6


class MaxLabel:
    """The mode label of the sample at the thigh maximum (``reset_anchor: thigh_max``), streamed:
    the label at a heel strike belongs to the stride that starts there, the thigh maximum to the
    one that ends (LW before LW-RA, RA before RA-LW). Remembers the last label change since the
    last restart: the maximum ``since_max_s`` before ``t_s`` has the label before it when the
    change came later. O(1) state; :meth:`PhaseSmoother.restart_lags` is the batch rule."""

    __slots__ = ("mode", "before", "t_change")

    def __init__(self, mode=None):
        self.mode, self.before, self.t_change = mode, None, -math.inf

    def step(self, t_s: float, mode) -> None:
        """Every sample, before a restart at it."""
        if mode != self.mode:
            self.before, self.t_change, self.mode = self.mode, t_s, mode

    def at(self, t_s: float, since_max_s: float):
        if since_max_s == since_max_s and self.t_change > t_s - since_max_s + MAX_LABEL_TOL_S:
            return self.before
        return self.mode

    def restarted(self) -> None:
        self.t_change = -math.inf


def max_labels(time_s, starts, since_max_s, labels) -> list:
    """Batch :class:`MaxLabel`: per segment start, the label at its thigh maximum (``None`` labels: None)."""
    if labels is None:
        return [None] * len(starts)
    t = np.asarray(time_s, dtype=float)
    lab_arr = np.asarray(labels, dtype=object)
    changes = (np.flatnonzero(lab_arr[1:] != lab_arr[:-1]) + 1).tolist()  # first sample of a new label
    out, prev = [], None
    for a in np.asarray(starts).tolist():
        lab = labels[a]
        sm = float(since_max_s[a]) if since_max_s is not None else math.nan
        if prev is not None and sm == sm:
            k = bisect.bisect_right(changes, a) - 1  # the last change at or before a ...
            if k >= 0 and changes[k] > prev and float(t[changes[k]]) > float(t[a]) - sm + MAX_LABEL_TOL_S:
                lab = labels[changes[k] - 1]  # ... after the previous restart, and after the maximum
        out.append(lab)
        prev = a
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
        or with ``reset_anchor: thigh_max`` (and a trigger that saw the thigh maximum's peak time
        ``since_max_s`` before) that time minus the mode's thigh-maximum-to-heel-strike time,
        ``(1 - phase of the mean thigh maximum) x stride_s`` (the stride time the smoother expects)."""
        if self.reset_anchor != "thigh_max" or since_max_s != since_max_s:
            return lag_s
        table = self.thigh_max_phase_
        if self.model_by == "global" or label not in table:
            label = GLOBAL
        s_max = table.get(label)
        return lag_s if s_max is None else since_max_s - (1.0 - s_max) * stride_s

    def restart_lags(self, starts, reset_lag_s, reset_since_max_s, labels, stride_s, time_s=None) -> np.ndarray:
        """``restart_lag`` of every segment start (zeros without lags); ``stride_s`` per segment.
        With ``time_s`` and ``reset_anchor: thigh_max`` the label is the one at the thigh maximum
        (:func:`max_labels`, the batch :class:`MaxLabel`), else the one at the start."""
        out = np.zeros(len(starts))
        if reset_lag_s is None:
            return out
        lag = np.asarray(reset_lag_s, dtype=float)
        since = np.full(len(lag), np.nan) if reset_since_max_s is None else np.asarray(reset_since_max_s, dtype=float)
        if labels is not None and time_s is not None and self.reset_anchor == "thigh_max":
            seg_labels = max_labels(time_s, starts, since, labels)
        else:
            seg_labels = [None if labels is None else labels[a] for a in np.asarray(starts).tolist()]
        for j, a in enumerate(np.asarray(starts).tolist()):
            out[j] = self.restart_lag(float(lag[a]), float(since[a]), seg_labels[j], float(stride_s[j]))
        return out

    def prior_rate(self, label=None) -> float:
        if self.model_by == "global" or label not in self.prior_rate_per_s_:
            label = GLOBAL
        return self.prior_rate_per_s_.get(label, 1.0 / 1.1)

    def smooth(self, time_s, s_hat, reset_idx, mode_labels=None) -> SmoothResult:  # pragma: no cover
        raise NotImplementedError

    def online(self, mode=None):  # pragma: no cover - interface
        raise NotImplementedError
