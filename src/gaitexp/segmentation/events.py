"""`segmentation=events`: the recorded heel-strike flags, used for both truth and resets."""
from __future__ import annotations

import numpy as np

from ..schemas import stage
from ..trials.trial import Trial
from .base import Segmenter


@stage("segmentation", "events")
class EventSegmenter(Segmenter):
    name = "events"

    def detect(self, trial: Trial) -> np.ndarray:
        idx = trial.heel_strike_idx
        self.report_ = {"n_detected": int(len(idx))}
        return idx
