"""The jobs Hydra's basic sweeper makes of a multirun's overrides (``a=1,2 b=x,y``: four jobs).

Hydra ships its basic sweeper only as ``hydra._internal.core_plugins.basic_sweeper.BasicSweeper``
(``hydra-core`` is pinned to 1.3.x for it); its expansion is used here rather than written
again, so ``gaitexp-pipeline`` and the sweep summary count exactly the jobs Hydra launches."""
from __future__ import annotations


def basic_sweep_jobs(overrides: list[str]) -> list[list[str]]:
    """Every job's override list, in the order Hydra's basic sweeper launches them."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(list(overrides))
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]


def expands_like_basic(sweeper_target: str) -> bool:
    """Whether the sweeper class ``sweeper_target`` (a config's ``hydra.sweeper._target_``) makes
    its jobs with the basic sweeper's own expansion (Hydra's ``basic`` and its subclasses that
    keep ``split_arguments``); False when it cannot be imported."""
    import importlib

    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    module, _, name = sweeper_target.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError):  # not installed, or no such class: not counted
        return False
    return isinstance(cls, type) and issubclass(cls, BasicSweeper) and cls.split_arguments is BasicSweeper.split_arguments
