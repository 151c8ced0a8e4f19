"""Hydra callback: a multirun is one MLflow parent run; each job becomes its child."""
from __future__ import annotations

import logging
from pathlib import Path

from hydra.experimental.callback import Callback
from hydra.utils import instantiate
from omegaconf import DictConfig

log = logging.getLogger(__name__)


class MlflowSweepCallback(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        tracker = instantiate(config.tracking)
        sweep_dir = Path(config.hydra.sweep.dir)
        overrides = " ".join(config.hydra.overrides.task)
        self.parent_id = tracker.start_parent(sweep_dir, {"gaitexp.overrides": overrides})
        log.info("sweep %s: mlflow parent run %s", sweep_dir, self.parent_id)

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        tracker = instantiate(config.tracking)
        tracker.end_parent(Path(config.hydra.sweep.dir))
