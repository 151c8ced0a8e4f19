"""Smoother interface: fit(profiles) stores per-mode stride-time priors, smooth(...) runs it.

``smooth(time_s, s_hat, reset_idx, mode_labels)`` restarts at each detected heel strike and
returns the smoothed phase s_tilde (0..1) and the phase rate (1/s).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..estimators.base import GLOBAL
from ..trials.profiles import ModeProfile


@dataclass
class SmoothResult:
    s_tilde: np.ndarray
    rate_per_s: np.ndarray


class PhaseSmoother:
    name = "base"
    #: as ``PhaseEstimator.segment_local``: ``smooth`` keeps nothing across a reset, so a block
    #: of trials is smoothed in one call. Subclasses that carry anything across resets set it False.
    segment_local: bool = False

    def __init__(self, model_by: str = "mode"):
        self.model_by = model_by
        self.prior_rate_per_s_: dict[str, float] = {}

    def fit(self, profiles: dict[str, ModeProfile]) -> "PhaseSmoother":
        self.prior_rate_per_s_ = {k: 1.0 / p.mean_duration_s for k, p in profiles.items() if p.n_cycles}
        return self

    def prior_rate(self, label=None) -> float:
        if self.model_by == "global" or label not in self.prior_rate_per_s_:
            label = GLOBAL
        return self.prior_rate_per_s_.get(label, 1.0 / 1.1)

    def smooth(self, time_s, s_hat, reset_idx, mode_labels=None) -> SmoothResult:  # pragma: no cover
        raise NotImplementedError

    def online(self, mode=None):  # pragma: no cover - interface
        raise NotImplementedError
