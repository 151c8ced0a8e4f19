"""Evaluation: metrics and protocols (which cycles fit, which are scored)."""
from .continuous import Continuous
from .metrics import compute_metrics
from .protocols import EvaluationProtocol, InSample, LeaveOneSubjectOut

__all__ = ["EvaluationProtocol", "InSample", "LeaveOneSubjectOut", "Continuous", "compute_metrics"]
