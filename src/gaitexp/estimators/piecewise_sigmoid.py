"""`estimator=piecewise_sigmoid`: the paper's piecewise monotonic thigh-angle model.

Fit (per mode, on the mean thigh profile Phi of the training cycles, paper Sec. II-A):
stance = [0, argmin Phi] (thigh falls), swing = [argmin, argmax] (rises), retraction =
[argmax, 1] (falls again before heel strike); one biased sigmoid per stage.
With ``retraction=False`` (the ablation) the swing sigmoid covers [argmin, 1].

Estimate: the stage is switched online from the thigh angle alone, with hysteresis so
noise cannot flip it back and forth: stance -> swing once the thigh has risen
``hysteresis_deg`` above its running minimum (and is in the lower part of the model's
range), swing -> retraction once it has fallen ``hysteresis_deg`` below its running
maximum (in the upper part). Every detected heel strike restarts in stance. The phase is
the stage's inverse sigmoid (paper Eq. estimate), clipped into the stage's phase interval.

``walker_calibration_strides`` > 0 maps the thigh angle onto the training range first, from
the walker's own recent strides (offset and gain, :mod:`gaitexp.estimators.thigh_calibration`;
the identity counts as ``walker_calibration_prior_strides`` strides): a model fitted on other
walkers or another lab then reads this walker's sensor mounting and swing amplitude. The C
export runs the same recursion (docs/export.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..trials.recording import reset_starts
from ..trials.profiles import ModeProfile
from ..schemas import stage
from .base import EstimateResult, PhaseEstimator
from .sigmoid import INVERSE_EPS, Sigmoid, fit_sigmoid

STANCE, SWING, RETRACTION = 0, 1, 2


@dataclass(frozen=True)
class PiecewiseModel:
    """Fitted stages of one mode: sigmoids and their phase intervals."""

    stance: Sigmoid
    swing: Sigmoid
    retraction: Sigmoid | None
    s_stance_end: float  # phase of the thigh minimum
    s_swing_end: float  # phase of the thigh maximum (1.0 without retraction)
    phi_min_deg: float
    phi_max_deg: float
    swing_gate_deg: float  # stance -> swing only below this thigh angle
    retraction_gate_deg: float  # swing -> retraction only above this thigh angle
    mean_duration_s: float

    @property
    def has_retraction(self) -> bool:
        return self.retraction is not None

    def sigmoids(self) -> tuple[Sigmoid, Sigmoid, Sigmoid]:
        return self.stance, self.swing, self.retraction or self.swing

    def bounds(self) -> tuple[tuple[float, float], ...]:
        return ((0.0, self.s_stance_end), (self.s_stance_end, self.s_swing_end), (self.s_swing_end, 1.0))

    def thigh_curve(self, s: np.ndarray) -> np.ndarray:
        """The fitted model phi(s) (for figures)."""
        s = np.asarray(s, dtype=float)
        out = np.where(s <= self.s_stance_end, self.stance(s), self.swing(s))
        if self.retraction is not None:
            out = np.where(s > self.s_swing_end, self.retraction(s), out)
        return out


def fit_piecewise(
    profile: ModeProfile,
    retraction: bool = True,
    min_retraction_deg: float = 1.0,
    swing_gate: float = 0.5,
    retraction_gate: float = 0.5,
) -> PiecewiseModel:
    s = profile.phase
    phi = profile.mean("thigh_deg")
    n = len(s)
    # stance ends at the thigh minimum; search mid-cycle so a retraction dip is not taken
    lo, hi = int(0.2 * (n - 1)), int(0.9 * (n - 1))
    i_min = lo + int(np.argmin(phi[lo : hi + 1]))
    i_max = i_min + int(np.argmax(phi[i_min:]))
    use_re = retraction and i_max <= n - 4 and (phi[i_max] - phi[-1]) >= min_retraction_deg
    i_sw_end = i_max if use_re else n - 1
    stance = fit_sigmoid(s[: i_min + 1], phi[: i_min + 1], rising=False)
    swing = fit_sigmoid(s[i_min : i_sw_end + 1], phi[i_min : i_sw_end + 1], rising=True)
    retr = fit_sigmoid(s[i_max:], phi[i_max:], rising=False) if use_re else None
    pmin, pmax = float(phi.min()), float(phi.max())
    return PiecewiseModel(
        stance=stance,
        swing=swing,
        retraction=retr,
        s_stance_end=float(s[i_min]),
        s_swing_end=float(s[i_max]) if use_re else 1.0,
        phi_min_deg=pmin,
        phi_max_deg=pmax,
        swing_gate_deg=pmin + swing_gate * (pmax - pmin),
        retraction_gate_deg=pmin + retraction_gate * (pmax - pmin),
        mean_duration_s=profile.mean_duration_s,
    )


@stage("estimator", "piecewise_sigmoid_calibrated",  # the walker thigh calibration on
       preset={"walker_calibration_strides": 8, "walker_calibration_prior_strides": 8.0})
@stage("estimator", "piecewise_sigmoid")
class PiecewiseSigmoidEstimator(PhaseEstimator):
    name = "piecewise_sigmoid"
    segment_local = True  # stage, running min/max restart at every reset

    def __init__(
        self,
        retraction: bool = True,
        hysteresis_deg: float = 2.0,
        swing_gate: float = 0.5,
        retraction_gate: float = 0.5,
        min_retraction_deg: float = 1.0,
        model_by: str = "mode",
        # thigh offset/gain from the walker's last n strides (0: off) and the identity's weight in strides
        walker_calibration_strides: int = 0,
        walker_calibration_prior_strides: float = 4.0,
        max_gap_s: float = 0.5,  # a larger time step starts a new recording (calibration emptied)
    ):
        super().__init__(model_by=model_by)
        if walker_calibration_strides < 0 or walker_calibration_prior_strides < 0:
            raise ValueError("estimator.walker_calibration_strides and walker_calibration_prior_strides must be >= 0, "
                             f"got {walker_calibration_strides}, {walker_calibration_prior_strides}")
        self.walker_calibration_strides = int(walker_calibration_strides)
        self.walker_calibration_prior_strides = float(walker_calibration_prior_strides)
        self.max_gap_s = max_gap_s
        self.thigh_range_deg_: dict = {}
        if self.walker_calibration_strides > 0:
            self.segment_local = False  # the calibration spans the resets of a recording
        self.retraction = retraction
        self.hysteresis_deg = hysteresis_deg
        self.swing_gate = swing_gate
        self.retraction_gate = retraction_gate
        self.min_retraction_deg = min_retraction_deg

    def fit(self, profiles) -> "PiecewiseSigmoidEstimator":
        from .thigh_calibration import training_ranges

        super().fit(profiles)
        self.thigh_range_deg_ = training_ranges({k: profiles[k] for k in self.models_})
        return self

    def thigh_range(self, label):
        """The training (min, max) thigh angle of the model for ``label`` (None: unknown)."""
        return self.thigh_range_deg_.get(self.model_key(label))

    def calibrated(self, time_s, thigh_deg, reset_idx, mode_labels=None):
        """The thigh angle mapped onto the training range (the input itself when calibration is off)."""
        if self.walker_calibration_strides <= 0:
            return thigh_deg
        from .thigh_calibration import calibrate_batch

        def ref(i):
            return self.thigh_range(None if mode_labels is None else mode_labels[i])

        return calibrate_batch(time_s, thigh_deg, reset_idx, ref, self.walker_calibration_strides,
                               self.walker_calibration_prior_strides, self.max_gap_s)

    def fit_mode(self, profile: ModeProfile) -> PiecewiseModel:
        return fit_piecewise(
            profile,
            retraction=self.retraction,
            min_retraction_deg=self.min_retraction_deg,
            swing_gate=self.swing_gate,
            retraction_gate=self.retraction_gate,
        )

    # batch --------------------------------------------------------------------
    def estimate(self, time_s, thigh_deg, reset_idx, mode_labels=None) -> EstimateResult:
        """One compiled pass over the samples (``piecewise_kernel``), the streaming twin's arithmetic."""
        from .piecewise_kernel import run_piecewise

        phi = np.asarray(self.calibrated(time_s, thigh_deg, reset_idx, mode_labels), dtype=float)
        starts = reset_starts(len(phi), reset_idx)
        seg_model, names = self.segment_model_codes(mode_labels, starts)
        s_hat, stage = run_piecewise(phi, starts, seg_model, [self.models_[k] for k in names], self.hysteresis_deg, INVERSE_EPS)
        keys = np.array(names + [None], dtype=object)[:-1][seg_model].tolist()
        return EstimateResult(s_hat=s_hat, stage=stage, extra={"segment_models": keys})

    # streaming ----------------------------------------------------------------
    def online(self, mode=None) -> "OnlinePiecewiseSigmoid":
        return OnlinePiecewiseSigmoid(self, mode)


class OnlinePiecewiseSigmoid:
    """Streaming twin of ``PiecewiseSigmoidEstimator.estimate``: O(1) time and memory per sample."""

    def __init__(self, estimator: PiecewiseSigmoidEstimator, mode=None):
        self.estimator = estimator
        self.hyst = estimator.hysteresis_deg
        self._select(mode)
        self.stage = STANCE
        self.run_min = math.inf
        self.run_max = -math.inf
        self.cal = None
        self.mode = mode
        if estimator.walker_calibration_strides > 0:
            from .thigh_calibration import OnlineWalkerCalibration

            self.cal = OnlineWalkerCalibration(estimator.walker_calibration_strides,
                                               estimator.walker_calibration_prior_strides, estimator.max_gap_s)

    def _select(self, mode) -> None:
        m = self.estimator.model_for(mode)
        self.model = m
        self._sig = m.sigmoids()
        self._bounds = m.bounds()

    def reset(self, mode=None) -> None:
        if mode is not None:
            self._select(mode)
        self.stage = STANCE
        self.run_min = math.inf
        self.run_max = -math.inf

    def update(self, t_s: float, thigh_deg: float, heel_strike: bool = False, mode=None) -> tuple[float, int]:
        """Feed one sample; returns (s_hat, stage)."""
        if heel_strike:
            self.reset(mode)
            if mode is not None:
                self.mode = mode
        x = float(thigh_deg)
        if self.cal is not None:
            x = self.cal.update(t_s, x, heel_strike, self.estimator.thigh_range(self.mode))
        if x != x:  # NaN: hold the stage, no phase
            return math.nan, self.stage
        m = self.model
        if self.stage == STANCE:
            if x < self.run_min:
                self.run_min = x
            if x > self.run_min + self.hyst and x < m.swing_gate_deg:
                self.stage = SWING
                self.run_max = x
        elif self.stage == SWING:
            if x > self.run_max:
                self.run_max = x
            if m.has_retraction and x < self.run_max - self.hyst and x > m.retraction_gate_deg:
                self.stage = RETRACTION
        lo, hi = self._bounds[self.stage]
        s = self._sig[self.stage].inverse_scalar(x)
        s = lo if s < lo else hi if s > hi else s
        return s, self.stage
