"""Evaluation protocols: which subjects' cycles a fold fits on and which it scores."""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..trials.cycles import label_codes
from ..schemas import stage
from ..trials.trial import PAPER_MODES

METRIC_COLUMNS = ["mode", "subject", "signal", "metric", "value"]


def present_modes(trials) -> list:
    """The labels some sample of ``trials`` has, sorted: a categorical's used categories, from
    its integer codes (no hashing of every sample's label)."""
    present = set()
    for t in trials:
        codes, names = label_codes(t.mode_column)
        if len(codes):
            present.update(names[i] for i in np.flatnonzero(np.bincount(codes, minlength=len(names))))
    return sorted(present)


class EvaluationProtocol:
    """Base of every protocol: ``splits`` (required) + the optional parts with defaults."""

    name = "base"

    def splits(self, subjects: list[str]) -> list[tuple[str, list[str], list[str]]]:  # pragma: no cover
        raise NotImplementedError

    def scored_modes(self, dataset, trials) -> list[str]:
        """The dataset's requested modes present in the trials (default: paper modes and ``X_Y`` labels)."""
        present = present_modes(trials)
        wanted = dataset.modes if dataset.modes else [m for m in present if m in PAPER_MODES or "_" in m]
        return [m for m in wanted if m in present]

    def labels_for(self, component, labels):
        """The mode labels ``component`` may read (default: all of them, the paper's oracle)."""
        return labels

    def extra_metrics(self, traces: pd.DataFrame) -> pd.DataFrame:
        """Protocol-specific metric rows beside ``compute_metrics`` (default: none)."""
        return pd.DataFrame(columns=METRIC_COLUMNS)


@stage("evaluation", "in_sample")
class InSample(EvaluationProtocol):
    """The paper's protocol: fit on the mean profile of the very cycles that are scored."""

    name = "in_sample"

    def splits(self, subjects: list[str]) -> list[tuple[str, list[str], list[str]]]:
        subjects = sorted(set(subjects))
        return [("all", subjects, subjects)]


@stage("evaluation", "loso")
class LeaveOneSubjectOut(EvaluationProtocol):
    """Fit on every other subject, score the held-out one; one fold per subject."""

    name = "loso"

    def splits(self, subjects: list[str]) -> list[tuple[str, list[str], list[str]]]:
        subjects = sorted(set(subjects))
        if len(subjects) < 2:
            raise ValueError(f"evaluation=loso needs >= 2 subjects, the dataset has {subjects}")
        return [(s, [o for o in subjects if o != s], [s]) for s in subjects]
