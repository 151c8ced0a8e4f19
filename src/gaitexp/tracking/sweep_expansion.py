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


def read_jobs(jobs_file) -> list[list[str]]:
    """The override list of every job in ``jobs_file`` (a YAML list of lists of strings:
    ``hydra/sweeper=job_list``'s ``hydra.sweeper.jobs_file``)."""
    from pathlib import Path

    import yaml
    from hydra.errors import HydraException

    if not jobs_file:
        raise HydraException("hydra/sweeper=job_list needs hydra.sweeper.jobs_file=<YAML list of override lists>")
    path = Path(str(jobs_file))
    try:
        jobs = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise HydraException(f"hydra.sweeper.jobs_file={path}: cannot read it ({exc})") from exc
    if not isinstance(jobs, list) or not all(isinstance(j, list) and all(isinstance(o, str) for o in j) for j in jobs):
        raise HydraException(f"hydra.sweeper.jobs_file={path}: expected a list of override lists (strings)")
    return jobs
