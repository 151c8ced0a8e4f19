"""`dataset=tidy`: a folder of trial files (Parquet or CSV), one leg per file.

The default layout is the one of ``../shared/data/README.md``: columns ``time_s,
thigh_deg, heel_strike, mode`` (+ optional ``knee_deg, ankle_deg, foot_acc_up_mps2,
speed_mps``). Lab exports with other names are read through config:

``columns``
    ``{canonical: name in the file}``; canonical names may be written short
    (``thigh``, ``knee``, ``ankle``, ``time``, ``foot_acc``, ``hs``) or in full
    (``thigh_deg``, ...), e.g. ``columns: {thigh: ThighAngle, time: Time, heel_strike: HS}``.
``thigh_unit`` / ``knee_unit`` / ``ankle_unit``
    ``deg``, ``rad`` or ``auto`` (default): ``auto`` takes a column spanning less than
    3.5 units as radians, converts it and counts the repair ``<col>_rad_to_deg``.
``time_unit``
    ``s`` or ``ms``.
``default_mode``
    label for files without a ``mode`` column (e.g. ``LW`` for level-walking sessions);
    None means such files are an error.

Several files per subject are fine: each file is one Trial, named by its path relative
to ``root`` (without suffix). Subject and side come, in this order, from a
``subject``/``side`` column, the Parquet ``curation`` metadata (or a ``<file>.json``
side-car), the folder/file name via ``subject_regex``/``side_regex``, else the first
``_``-separated token of the file name and ``default_side``.

Every file goes through :func:`gaitexp.datasets.repair.clean_trial_frame` (NaN runs,
spikes, duplicate stamps, units, ...); a file that fails is reported in ``skipped_`` and
the others still load.
"""
from __future__ import annotations

import json
import logging
import re
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from ..schemas import stage
from ..trial import OPTIONAL_COLUMNS, REQUIRED_COLUMNS, Trial, TrialError
from .base import Dataset
from .repair import clean_trial_frame

log = logging.getLogger(__name__)

_ALIASES = {
    "time": "time_s",
    "t": "time_s",
    "thigh": "thigh_deg",
    "knee": "knee_deg",
    "ankle": "ankle_deg",
    "foot_acc": "foot_acc_up_mps2",
    "hs": "heel_strike",
    "heel_strikes": "heel_strike",
    "to": "toe_off",
    "speed": "speed_mps",
    "label": "mode",
    "labels": "mode",
}
_KNOWN = set(REQUIRED_COLUMNS) | set(OPTIONAL_COLUMNS) | {"subject", "side"}
DEFAULT_SIDE_RE = r"(?:^|[_\-\s.])(L|R|left|right)$"


def canonical_name(key: str) -> str:
    k = str(key).strip()
    k = _ALIASES.get(k.lower(), k)
    if k not in _KNOWN:
        raise ValueError(f"dataset.columns: unknown key {key!r} (use one of {sorted(_KNOWN | set(_ALIASES))})")
    return k


def _read_metadata(path: Path) -> dict:
    meta: dict = {}
    side_car = path.with_suffix(".json")
    if side_car.is_file():
        try:
            meta.update(json.loads(side_car.read_text()))
        except ValueError as exc:
            raise TrialError(f"{side_car}: unreadable JSON side-car ({exc})") from exc
    if path.suffix == ".parquet":
        md = pq.read_schema(path).metadata or {}
        raw = md.get(b"curation")
        if raw:
            try:
                meta.update(json.loads(raw))
            except ValueError:
                log.warning("%s: curation metadata is not JSON, ignored", path)
    return meta


def read_table(path: Path) -> pd.DataFrame:
    """Read a Parquet or CSV file; unreadable (empty, truncated, corrupt) files raise TrialError."""
    try:
        if path.suffix == ".parquet":
            return pd.read_parquet(path)
        return pd.read_csv(path, comment="#")
    except pd.errors.EmptyDataError as exc:
        raise TrialError(f"{path}: empty file (no header, no rows)") from exc
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TrialError(f"{path}: unreadable {path.suffix[1:]} file (truncated or corrupt?): {msg}") from exc
    except Exception as exc:  # pyarrow raises its own error types
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TrialError(f"{path}: unreadable {path.suffix[1:]} file (truncated or corrupt?): {msg}") from exc


def _norm_side(s) -> str | None:
    if s is None:
        return None
    s = str(s).strip().upper()
    return {"LEFT": "L", "RIGHT": "R", "L": "L", "R": "R"}.get(s)


@stage("dataset", "tidy")
class TidyDataset(Dataset):
    """Read every ``*.parquet`` / ``*.csv`` under ``root`` matching ``pattern`` as one Trial each."""

    def __init__(
        self,
        root: str,
        pattern: str = "**/*",
        modes: list[str] | None = None,
        subjects: list[str] | None = None,
        max_files: int | None = None,
        # {canonical name (thigh, knee, ankle, time, heel_strike, mode, foot_acc, ...): column in the file}
        columns: Mapping[str, str] = MappingProxyType({}),
        thigh_unit: str = "auto",  # deg | rad | auto (range < 3.5 -> radians, counted repair)
        knee_unit: str = "auto",
        ankle_unit: str = "auto",
        time_unit: str = "s",  # s | ms
        default_mode: str | None = None,  # label for files without a mode column
        default_side: str = "R",
        subject_regex: str | None = None,  # searched in the path relative to root; group 1 = subject
        side_regex: str | None = DEFAULT_SIDE_RE,  # searched in the file stem
        max_nan_run: int = 10,  # NaN runs up to this many samples are interpolated
        spike_window: int = 5,  # running-median width (samples) of the spike repair
        spike_deg: float | None = 5.0,  # |x - median| above this is a spike (None: off)
        flatline_samples: int | None = 8,  # >= this many identical samples = frozen sensor -> NaN (None: off)
    ):
        super().__init__(modes=modes, subjects=subjects)
        self.root = root
        self.pattern = pattern
        self.max_files = max_files
        self.columns = {canonical_name(k): str(v) for k, v in (dict(columns) if columns else {}).items()}
        self.units = {"thigh_deg": thigh_unit, "knee_deg": knee_unit, "ankle_deg": ankle_unit}
        if time_unit not in ("s", "ms"):
            raise ValueError(f"dataset.time_unit={time_unit!r}: use s or ms")
        self.time_unit = time_unit
        self.default_mode = default_mode
        self.default_side = default_side
        self.subject_regex = re.compile(subject_regex) if subject_regex else None
        self.side_regex = re.compile(side_regex, re.IGNORECASE) if side_regex else None
        self.clean_kw = dict(
            max_nan_run=max_nan_run, spike_window=spike_window, spike_deg=spike_deg, flatline_samples=flatline_samples
        )

    def input_files(self) -> list[Path]:
        return self.files()

    def files(self) -> list[Path]:
        root = Path(self.root).expanduser()
        if root.is_file():
            return [root]
        if not root.is_dir():
            raise FileNotFoundError(f"dataset.root={self.root}: not a directory")
        files = sorted(p for p in root.glob(self.pattern) if p.suffix in (".parquet", ".csv") and p.is_file())
        if not files:
            raise FileNotFoundError(f"dataset.root={self.root}: no .parquet or .csv trial files")
        return files

    def load(self) -> list[Trial]:
        trials = []
        seen: set[str] = set()
        for path in self.files():
            if self.max_files is not None and len(trials) >= self.max_files:
                break
            try:
                trial = self.read_trial(path)
            except (TrialError, OSError, ValueError, KeyError) as exc:
                self._skip(str(path), str(exc))
                continue
            if trial is None:
                continue
            if trial.key in seen:  # same stem in two folders: name it by its relative path
                try:
                    trial.trial = str(path.relative_to(Path(self.root).expanduser()).with_suffix(""))
                except ValueError:
                    trial.trial = str(path.with_suffix(""))
            seen.add(trial.key)
            self._count_repairs(trial)
            trials.append(trial)
        if not trials:
            raise TrialError(f"dataset.root={self.root}: no usable trial (skipped {len(self.skipped_)})")
        if self.repairs_:
            log.info("tidy: repairs over %d trials: %s", len(trials), self.repairs_)
        return trials

    # ------------------------------------------------------------------------------
    def _rename(self, df: pd.DataFrame, where: str) -> pd.DataFrame:
        if not self.columns:
            return df
        absent = [f"{k} <- {v}" for k, v in self.columns.items() if v not in df.columns]
        required_absent = [a for a in absent if a.split(" <- ")[0] in REQUIRED_COLUMNS]
        if required_absent:
            raise TrialError(
                f"{where}: column {', '.join(a.split(' <- ')[1] for a in required_absent)}: missing "
                f"(mapped by dataset.columns; have {', '.join(map(str, df.columns))})"
            )
        mapping = {v: k for k, v in self.columns.items() if v in df.columns}
        clash = [k for k in mapping.values() if k in df.columns and k not in mapping]
        df = df.drop(columns=clash)
        return df.rename(columns=mapping)

    def _identity(self, path: Path, df: pd.DataFrame, meta: dict) -> tuple[str, str]:
        rel = str(path.relative_to(Path(self.root).expanduser())) if Path(self.root).is_dir() else path.name
        subject = None
        if "subject" in df.columns and len(df):
            subject = str(df["subject"].iloc[0])
        elif meta.get("subject") is not None:
            subject = str(meta["subject"])
        elif self.subject_regex is not None:
            m = self.subject_regex.search(rel)
            if m:
                subject = m.group(1) if m.groups() else m.group(0)
        if subject is None:
            subject = path.stem.split("_")[0]
        side = None
        if "side" in df.columns and len(df):
            side = _norm_side(df["side"].iloc[0])
        if side is None:
            side = _norm_side(meta.get("side"))
        if side is None and self.side_regex is not None:
            m = self.side_regex.search(path.stem)
            if m:
                side = _norm_side(m.group(1) if m.groups() else m.group(0))
        return subject, side or self.default_side

    def read_trial(self, path: Path) -> Trial | None:
        where = str(path)
        df = read_table(path)
        meta = _read_metadata(path)
        df = self._rename(df, where)
        subject, side = self._identity(path, df, meta)
        if not self._wants_subject(subject):
            return None
        if "mode" not in df.columns and self.default_mode is not None:
            df["mode"] = self.default_mode
        if self.time_unit == "ms" and "time_s" in df.columns:
            df["time_s"] = pd.to_numeric(df["time_s"], errors="coerce") / 1000.0
        df, repairs = clean_trial_frame(df, where, units=self.units, **self.clean_kw)
        df = df.drop(columns=[c for c in ("subject", "side") if c in df.columns])
        if self.modes is not None and not np.isin(df["mode"].to_numpy(dtype=str), self.modes).any():
            log.info("%s: none of the modes %s, not loaded", where, self.modes)
            return None
        name = path.stem
        rate = float(meta.get("rate_hz", np.nan)) if isinstance(meta.get("rate_hz"), (int, float)) else np.nan
        for k, v in repairs.items():
            log.info("%s: repair %s x%d", where, k, v)
        return Trial(
            data=df,
            subject=subject,
            trial=name,
            side=side,
            source=str(meta.get("source", path.parent.name)),
            rate_hz=rate,
            path=where,
            meta={k: v for k, v in meta.items() if isinstance(v, (str, int, float))},
            repairs=repairs,
        )
