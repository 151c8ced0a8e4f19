"""Schema of the top-level config: one node per stage plus seed and run naming."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from omegaconf import MISSING


@dataclass
class FiguresConf:
    enabled: bool = True
    n_cycles: int = 6  # cycles shown in the phase-vs-truth figure
    dpi: int = 110


@dataclass
class CacheConf:
    prepared: bool = True  # reuse loaded + segmented data across jobs (gaitexp.engine.prepared_cache)
    dir: str = "outputs/cache"


@dataclass
class RootConf:
    seed: int = 0
    name: str = "gaitexp"  # MLflow experiment name
    dataset: Any = MISSING
    segmentation: Any = MISSING
    estimator: Any = MISSING
    smoother: Any = MISSING
    controller: Any = MISSING
    plant: Any = MISSING
    evaluation: Any = MISSING
    tracking: Any = MISSING
    figures: FiguresConf = field(default_factory=FiguresConf)
    cache: CacheConf = field(default_factory=CacheConf)
    model_by: Optional[str] = None  # mode | global: sets estimator/smoother/controller.model_by at once


def register_root(cs) -> None:
    cs.store(name="base_config", node=RootConf)
