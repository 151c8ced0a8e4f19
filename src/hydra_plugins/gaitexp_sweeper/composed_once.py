"""A Hydra ``ConfigLoader`` that hands Hydra's basic launcher the config its sweeper's check
has just composed for the same job, instead of composing it a second time.

Hydra's basic sweeper composes every job of a batch before it launches any (its check), and
the basic launcher, in the same process, composes each one again before it runs it
(``load_sweep_config``, ~0.14 s each for gaitexp's config). The check's result is otherwise
thrown away, and the launcher's compose of the same master config and overrides is the same
call, so the first result is kept for the launcher and handed over once (then forgotten).
Every other call goes to Hydra's own loader. Only for the basic launcher: a launcher that
ships its Hydra context to other processes composes there from overrides.
"""
from __future__ import annotations

from typing import Dict, List, Tuple

from hydra.core.config_loader import ConfigLoader
from omegaconf import DictConfig

from .delegating_loader import DelegatingLoader

MAX_KEPT = 512  # composed configs held at a time (~0.3 MB each); the rest the launcher composes


class ComposedOnce(DelegatingLoader):
    def __init__(self, loader: ConfigLoader) -> None:
        super().__init__(loader)
        self.kept: Dict[Tuple[int, Tuple[str, ...]], DictConfig] = {}

    def compose_for_launch(self, master_config: DictConfig, sweep_overrides: List[str]) -> DictConfig:
        """``load_sweep_config`` as Hydra's check calls it; the result also kept for the launcher."""
        cfg = self.loader.load_sweep_config(master_config, list(sweep_overrides))
        if len(self.kept) < MAX_KEPT:
            self.kept[(id(master_config), tuple(sweep_overrides))] = cfg
        return cfg

    def load_sweep_config(self, master_config: DictConfig, sweep_overrides: List[str]) -> DictConfig:
        kept = self.kept.pop((id(master_config), tuple(sweep_overrides)), None)
        return kept if kept is not None else self.loader.load_sweep_config(master_config, sweep_overrides)
