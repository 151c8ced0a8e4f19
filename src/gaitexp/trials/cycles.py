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


def cycles_from_heel_strikes(trial: Trial, heel_strike_idx: np.ndarray | None = None) -> CycleTable:
    """Split a trial at heel strikes (default: the recorded ones) and judge every cycle.

    The true phase is s = (t - t_hs) / T (paper Eq. phase_value), in 0..1. One compiled pass
    over the samples (:func:`gaitexp.trials.cycle_kernel.judge_cycles`) checks every cycle for a long
    time step (a gap), a non-finite angle and a label change, and fills the true phase of the
    valid ones.
    """
    from .cycle_kernel import judge_cycles

    t = trial.time_s
    n = len(t)
    hs = trial.heel_strike_idx if heel_strike_idx is None else np.asarray(heel_strike_idx, dtype=int)
    s_true = np.full(n, np.nan)
    cycle_id = np.full(n, -1, dtype=np.int32)
    if len(hs) < 2:
        return CycleTable(table={c: np.zeros(0, dtype=_DTYPES[c]) for c in TABLE_COLUMNS}, s_true=s_true, cycle_id=cycle_id)
    codes, names = label_codes(trial.mode_column)
    a, b = hs[:-1], hs[1:]
    dur = t[b] - t[a]
    med = _median(dur)
    long_idx = long_steps(np.diff(t))  # steps longer than GAP_FACTOR x the median step
    long_step = np.zeros(n - 1 if len(long_idx) else 0, dtype=bool)
    long_step[long_idx] = True
    finite = np.isfinite(trial.thigh_deg)
    verdict = _VERDICT_NAMES[judge_cycles(
        np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(hs, dtype=np.int64), np.asarray(codes, dtype=np.int64),
        finite if not finite.all() else finite[:0], long_step, MIN_RELATIVE_DURATION * med, MAX_RELATIVE_DURATION * med,
        s_true, cycle_id)]  # fmt: skip
    table = {
        "start": a.astype(int), "end": b.astype(int), "t_start_s": t[a].astype(float), "duration_s": dur.astype(float),
        "mode": np.asarray([str(m) for m in names], dtype=object)[codes[a]], "verdict": verdict,
    }  # fmt: skip
    return CycleTable(table=table, s_true=s_true, cycle_id=cycle_id)


def _median(x: np.ndarray) -> float:
    """``float(np.median(x))`` of a short array without its overhead: the middle of the sorted
    values, or the mean of the two middle ones (``(a + b) / 2``, as ``np.mean`` of them)."""
    srt = np.sort(x)  # NaN sorts last: a NaN makes the median NaN, as np.median's
    m = len(srt) // 2
    if np.isnan(srt[-1]):
        return float("nan")
    return float(srt[m]) if len(srt) % 2 else float((srt[m - 1] + srt[m]) / 2)


def resample_cycle(signals, time_s: np.ndarray, start: int, end: int, phase_grid: np.ndarray) -> list[np.ndarray]:
    """One cycle of each signal on a phase grid (0..1), linear interpolation in true phase
    (the cycle's true phase computed once for all of them).

    ``end`` is the next heel strike's sample, included so the grid closes at s = 1.
    """
    stop = min(end, len(time_s) - 1) + 1
    t = time_s[start:stop]
    s = (t - t[0]) / (time_s[end] - t[0])
    return [np.interp(phase_grid, s, v[start:stop]) for v in signals]
