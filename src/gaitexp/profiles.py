"""Per-mode cycle profiles on a phase grid: what estimators and virtual constraints are fitted on."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .cycles import CycleTable, resample_cycle
from .trial import Trial

PHASE_GRID = np.linspace(0.0, 1.0, 101)
SIGNALS = ("thigh_deg", "knee_deg", "ankle_deg")


@dataclass
class ModeProfile:
    """All training cycles of one mode resampled on ``phase`` (0..1, both ends included)."""

    mode: str
    phase: np.ndarray
    curves: dict[str, np.ndarray] = field(default_factory=dict)  # signal -> (n_cycles, n_phase)
    duration_s: np.ndarray = field(default_factory=lambda: np.empty(0))
    subjects: list[str] = field(default_factory=list)

    @property
    def n_cycles(self) -> int:
        return len(self.duration_s)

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


def build_profiles(
    items: list[tuple[Trial, CycleTable]],
    phase_grid: np.ndarray = PHASE_GRID,
    add_global: bool = True,
) -> dict[str, ModeProfile]:
    """Group the valid cycles of the given trials by mode.

    With ``add_global`` a key ``"*"`` holds every valid cycle regardless of mode (the
    fallback model for labels that have no model of their own). Each cycle is resampled
    once, all signals together (:func:`resample_cycle`), into one array per trial; the modes
    then take their rows, in trial and cycle order.
    """
    phase_grid = np.asarray(phase_grid, dtype=float)
    acc: dict[str, dict] = {}
    for trial, cycles in items:
        valid = cycles.valid_columns()
        starts, ends = np.asarray(valid["start"]).tolist(), np.asarray(valid["end"]).tolist()
        if not starts:
            continue
        t = trial.time_s
        columns = [trial.column(sig) for sig in SIGNALS]
        rows = [j for j, v in enumerate(columns) if v is not None]  # signals the trial has
        present = [columns[j] for j in rows]
        curves = np.full((len(SIGNALS), len(starts), len(phase_grid)), np.nan)
        for c, (start, end) in enumerate(zip(starts, ends)):
            for j, row in zip(rows, resample_cycle(present, t, start, end, phase_grid)):
                curves[j, c] = row
        modes = np.asarray(valid["mode"], dtype=object)
        dur = np.asarray(valid["duration_s"], dtype=float)
        order = list(dict.fromkeys(modes.tolist()))
        keys = [*order[:1], *(["*"] if add_global else []), *order[1:]]  # the first-seen order of the keys
        for key in keys:
            a = acc.setdefault(key, {"curves": {sig: [] for sig in SIGNALS}, "dur": [], "subj": []})
            rows = slice(None) if key == "*" else np.flatnonzero(modes == key)
            for j, sig in enumerate(SIGNALS):
                a["curves"][sig].append(curves[j, rows])
            a["dur"].append(dur[rows])
            a["subj"].append(trial.subject)
    return {
        mode: ModeProfile(
            mode=mode,
            phase=phase_grid,
            curves={sig: np.vstack(c) for sig, c in a["curves"].items()},
            duration_s=np.concatenate(a["dur"]).astype(float),
            subjects=sorted(set(a["subj"])),
        )
        for mode, a in acc.items()
    }
