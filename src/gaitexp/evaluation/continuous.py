"""`evaluation=continuous`: score whole recordings, steady strides and transitions as they come.

The paper scores each mode with the model of that mode, picked by the true label. Here
the job runs every recording start to end and scores every valid stride whatever its
label (``score_modes=null``: all labels except ``exclude_modes``), and **no mode label
reaches the estimator, smoother or controller** unless that component is configured
``model_by=mode``: then it reads the true label, i.e. it is the oracle upper bound.

The job honours the protocol through these hooks (absent on the other protocols):

``scored_modes(dataset, trials)``  which labels carry a true phase (are scored and fitted on)
``labels_for(component, labels)``  the labels a component may see (``None`` = hidden)
``extra_metrics(traces)``          pooled ``steady`` / ``transitions`` rows for ``metrics.parquet``

Folds: ``folds=in_sample`` (fit on all subjects, as the paper) or ``folds=loso``.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..trials.cycles import label_codes
from ..schemas import stage
from ..trials.trial import STEADY_MODES, TRANSITION_MODES
from .metrics import ALL, METRICS, error_stats, signal_pairs
from .protocols import EvaluationProtocol, InSample, LeaveOneSubjectOut, present_modes

STEADY = "steady"
TRANSITIONS = "transitions"  # pooled group (plural: the source label "transition" keeps its own row)
TRANSITION_LABEL = "transition"  # source label: any other change inside a stride
FOLDS = {"in_sample": InSample, "loso": LeaveOneSubjectOut}


def mode_group(label: str) -> str | None:
    """``steady`` for LW/RA/RD/SA/SD, ``transitions`` for any stride that changes terrain."""
    if label in STEADY_MODES:
        return STEADY
    if label in TRANSITION_MODES or label == TRANSITION_LABEL or "-" in label:
        return TRANSITIONS
    return None


@stage("evaluation", "continuous")
class Continuous(EvaluationProtocol):
    """Whole-recording scoring with hidden labels (see module docstring)."""

    name = "continuous"

    def __init__(
        self,
        folds: str = "in_sample",  # in_sample | loso
        score_modes: list[str] | None = None,  # None: every label present except exclude_modes
        exclude_modes: tuple[str, ...] = ("stand",),
    ):
        if folds not in FOLDS:
            raise ValueError(f"evaluation.folds={folds!r}: expected one of {sorted(FOLDS)}")
        self.folds = folds
        self.score_modes = list(score_modes) if score_modes else None
        self.exclude_modes = tuple(exclude_modes or ())
        self._splitter = FOLDS[folds]()

    def splits(self, subjects: list[str]) -> list[tuple[str, list[str], list[str]]]:
        return self._splitter.splits(subjects)

    def scored_modes(self, dataset, trials) -> list[str]:
        present = present_modes(trials)
        wanted = self.score_modes or getattr(dataset, "modes", None) or present
        return [m for m in wanted if m in present and m not in self.exclude_modes]

    def labels_for(self, component, labels):
        """The true labels only for a component that is the oracle (``model_by=mode``)."""
        return labels if getattr(component, "model_by", None) == "mode" else None

    def extra_metrics(self, traces: pd.DataFrame) -> pd.DataFrame:
        """Rows ``mode in {steady, transitions}`` pooled over their labels, per subject and ``all``."""
        mode_codes, mode_names = label_codes(traces["mode"])  # one mode_group per label, not per sample
        groups = np.array([mode_group(str(m)) for m in mode_names], dtype=object)[mode_codes]
        subject_codes, subject_names = label_codes(traces["subject"])
        pairs = signal_pairs(traces)
        rows = []
        for g in (STEADY, TRANSITIONS):
            sel_g = groups == g
            if not sel_g.any():
                continue
            subsets = [(ALL, sel_g)] + [(subject_names[c], sel_g & (subject_codes == c)) for c in pd.unique(subject_codes[sel_g])]
            for sig, (est, ref, scale) in pairs.items():
                for subj, sel in subsets:
                    st = error_stats(est[sel] * scale, ref[sel] * scale)
                    if st is None:
                        continue
                    rows.extend((g, str(subj), sig, metric, st[metric]) for metric in METRICS)
        return pd.DataFrame(rows, columns=["mode", "subject", "signal", "metric", "value"])
