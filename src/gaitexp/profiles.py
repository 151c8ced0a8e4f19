"""Per-mode cycle profiles on a phase grid: what estimators and virtual constraints are fitted on."""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from .cycles import CycleTable, resample_cycle
from .trial import Trial

PHASE_GRID = np.linspace(0.0, 1.0, 101)
SIGNALS = ("thigh_deg", "knee_deg", "ankle_deg")


def _nan_stats(curves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(nanmean, nanstd) over cycles; all-NaN phase columns give NaN without a warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(curves, axis=0), np.nanstd(curves, axis=0)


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
        return np.nanmean(self.curves[signal], axis=0)

    def std(self, signal: str = "thigh_deg") -> np.ndarray:
        return np.nanstd(self.curves[signal], axis=0)

    def has(self, signal: str) -> bool:
        c = self.curves.get(signal)
        return c is not None and c.size > 0 and bool(np.isfinite(c).any())

    @property
    def mean_duration_s(self) -> float:
        return float(np.mean(self.duration_s))

    def summary(self) -> "ProfileSummary":
        """Mean and spread per signal, cycle count and subjects, without the per-cycle curves."""
        stats = {sig: _nan_stats(c) if c.size else (np.full(len(self.phase), np.nan),) * 2 for sig, c in self.curves.items()}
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
class _TrialCycles:
    """One trial's valid cycles as ``build_profiles`` uses them (first pass)."""

    trial: Trial
    starts: list[int]
    ends: list[int]
    modes: list
    duration_s: np.ndarray
    rows: list[int]  # indices into SIGNALS of the signals the trial has


def build_profiles(
    items: list[tuple[Trial, CycleTable]],
    phase_grid: np.ndarray = PHASE_GRID,
    add_global: bool = True,
) -> dict[str, ModeProfile]:
    """Group the valid cycles of the given trials by mode.

    With ``add_global`` a key ``"*"`` holds every valid cycle regardless of mode (the
    fallback model for labels that have no model of their own). Keys are in first-seen order
    (a trial's first mode, ``"*"``, its other modes, then later trials' new modes); rows are in
    trial and cycle order. A first pass counts each key's cycles, so every curve array is
    allocated once at its final size and each cycle is resampled once, all signals together
    (:func:`resample_cycle`), straight into its rows.
    """
    phase_grid = np.asarray(phase_grid, dtype=float)
    n_phase = len(phase_grid)
    seen: list[_TrialCycles] = []
    counts: dict[str, int] = {}
    present: dict[str, set[int]] = {}
    subjects: dict[str, set[str]] = {}
    for trial, cycles in items:
        valid = cycles.valid_columns()
        starts, ends = np.asarray(valid["start"]).tolist(), np.asarray(valid["end"]).tolist()
        if not starts:
            continue
        rows = [j for j, sig in enumerate(SIGNALS) if trial.column(sig) is not None]
        tc = _TrialCycles(trial, starts, ends, np.asarray(valid["mode"], dtype=object).tolist(),
                          np.asarray(valid["duration_s"], dtype=float), rows)  # fmt: skip
        seen.append(tc)
        order = list(dict.fromkeys(tc.modes))
        for key in [*order[:1], *(["*"] if add_global else []), *order[1:]]:
            n = len(tc.modes) if key == "*" else tc.modes.count(key)
            counts[key] = counts.get(key, 0) + n
            present.setdefault(key, set()).update(rows)
            subjects.setdefault(key, set()).add(trial.subject)
    curves = {
        key: {sig: np.full((n, n_phase), np.nan) if j in present[key] else np.broadcast_to(np.nan, (n, n_phase))
              for j, sig in enumerate(SIGNALS)}
        for key, n in counts.items()
    }  # fmt: skip
    durations = {key: np.empty(n) for key, n in counts.items()}
    filled = dict.fromkeys(counts, 0)
    for tc in seen:
        t = tc.trial.time_s
        columns = [tc.trial.column(SIGNALS[j]) for j in tc.rows]
        for start, end, mode, dur in zip(tc.starts, tc.ends, tc.modes, tc.duration_s.tolist()):
            values = resample_cycle(columns, t, start, end, phase_grid)
            for key in (mode, "*") if add_global else (mode,):
                r = filled[key]
                for j, row in zip(tc.rows, values):
                    curves[key][SIGNALS[j]][r] = row
                durations[key][r] = dur
                filled[key] = r + 1
    return {
        key: ModeProfile(mode=key, phase=phase_grid, curves=curves[key], duration_s=durations[key], subjects=sorted(subjects[key]))
        for key in counts
    }
