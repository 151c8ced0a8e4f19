"""Evaluation protocols: which subjects' cycles a fold fits on and which it scores."""
from __future__ import annotations

from dataclasses import dataclass

from ..schemas import schema


class InSample:
    """The paper's protocol: fit on the mean profile of the very cycles that are scored."""

    name = "in_sample"

    def splits(self, subjects: list[str]) -> list[tuple[str, list[str], list[str]]]:
        subjects = sorted(set(subjects))
        return [("all", subjects, subjects)]


class LeaveOneSubjectOut:
    """Fit on every other subject, score the held-out one; one fold per subject."""

    name = "loso"

    def splits(self, subjects: list[str]) -> list[tuple[str, list[str], list[str]]]:
        subjects = sorted(set(subjects))
        if len(subjects) < 2:
            raise ValueError(f"evaluation=loso needs >= 2 subjects, the dataset has {subjects}")
        return [(s, [o for o in subjects if o != s], [s]) for s in subjects]


@schema("evaluation", "in_sample")
@dataclass
class InSampleConf:
    _target_: str = "gaitexp.evaluation.protocols.InSample"


@schema("evaluation", "loso")
@dataclass
class LosoConf:
    _target_: str = "gaitexp.evaluation.protocols.LeaveOneSubjectOut"
