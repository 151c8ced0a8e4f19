"""The job's stages, built from its composed config; every fold fits fresh copies of them."""
from __future__ import annotations

import copy
from dataclasses import dataclass

from hydra.utils import instantiate


@dataclass
class Stages:
    """Unfitted stages of a job; ``fresh(name)`` gives a new, unfitted copy for each fold."""

    estimator: object
    smoother: object
    controller: object
    plant: object

    def fresh(self, name: str):
        return copy.deepcopy(getattr(self, name))


def apply_model_by(cfg) -> None:
    """Top-level ``model_by`` (if set) overrides estimator/smoother/controller ``model_by``."""
    value = cfg.get("model_by") if hasattr(cfg, "get") else None
    if value is None:
        return
    for group in ("estimator", "smoother", "controller"):
        node = cfg.get(group)
        if node is not None and "model_by" in node:
            node.model_by = value


def build_stages(cfg) -> Stages:
    """The estimator, smoother, controller and plant of ``cfg`` (its top-level ``model_by`` applied first)."""
    apply_model_by(cfg)
    return Stages(instantiate(cfg.estimator), instantiate(cfg.smoother), instantiate(cfg.controller), instantiate(cfg.plant))
