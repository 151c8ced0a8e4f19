"""``hydra/sweeper=parallel_check``: Hydra's basic sweeper, with its up-front check of every job
of a batch run on the joblib launcher's workers instead of one after another in the driver.

Hydra's basic sweeper composes every job of a batch before launching any
(``validate_batch_is_legal``), serially in the driver while the workers have not started: one
compose of gaitexp's config is ~0.14 s, so 200 jobs wait ~30 s before the first one runs. This
sweeper checks the same jobs the same way (``load_sweep_config`` of each one, the call Hydra's
check and its joblib launcher make) on the loky workers the launcher then reuses for the jobs,
split in chunks so that each chunk ships Hydra's state once. The first job (in launch order)
that cannot be composed is composed again in the driver, so the sweep stops before anything
runs with the error Hydra's basic sweeper raises for it.
With another launcher (basic, Ray, submitit) or one worker, the check is the basic sweeper's.
"""
from dataclasses import dataclass
from typing import List, Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

CHUNKS_PER_WORKER = 4  # load balance against Hydra's state shipped once per chunk (~10 ms)


@dataclass
class ParallelCheckSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.gaitexp_sweeper.parallel_check.ParallelCheckSweeper"


ConfigStore.instance().store(group="hydra/sweeper", name="parallel_check", node=ParallelCheckSweeperConf, provider="gaitexp")


def first_uncomposable(state, hydra_context, config, jobs: List[List[str]], numbers: List[int], tracking: bool) -> Optional[int]:
    """In a launcher worker: Hydra's state as the launcher sets it, the job stack imported (the
    worker's memory reference for loky's leak guard, as for the jobs that follow), then each job
    composed as Hydra's check composes it; the number of the first that fails, or None."""
    from hydra.core.singleton import Singleton

    from gaitexp.engine.launcher_pool import import_job_stack

    Singleton.set_state(state)
    import_job_stack(tracking)
    for number, overrides in zip(numbers, jobs):
        try:
            hydra_context.config_loader.load_sweep_config(master_config=config, sweep_overrides=list(overrides))
        except Exception:
            return number
    return None


def joblib_workers(config) -> int:
    """The joblib launcher's worker count from the multirun's config (1 for any other launcher)."""
    target = str(OmegaConf.select(config, "hydra.launcher._target_", default=""))
    if not target.endswith("JoblibLauncher"):
        return 1
    from gaitexp.tracking.sweep_summary import n_workers

    return n_workers(config) or 1


class ParallelCheckSweeper(BasicSweeper):
    def __init__(self, max_batch_size: Optional[int], params: Optional[dict] = None) -> None:
        super().__init__(max_batch_size=max_batch_size, params=params)

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        workers = min(joblib_workers(self.config), len(batch))
        if workers < 2:
            return super().validate_batch_is_legal(batch)
        from hydra.core.singleton import Singleton
        from joblib import delayed

        from gaitexp.engine.launcher_pool import launcher_pool

        n_chunks = min(len(batch), workers * CHUNKS_PER_WORKER)
        numbers = [list(range(i, len(batch), n_chunks)) for i in range(n_chunks)]
        tracking = bool(OmegaConf.select(self.config, "tracking.enabled", default=True))
        state = Singleton.get_state()
        failed = launcher_pool(workers)(
            delayed(first_uncomposable)(state, self.hydra_context, self.config, [batch[k] for k in ks], ks, tracking)
            for ks in numbers
        )  # fmt: skip
        failed = [k for k in failed if k is not None]
        if failed:  # the first failing job, composed here: Hydra's own error, as the basic sweeper raises it
            super().validate_batch_is_legal([batch[min(failed)]])
