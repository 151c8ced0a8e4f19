"""gaitexp: declarative experiment pipelines for thigh-angle gait-phase estimation.

Python API (see docs/python_api.md)::

    import gaitexp
    r = gaitexp.run(["estimator=atan2_dot"])     # the CLI job; r.traces, r.metrics, r.summary, r.models
    cfg = gaitexp.compose(["smoother=none"])     # the typed config the CLI composes
    r = gaitexp.evaluate(estimator, smoother, trials, protocol="loso")   # on objects built in Python
"""
from .trial import PAPER_MODES, STEADY_MODES, TRANSITION_MODES, Trial, TrialError

__all__ = [
    "Trial", "TrialError", "PAPER_MODES", "STEADY_MODES", "TRANSITION_MODES",
    "run", "compose", "evaluate", "build_profiles", "PhaseTracker", "JobResult",
]  # fmt: skip
__version__ = "0.1.0"

_LAZY = {
    "run": ("api", "run"), "compose": ("api", "compose"), "evaluate": ("api", "evaluate"),
    "build_profiles": ("profiles", "build_profiles"), "PhaseTracker": ("streaming", "PhaseTracker"),
    "JobResult": ("job", "JobResult"),
}  # fmt: skip


def __getattr__(name: str):
    """The API is imported on first use, so ``import gaitexp`` stays cheap."""
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attr)
    raise AttributeError(f"module 'gaitexp' has no attribute {name!r}")
