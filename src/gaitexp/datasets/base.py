"""Dataset base class: load() -> list[Trial], with a report of what was skipped and why."""
from __future__ import annotations

import logging

from ..trials.trial import Trial

log = logging.getLogger(__name__)


class Dataset:
    """Base of every dataset entry.

    ``modes`` selects the locomotion modes whose cycles are fitted and scored (None = all
    paper modes present); ``subjects`` restricts the subjects loaded (None = all).
    After ``load()``, ``skipped_`` lists ``{"file", "problem"}`` of every trial that could
    not be used (one bad file never aborts the others) and ``repairs_`` counts repairs.
    """

    def __init__(self, modes: list[str] | None = None, subjects: list[str] | None = None):
        self.modes = list(modes) if modes else None
        self.subjects = list(subjects) if subjects else None
        self.skipped_: list[dict] = []
        self.repairs_: dict[str, int] = {}

    def load(self) -> list[Trial]:  # pragma: no cover - interface
        raise NotImplementedError

    def input_files(self) -> list:
        """The files ``load`` reads (their path, size and mtime are part of a job's identity);
        none for generated data."""
        return []

    # helpers for subclasses ---------------------------------------------------
    def _skip(self, file: str, problem: str) -> None:
        log.warning("skipping %s: %s", file, problem)
        self.skipped_.append({"file": str(file), "problem": problem})

    def _count_repairs(self, trial: Trial) -> None:
        for k, v in trial.repairs.items():
            self.repairs_[k] = self.repairs_.get(k, 0) + int(v)

    def _wants_subject(self, subject: str) -> bool:
        return self.subjects is None or subject in self.subjects
