"""Phase estimators (batch + streaming twins); see ``base.PhaseEstimator`` and ``gaitexp.engine.contracts``."""
from .adaptive_oscillator import AdaptiveOscillatorEstimator
from .atan2 import Atan2Estimator
from .base import GLOBAL, EstimateResult, PhaseEstimator
from .piecewise_online import PiecewiseOnlineEstimator
from .phase_hmm import PhaseHmmEstimator
from .piecewise_sigmoid import PiecewiseSigmoidEstimator
from .time_based import TimeBasedEstimator

__all__ = [
    "GLOBAL", "EstimateResult", "PhaseEstimator", "PiecewiseSigmoidEstimator", "Atan2Estimator",
    "TimeBasedEstimator", "AdaptiveOscillatorEstimator", "PiecewiseOnlineEstimator",
    "PhaseHmmEstimator",
]  # fmt: skip
