"""The Trial: the one data contract every dataset produces.

A Trial is one continuous recording of one leg: a table of samples plus metadata.

Required columns
    time_s        float64, strictly increasing seconds
    thigh_deg     float64, global sagittal thigh angle, flexion (knee forward) positive
    heel_strike   bool, True at each *recorded* heel strike of this leg (ground truth)
    mode          str, per-sample locomotion label (LW, RA, RD, SA, SD, LW-RA, ..., stand, unknown);
                  pandas' str dtype or a categorical of str (as the dataset loaders make it)
Optional columns
    knee_deg, ankle_deg        joint angles (knee flexion +, ankle dorsiflexion +)
    foot_acc_up_mps2           foot (or shank) vertical acceleration, +9.8 at rest
    toe_off                    bool, recorded toe-off events
    speed_mps                  walking speed
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

REQUIRED_COLUMNS = ("time_s", "thigh_deg", "heel_strike", "mode")
OPTIONAL_COLUMNS = ("knee_deg", "ankle_deg", "foot_acc_up_mps2", "toe_off", "speed_mps")

STEADY_MODES = ("LW", "RA", "RD", "SA", "SD")
TRANSITION_MODES = ("LW-RA", "RA-LW", "LW-RD", "RD-LW", "LW-SA", "SA-LW", "LW-SD", "SD-LW")
PAPER_MODES = STEADY_MODES + TRANSITION_MODES


def _str_categorical(col: pd.Series) -> bool:
    """A categorical column whose categories are all str, without missing values (1 B/sample labels)."""
    dtype = col.dtype
    return (isinstance(dtype, pd.CategoricalDtype) and all(isinstance(c, str) for c in dtype.categories)
            and not (col.array.codes < 0).any())  # fmt: skip


class TrialError(ValueError):
    """A trial's content is unusable; the message names the file, column and problem."""


@dataclass
class Trial:
    """One leg's continuous recording (see module docstring for the columns)."""

    data: pd.DataFrame
    subject: str
    trial: str
    side: str = "R"
    source: str = "unknown"
    rate_hz: float = float("nan")
    path: str = ""
    meta: dict = field(default_factory=dict)
    repairs: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = self.path or f"{self.subject}/{self.trial}"
        names = set(self.data.columns)
        missing = [c for c in REQUIRED_COLUMNS if c not in names]
        if missing:
            raise TrialError(f"{where}: missing required column(s) {', '.join(missing)}")
        if len(self.data) < 2:
            raise TrialError(f"{where}: column time_s: fewer than 2 samples")
        t = self.data["time_s"].to_numpy(dtype=float)
        if not np.isfinite(t).all():
            raise TrialError(f"{where}: column time_s: non-finite timestamps")
        dt = t[1:] - t[:-1]
        if (dt <= 0).any():
            raise TrialError(f"{where}: column time_s: timestamps not strictly increasing")
        if not np.isfinite(self.rate_hz):
            self.rate_hz = float(1.0 / np.median(dt))
        index = self.data.index
        # a new frame (the caller's is never changed below), copied only where a column is converted
        if isinstance(index, pd.RangeIndex) and index.start == 0 and index.step == 1:
            self.data = self.data.copy(deep=False)
        else:
            self.data = self.data.reset_index(drop=True)
        if self.data["heel_strike"].dtype != bool:
            self.data["heel_strike"] = self.data["heel_strike"].astype(bool)
        mode = self.data["mode"]
        if str(mode.dtype) != "str" and not _str_categorical(mode):  # pandas' str dtype, or a categorical of str
            self.data["mode"] = mode.astype(str)

    # convenient typed views -------------------------------------------------
    @property
    def key(self) -> str:
        return f"{self.subject}/{self.trial}/{self.side}"

    @property
    def time_s(self) -> np.ndarray:
        return self.data["time_s"].to_numpy(dtype=float)

    @property
    def thigh_deg(self) -> np.ndarray:
        return self.data["thigh_deg"].to_numpy(dtype=float)

    @property
    def mode(self) -> np.ndarray:
        """Labels as an object array whose elements share one str per distinct label (8 B/sample)."""
        codes, names = pd.factorize(self.data["mode"], use_na_sentinel=False)
        return np.asarray(names, dtype=object)[codes]

    @property
    def heel_strike_idx(self) -> np.ndarray:
        return np.flatnonzero(self.data["heel_strike"].to_numpy(dtype=bool))

    def column(self, name: str) -> np.ndarray | None:
        """Float view of an optional column, or None when the trial lacks it."""
        if name not in self.data.columns:
            return None
        return self.data[name].to_numpy(dtype=float)

    def __len__(self) -> int:
        return len(self.data)
