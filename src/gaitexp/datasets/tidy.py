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

Every file goes through :func:`gaitexp.datasets.repair.clean_trial_columns` (NaN runs,
spikes, duplicate stamps, units, ...); a file that fails is reported in ``skipped_`` and
the others still load. Only the Trial columns (``gaitexp.trials.trial``) plus ``keep_columns`` are
read into the trials (Parquet files: only those columns are decoded); the file's other
columns are read only when a duplicated time stamp needs the whole row compared.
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
from ..trials.trial import OPTIONAL_COLUMNS, REQUIRED_COLUMNS, Trial, TrialError
from .base import Dataset
from .repair import Labels, clean_trial_columns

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
THREADED_READ_ROWS = 500_000  # files with at least this many rows are decoded by pyarrow's thread pool
DEFAULT_SIDE_RE = r"(?:^|[_\-\s.])(L|R|left|right)$"


def canonical_name(key: str) -> str:
    k = str(key).strip()
    k = _ALIASES.get(k.lower(), k)
    if k not in _KNOWN:
        raise ValueError(f"dataset.columns: unknown key {key!r} (use one of {sorted(_KNOWN | set(_ALIASES))})")
    return k


def _read_metadata(path: Path, schema_metadata: dict | None = None) -> dict:
    meta: dict = {}
    side_car = path.with_suffix(".json")
    if side_car.is_file():
        try:
            meta.update(json.loads(side_car.read_text()))
        except ValueError as exc:
            raise TrialError(f"{side_car}: unreadable JSON side-car ({exc})") from exc
    if path.suffix == ".parquet":
        md = schema_metadata if schema_metadata is not None else (pq.read_schema(path).metadata or {})
        raw = md.get(b"curation")
        if raw:
            try:
                meta.update(json.loads(raw))
            except ValueError:
                log.warning("%s: curation metadata is not JSON, ignored", path)
    return meta


def _unreadable(path: Path, exc: Exception) -> TrialError:
    msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return TrialError(f"{path}: unreadable {path.suffix[1:]} file (truncated or corrupt?): {msg}")


def read_table(path: Path) -> pd.DataFrame:
    """Read a Parquet or CSV file; unreadable (empty, truncated, corrupt) files raise TrialError."""
    try:
        if path.suffix == ".parquet":
            return pd.read_parquet(path)
        return pd.read_csv(path, comment="#")
    except pd.errors.EmptyDataError as exc:
        raise TrialError(f"{path}: empty file (no header, no rows)") from exc
    except Exception as exc:  # OSError, ValueError, ParserError; pyarrow raises its own error types
        raise _unreadable(path, exc) from exc


def _arrow_values(col) -> np.ndarray:
    """An Arrow column as a NumPy array (as pandas reads it: nulls NaN/None)."""
    import pyarrow as pa

    if isinstance(col, pa.ChunkedArray):
        col = col.combine_chunks() if col.num_chunks != 1 else col.chunk(0)
    return col.to_numpy(zero_copy_only=False)


def _open_parquet(path: Path, labels: str | None) -> pq.ParquetFile:
    """``ParquetFile`` of ``path``, ``labels`` read as a dictionary column when the file has it."""
    if labels:
        try:
            return pq.ParquetFile(path, pre_buffer=False, read_dictionary=[labels])  # small files: no I/O-pool round trip
        except KeyError:  # no such column in this file
            pass
    return pq.ParquetFile(path, pre_buffer=False)


class FileColumns:
    """The columns of one trial file, decoded on demand (Parquet: only the requested ones)."""

    def __init__(self, path: Path, labels: str | None = None):
        """``labels``: the file's label column (e.g. ``mode``), read as a dictionary array (its
        codes decoded from the file's dictionary pages, not hashed from decoded strings)."""
        self.path = path
        self.schema_metadata: dict = {}
        try:
            if path.suffix == ".parquet":
                self._pf = _open_parquet(path, labels)
                schema = self._pf.schema_arrow
                self.schema_metadata = schema.metadata or {}
                self.names = [n for n in schema.names if not n.startswith("__index_level_")]
            else:
                self._pf = None
                self._df = read_table(path)
                self.names = [str(c) for c in self._df.columns]
        except TrialError:
            raise
        except Exception as exc:
            raise _unreadable(path, exc) from exc

    def read(self, names: list[str]) -> dict:
        """``{name: array}`` (``mode`` as :class:`Labels`) of the file columns ``names``."""
        if self._pf is None:
            return {n: Labels.of(self._df[n]) if n == "mode" else self._df[n].to_numpy() for n in names}
        try:  # decoding threads pay off only on large files (a 5k-row trial reads ~2x faster without)
            threads = self._pf.metadata.num_rows >= THREADED_READ_ROWS
            table = self._pf.read(columns=names, use_pandas_metadata=False, use_threads=threads)
        except Exception as exc:
            raise _unreadable(self.path, exc) from exc
        return {n: table.column(n) for n in names}


def _first_value(x):
    v = x[0] if not hasattr(x, "slice") else x.slice(0, 1).to_pylist()[0]
    return np.nan if v is None else v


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
        keep_columns: list[str] | None = None,  # file columns kept besides the Trial columns (e.g. an estimator's signals)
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
        self.keep_columns = [str(c) for c in keep_columns] if keep_columns else []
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
                root = self._root_dir()  # the files are globbed under it
                trial.trial = str((path.relative_to(root) if root is not None else path).with_suffix(""))
            seen.add(trial.key)
            self._count_repairs(trial)
            trials.append(trial)
        if not trials:
            raise TrialError(f"dataset.root={self.root}: no usable trial (skipped {len(self.skipped_)})")
        if self.repairs_:
            log.info("tidy: repairs over %d trials: %s", len(trials), self.repairs_)
        return trials

    # ------------------------------------------------------------------------------
    def _renamed(self, names: list[str], where: str) -> dict[str, str | None]:
        """File column -> its name in the trial (``dataset.columns`` applied; None: dropped)."""
        if not self.columns:
            return {n: n for n in names}
        absent = [f"{k} <- {v}" for k, v in self.columns.items() if v not in names]
        required_absent = [a for a in absent if a.split(" <- ")[0] in REQUIRED_COLUMNS]
        if required_absent:
            raise TrialError(
                f"{where}: column {', '.join(a.split(' <- ')[1] for a in required_absent)}: missing "
                f"(mapped by dataset.columns; have {', '.join(map(str, names))})"
            )
        mapping = {v: k for k, v in self.columns.items() if v in names}
        clash = {k for k in mapping.values() if k in names and k not in mapping}
        return {n: mapping.get(n, None if n in clash else n) for n in names}

    def _root_dir(self) -> Path | None:
        """``root`` (``~`` expanded) when it is a folder, else None (a single file); looked up
        once per root, not once per trial file."""
        seen = self.__dict__.get("_root_seen")
        if seen is None or seen[0] != self.root:
            root = Path(self.root).expanduser()
            seen = self.__dict__["_root_seen"] = (self.root, root if root.is_dir() else None)
        return seen[1]

    def _identity(self, path: Path, first: dict, meta: dict) -> tuple[str, str]:
        root = self._root_dir()
        rel = str(path.relative_to(root)) if root is not None else path.name
        subject = None
        if "subject" in first:
            subject = str(first["subject"])
        elif meta.get("subject") is not None:
            subject = str(meta["subject"])
        elif self.subject_regex is not None:
            m = self.subject_regex.search(rel)
            if m:
                subject = m.group(1) if m.groups() else m.group(0)
        if subject is None:
            subject = path.stem.split("_")[0]
        side = None
        if "side" in first:
            side = _norm_side(first["side"])
        if side is None:
            side = _norm_side(meta.get("side"))
        if side is None and self.side_regex is not None:
            m = self.side_regex.search(path.stem)
            if m:
                side = _norm_side(m.group(1) if m.groups() else m.group(0))
        return subject, side or self.default_side

    def read_trial(self, path: Path) -> Trial | None:
        where = str(path)
        src = FileColumns(path, labels=self.columns.get("mode", "mode"))
        meta = _read_metadata(path, src.schema_metadata)
        renamed = self._renamed(src.names, where)
        wanted = _KNOWN | set(self.keep_columns)
        use = {f: n for f, n in renamed.items() if n in wanted}
        cols = {use[f]: v for f, v in src.read(list(use)).items()}
        rest = [f for f, n in renamed.items() if n is not None and n not in wanted]

        def others() -> dict:  # compared only for a duplicated time stamp
            return {f: v if isinstance(v, (np.ndarray, Labels)) else Labels.of(v) for f, v in src.read(rest).items()}

        n_rows = len(next(iter(cols.values()))) if cols else 0
        first = {k: _first_value(cols[k]) for k in ("subject", "side") if k in cols and n_rows}
        subject, side = self._identity(path, first, meta)
        if not self._wants_subject(subject):
            return None
        cols = {k: v if k == "mode" or isinstance(v, np.ndarray) else _arrow_values(v) for k, v in cols.items()}
        if "mode" not in cols and self.default_mode is not None and cols:
            cols["mode"] = Labels(np.zeros(n_rows, dtype=np.int32), [self.default_mode])
        have = [n for n in renamed.values() if n is not None] + (["mode"] if "mode" in cols and "mode" not in renamed.values() else [])
        if not have:
            raise TrialError(f"{where}: no columns (empty file)")
        missing = [c for c in ("time_s", "thigh_deg", "heel_strike", "mode") if c not in cols]
        if missing:
            raise TrialError(f"{where}: column {', '.join(missing)}: missing (have {', '.join(have)})")
        if self.time_unit == "ms" and "time_s" in cols:
            cols["time_s"] = pd.to_numeric(pd.Series(cols["time_s"]), errors="coerce").to_numpy(dtype=float) / 1000.0
        cols, repairs = clean_trial_columns(cols, where, units=self.units, others=others if rest else None, **self.clean_kw)
        for c in ("subject", "side"):
            cols.pop(c, None)
        mode = cols["mode"]
        if self.modes is not None and not set(self.modes) & {mode.names[c] for c in np.unique(mode.codes)}:
            log.info("%s: none of the modes %s, not loaded", where, self.modes)
            return None
        name = path.stem
        rate = float(meta.get("rate_hz", np.nan)) if isinstance(meta.get("rate_hz"), (int, float)) else np.nan
        for k, v in repairs.items():
            log.info("%s: repair %s x%d", where, k, v)
        return Trial.from_columns(
            {k: v.categorical() if isinstance(v, Labels) else v for k, v in cols.items()},
            subject=subject,
            trial=name,
            side=side,
            source=str(meta.get("source", path.parent.name)),
            rate_hz=rate,
            path=where,
            meta={k: v for k, v in meta.items() if isinstance(v, (str, int, float))},
            repairs=repairs,
        )
