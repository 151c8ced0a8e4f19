"""gaitexp: declarative experiment pipelines for thigh-angle gait-phase estimation."""
from .trial import PAPER_MODES, STEADY_MODES, TRANSITION_MODES, Trial, TrialError

__all__ = ["Trial", "TrialError", "PAPER_MODES", "STEADY_MODES", "TRANSITION_MODES"]
__version__ = "0.1.0"
