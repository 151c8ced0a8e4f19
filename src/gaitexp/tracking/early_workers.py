"""The joblib launcher's loky workers started when a multirun starts (the sweep callback's
``on_multirun_start``, which Hydra calls before it instantiates the sweeper), so they import the
job stack while the driver opens the MLflow store; ``hydra/sweeper=parallel_check`` takes the
start over (:func:`take_early_start`)."""
from __future__ import annotations

import threading
from typing import Optional

from omegaconf import OmegaConf


def joblib_workers(config) -> int:
    """The joblib launcher's worker count from the multirun's config (1 for any other launcher)."""
    target = str(OmegaConf.select(config, "hydra.launcher._target_", default=""))
    if not target.endswith("JoblibLauncher"):
        return 1
    from .sweep_summary import n_workers

    return n_workers(config) or 1


_EARLY: dict = {}  # the workers' start thread of the multirun in progress, by sweep folder


def start_workers_early(config, inline_tracking: bool = True) -> None:
    """``start_workers`` for this multirun now (Hydra calls the callbacks' ``on_multirun_start``
    before it instantiates the sweeper: the store is opened meanwhile); the sweeper's ``setup``
    takes the thread over. Only with this sweeper."""
    target = str(OmegaConf.select(config, "hydra.sweeper._target_", default=""))
    if target.endswith("parallel_check.ParallelCheckSweeper"):
        _EARLY.clear()
        _EARLY[str(OmegaConf.select(config, "hydra.sweep.dir", default=""))] = start_workers(config, inline_tracking)


def start_workers(config, inline_tracking: bool = True) -> Optional[threading.Thread]:
    """With the joblib launcher on 2+ workers: start its loky workers and import the job stack
    in them (their first task: loky's memory reference) in a thread of the driver, while the
    store writer (or the driver) opens the MLflow store and creates the sweep's parent run; None
    otherwise. ``inline_tracking``: the jobs log their own runs (MLflow imported in the workers too)."""
    workers = joblib_workers(config)
    if workers < 2:
        return None
    tracking = inline_tracking and bool(OmegaConf.select(config, "tracking.enabled", default=True))

    def start() -> None:
        from joblib import delayed

        from ..engine.launcher_pool import import_job_stack, launcher_pool

        try:
            launcher_pool(workers)(delayed(import_job_stack)(tracking) for _ in range(workers))
        except Exception:  # the check meets the same problem on these workers and reports it
            pass

    thread = threading.Thread(target=start, name="gaitexp-start-workers", daemon=True)
    thread.start()
    return thread


def take_early_start(config):
    """The start thread :func:`start_workers_early` began for this multirun (None: nothing to
    start), or False when it was not called."""
    return _EARLY.pop(str(OmegaConf.select(config, "hydra.sweep.dir", default="")), False)
