"""Bad input: checks and counted repairs shared by every dataset loader.

Every problem in a recording either raises :class:`gaitexp.trial.TrialError` with a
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
    containing them get the verdict ``nan`` in :func:`gaitexp.cycles.cycles_from_heel_strikes`
    and never reach a metric.
``time_gaps``
    time steps longer than ``GAP_FACTOR`` x the median step (dropped samples): kept, the
    cycles across them get the verdict ``gap``.
``heel_strike_nan_as_false`` / ``mode_missing_as_unknown``
    missing event flags read as "no event", missing labels as ``unknown``.
"""
from __future__ import annotations

import logging

import numpy as np
import pandas as pd
from scipy.ndimage import median_filter

from ..cycles import GAP_FACTOR
from ..trial import TrialError

log = logging.getLogger(__name__)

#: an angle signal of a gait recording spanning less than this (in its own unit) is radians
#: (a walking thigh spans 30-70 deg, i.e. 0.5-1.2 rad; 3.5 rad would be 200 deg)
RADIAN_RANGE_LIMIT = 3.5
ANGLE_COLUMNS = ("thigh_deg", "knee_deg", "ankle_deg")
SIGNAL_COLUMNS = ANGLE_COLUMNS + ("foot_acc_up_mps2", "speed_mps")
G = 9.80665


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
    same = np.concatenate([[False], np.diff(x) == 0])
    edges = np.flatnonzero(np.diff(np.concatenate([[0], same.astype(np.int8), [0]])))
    n = 0
    for a, b in zip(edges[::2], edges[1::2]):
        if b - a + 1 >= min_run and (where is None or where[a:b].any()):  # repeats a..b-1
            x[a:b] = np.nan
            n += b - a
    return x, n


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
    xf = pd.Series(x).ffill().bfill().to_numpy()
    med = median_filter(xf, size=window, mode="nearest")
    dev = np.abs(xf - med)
    bound = np.maximum(threshold, 3.0 * 1.4826 * median_filter(dev, size=window, mode="nearest"))
    spikes = finite & (np.abs(x - med) > bound)
    x[spikes] = med[spikes]
    return x, int(spikes.sum())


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


def fix_time(df: pd.DataFrame, where: str, repairs: dict) -> pd.DataFrame:
    """Time stamps: drop trailing rows without time and exact duplicate rows; else error."""
    if "time_s" not in df.columns:
        raise TrialError(f"{where}: column time_s: missing")
    t = pd.to_numeric(df["time_s"], errors="coerce").to_numpy(dtype=float)
    bad = ~np.isfinite(t)
    if bad.any():
        first = int(np.argmax(bad))
        if bad[first:].all():  # only at the end: a truncated file
            _bump(repairs, "trailing_rows_dropped", int(bad.sum()))
            df, t = df.iloc[:first], t[:first]
        else:
            raise TrialError(f"{where}: column time_s: missing/non-numeric timestamp at row {first}")
    df = df.copy(deep=False)  # copy-on-write: the caller's frame is never modified
    df["time_s"] = t
    if len(df) == 0:
        raise TrialError(f"{where}: column time_s: no samples (empty file)")
    dt = np.diff(t)
    if np.any(dt <= 0):
        dup = np.concatenate([[False], dt == 0])
        if dup.any():
            prev = df.shift(1)
            same_row = (df.eq(prev) | (df.isna() & prev.isna())).all(axis=1).to_numpy()
            exact = dup & same_row
            if exact.any():
                _bump(repairs, "duplicate_rows_dropped", int(exact.sum()))
                df = df.loc[~exact]
                t = df["time_s"].to_numpy(dtype=float)
                dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0)) + 1
            kind = "duplicated" if dt[i - 1] == 0 else "decreasing"
            raise TrialError(
                f"{where}: column time_s: {kind} timestamp at row {i} (t={t[i]:.6g} s after {t[i - 1]:.6g} s)"
            )
    if len(df) >= 3:
        med = float(np.median(dt))
        _bump(repairs, "time_gaps", int(np.sum(dt > GAP_FACTOR * med)))
    return df.reset_index(drop=True)


def clean_trial_frame(
    df: pd.DataFrame,
    where: str,
    *,
    units: dict[str, str] | None = None,
    max_nan_run: int = 10,
    spike_window: int = 5,
    spike_deg: float | None = 5.0,
    flatline_samples: int | None = 8,
    min_heel_strikes: int = 2,
    min_samples: int = 10,
) -> tuple[pd.DataFrame, dict[str, int]]:
    """Check and repair a frame with the Trial columns; returns (frame, repairs).

    Order: required columns -> time stamps -> events/labels -> units -> flatlines -> spikes
    -> NaN runs. Raises :class:`TrialError` (one line, naming file and column) when the
    trial cannot be used.
    """
    repairs: dict[str, int] = {}
    if df is None or len(df.columns) == 0:
        raise TrialError(f"{where}: no columns (empty file)")
    missing = [c for c in ("time_s", "thigh_deg", "heel_strike", "mode") if c not in df.columns]
    if missing:
        raise TrialError(f"{where}: column {', '.join(missing)}: missing (have {', '.join(map(str, df.columns))})")
    if len(df) == 0:
        raise TrialError(f"{where}: column time_s: no samples (empty file)")
    df = fix_time(df, where, repairs)
    if len(df) and df[["thigh_deg", "heel_strike", "mode"]].iloc[-1].isna().any():
        # a truncated CSV's last line: time present, the other fields cut off
        _bump(repairs, "trailing_rows_dropped", 1)
        df = df.iloc[:-1].reset_index(drop=True)
    if len(df) < min_samples:
        raise TrialError(f"{where}: column time_s: only {len(df)} samples (truncated file?)")
    hs_raw = df["heel_strike"]
    n_nan = int(hs_raw.isna().sum())
    _bump(repairs, "heel_strike_nan_as_false", n_nan)
    if hs_raw.dtype == object or str(hs_raw.dtype) in ("string", "str"):
        hs = hs_raw.astype(str).str.strip().str.lower().isin(("1", "true", "t", "yes", "1.0"))
    else:
        hs = pd.to_numeric(hs_raw, errors="coerce").fillna(0).to_numpy() != 0
    df["heel_strike"] = np.asarray(hs, dtype=bool)
    n_hs = int(df["heel_strike"].sum())
    if n_hs < min_heel_strikes:
        raise TrialError(
            f"{where}: column heel_strike: {n_hs} heel strike(s), need >= {min_heel_strikes} for one complete cycle"
        )
    mode = df["mode"]
    n_nan = int(mode.isna().sum())
    _bump(repairs, "mode_missing_as_unknown", n_nan)
    if n_nan:
        mode = mode.astype(object).where(mode.notna(), "unknown")
    if n_nan or str(mode.dtype) != "str":  # already pandas' default str dtype: keep
        df["mode"] = mode.astype(str)
    t = df["time_s"].to_numpy(dtype=float)
    units = units or {}
    hs_idx = np.flatnonzero(df["heel_strike"].to_numpy())
    walking = np.zeros(len(df), dtype=bool)
    walking[hs_idx[0] : hs_idx[-1] + 1] = True
    walking &= (df["mode"] != "stand").to_numpy(dtype=bool)
    for col in SIGNAL_COLUMNS:
        if col not in df.columns:
            continue
        x = pd.to_numeric(df[col], errors="coerce").to_numpy(dtype=float)
        if not np.isfinite(x).any():
            if col == "thigh_deg":
                raise TrialError(f"{where}: column {col}: no finite value")
            log.warning("%s: column %s has no finite value, dropped", where, col)
            df = df.drop(columns=[col])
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
        df[col] = x
    return df, repairs
