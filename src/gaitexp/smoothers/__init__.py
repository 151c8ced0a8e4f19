"""Phase smoothers: the estimated phase stream in, smoothed phase and phase rate out."""
from .base import PhaseSmoother, SmoothResult
from .kalman import KalmanSmoother
from .kalman_adaptive import AdaptiveKalmanSmoother
from .none import NoSmoother

__all__ = ["PhaseSmoother", "SmoothResult", "KalmanSmoother", "AdaptiveKalmanSmoother", "NoSmoother"]
