"""`segmentation=events`: the recorded heel-strike flags, used for both truth and resets.

Its streaming twin (:class:`OnlineEvents`) replays the recorded flag of each sample: the
oracle trigger of ``+experiment=realtime segmentation=events``.
"""
from __future__ import annotations

import numpy as np

from ..schemas import stage
from ..trial import Trial
from .base import Segmenter


class OnlineEvents:
    """Streaming twin of ``segmentation=events``: reports the recorded flag it is given."""

    __slots__ = ("lag_s", "n_events")

    def __init__(self) -> None:
        self.lag_s = 0.0
        self.n_events = 0

    def reset(self) -> None:
        self.n_events = 0

    def update(self, t_s: float, thigh_deg: float = float("nan"), foot_acc_up_mps2: float = float("nan"),
               heel_strike: bool = False) -> bool:
        if heel_strike:
            self.n_events += 1
            return True
        return False


@stage("segmentation", "events")
class EventSegmenter(Segmenter):
    name = "events"

    def detect(self, trial: Trial) -> np.ndarray:
        """The recorded heel strikes (what :class:`OnlineEvents` reports, sample by sample)."""
        idx = trial.heel_strike_idx
        self.report_ = {"n_detected": int(len(idx))}
        self.lag_s_ = np.zeros(len(idx))
        return idx

    def online(self, rate_hz: float | None = None) -> OnlineEvents:
        return OnlineEvents()
