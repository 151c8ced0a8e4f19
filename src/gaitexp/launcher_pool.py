"""The loky worker processes Hydra's joblib launcher runs jobs in, shared with gaitexp's own
parallel passes (compose + look-up of a pipeline's jobs, its tables and figures)."""
from __future__ import annotations


def launcher_pool(n_workers: int):
    """A joblib Parallel on the loky workers Hydra's joblib launcher uses (and reuses) for the jobs.

    Same memmapping arguments as the launcher (max_nbytes=None, mmap_mode="r"): with other
    ones loky shuts the workers down and starts new ones (~2 s each time)."""
    from joblib import Parallel

    return Parallel(n_jobs=n_workers, backend="loky", max_nbytes=None, mmap_mode="r")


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
