"""``hydra/sweeper=cached_basic`` (gaitexp's default): Hydra's basic sweeper, composing fast.

Hydra 1.3 composes every job from scratch, twice: once in the driver before anything is
launched (the basic sweeper's ``validate_batch_is_legal``, one job after another while all
workers idle) and again in the worker that runs it. For gaitexp's config tree that is
~0.2 s per compose, more than a small job computes. This sweeper hands the launcher (any
launcher: basic, joblib, Ray, submitit) a ``CachingConfigLoader``
(``gaitexp/tracking/compose_cache.py``): the defaults list of each distinct set of group
choices is merged once per process and each job's value overrides are applied to a copy,
~15 ms per job, with a result equal to Hydra's own compose (``tests/test_compose_cache.py``).

    hydra.sweeper.compose_cache=false   # Hydra's own compose for every job
    hydra.sweeper.check=first           # the driver composes only the first job of each batch
                                        # (``hydra/sweeper=quick_check``): a bad override value
                                        # in a later job then aborts the sweep when it is
                                        # launched instead of before the sweep starts
"""

from dataclasses import dataclass
from typing import Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf
from hydra.core.config_store import ConfigStore
from hydra.types import HydraContext


@dataclass
class CachedBasicSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.gaitexp_sweeper.cached_basic.CachedBasicSweeper"
    check: str = "all"  # all | first: which jobs of a batch the driver composes before launching
    compose_cache: bool = True


@dataclass
class QuickCheckSweeperConf(CachedBasicSweeperConf):
    check: str = "first"


ConfigStore.instance().store(group="hydra/sweeper", name="cached_basic", node=CachedBasicSweeperConf, provider="gaitexp")
ConfigStore.instance().store(group="hydra/sweeper", name="quick_check", node=QuickCheckSweeperConf, provider="gaitexp")


class CachedBasicSweeper(BasicSweeper):
    def __init__(
        self, max_batch_size: Optional[int], params: Optional[dict] = None, check: str = "all", compose_cache: bool = True
    ) -> None:
        if check not in ("first", "all"):
            raise ValueError(f"hydra.sweeper.check={check!r}: want 'first' or 'all'")
        super().__init__(max_batch_size=max_batch_size, params=params)
        self.check = check
        self.compose_cache = compose_cache

    def setup(self, *, hydra_context: HydraContext, task_function, config) -> None:
        if self.compose_cache:
            from gaitexp.tracking.compose_cache import CachingConfigLoader

            loader = CachingConfigLoader.wrap(hydra_context.config_loader)
            hydra_context = HydraContext(config_loader=loader, callbacks=hydra_context.callbacks)
        super().setup(hydra_context=hydra_context, task_function=task_function, config=config)

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        super().validate_batch_is_legal(batch if self.check == "all" else batch[:1])
