"""Segmenter interface: detect(trial) -> heel-strike sample indices (sorted, unique)."""
from __future__ import annotations

import numpy as np

from ..trials.trial import Trial


class Segmenter:
    """Detects heel strikes of one trial.

    The ground-truth phase always comes from the trial's *recorded* heel strikes; what a
    segmenter returns is what the estimator and smoother reset on, so its detection
    errors show up in the phase error. After ``detect``, ``report_`` holds counts.
    """

    name = "base"

    def __init__(self) -> None:
        self.report_: dict[str, float] = {}

    def detect(self, trial: Trial) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError
