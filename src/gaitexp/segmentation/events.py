"""`segmentation=events`: the recorded heel-strike flags, used for both truth and resets."""
from __future__ import annotations

import numpy as np

from ..trial import Trial
from .base import Segmenter


class EventSegmenter(Segmenter):
    name = "events"

    def detect(self, trial: Trial) -> np.ndarray:
        idx = trial.heel_strike_idx
        self.report_ = {"n_detected": int(len(idx))}
        return idx


from dataclasses import dataclass  # noqa: E402

from ..schemas import schema  # noqa: E402


@schema("segmentation", "events")
@dataclass
class EventsConf:
    _target_: str = "gaitexp.segmentation.events.EventSegmenter"
