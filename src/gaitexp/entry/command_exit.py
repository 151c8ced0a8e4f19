"""The end of a ``gaitexp`` / ``gaitexp-pipeline`` command: what its process would otherwise wait for."""
from __future__ import annotations

import gc

from ..engine.launcher_pool import release_workers


def end_command() -> None:
    """Let the idle launcher workers go and freeze the objects the cycle collector tracks.

    At exit the interpreter tears its modules down and runs the cycle collector over every
    object still alive (MLflow, SQLAlchemy, pandas, Numba, Hydra): ~0.9 s at the end of one
    ``gaitexp`` job (4.9 -> 4.0 s). Nothing needs collecting then: logging, MLflow and the
    workers are closed by their own exit handlers, which still run, and gaitexp closes the
    files it writes. Only for a process about to exit (``gc.freeze``: frozen objects are never
    collected); the Python API does not call it. A SQLite store in write-ahead-log mode gets its
    log moved into ``mlflow.db`` first (the exit does not close the connections that would)."""
    release_workers()
    import sys

    if "gaitexp.tracking.mlflow_store" in sys.modules:
        from ..tracking.mlflow_store import checkpoint_open_stores

        checkpoint_open_stores()
    gc.freeze()
