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
from ..trials.profiles import ModeProfile
from ..schemas import stage

JOINTS = ("knee_deg", "ankle_deg")
PERIODIC_TOL_DEG = 3.0  # default: mean curve closing within this -> periodic spline


def fit_constraint(phase: np.ndarray, mean_deg: np.ndarray, periodic_tol_deg: float) -> CubicSpline:
    y = np.asarray(mean_deg, dtype=float).copy()
    if abs(y[-1] - y[0]) <= periodic_tol_deg:
        y[0] = y[-1] = 0.5 * (y[0] + y[-1])
        return CubicSpline(phase, y, bc_type="periodic")
    return CubicSpline(phase, y, bc_type="not-a-knot")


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
        """Derivative ``nu`` of each sample's constraint at its clipped phase, one compiled pass
        (``spline_kernel.spline_values``, SciPy's arithmetic) for a whole stream."""
        from .spline_kernel import pack_splines, spline_values

        s = np.asarray(s, dtype=float)
        if not self.has(joint):
            return np.full(s.shape, np.nan)
        flat = s.ravel()
        if labels is None or self.model_by == "global":
            codes, names = np.zeros(len(flat), dtype=np.int8), [GLOBAL]
        elif isinstance(labels, pd.Categorical):  # the job's mode column: its own codes
            codes, names = labels.codes, list(labels.categories)
        else:
            codes, names = pd.factorize(np.asarray(labels, dtype=object))  # one hash pass, no sort of strings
        if len(codes) != len(flat):
            raise ValueError(f"virtual constraint {joint}: {len(codes)} labels for {len(flat)} phase samples")
        if not len(names):  # no label at all (an empty stream): nothing to evaluate
            return np.full(s.shape, np.nan)
        out = np.empty(len(flat))
        spline_values(flat, np.ascontiguousarray(codes), *pack_splines([self.spline(joint, m) for m in names]), int(nu), out)
        return out.reshape(s.shape)

    def desired(self, joint: str, s, labels=None) -> np.ndarray:
        """Desired angle (deg) at phase s."""
        return self._apply(joint, s, labels, 0)

    def desired_rate(self, joint: str, s, rate_per_s, labels=None) -> np.ndarray:
        """Desired angular velocity (deg/s) = spline derivative x phase rate."""
        return self._apply(joint, s, labels, 1) * np.asarray(rate_per_s, dtype=float)
