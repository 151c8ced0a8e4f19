"""Phase estimators (batch + streaming twins); see ``base.PhaseEstimator``."""
from .base import GLOBAL, EstimateResult, PhaseEstimator

__all__ = ["GLOBAL", "EstimateResult", "PhaseEstimator"]
