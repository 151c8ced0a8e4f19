"""`evaluation=transfer`: fit every stage on another dataset, score the job's dataset (one fold).

    gaitexp dataset=tidy dataset.root=DIR_TEST evaluation=transfer evaluation.train_root=DIR_TRAIN
    gaitexp dataset=tidy dataset.root=DIR_TEST evaluation=transfer evaluation.train_dataset=synthetic

The training set is a tidy folder (``train_root``, read like ``dataset=tidy`` with
``train_pattern`` / ``train_subjects`` / ``train_options``) or the embedded generator
(``train_dataset=synthetic``, its parameters in ``train_options``: sim-to-real). Its trials go
through the job's segmentation; every stage is fitted on all of its valid cycles, then run on
every trial of the job's dataset. The one fold is named by the training set
(``train:<folder name>``, the pattern's first folder when it names one, e.g. ``xsens`` for
``train_pattern=xsens/*.parquet``; or ``train:synthetic``).

A scored mode with no valid training stride cannot be modelled: ``missing_modes=error`` (the
default) stops the job with a one-line error naming the modes; ``missing_modes=drop`` scores
only the modes both sets have and lists the dropped ones in the job summary
(``transfer.modes_left_out``, counted in ``transfer.n_modes_left_out``).
"""
from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ..schemas import stage
from .protocols import EvaluationProtocol

log = logging.getLogger(__name__)

TRAIN_DATASETS = ("tidy", "synthetic")
MISSING_MODES = ("error", "drop")


@stage("evaluation", "transfer")
class Transfer(EvaluationProtocol):
    """Fit on a separate training set, score all subjects of the job's dataset (see module docstring)."""

    name = "transfer"

    def __init__(
        self,
        train_root: str | None = None,  # tidy folder of the training trials (train_dataset=tidy)
        train_dataset: str = "tidy",  # tidy | synthetic
        train_pattern: str = "**/*",
        train_subjects: list[str] | None = None,
        train_options: Mapping[str, Any] = MappingProxyType({}),  # extra TidyDataset / SyntheticDataset parameters
        missing_modes: str = "error",  # error | drop: a scored mode the training set lacks
    ):
        if train_dataset not in TRAIN_DATASETS:
            raise ValueError(f"evaluation.train_dataset={train_dataset!r}: expected one of {TRAIN_DATASETS}")
        if missing_modes not in MISSING_MODES:
            raise ValueError(f"evaluation.missing_modes={missing_modes!r}: expected one of {MISSING_MODES}")
        self.train_root = train_root
        self.train_dataset = train_dataset
        self.train_pattern = train_pattern
        self.train_subjects = list(train_subjects) if train_subjects else None
        self.train_options = dict(train_options or {})
        self.missing_modes = missing_modes
        self.fold_name = f"train:{self.train_name}"
        self.report_: dict = {}

    @property
    def train_name(self) -> str:
        if self.train_dataset == "synthetic":
            return "synthetic"
        if not self.train_root:
            return "unset"
        name = Path(str(self.train_root)).expanduser().resolve().name or str(self.train_root)
        head = Path(self.train_pattern).parts[0] if Path(self.train_pattern).parts else ""
        return head if head and not any(c in head for c in "*?[") and len(Path(self.train_pattern).parts) > 1 else name

    def training_dataset(self, modes: list[str] | None):
        """The training Dataset object (not loaded), restricted to the job's requested modes."""
        opts = {"modes": modes, "subjects": self.train_subjects, **self.train_options}  # train_options may set modes
        if self.train_dataset == "synthetic":
            from ..datasets.synthetic import SyntheticDataset

            return SyntheticDataset(**opts)
        from ..datasets.tidy import TidyDataset

        if not self.train_root:
            raise ValueError("evaluation=transfer: set evaluation.train_root=DIR (a tidy folder) or evaluation.train_dataset=synthetic")
        root = Path(str(self.train_root)).expanduser()
        if not root.is_dir():
            raise ValueError(f"evaluation.train_root={self.train_root}: no such folder")
        return TidyDataset(root=str(root), pattern=self.train_pattern, **opts)

    def training_trials(self, dataset) -> list:
        """The training set's trials (loaded); an empty set is a one-line error."""
        train = self.training_dataset(getattr(dataset, "modes", None))
        trials = train.load()
        self.report_ = {"train": self.train_name, "train_dataset": self.train_dataset, "train_root": self.train_root,
                        "train_skipped_files": list(train.skipped_), "train_repairs": dict(train.repairs_)}  # fmt: skip
        if not trials:
            raise ValueError(f"evaluation=transfer: the training set {self.train_name} ({self.train_root or 'generator'}) has no readable trial")
        return trials

    def shared_modes(self, modes: list[str], train_modes: list[str]) -> list[str]:
        """The scored modes the training set has valid strides of; a missing one is an error
        (``missing_modes=error``) or dropped and reported (``drop``)."""
        have = set(train_modes)
        missing = [m for m in modes if m not in have]
        if missing and self.missing_modes == "error":
            raise ValueError(
                f"evaluation=transfer: the training set {self.train_name} has no valid stride of mode(s) {missing} "
                f"that the test set scores; score shared modes only with evaluation.missing_modes=drop or set dataset.modes"
            )
        kept = [m for m in modes if m in have]
        if missing:
            log.warning("transfer: modes %s are not in the training set %s: not scored", missing, self.train_name)
        self.report_.update({"modes_left_out": missing, "n_modes_left_out": len(missing), "modes_shared": kept})
        return kept

    def splits(self, subjects: list[str]) -> list[tuple[str, list[str], list[str]]]:
        """One fold: every subject of the job's dataset is scored (the training subjects are the training set's)."""
        subjects = sorted(set(subjects))
        return [(self.fold_name, [], subjects)]

