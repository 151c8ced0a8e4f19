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
    fallback model for labels that have no model of their own).
    """
    acc: dict[str, dict] = {}
    for trial, cycles in items:
        t = trial.time_s
        signals = {s: trial.column(s) for s in SIGNALS}
        missing = np.full(len(phase_grid), np.nan)
        valid = cycles.valid_columns()
        for start, end, mode, dur in zip(valid["start"], valid["end"], valid["mode"], valid["duration_s"]):
            curves = {s: missing if v is None else resample_cycle(v, t, start, end, phase_grid) for s, v in signals.items()}
            for key in ([mode, "*"] if add_global else [mode]):  # resampled once, shared by both keys
                a = acc.setdefault(key, {"curves": {s: [] for s in SIGNALS}, "dur": [], "subj": []})
                for s in SIGNALS:
                    a["curves"][s].append(curves[s])
                a["dur"].append(float(dur))
                a["subj"].append(trial.subject)
    return {
        mode: ModeProfile(
            mode=mode,
            phase=phase_grid,
            curves={s: np.vstack(c) for s, c in a["curves"].items()},
            duration_s=np.asarray(a["dur"], dtype=float),
            subjects=sorted(set(a["subj"])),
        )
        for mode, a in acc.items()
    }
