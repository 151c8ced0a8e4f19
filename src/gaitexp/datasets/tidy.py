"""`dataset=tidy`: a folder of trial files (Parquet or CSV), one leg per file.

The layout is the one of ``../shared/data/README.md``: columns ``time_s, thigh_deg,
heel_strike, mode`` (+ optional ``knee_deg, ankle_deg, foot_acc_up_mps2``). Subject, side
and source come from a ``subject``/``side`` column, the Parquet ``curation`` metadata, or
the file name (``<subject>_..._<L|R>.parquet``), in that order.
"""
from __future__ import annotations

import json
import logging
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from ..trial import Trial, TrialError
from .base import Dataset

log = logging.getLogger(__name__)

_SIDE_RE = re.compile(r"_(L|R)$")


def _read_metadata(path: Path) -> dict:
    if path.suffix != ".parquet":
        return {}
    md = pq.read_schema(path).metadata or {}
    raw = md.get(b"curation")
    if not raw:
        return {}
    try:
        return json.loads(raw)
    except ValueError:
        return {}


class TidyDataset(Dataset):
    """Read every ``*.parquet`` / ``*.csv`` under ``root`` (recursively) as one Trial."""

    def __init__(
        self,
        root: str,
        pattern: str = "**/*",
        modes: list[str] | None = None,
        subjects: list[str] | None = None,
        max_files: int | None = None,
    ):
        super().__init__(modes=modes, subjects=subjects)
        self.root = root
        self.pattern = pattern
        self.max_files = max_files

    def files(self) -> list[Path]:
        root = Path(self.root).expanduser()
        if not root.is_dir():
            raise FileNotFoundError(f"dataset.root={self.root}: not a directory")
        files = sorted(p for p in root.glob(self.pattern) if p.suffix in (".parquet", ".csv") and p.is_file())
        if not files:
            raise FileNotFoundError(f"dataset.root={self.root}: no .parquet or .csv trial files")
        return files

    def load(self) -> list[Trial]:
        trials = []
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
            self._count_repairs(trial)
            trials.append(trial)
        if not trials:
            raise TrialError(f"dataset.root={self.root}: no usable trial (skipped {len(self.skipped_)})")
        return trials

    def read_trial(self, path: Path) -> Trial | None:
        meta = _read_metadata(path)
        df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path, comment="#")
        stem = path.stem
        subject = str(df["subject"].iloc[0]) if "subject" in df.columns and len(df) else meta.get("subject")
        if subject is None:
            subject = stem.split("_")[0]
        if not self._wants_subject(subject):
            return None
        side = meta.get("side")
        if side is None:
            m = _SIDE_RE.search(stem)
            side = m.group(1) if m else "R"
        for col in ("thigh_deg", "knee_deg", "ankle_deg", "foot_acc_up_mps2", "time_s"):
            if col in df.columns:
                df[col] = df[col].astype(np.float64)
        if "heel_strike" in df.columns:
            df["heel_strike"] = df["heel_strike"].fillna(False).astype(bool)
        rate = float(meta.get("rate_hz", np.nan))
        return Trial(
            data=df,
            subject=subject,
            trial=stem,
            side=str(side),
            source=str(meta.get("source", path.parent.name)),
            rate_hz=rate,
            path=str(path),
            meta={k: v for k, v in meta.items() if isinstance(v, (str, int, float))},
        )


from dataclasses import dataclass, field  # noqa: E402

from ..schemas import schema  # noqa: E402


@schema("dataset", "tidy")
@dataclass
class TidyConf:
    _target_: str = "gaitexp.datasets.tidy.TidyDataset"
    root: str = "../shared/data/real"
    pattern: str = "**/*"
    modes: list[str] | None = None
    subjects: list[str] | None = None
    max_files: int | None = None
