"""Virtual constraints: desired knee/ankle angle as cubic splines of the gait phase, per mode.

Fitted on the mean joint angle of the training cycles of each mode (paper Sec. II-C). A
spline is periodic when the mean curve closes (|end - start| <= ``periodic_tol_deg``, then
the two ends are averaged), otherwise not-a-knot. Labels without a model use the global
fit ``"*"``.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.interpolate import CubicSpline

from ..estimators.base import GLOBAL
from ..label_columns import run_starts
from ..profiles import ModeProfile
from ..schemas import stage

JOINTS = ("knee_deg", "ankle_deg")
PERIODIC_TOL_DEG = 3.0  # default: mean curve closing within this -> periodic spline


def fit_constraint(phase: np.ndarray, mean_deg: np.ndarray, periodic_tol_deg: float) -> CubicSpline:
    y = np.asarray(mean_deg, dtype=float).copy()
    if abs(y[-1] - y[0]) <= periodic_tol_deg:
        y[0] = y[-1] = 0.5 * (y[0] + y[-1])
        return CubicSpline(phase, y, bc_type="periodic")
    return CubicSpline(phase, y, bc_type="not-a-knot")


CHUNK_SAMPLES = 1 << 18  # samples per evaluation pass of a whole stream (~2 MB per float temporary)


@stage("controller", "virtual_constraint")
class VirtualConstraints:
    """``fit(profiles)`` then ``desired(joint, s, labels)`` / ``desired_rate(joint, s, rate, labels)``."""

    def __init__(self, periodic_tol_deg: float = PERIODIC_TOL_DEG, model_by: str = "mode"):
        self.periodic_tol_deg = periodic_tol_deg
        self.model_by = model_by
        self.splines_: dict[str, dict[str, CubicSpline]] = {}

    def fit(self, profiles: dict[str, ModeProfile]) -> "VirtualConstraints":
        self.splines_ = {}
        for joint in JOINTS:
            self.splines_[joint] = {
                mode: fit_constraint(p.phase, p.mean(joint), self.periodic_tol_deg)
                for mode, p in profiles.items()
                if p.has(joint) and np.all(np.isfinite(p.mean(joint)))
            }
        return self

    def has(self, joint: str) -> bool:
        return bool(self.splines_.get(joint))

    def spline(self, joint: str, label=None) -> CubicSpline:
        table = self.splines_[joint]
        if self.model_by == "global" or label not in table:
            return table[GLOBAL]
        return table[label]

    def _apply(self, joint, s, labels, nu):
        s = np.asarray(s, dtype=float)
        out = np.full(s.shape, np.nan)
        if not self.has(joint):
            return out
        if labels is None or self.model_by == "global":
            codes, names = None, [GLOBAL]
        elif isinstance(labels, pd.Categorical):  # the job's mode column: its own codes
            codes, names = labels.codes, list(labels.categories)
        else:
            codes, names = pd.factorize(np.asarray(labels, dtype=object))  # one hash pass, no sort of strings
        splines: dict[int, CubicSpline] = {}  # looked up for the labels that occur
        for a in range(0, len(s), CHUNK_SAMPLES):  # elementwise: chunks bound the temporaries, not the values
            sl = slice(a, a + CHUNK_SAMPLES)
            finite = np.isfinite(s[sl])
            c = np.where(finite, 0 if codes is None else codes[sl], -1)
            for k in np.unique(c[run_starts(c)]).tolist():
                if k < 0:
                    continue
                if k not in splines:
                    splines[k] = self.spline(joint, names[k])
                ok = c == k
                out[sl][ok] = splines[k](np.clip(s[sl][ok], 0.0, 1.0), nu)
        return out

    def desired(self, joint: str, s, labels=None) -> np.ndarray:
        """Desired angle (deg) at phase s."""
        return self._apply(joint, s, labels, 0)

    def desired_rate(self, joint: str, s, rate_per_s, labels=None) -> np.ndarray:
        """Desired angular velocity (deg/s) = spline derivative x phase rate."""
        return self._apply(joint, s, labels, 1) * np.asarray(rate_per_s, dtype=float)
