"""The start and end of a ``gaitexp`` / ``gaitexp-pipeline`` command: the cycle collector's pace
for a process that runs jobs, and what its process would otherwise wait for at exit."""
from __future__ import annotations

import gc

from ..engine.launcher_pool import release_workers

#: allocations between two young-generation collections in a command (CPython's default: 700)
GC_YOUNG_THRESHOLD = 20_000


def start_command() -> None:
    """Collect cycles less often in a command's process (the first threshold 700 -> 20 000).

    With the job stack imported the process tracks ~265 000 objects, and at CPython's default
    pace a full collection (~0.15-0.4 s, every object traversed) came every few jobs: 6 of them
    and ~1 s of collector time in all in a sweep of 40 tiny synthetic jobs (~12 % of the
    command's CPU), where a job composes, copies and drops a few thousand config nodes. At the
    slower pace the young objects die before a collection sees them, little reaches the old
    generation, and the same sweep spends ~0.3-0.5 s collecting (one full collection, at
    start-up; a young collection now costs more, ~15 ms, and an older-generation one up to
    ~0.1 s, but they are 4-5x fewer).
    Garbage cycles still go at the next young collection (every 20 000 allocations, a few
    times a job). Only for a process about to run the command; the Python API leaves the
    collector as it is."""
    _, older, oldest = gc.get_threshold()
    gc.set_threshold(GC_YOUNG_THRESHOLD, older, oldest)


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

    if "gaitexp.tracking.writer_client" in sys.modules:  # a spare writer no sweep took
        from ..tracking.writer_client import drop_spare

        drop_spare()

    if "gaitexp.tracking.mlflow_store" in sys.modules:
        from ..tracking.mlflow_store import checkpoint_open_stores

        checkpoint_open_stores()
    gc.freeze()
