"""Gait cycles: heel strike to next heel strike of the same leg, true phase, validity verdicts."""
from __future__ import annotations

import numpy as np
import pandas as pd

from .trial import Trial

#: a cycle shorter/longer than these fractions of the trial's median cycle is rejected
MIN_RELATIVE_DURATION = 0.6
MAX_RELATIVE_DURATION = 1.67
#: a time step longer than this multiple of the median step is a gap
GAP_FACTOR = 3.0

VERDICTS = ("ok", "too_short", "too_long", "gap", "nan", "mode_change")
TABLE_COLUMNS = ["start", "end", "t_start_s", "duration_s", "mode", "verdict"]


class CycleTable:
    """Cycles of one trial: one row per cycle (NumPy columns), plus the per-sample true phase.

    ``table`` may be given as a DataFrame or a mapping of the ``TABLE_COLUMNS``; it is kept as
    one array per column (``columns``), and ``table`` builds a new DataFrame of them."""

    __slots__ = ("columns", "s_true", "cycle_id")

    def __init__(self, table, s_true: np.ndarray, cycle_id: np.ndarray):
        get = (lambda c: table[c].to_numpy()) if isinstance(table, pd.DataFrame) else (lambda c: np.asarray(table[c]))
        n = len(table) if isinstance(table, pd.DataFrame) else len(table["start"])
        self.columns = {c: get(c) if n else np.zeros(0, dtype=_DTYPES[c]) for c in TABLE_COLUMNS}
        self.s_true = s_true  # per sample, NaN outside valid cycles
        self.cycle_id = cycle_id  # per sample, -1 outside valid cycles

    def __len__(self) -> int:
        return len(self.columns["start"])

    @property
    def table(self) -> pd.DataFrame:
        """start, end (exclusive), t_start_s, duration_s, mode, verdict (a new frame per call)."""
        return pd.DataFrame({c: v.copy() for c, v in self.columns.items()})

    @property
    def verdict(self) -> np.ndarray:
        return self.columns["verdict"]

    def valid_columns(self) -> dict[str, np.ndarray]:
        """The columns of the cycles with verdict ``ok``."""
        ok = self.columns["verdict"] == "ok"
        return {c: v[ok] for c, v in self.columns.items()}

    @property
    def valid(self) -> pd.DataFrame:
        return self.table[self.columns["verdict"] == "ok"]

    def verdict_counts(self) -> dict[str, int]:
        """{verdict: number of cycles} of the verdicts present, most frequent first."""
        counts: dict[str, int] = {}
        for v in sorted(map(str, self.columns["verdict"].tolist())):  # ties stay in name order
            counts[v] = counts.get(v, 0) + 1
        return dict(sorted(counts.items(), key=lambda kv: -kv[1]))

    def counts(self) -> dict[str, int]:
        vc = self.verdict_counts()
        return {v: int(vc.get(v, 0)) for v in VERDICTS}


_DTYPES = {"start": np.int64, "end": np.int64, "t_start_s": float, "duration_s": float, "mode": object, "verdict": object}


def label_codes(col) -> tuple[np.ndarray, list]:
    """Integer codes and names of a label column (Series or array; a categorical's own codes,
    else factorized)."""
    arr = col.array if isinstance(col, pd.Series) else col
    if isinstance(arr, pd.Categorical):
        codes = np.asarray(arr.codes)
        if len(codes) and codes.min() >= 0:
            return codes, list(arr.categories)
    codes, names = pd.factorize(arr, use_na_sentinel=False)
    return codes, list(names)


_VERDICT_NAMES = np.array(VERDICTS, dtype=object)


def long_steps(dt: np.ndarray, factor: float = GAP_FACTOR) -> np.ndarray:
    """Indices of the time steps longer than ``factor`` x the median step. None can be when the
    longest step is within ``factor`` x the shortest (the median is between them): then the
    median is not taken (a uniformly sampled trial, the usual case)."""
    if not len(dt) or dt.max() <= factor * dt.min():
        return np.zeros(0, dtype=np.intp)
    return np.flatnonzero(dt > factor * float(np.median(dt)))


def _any_between(marks: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per cycle: is any of the sorted sample indices ``marks`` in ``a <= i < b``?"""
    if not len(marks):
        return np.zeros(len(a), dtype=bool)
    return np.searchsorted(marks, b) > np.searchsorted(marks, a)


def _first_true(conditions: list[np.ndarray]) -> np.ndarray:
    """Index into ``VERDICTS`` per cycle: 1 + the first true condition, 0 (ok) when none is."""
    code = np.zeros(len(conditions[0]), dtype=np.intp)
    for k in range(len(conditions), 0, -1):  # the first condition is written last
        code[conditions[k - 1]] = k
    return code


def cycles_from_heel_strikes(trial: Trial, heel_strike_idx: np.ndarray | None = None) -> CycleTable:
    """Split a trial at heel strikes (default: the recorded ones) and judge every cycle.

    The true phase is s = (t - t_hs) / T (paper Eq. phase_value), in 0..1. One vectorised
    pass: the per-cycle gap / NaN / mode-change checks look the marked samples (long steps,
    non-finite angles, label changes) up between the heel strikes (``np.searchsorted``).
    """
    t = trial.time_s
    n = len(t)
    hs = trial.heel_strike_idx if heel_strike_idx is None else np.asarray(heel_strike_idx, dtype=int)
    s_true = np.full(n, np.nan)
    cycle_id = np.full(n, -1, dtype=np.int32)
    if len(hs) < 2:
        return CycleTable(table={c: np.zeros(0, dtype=_DTYPES[c]) for c in TABLE_COLUMNS}, s_true=s_true, cycle_id=cycle_id)
    codes, names = label_codes(trial.mode_column)
    a, b = hs[:-1], hs[1:]
    dt = np.diff(t)
    dur = t[b] - t[a]
    med = float(np.median(dur))
    # gap: any step in t[a..b] (b - a steps) longer than GAP_FACTOR x the median step
    gap = _any_between(long_steps(dt), a, b)
    finite = np.isfinite(trial.thigh_deg)
    has_nan = np.zeros(len(a), dtype=bool) if finite.all() else _any_between(np.flatnonzero(~finite), a, b)
    mode_change = _any_between(np.flatnonzero(codes[1:] != codes[:-1]), a, b - 1)  # a label differs inside samples a..b-1
    verdict = _VERDICT_NAMES[_first_true(
        [dur < MIN_RELATIVE_DURATION * med, dur > MAX_RELATIVE_DURATION * med, gap, has_nan, mode_change])]  # fmt: skip
    ok = np.flatnonzero(verdict == "ok")
    if len(ok):
        lengths = b[ok] - a[ok]
        idx = np.repeat(a[ok] - np.cumsum(np.r_[0, lengths[:-1]]), lengths) + np.arange(lengths.sum())
        start = np.repeat(a[ok], lengths)
        s_true[idx] = (t[idx] - t[start]) / np.repeat(dur[ok], lengths)
        cycle_id[idx] = np.repeat(ok, lengths)
    table = {
        "start": a.astype(int), "end": b.astype(int), "t_start_s": t[a].astype(float), "duration_s": dur.astype(float),
        "mode": np.asarray([str(m) for m in names], dtype=object)[codes[a]], "verdict": verdict,
    }  # fmt: skip
    return CycleTable(table=table, s_true=s_true, cycle_id=cycle_id)


def resample_cycle(signals, time_s: np.ndarray, start: int, end: int, phase_grid: np.ndarray) -> list[np.ndarray]:
    """One cycle of each signal on a phase grid (0..1), linear interpolation in true phase
    (the cycle's true phase computed once for all of them).

    ``end`` is the next heel strike's sample, included so the grid closes at s = 1.
    """
    stop = min(end, len(time_s) - 1) + 1
    t = time_s[start:stop]
    s = (t - t[0]) / (time_s[end] - t[0])
    return [np.interp(phase_grid, s, v[start:stop]) for v in signals]
