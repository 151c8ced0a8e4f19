"""Per-mode cycle profiles on a phase grid: what estimators and virtual constraints are fitted on."""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .cycles import CycleTable
from .trial import Trial

PHASE_GRID = np.linspace(0.0, 1.0, 101)
SIGNALS = ("thigh_deg", "knee_deg", "ankle_deg")


def nan_mean(curves: np.ndarray) -> np.ndarray:
    """``np.nanmean(curves, axis=0)``; without a NaN it is ``np.mean`` (the same floats, no
    NaN-replaced copy of the curves); an absent signal's all-NaN view gives NaN directly."""
    return _over_cycles(curves, np.mean, np.nanmean)


def nan_std(curves: np.ndarray) -> np.ndarray:
    """``np.nanstd(curves, axis=0)``; without a NaN it is ``np.std`` (the same floats)."""
    return _over_cycles(curves, np.std, np.nanstd)


def _over_cycles(curves: np.ndarray, plain, nan_aware) -> np.ndarray:
    """``nan_aware(curves, axis=0)``, by ``plain`` when there is no NaN (the same floats)."""
    if _absent(curves):
        return np.full(curves.shape[1], np.nan)
    return nan_aware(curves, axis=0) if _has_nan(curves) else plain(curves, axis=0)


def _absent(curves: np.ndarray) -> bool:
    """The zero-stride all-NaN view of a signal none of a mode's trials has (see
    :func:`profiles_from_cycles`): its NaN statistics need no NaN-replaced copy of it."""
    return curves.ndim == 2 and curves.size > 0 and curves.strides == (0, 0) and bool(np.isnan(curves[0, 0]))


def _has_nan(curves: np.ndarray) -> bool:
    return curves.size == 0 or bool(np.isnan(curves).any())


def _nan_stats(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(nan_mean, nan_std) over cycles; all-NaN phase columns give NaN without a warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return nan_mean(curves), nan_std(curves)


@dataclass
class ModeProfile:
    """All training cycles of one mode resampled on ``phase`` (0..1, both ends included).

    A signal that none of the mode's trials has is a read-only all-NaN array that takes no
    memory (``np.broadcast_to``); ``has`` is False for it."""

    mode: str
    phase: np.ndarray
    curves: dict[str, np.ndarray] = field(default_factory=dict)  # signal -> (n_cycles, n_phase)
    duration_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    subjects: list[str] = field(default_factory=list)

    @property
    def n_cycles(self) -> int:
        return len(self.duration_s)

    @property
    def signals(self) -> tuple[str, ...]:
        return tuple(self.curves)

    def mean(self, signal: str = "thigh_deg") -> np.ndarray:
        return nan_mean(self.curves[signal])

    def std(self, signal: str = "thigh_deg") -> np.ndarray:
        return nan_std(self.curves[signal])

    def has(self, signal: str) -> bool:
        c = self.curves.get(signal)
        return c is not None and c.size > 0 and bool(np.isfinite(c).any())

    @property
    def mean_duration_s(self) -> float:
        return float(np.mean(self.duration_s))

    def summary(self) -> "ProfileSummary":
        """Mean and spread per signal, cycle count and subjects, without the per-cycle curves."""
        stats = {sig: _nan_stats(c) for sig, c in self.curves.items()}
        return ProfileSummary(
            mode=self.mode,
            phase=self.phase,
            n_cycles=self.n_cycles,
            mean_duration_s=self.mean_duration_s if self.n_cycles else float("nan"),
            subjects=list(self.subjects),
            means={sig: m for sig, (m, _) in stats.items()},
            stds={sig: s for sig, (_, s) in stats.items()},
        )


@dataclass
class ProfileSummary:
    """What a job keeps of a fold's :class:`ModeProfile` (``JobResult.models[fold]["profiles"]``):
    the same ``mean``/``std``/``has``/``n_cycles``/``mean_duration_s``/``subjects``, a few
    kB per mode instead of every training cycle."""

    mode: str
    phase: np.ndarray
    n_cycles: int
    mean_duration_s: float
    subjects: list[str]
    means: dict[str, np.ndarray]
    stds: dict[str, np.ndarray]

    @property
    def signals(self) -> tuple[str, ...]:
        return tuple(self.means)

    def mean(self, signal: str = "thigh_deg") -> np.ndarray:
        return self.means[signal]

    def std(self, signal: str = "thigh_deg") -> np.ndarray:
        return self.stds[signal]

    def has(self, signal: str) -> bool:
        m = self.means.get(signal)
        return m is not None and self.n_cycles > 0 and bool(np.isfinite(m).any())


@dataclass
class TrialCycles:
    """One trial's valid cycles, each signal the trial has resampled on the phase grid."""

    subject: str
    modes: list
    duration_s: np.ndarray
    rows: list[int]  # indices into SIGNALS of the signals the trial has
    curves: np.ndarray  # (len(rows), n_cycles, n_phase)


def resample_trial_cycles(trial: Trial, cycles: CycleTable, phase_grid: np.ndarray = PHASE_GRID) -> TrialCycles:
    """Every valid cycle of ``trial`` resampled once, all signals together (as
    :func:`resample_cycle` does cycle by cycle; one compiled pass over the trial's cycles)."""
    from .cycle_kernel import resample_cycles

    phase_grid = np.asarray(phase_grid, dtype=float)
    valid = cycles.valid_columns()
    starts, ends = np.asarray(valid["start"], dtype=np.int64), np.asarray(valid["end"], dtype=np.int64)
    rows = [j for j, sig in enumerate(SIGNALS) if trial.column(sig) is not None]
    columns = np.stack([np.asarray(trial.column(SIGNALS[j]), dtype=float) for j in rows]) if rows else np.zeros((0, len(trial)))
    curves = np.empty((len(rows), len(starts), len(phase_grid)))
    if len(starts) and rows:
        resample_cycles(columns, np.ascontiguousarray(trial.time_s, dtype=float), starts, ends, phase_grid, curves)
    return TrialCycles(trial.subject, np.asarray(valid["mode"], dtype=object).tolist(), np.asarray(valid["duration_s"], dtype=float),
                       rows, curves)  # fmt: skip


def _cycles_by_mode(modes: list) -> dict:
    """Mode -> the indices of its cycles, in cycle order (modes in first-seen order)."""
    groups: dict = {}
    for c, m in enumerate(modes):
        groups.setdefault(m, []).append(c)
    return groups


def profiles_from_cycles(per_trial: list[TrialCycles], phase_grid: np.ndarray = PHASE_GRID, add_global: bool = True) -> dict[str, ModeProfile]:
    """Group resampled cycles by mode (see :func:`build_profiles`): each key's curve arrays are
    allocated once at their final size and filled trial by trial."""
    phase_grid = np.asarray(phase_grid, dtype=float)
    n_phase = len(phase_grid)
    per_trial = [tc for tc in per_trial if tc.modes]
    counts: dict[str, int] = {}
    present: dict[str, set[int]] = {}  # signals some of a key's trials have
    complete: dict[str, set[int]] = {}  # signals all of them have
    subjects: dict[str, set[str]] = {}
    by_mode = [_cycles_by_mode(tc.modes) for tc in per_trial]
    for tc, groups in zip(per_trial, by_mode):
        order = list(groups)
        for key in [*order[:1], *(["*"] if add_global else []), *order[1:]]:  # first-seen key order
            counts[key] = counts.get(key, 0) + (len(tc.modes) if key == "*" else len(groups[key]))
            present.setdefault(key, set()).update(tc.rows)
            complete[key] = complete.get(key, set(tc.rows)) & set(tc.rows)
            subjects.setdefault(key, set()).add(tc.subject)
    curves = {
        key: {sig: (np.empty((n, n_phase)) if j in complete[key] else np.full((n, n_phase), np.nan)) if j in present[key]
              else np.broadcast_to(np.nan, (n, n_phase)) for j, sig in enumerate(SIGNALS)}
        for key, n in counts.items()
    }  # fmt: skip  (every row of a signal all the key's trials have is filled below: no NaN fill first)
    durations = {key: np.empty(n) for key, n in counts.items()}
    filled = dict.fromkeys(counts, 0)
    for tc, groups in zip(per_trial, by_mode):
        for key in dict.fromkeys([*(["*"] if add_global else []), *groups]):
            sel = slice(None) if key == "*" else groups[key]  # in cycle order
            dur = tc.duration_s[sel]
            r0, r1 = filled[key], filled[key] + len(dur)
            for jj, j in enumerate(tc.rows):
                curves[key][SIGNALS[j]][r0:r1] = tc.curves[jj, sel]
            durations[key][r0:r1] = dur
            filled[key] = r1
    return {
        key: ModeProfile(mode=key, phase=phase_grid, curves=curves[key], duration_s=durations[key], subjects=sorted(subjects[key]))
        for key in counts
    }


def build_profiles(
    items: list[tuple[Trial, CycleTable]],
    phase_grid: np.ndarray = PHASE_GRID,
    add_global: bool = True,
) -> dict[str, ModeProfile]:
    """Group the valid cycles of the given trials by mode.

    With ``add_global`` a key ``"*"`` holds every valid cycle regardless of mode (the
    fallback model for labels that have no model of their own). Keys are in first-seen order
    (a trial's first mode, ``"*"``, its other modes, then later trials' new modes); rows are in
    trial and cycle order. Each cycle is resampled once, all signals together
    (:func:`resample_trial_cycles`); a signal none of a key's trials has takes no memory.
    """
    return profiles_from_cycles([resample_trial_cycles(t, c, phase_grid) for t, c in items], phase_grid, add_global)


class FoldCycles:
    """The cycles of every trial of a multi-fold job resampled once; ``profiles(trials)`` gives
    a fold's profiles from its training trials' rows (the same arrays :func:`build_profiles`
    makes). The resampled cycles are let go after ``uses`` folds."""

    def __init__(self, items: list[tuple[Trial, CycleTable]], uses: int, phase_grid: np.ndarray = PHASE_GRID):
        self.phase_grid = np.asarray(phase_grid, dtype=float)
        self.by_trial = {id(t): resample_trial_cycles(t, c, self.phase_grid) for t, c in items}
        self.uses = int(uses)

    def profiles(self, trials: list[Trial]) -> dict[str, ModeProfile]:
        out = profiles_from_cycles([self.by_trial[id(t)] for t in trials], self.phase_grid)
        self.uses -= 1
        if self.uses <= 0:
            self.by_trial = {}
        return out
