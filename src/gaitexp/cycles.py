"""Gait cycles: heel strike to next heel strike of the same leg, true phase, validity verdicts."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .trial import Trial

#: a cycle shorter/longer than these fractions of the trial's median cycle is rejected
MIN_RELATIVE_DURATION = 0.6
MAX_RELATIVE_DURATION = 1.67
#: a time step longer than this multiple of the median step is a gap
GAP_FACTOR = 3.0

VERDICTS = ("ok", "too_short", "too_long", "gap", "nan", "mode_change")


@dataclass
class CycleTable:
    """Cycles of one trial: one row per cycle, plus the per-sample true phase."""

    table: pd.DataFrame  # start, end (exclusive), t_start_s, duration_s, mode, verdict
    s_true: np.ndarray  # per sample, NaN outside valid cycles
    cycle_id: np.ndarray  # per sample, -1 outside valid cycles

    @property
    def valid(self) -> pd.DataFrame:
        return self.table[self.table["verdict"] == "ok"]

    def counts(self) -> dict[str, int]:
        vc = self.table["verdict"].value_counts()
        return {v: int(vc.get(v, 0)) for v in VERDICTS}


def cycles_from_heel_strikes(trial: Trial, heel_strike_idx: np.ndarray | None = None) -> CycleTable:
    """Split a trial at heel strikes (default: the recorded ones) and judge every cycle.

    The true phase is s = (t - t_hs) / T (paper Eq. phase_value), in 0..1.
    """
    t = trial.time_s
    n = len(t)
    hs = trial.heel_strike_idx if heel_strike_idx is None else np.asarray(heel_strike_idx, dtype=int)
    s_true = np.full(n, np.nan)
    cycle_id = np.full(n, -1, dtype=np.int64)
    rows = []
    if len(hs) >= 2:
        thigh = trial.thigh_deg
        modes = trial.mode
        dt_med = float(np.median(np.diff(t)))
        durations = t[hs[1:]] - t[hs[:-1]]
        med = float(np.median(durations))
        for k, (a, b) in enumerate(zip(hs[:-1], hs[1:])):
            dur = t[b] - t[a]
            seg_modes = modes[a:b]
            mode = seg_modes[0]
            if dur < MIN_RELATIVE_DURATION * med:
                verdict = "too_short"
            elif dur > MAX_RELATIVE_DURATION * med:
                verdict = "too_long"
            elif np.any(np.diff(t[a : b + 1]) > GAP_FACTOR * dt_med):
                verdict = "gap"
            elif not np.all(np.isfinite(thigh[a:b])):
                verdict = "nan"
            elif np.any(seg_modes != mode):
                verdict = "mode_change"
            else:
                verdict = "ok"
            rows.append((int(a), int(b), float(t[a]), float(dur), str(mode), verdict))
            if verdict == "ok":
                s_true[a:b] = (t[a:b] - t[a]) / dur
                cycle_id[a:b] = k
    table = pd.DataFrame(rows, columns=["start", "end", "t_start_s", "duration_s", "mode", "verdict"])
    return CycleTable(table=table, s_true=s_true, cycle_id=cycle_id)


def resample_cycle(values: np.ndarray, time_s: np.ndarray, start: int, end: int, phase_grid: np.ndarray) -> np.ndarray:
    """One cycle's signal on a phase grid (0..1), linear interpolation in true phase.

    ``end`` is the next heel strike's sample, included so the grid closes at s = 1.
    """
    end_incl = min(end, len(values) - 1)
    t = time_s[start : end_incl + 1]
    s = (t - t[0]) / (time_s[end] - t[0])
    return np.interp(phase_grid, s, values[start : end_incl + 1])
