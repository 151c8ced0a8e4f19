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

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

REQUIRED_COLUMNS = ("time_s", "thigh_deg", "heel_strike", "mode")
OPTIONAL_COLUMNS = ("knee_deg", "ankle_deg", "foot_acc_up_mps2", "toe_off", "speed_mps")

STEADY_MODES = ("LW", "RA", "RD", "SA", "SD")
TRANSITION_MODES = ("LW-RA", "RA-LW", "LW-RD", "RD-LW", "LW-SA", "SA-LW", "LW-SD", "SD-LW")
PAPER_MODES = STEADY_MODES + TRANSITION_MODES


def _str_labels(col) -> bool:
    """pandas' str dtype, or a categorical whose categories are all str, without missing values
    (1 B/sample labels); ``col`` a Series or a pandas array."""
    if str(col.dtype) == "str":
        return True
    arr = col.array if isinstance(col, pd.Series) else col
    return (isinstance(arr, pd.Categorical) and all(isinstance(c, str) for c in arr.categories)
            and not (arr.codes < 0).any())  # fmt: skip


class TrialError(ValueError):
    """A trial's content is unusable; the message names the file, column and problem."""


def _time_steps(t: np.ndarray, where: str) -> np.ndarray:
    """The steps of a trial's time stamps; non-finite or not strictly increasing stamps raise TrialError."""
    if not np.isfinite(t).all():
        raise TrialError(f"{where}: column time_s: non-finite timestamps")
    dt = t[1:] - t[:-1]
    if (dt <= 0).any():
        raise TrialError(f"{where}: column time_s: timestamps not strictly increasing")
    return dt


@dataclass
class Trial:
    """One leg's continuous recording (see module docstring for the columns).

    ``data`` is the samples as a DataFrame. A trial made by :meth:`from_columns` (the tidy
    loader) keeps the column arrays and builds the frame when ``data`` is first used; the
    typed views (``time_s``, ``thigh_deg``, ``heel_strike_idx``, ``column()``, ...) read the
    arrays until then, and the frame after."""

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
        dt = _time_steps(self.data["time_s"].to_numpy(dtype=float), where)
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
        if not _str_labels(mode):
            self.data["mode"] = mode.astype(str)

    @classmethod
    def from_columns(cls, columns: Mapping[str, object], **fields) -> Trial:
        """A Trial from a loader's column arrays (``{name: array}``; ``mode`` a categorical of
        str, as :meth:`Labels.categorical` makes it), with the same checks and conversions as
        ``Trial(data=frame, ...)`` but made on the arrays, and the frame built once and not
        copied (the caller hands its arrays over); ``fields`` are the other dataclass fields."""
        names = {f.name for f in dataclasses.fields(cls)} - {"data"}
        unknown = sorted(set(fields) - names)
        if unknown:
            raise TypeError(f"Trial.from_columns() got unexpected field(s) {', '.join(unknown)}")
        where = fields.get("path") or f"{fields.get('subject')}/{fields.get('trial')}"
        missing = [c for c in REQUIRED_COLUMNS if c not in columns]
        if missing:
            raise TrialError(f"{where}: missing required column(s) {', '.join(missing)}")
        cols = dict(columns)
        n = len(cols["time_s"])
        uneven = [k for k, v in cols.items() if len(v) != n]
        if uneven:
            raise TrialError(f"{where}: column {uneven[0]}: {len(cols[uneven[0]])} rows, time_s has {n}")
        if n < 2:
            raise TrialError(f"{where}: column time_s: fewer than 2 samples")
        cols["time_s"] = t = np.asarray(cols["time_s"], dtype=float)
        dt = _time_steps(t, where)
        hs = np.asarray(cols["heel_strike"])
        cols["heel_strike"] = hs if hs.dtype == bool else pd.Series(hs, copy=False).astype(bool).to_numpy()
        mode = cols["mode"]
        if not (isinstance(mode, pd.api.extensions.ExtensionArray) and _str_labels(mode)):  # else kept as given
            mode = pd.Series(mode, copy=False)
            mode = mode.array if _str_labels(mode) else mode.astype(str).array
        cols["mode"] = mode
        trial = cls.__new__(cls)
        for f in dataclasses.fields(cls):
            if f.name == "data":
                continue
            if f.name in fields:
                value = fields[f.name]
            elif f.default is not dataclasses.MISSING:
                value = f.default
            else:
                value = f.default_factory()
            setattr(trial, f.name, value)
        trial.__dict__["_columns"] = cols  # the frame is built from these on first use of ``data``
        if not np.isfinite(trial.rate_hz):
            trial.rate_hz = float(1.0 / np.median(dt))
        return trial

    # the samples: a frame, or (from_columns) the column arrays until ``data`` is first used
    def _get_data(self) -> pd.DataFrame:
        frame = self.__dict__.get("_frame")
        if frame is None:
            frame = pd.DataFrame(self.__dict__.pop("_columns"), copy=False)
            self.__dict__["_frame"] = frame
        return frame

    def _set_data(self, frame: pd.DataFrame) -> None:
        self.__dict__["_frame"] = frame
        self.__dict__.pop("_columns", None)

    def __setstate__(self, state: dict) -> None:
        if "data" in state:  # pickled before the frame was built lazily
            state = {**state, "_frame": state["data"]}
            del state["data"]
        self.__dict__.update(state)

    def _raw(self, name: str):
        """Column ``name`` as stored (array, or the frame's Series); None when absent."""
        cols = self.__dict__.get("_columns")
        if cols is not None:
            return cols.get(name)
        frame = self.__dict__["_frame"]
        return frame[name] if name in frame.columns else None

    @property
    def columns(self) -> list[str]:
        """The trial's column names (without building its frame)."""
        cols = self.__dict__.get("_columns")
        return list(cols) if cols is not None else [str(c) for c in self.__dict__["_frame"].columns]

    @property
    def mode_column(self):
        """The ``mode`` labels as stored: a categorical (or str) array, no object per sample."""
        m = self._raw("mode")
        return m.array if isinstance(m, pd.Series) else m

    # convenient typed views -------------------------------------------------
    @property
    def key(self) -> str:
        return f"{self.subject}/{self.trial}/{self.side}"

    @property
    def time_s(self) -> np.ndarray:
        return _floats(self._raw("time_s"))

    @property
    def thigh_deg(self) -> np.ndarray:
        return _floats(self._raw("thigh_deg"))

    @property
    def mode(self) -> np.ndarray:
        """Labels as an object array whose elements share one str per distinct label (8 B/sample)."""
        codes, names = pd.factorize(self.mode_column, use_na_sentinel=False)
        return np.asarray(names, dtype=object)[codes]

    @property
    def heel_strike_idx(self) -> np.ndarray:
        hs = self._raw("heel_strike")
        return np.flatnonzero(hs.to_numpy(dtype=bool) if isinstance(hs, pd.Series) else np.asarray(hs, dtype=bool))

    def column(self, name: str) -> np.ndarray | None:
        """Float view of an optional column, or None when the trial lacks it."""
        v = self._raw(name)
        return None if v is None else _floats(v)

    def __len__(self) -> int:
        return len(self._raw("time_s"))


Trial.data = property(Trial._get_data, Trial._set_data, doc="The samples as a DataFrame (one column per signal).")


def _floats(v) -> np.ndarray:
    """A column as float64 NumPy (a view when it already is one)."""
    return v.to_numpy(dtype=float) if isinstance(v, pd.Series) else np.asarray(v, dtype=float)
