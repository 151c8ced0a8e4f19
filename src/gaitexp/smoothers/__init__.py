"""Phase smoothers: the estimated phase stream in, smoothed phase and phase rate out."""
from .base import PhaseSmoother, SmoothResult

__all__ = ["PhaseSmoother", "SmoothResult"]
