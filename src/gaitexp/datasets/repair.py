"""Bad input: checks and counted repairs shared by every dataset loader.

Every problem in a recording either raises :class:`gaitexp.trials.trial.TrialError` with a
one-line message ``<file>: column <col>: <problem>`` (the dataset then reports and skips
that trial, the others still load) or is repaired and counted in ``trial.repairs``
(``{name: count}``, summed over trials in ``Dataset.repairs_``). See ``docs/bad_input.md``
for the table of cases; every row there has a test in ``tests/test_bad_input.py``.

Repairs (names as they appear in ``trial.repairs``):

``duplicate_rows_dropped``
    rows whose timestamp *and* values repeat the previous row exactly (logging glitch).
``trailing_rows_dropped``
    rows at the end of a file without a timestamp, or a last row missing the thigh angle,
    heel-strike flag or label (a truncated CSV's last line).
``<col>_rad_to_deg``
    an angle column whose range is below :data:`RADIAN_RANGE_LIMIT` is taken as radians
    (``<col>_unit: auto``) and converted (count = 1 per column).
``<col>_spikes_repaired``
    samples further than ``max(spike_deg, 3 x 1.4826 x local MAD)`` from the running median
    (``spike_window`` samples; a Hampel filter) replaced by that median (isolated 1-2
    sample outliers; fast motion at low sampling rates is left alone).
``<col>_flatline_samples``
    samples of a run of >= ``flatline_samples`` identical values (a frozen sensor /
    dropout) while walking (between the first and last heel strike, not ``stand``), set to
    NaN and then handled as a NaN run.
``<col>_nan_interpolated``
    samples inside NaN runs of at most ``max_nan_run`` samples, linearly interpolated.
``<col>_nan_long_runs``
    NaN runs longer than that: left as NaN (not a repair but counted), so the cycles
    containing them get the verdict ``nan`` in :func:`gaitexp.trials.cycles.cycles_from_heel_strikes`
    and never reach a metric.
``time_gaps``
    time steps longer than ``GAP_FACTOR`` x the median step (dropped samples): kept, the
    cycles across them get the verdict ``gap``.
``heel_strike_nan_as_false`` / ``mode_missing_as_unknown``
    missing event flags read as "no event", missing labels as ``unknown``.
"""
from __future__ import annotations

import functools
import logging

import numpy as np
import pandas as pd

from ..trials.cycles import GAP_FACTOR, long_steps
from ..trials.trial import TrialError

log = logging.getLogger(__name__)

#: an angle signal of a gait recording spanning less than this (in its own unit) is radians
#: (a walking thigh spans 30-70 deg, i.e. 0.5-1.2 rad; 3.5 rad would be 200 deg)
RADIAN_RANGE_LIMIT = 3.5
ANGLE_COLUMNS = ("thigh_deg", "knee_deg", "ankle_deg")
SIGNAL_COLUMNS = ANGLE_COLUMNS + ("foot_acc_up_mps2", "speed_mps")
G = 9.80665
_NO_WHERE = np.zeros(0, dtype=bool)


def _bump(repairs: dict, name: str, n: int) -> None:
    if n:
        repairs[name] = repairs.get(name, 0) + int(n)


def nan_runs(x: np.ndarray) -> list[tuple[int, int]]:
    """(start, end exclusive) of every run of NaN in ``x``."""
    bad = ~np.isfinite(x)
    if not bad.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(np.int8), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def fill_short_nan_runs(x: np.ndarray, t: np.ndarray, max_run: int) -> tuple[np.ndarray, int, int]:
    """Linearly interpolate NaN runs of <= ``max_run`` samples that have data on both sides.

    Returns (filled copy, samples interpolated, runs left as NaN). Runs at either end of
    the recording cannot be interpolated and stay NaN.
    """
    x = np.array(x, dtype=float)
    filled = long_runs = 0
    for a, b in nan_runs(x):
        if b - a <= max_run and a > 0 and b < len(x):
            x[a:b] = np.interp(t[a:b], [t[a - 1], t[b]], [x[a - 1], x[b]])
            filled += b - a
        else:
            long_runs += 1
    return x, filled, long_runs


def flatline_to_nan(x: np.ndarray, min_run: int, where: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Set runs of >= ``min_run`` identical finite values (a frozen sensor) to NaN, but the first.

    ``where`` (bool per sample) limits the check to walking (between the first and last heel
    strike, outside ``stand``): a quantised or noise-free signal may legitimately hold still.
    """
    x = np.array(x, dtype=float)
    if min_run is None or min_run < 2 or len(x) < min_run:
        return x, 0
    from .repair_kernels import flatline_runs_to_nan

    mask = np.asarray(where, dtype=bool) if where is not None else _NO_WHERE
    return x, int(flatline_runs_to_nan(x, int(min_run), mask, where is not None))


def running_median(x: np.ndarray, window: int) -> np.ndarray:
    """Median of each ``window`` (odd) samples around every sample, edges repeated (as
    ``scipy.ndimage.median_filter(x, window, mode="nearest")``, the same values). Windows of 3
    and 5 take a min/max selection network over shifted views (~4x faster on a 6k-sample
    trial); other widths call SciPy."""
    n = len(x)
    if window not in (3, 5) or n < window:
        from scipy.ndimage import median_filter  # imported when a file is repaired (not on a prepared-cache hit)

        return median_filter(x, size=window, mode="nearest")
    half = window // 2
    padded = np.concatenate([np.repeat(x[:1], half), x, np.repeat(x[-1:], half)])
    v = [padded[i : i + n] for i in range(window)]
    if window == 3:
        return np.maximum(np.minimum(v[0], v[1]), np.minimum(np.maximum(v[0], v[1]), v[2]))
    lo, hi = np.maximum(np.minimum(v[0], v[1]), np.minimum(v[2], v[3])), np.minimum(np.maximum(v[0], v[1]), np.maximum(v[2], v[3]))
    # the min and the max of v0..v3 are out; the median of 5 is the median of (lo, hi, v4)
    return np.maximum(np.minimum(lo, hi), np.minimum(np.maximum(lo, hi), v[4]))


def repair_spikes(x: np.ndarray, window: int, threshold: float) -> tuple[np.ndarray, int]:
    """Replace samples further than the Hampel bound from the running median by the median.

    The bound is ``max(threshold, 3 x 1.4826 x MAD)`` over the same ``window`` (odd)
    samples, so fast genuine motion at a low sampling rate (large local spread) is never
    taken for a spike, while an isolated 1-2 sample outlier on a smooth signal is; on the
    real thigh recordings the residual never exceeds 2 deg.
    """
    x = np.array(x, dtype=float)
    if threshold is None or window is None or window < 3 or len(x) < window:
        return x, 0
    window = int(window) | 1
    finite = np.isfinite(x)
    # NaN-safe: median over the finite neighbours (fill NaN with nearest for the filter only)
    xf = x if finite.all() else pd.Series(x).ffill().bfill().to_numpy()
    half = window // 2
    # a sample is further than the threshold from its window's median only if some other sample
    # of the window is: when none is (a smooth signal), the median is not needed
    from .repair_kernels import steps_within

    if steps_within(np.ascontiguousarray(xf, dtype=float), half, float(threshold)):
        return x, 0
    from .repair_kernels import hampel_spikes

    med = running_median(xf, window)
    # the bound is >= threshold: only samples further than it from the median can be spikes, so
    # the MAD (running median of |x - med|, edges repeated as mode="nearest") is taken there only
    return x, int(hampel_spikes(x, np.ascontiguousarray(xf, dtype=float), med, half, float(threshold)))


def angle_to_degrees(x: np.ndarray, unit: str, where: str, col: str, repairs: dict) -> np.ndarray:
    """Convert an angle column to degrees: ``deg``, ``rad`` or ``auto`` (radians if range < 3.5)."""
    x = np.asarray(x, dtype=float)
    unit = (unit or "auto").lower()
    finite = x[np.isfinite(x)]
    rng = float(finite.max() - finite.min()) if finite.size else 0.0
    if unit in ("rad", "radian", "radians"):
        return np.degrees(x)
    if unit in ("deg", "degree", "degrees"):
        if finite.size and 0 < rng < RADIAN_RANGE_LIMIT and col == "thigh_deg":
            raise TrialError(
                f"{where}: column {col}: range {rng:.2f} looks like radians, not degrees "
                f"(set {col.split('_')[0]}_unit: rad or auto)"
            )
        return x
    if unit == "auto":
        if finite.size and rng < RADIAN_RANGE_LIMIT:
            log.info("%s: column %s spans %.2f, taken as radians and converted", where, col, rng)
            _bump(repairs, f"{col}_rad_to_deg", 1)
            return np.degrees(x)
        return x
    raise TrialError(f"{where}: column {col}: unknown unit {unit!r} (deg, rad or auto)")


def _by_appearance(codes: np.ndarray, names: list) -> tuple[np.ndarray, list]:
    """``codes`` into ``names`` renumbered so the names are in order of first appearance, unused
    ones dropped (as ``dictionary_encode`` numbers them; a file's dictionary may be in any order)."""
    valid = codes[codes >= 0] if len(codes) and codes.min() < 0 else codes
    if not len(valid):
        return codes, []
    top = np.maximum.accumulate(valid)
    if valid[0] == 0 and top[-1] == len(names) - 1 and (valid[1:] <= top[:-1] + 1).all():
        return codes, names  # each new name is the next code: already in order, all used
    order = pd.unique(valid)
    remap = np.full(len(names) + 1, -1, dtype=np.int32)  # last slot: code -1 stays -1
    remap[order] = np.arange(len(order), dtype=np.int32)
    return remap[codes], [names[i] for i in order]


class Labels:
    """A label column as integer codes into ``names`` (code -1: missing), e.g. ``mode``."""

    __slots__ = ("codes", "names")

    def __init__(self, codes: np.ndarray, names):
        self.codes = np.asarray(codes)
        self.names = list(names)

    @classmethod
    def of(cls, values) -> "Labels":
        """Codes of any label column (NumPy/pandas/Arrow array; missing values get -1)."""
        if isinstance(values, Labels):
            return values
        if hasattr(values, "dictionary_encode"):  # pyarrow (chunked) array: encoded in C
            import pyarrow as pa

            enc = values if pa.types.is_dictionary(values.type) else values.dictionary_encode()
            if isinstance(enc, pa.ChunkedArray):
                enc = enc.combine_chunks() if enc.num_chunks != 1 else enc.chunk(0)
            if isinstance(enc, pa.ChunkedArray) or not hasattr(enc, "indices"):  # empty chunked array
                return cls(np.zeros(0, dtype=np.int32), [])
            indices = enc.indices.fill_null(-1) if enc.null_count else enc.indices
            codes = indices.to_numpy(zero_copy_only=False).astype(np.int32, copy=False)
            return cls(*_by_appearance(codes, enc.dictionary.to_pylist()))
        codes, names = pd.factorize(pd.Series(values, copy=False), use_na_sentinel=True)
        return cls(codes.astype(np.int32), list(names))

    def __len__(self) -> int:
        return len(self.codes)

    def __getitem__(self, idx) -> "Labels":
        return Labels(self.codes[idx], self.names)

    def isna(self) -> np.ndarray:
        return self.codes < 0

    def as_str(self, missing: str = "unknown") -> "Labels":
        """Every name as ``str`` (merging names with equal str, e.g. 1 and "1"), missing -> ``missing``."""
        names = [str(n) if not isinstance(n, str) else n for n in self.names]
        codes = self.codes
        if (codes < 0).any():
            names, codes = names + [missing], np.where(codes < 0, len(names), codes)
        if len(set(names)) < len(names):
            uniq = list(dict.fromkeys(names))
            codes = np.asarray([uniq.index(n) for n in names], dtype=np.int32)[codes]
            names = uniq
        return Labels(codes, names)

    def categorical(self) -> pd.Categorical:
        """The labels as a categorical of their str values (1-2 B/sample; categories in order
        of first appearance in the file)."""
        lab = self.as_str()
        used = np.bincount(lab.codes, minlength=len(lab.names)) > 0
        if not used.all():  # names of dropped rows only (e.g. a truncated last row): not a category
            remap = np.cumsum(used) - 1
            lab = Labels(remap[lab.codes], [n for n, u in zip(lab.names, used) if u])
        return pd.Categorical.from_codes(lab.codes, dtype=label_dtype(tuple(lab.names)))

    def series(self) -> pd.Series:
        """:meth:`categorical` as a column."""
        return pd.Series(self.categorical())


@functools.lru_cache(maxsize=256)
def label_dtype(names: tuple[str, ...]) -> pd.CategoricalDtype:
    """The categorical dtype of these label names (shared: the files of a dataset mostly have the same labels)."""
    return pd.CategoricalDtype(pd.Index(list(names), dtype=object))


def _isna(x) -> np.ndarray:
    return x.isna() if isinstance(x, Labels) else pd.isna(x) if x.dtype == object else (
        np.isnan(x) if x.dtype.kind == "f" else np.zeros(len(x), dtype=bool))


def _to_float(x) -> np.ndarray:
    """``pd.to_numeric(x, errors="coerce")`` as float64 (non-numeric -> NaN)."""
    x = np.asarray(x)
    if x.dtype.kind in "fiub":
        return x.astype(float)
    return pd.to_numeric(pd.Series(x, copy=False), errors="coerce").to_numpy(dtype=float)


def _take(cols: dict, idx) -> dict:
    return {k: v[idx] for k, v in cols.items()}


def _same_as_previous(x) -> np.ndarray:
    """Per sample: equal to the previous sample (or both missing); False for sample 0."""
    if isinstance(x, Labels):
        x = x.codes
    na = _isna(x)
    same = (x[1:] == x[:-1]) | (na[1:] & na[:-1])
    return np.concatenate([[False], np.asarray(same, dtype=bool)])


def fix_time_columns(cols: dict, where: str, repairs: dict, others=None) -> dict:
    """Time stamps: drop trailing rows without time and exact duplicate rows; else error.

    ``cols``: name -> 1-D array (``mode`` may be :class:`Labels`); ``others``: optional
    callable returning the file's other columns, compared only when a duplicate time stamp
    needs the whole row."""
    if "time_s" not in cols:
        raise TrialError(f"{where}: column time_s: missing")
    t = _to_float(cols["time_s"])
    cols = dict(cols)
    bad = ~np.isfinite(t)
    if bad.any():
        first = int(np.argmax(bad))
        if bad[first:].all():  # only at the end: a truncated file
            _bump(repairs, "trailing_rows_dropped", int(bad.sum()))
            cols, t = _take(cols, slice(0, first)), t[:first]
        else:
            raise TrialError(f"{where}: column time_s: missing/non-numeric timestamp at row {first}")
    cols["time_s"] = t
    if len(t) == 0:
        raise TrialError(f"{where}: column time_s: no samples (empty file)")
    dt = np.diff(t)
    if np.any(dt <= 0):
        dup = np.concatenate([[False], dt == 0])
        if dup.any():
            same_row = np.ones(len(t), dtype=bool)
            rest = {k: v[: len(t)] for k, v in (others() if others is not None else {}).items()}
            for x in list(cols.values()) + list(rest.values()):
                same_row &= _same_as_previous(x)
            exact = dup & same_row
            if exact.any():
                _bump(repairs, "duplicate_rows_dropped", int(exact.sum()))
                cols = _take(cols, ~exact)
                t = cols["time_s"]
                dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0)) + 1
            kind = "duplicated" if dt[i - 1] == 0 else "decreasing"
            raise TrialError(
                f"{where}: column time_s: {kind} timestamp at row {i} (t={t[i]:.6g} s after {t[i - 1]:.6g} s)"
            )
    if len(t) >= 3:
        _bump(repairs, "time_gaps", len(long_steps(dt, GAP_FACTOR)))
    return cols


def fix_time(df: pd.DataFrame, where: str, repairs: dict) -> pd.DataFrame:
    """:func:`fix_time_columns` on a frame (returns a new frame, index reset)."""
    if "time_s" not in df.columns:
        raise TrialError(f"{where}: column time_s: missing")
    cols = fix_time_columns(_frame_columns(df), where, repairs)
    return _columns_frame(cols)


def _frame_columns(df: pd.DataFrame) -> dict:
    return {str(c) if not isinstance(c, str) else c: (Labels.of(df[c]) if c == "mode" else df[c].to_numpy())
            for c in df.columns}  # fmt: skip


def _columns_frame(cols: dict) -> pd.DataFrame:
    return pd.DataFrame({k: v.series() if isinstance(v, Labels) else v for k, v in cols.items()}, copy=False)


def _heel_strike_flags(x) -> np.ndarray:
    """Event flags as bool: strings ``1/true/t/yes/1.0`` (any case), numbers != 0; NaN is False."""
    x = np.asarray(x)
    if x.dtype == object or x.dtype.kind in "US":
        s = pd.Series(x, dtype=object).astype(str).str.strip().str.lower()
        return s.isin(("1", "true", "t", "yes", "1.0")).to_numpy(dtype=bool)
    if x.dtype == bool:
        return x.copy()
    v = _to_float(x)
    return (v != 0) & ~np.isnan(v)


def clean_trial_frame(df: pd.DataFrame, where: str, **kw) -> tuple[pd.DataFrame, dict[str, int]]:
    """:func:`clean_trial_columns` on a frame with the Trial columns; returns (frame, repairs)."""
    if df is None or len(df.columns) == 0:
        raise TrialError(f"{where}: no columns (empty file)")
    cols, repairs = clean_trial_columns(_frame_columns(df), where, **kw)
    return _columns_frame(cols), repairs


def clean_trial_columns(
    cols: dict,
    where: str,
    *,
    units: dict[str, str] | None = None,
    max_nan_run: int = 10,
    spike_window: int = 5,
    spike_deg: float | None = 5.0,
    flatline_samples: int | None = 8,
    min_heel_strikes: int = 2,
    min_samples: int = 10,
    others=None,
) -> tuple[dict, dict[str, int]]:
    """Check and repair the Trial columns (name -> 1-D NumPy array; ``mode`` as :class:`Labels`
    or any array); returns (columns, repairs) with ``time_s`` and the signals float64,
    ``heel_strike`` bool and ``mode`` as :class:`Labels` of str.

    Order: required columns -> time stamps -> events/labels -> units -> flatlines -> spikes
    -> NaN runs. Raises :class:`TrialError` (one line, naming file and column) when the
    trial cannot be used. ``others``: see :func:`fix_time_columns`.
    """
    repairs: dict[str, int] = {}
    if not cols:
        raise TrialError(f"{where}: no columns (empty file)")
    missing = [c for c in ("time_s", "thigh_deg", "heel_strike", "mode") if c not in cols]
    if missing:
        raise TrialError(f"{where}: column {', '.join(missing)}: missing (have {', '.join(map(str, cols))})")
    if len(cols["time_s"]) == 0:
        raise TrialError(f"{where}: column time_s: no samples (empty file)")
    cols = {k: (Labels.of(v) if k == "mode" else np.asarray(v)) for k, v in cols.items()}
    cols = fix_time_columns(cols, where, repairs, others)
    if len(cols["time_s"]) and any(_isna(cols[c][-1:])[0] for c in ("thigh_deg", "heel_strike", "mode")):
        # a truncated CSV's last line: time present, the other fields cut off
        _bump(repairs, "trailing_rows_dropped", 1)
        cols = _take(cols, slice(0, -1))
    n_samples = len(cols["time_s"])
    if n_samples < min_samples:
        raise TrialError(f"{where}: column time_s: only {n_samples} samples (truncated file?)")
    hs_raw = cols["heel_strike"]
    _bump(repairs, "heel_strike_nan_as_false", int(_isna(hs_raw).sum()))
    hs = cols["heel_strike"] = _heel_strike_flags(hs_raw)
    n_hs = int(hs.sum())
    if n_hs < min_heel_strikes:
        raise TrialError(
            f"{where}: column heel_strike: {n_hs} heel strike(s), need >= {min_heel_strikes} for one complete cycle"
        )
    mode = cols["mode"]
    _bump(repairs, "mode_missing_as_unknown", int(mode.isna().sum()))
    mode = cols["mode"] = mode.as_str("unknown")
    t = cols["time_s"]
    units = units or {}
    hs_idx = np.flatnonzero(hs)
    walking = np.zeros(n_samples, dtype=bool)
    walking[hs_idx[0] : hs_idx[-1] + 1] = True
    if "stand" in mode.names:
        walking &= mode.codes != mode.names.index("stand")
    for col in SIGNAL_COLUMNS:
        if col not in cols:
            continue
        x = _to_float(cols[col])
        if not np.isfinite(x).any():
            if col == "thigh_deg":
                raise TrialError(f"{where}: column {col}: no finite value")
            log.warning("%s: column %s has no finite value, dropped", where, col)
            del cols[col]
            _bump(repairs, f"{col}_dropped_all_nan", 1)
            continue
        if col in ANGLE_COLUMNS:
            x = angle_to_degrees(x, units.get(col, "auto"), where, col, repairs)
            x, n = flatline_to_nan(x, flatline_samples, walking)
            _bump(repairs, f"{col}_flatline_samples", n)
            x, n = repair_spikes(x, spike_window, spike_deg)
            _bump(repairs, f"{col}_spikes_repaired", n)
        x, n, long_runs = fill_short_nan_runs(x, t, max_nan_run)
        _bump(repairs, f"{col}_nan_interpolated", n)
        _bump(repairs, f"{col}_nan_long_runs", long_runs)
        cols[col] = x
    return cols, repairs
