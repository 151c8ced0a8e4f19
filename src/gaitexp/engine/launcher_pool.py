"""The loky worker processes Hydra's joblib launcher runs jobs in, shared with gaitexp's own
parallel passes (compose + look-up of a pipeline's jobs, its tables and figures)."""
from __future__ import annotations


def launcher_pool(n_workers: int):
    """A joblib Parallel on the loky workers Hydra's joblib launcher uses (and reuses) for the jobs.

    Same memmapping arguments as the launcher (max_nbytes=None, mmap_mode="r"): with other
    ones loky shuts the workers down and starts new ones (~2 s each time)."""
    from joblib import Parallel

    return Parallel(n_jobs=n_workers, backend="loky", max_nbytes=None, mmap_mode="r")


def import_job_stack(tracking: bool) -> None:
    """Import, in a pool worker about to run jobs, the modules a job imports (MLflow's store
    when ``tracking``).

    loky takes a worker's memory after its first task as the reference and replaces a
    worker that has grown 300 MB beyond it (its leak guard, with psutil installed). When
    the first task is a light one -- composing a job's config, 230 MB -- the jobs that follow
    (480-580 MB: the job modules, MLflow's SQLAlchemy store, the Numba kernels) trip it, and
    the new worker imports everything again (~4 s of CPU each). With these imports in the
    first task the reference is ~360 MB; with Numba's compiler started too (a process's first
    compiled call: ~45 MB and ~0.2 s, which the worker's first job would pay) ~50 MB more,
    which a worker's jobs and the pipelines' tables and figures after them stay within (they
    had ended at 626-688 MB, `docs/results/cost_per_sample.md`). Nothing is opened; the one
    call is a loading kernel on three samples."""
    import importlib

    modules = ["gaitexp.engine.job", "gaitexp.tracking.job_folder", "gaitexp.tracking.job_runner", "pyarrow.parquet",
               "matplotlib.figure", "matplotlib.backends.backend_agg"]  # fmt: skip
    if tracking:
        modules += ["mlflow.tracking", "mlflow.store.tracking.sqlalchemy_store"]
    for name in modules:
        importlib.import_module(name)
    import numpy as np

    from ..datasets.repair_kernels import steps_within

    steps_within(np.zeros(3), 1, 0.0)  # the types the spike repair calls it with: its cached machine code


def release_workers() -> None:
    """Terminate the idle loky workers at the end of a command instead of waiting for them.

    At interpreter exit loky joins its workers, and each one's own interpreter shutdown takes
    ~1.5-2 s with gaitexp's imports (MLflow, Numba, pandas, matplotlib): 2+ s at the end of
    every ``gaitexp -m`` / ``gaitexp-pipeline run``. Called once the command's jobs are done and
    their results collected, so nothing is lost; no executor, no effect."""
    import sys

    if "joblib.externals.loky.reusable_executor" not in sys.modules:
        return  # joblib (and its loky pool) never imported here
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor(reuse=True).shutdown(wait=False, kill_workers=True)
