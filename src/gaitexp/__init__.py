"""gaitexp: declarative experiment pipelines for thigh-angle gait-phase estimation.

Python API (see docs/python_api.md)::

    import gaitexp
    r = gaitexp.run(["estimator=atan2_dot"])     # the CLI job; r.traces, r.metrics, r.summary, r.models
    cfg = gaitexp.compose(["smoother=none"])     # the typed config the CLI composes
    r = gaitexp.evaluate(estimator, smoother, trials, protocol="loso")   # on objects built in Python
"""
import os

# NumPy asks Linux for transparent huge pages (madvise) for arrays of >= 4 MB. On VMs whose
# host backs guest memory lazily a fresh huge page costs far more to touch than small pages: a
# 12 M-sample job took 23.0 s with them and 15.8 s without (docs/results/cost_per_sample.md).
# Off unless the user set it; NumPy reads it at its import, so this applies when gaitexp is
# imported first (the commands, their sweep workers). ``NUMPY_MADVISE_HUGEPAGE=1`` keeps them.
os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")

from .trials.trial import PAPER_MODES, STEADY_MODES, TRANSITION_MODES, Trial, TrialError

__all__ = [
    "Trial", "TrialError", "PAPER_MODES", "STEADY_MODES", "TRANSITION_MODES",
    "run", "compose", "evaluate", "build_profiles", "PhaseTracker", "JobResult",
]  # fmt: skip
__version__ = "0.1.0"

_LAZY = {
    "run": ("entry.api", "run"), "compose": ("entry.api", "compose"), "evaluate": ("entry.api", "evaluate"),
    "build_profiles": ("trials.profiles", "build_profiles"), "PhaseTracker": ("streaming", "PhaseTracker"),
    "JobResult": ("engine.job", "JobResult"),
}  # fmt: skip


def __getattr__(name: str):
    """The API is imported on first use, so ``import gaitexp`` stays cheap."""
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attr)
    raise AttributeError(f"module 'gaitexp' has no attribute {name!r}")
