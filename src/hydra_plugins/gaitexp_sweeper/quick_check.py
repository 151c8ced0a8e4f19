"""``hydra/sweeper=quick_check``: Hydra's basic sweeper composing only the first job of each
batch in the driver before launching it.

Hydra's basic sweeper composes every job of a batch in the driver (``validate_batch_is_legal``)
before any is launched, one after another while the workers idle, and each job is composed
again in the worker that runs it (~0.2 s per compose for gaitexp's config tree on an idle
2-core machine). For a sweep of hundreds of jobs the up-front check alone takes minutes; with
``quick_check`` a bad value in a later job fails that job when it is launched (reported
``failed`` in the sweep summary) instead of stopping the sweep before it starts. A missing
group entry in the first job is still caught before anything runs. The default sweeper,
``parallel_check``, checks every job, on the launcher's workers.
"""
from dataclasses import dataclass
from typing import Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf
from hydra.core.config_store import ConfigStore

from .compose_memo import memoised


@dataclass
class QuickCheckSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.gaitexp_sweeper.quick_check.QuickCheckSweeper"


ConfigStore.instance().store(group="hydra/sweeper", name="quick_check", node=QuickCheckSweeperConf, provider="gaitexp")


class QuickCheckSweeper(BasicSweeper):
    def __init__(self, max_batch_size: Optional[int], params: Optional[dict] = None) -> None:
        super().__init__(max_batch_size=max_batch_size, params=params)

    def setup(self, *, hydra_context, task_function, config) -> None:
        super().setup(hydra_context=memoised(hydra_context), task_function=task_function, config=config)

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        super().validate_batch_is_legal(batch[:1])
