"""``hydra/sweeper=quick_check``: Hydra's basic sweeper without the serial pre-composition.

Hydra 1.3's basic sweeper composes the config of *every* job in the driver before it
launches any ("validate_batch_is_legal"), one after another: ~0.2-2 s per job for gaitexp's
config tree, during which all workers idle (200 jobs: minutes). The launcher composes each
job again in its worker anyway. This sweeper composes only the first job of each batch up
front (catches a typo in a group or key, which all jobs share) and leaves the rest to the
workers, in parallel. Trade-off: a bad override *value* in one job (e.g. a wrong type in a
sweep list) surfaces when that job is launched and aborts the sweep there instead of before
it starts; a resume then runs what is missing.

    gaitexp -m seed=range(200) hydra/sweeper=quick_check hydra/launcher=joblib
    hydra.sweeper.check=all   # compose every job up front, exactly like hydra/sweeper=basic
"""

from dataclasses import dataclass
from typing import Optional, Sequence

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper, BasicSweeperConf
from hydra.core.config_store import ConfigStore


@dataclass
class QuickCheckBasicSweeperConf(BasicSweeperConf):
    _target_: str = "hydra_plugins.gaitexp_sweeper.quick_check.QuickCheckBasicSweeper"
    check: str = "first"  # first | all: which jobs of a batch the driver composes before launching


ConfigStore.instance().store(group="hydra/sweeper", name="quick_check", node=QuickCheckBasicSweeperConf, provider="gaitexp")


class QuickCheckBasicSweeper(BasicSweeper):
    def __init__(self, max_batch_size: Optional[int], params: Optional[dict] = None, check: str = "first") -> None:
        if check not in ("first", "all"):
            raise ValueError(f"hydra.sweeper.check={check!r}: want 'first' or 'all'")
        super().__init__(max_batch_size=max_batch_size, params=params)
        self.check = check

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        super().validate_batch_is_legal(batch if self.check == "all" else batch[:1])
