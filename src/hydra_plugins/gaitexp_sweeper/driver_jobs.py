"""Hydra's basic launcher's loop and its ``run_job`` for jobs run in the driver, without two of
the config copies Hydra 1.3 makes per job.

Hydra's ``hydra.core.utils.run_job`` sets the job's Hydra config twice
(``HydraConfig.set_config``: a copy of the whole ``hydra`` node each time), once before the
job's output folder is known, so that a ``${hydra:...}`` in ``hydra.sweep.dir`` / ``subdir``
sees this job, and once after; then it deep-copies the job's whole config (``hydra`` node
included, ~5 ms for gaitexp's) to hand the task its config without the ``hydra`` node. Here:

* the first ``set_config`` is made only where the folder settings need it (an interpolation
  in them other than ``${now:...}`` and ``${hydra.<key>}``, which resolve in the config itself:
  gaitexp's ``outputs/multirun/${now:...}`` / ``${hydra.job.num}``, or any plain path);
* the task's config is an unpickled copy (~1.7 ms: dumped and loaded; a deep copy where the
  config does not pickle), as ``compose_memo`` makes each job's config.

Everything else is Hydra 1.3's ``run_job`` and ``BasicLauncher.launch`` as they are: the
callbacks, the job's logging (``hydra/job_logging``), ``hydra.output_subdir``,
``hydra.job.chdir``, ``hydra.job.env_set``, the ``JobReturn`` (its ``hydra_cfg`` a deep copy of
the job's Hydra config, as Hydra's), a failing task returned as ``FAILED``, the launcher's log
lines and logging between jobs. Measured on gaitexp's config with a task that does nothing:
~21 ms a job with Hydra's ``run_job``, ~11 ms with this one (min of 5 x 30 jobs, process time).
``tests/test_driver_jobs.py`` compares the two. Used by ``parallel_check`` when the launcher is
Hydra's basic launcher; any other launcher runs its jobs itself.
"""
from __future__ import annotations

import copy
import logging
import os
import pickle
import re
from pathlib import Path
from typing import Any, List, Sequence

from hydra import version
from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobReturn, JobRuntime, JobStatus, configure_log, env_override, filter_overrides, setup_globals
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf, open_dict, read_write

log = logging.getLogger(__name__)
# interpolations a job's folder settings may hold and still resolve without the job's HydraConfig
_IN_CONFIG = re.compile(r"\$\{(?:now:[^${}]*|hydra\.[\w.]+)\}")


def folder_needs_hydra_config(config: DictConfig) -> bool:
    """Whether ``hydra.sweep.dir`` / ``subdir`` hold an interpolation that may read the job's
    ``HydraConfig`` (``${hydra:...}``, a custom resolver, another node): then it is set before
    they are resolved, as Hydra does."""
    sweep = OmegaConf.to_container(config.hydra.sweep, resolve=False)
    return any(isinstance(v, str) and "${" in _IN_CONFIG.sub("", v) for v in (sweep.get("dir"), sweep.get("subdir")))


def copied(cfg: DictConfig) -> DictConfig:
    """A copy of ``cfg``: unpickled from its pickle (a deep copy where it does not pickle)."""
    try:
        return pickle.loads(pickle.dumps(cfg, protocol=pickle.HIGHEST_PROTOCOL))
    except Exception:
        return copy.deepcopy(cfg)


def launch(launcher: Any, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> List[JobReturn]:
    """Hydra 1.3's ``BasicLauncher.launch`` (``launcher``: the basic launcher, set up), each job
    through :func:`run_job`."""
    setup_globals()
    config, hydra_context = launcher.config, launcher.hydra_context
    configure_log(config.hydra.hydra_logging, config.hydra.verbose)
    Path(str(config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
    log.info(f"Launching {len(job_overrides)} jobs locally")
    runs: List[JobReturn] = []
    for idx, overrides in enumerate(job_overrides):
        idx = initial_job_idx + idx
        lst = " ".join(filter_overrides(overrides))
        log.info(f"\t#{idx} : {lst}")
        sweep_config = hydra_context.config_loader.load_sweep_config(config, list(overrides))
        with open_dict(sweep_config):
            sweep_config.hydra.job.id = idx
            sweep_config.hydra.job.num = idx
        runs.append(run_job(hydra_context=hydra_context, task_function=launcher.task_function, config=sweep_config))
        configure_log(config.hydra.hydra_logging, config.hydra.verbose)
    return runs


def run_job(task_function: TaskFunction, config: DictConfig, hydra_context: HydraContext) -> JobReturn:
    """``hydra.core.utils.run_job(task_function, config, "hydra.sweep.dir", "hydra.sweep.subdir",
    hydra_context)`` with the two copies left out (see module)."""
    if config.hydra.job.chdir is None and not version.base_at_least("1.2"):  # Hydra's deprecation path: its own run_job
        from hydra.core.utils import run_job as hydras_run_job

        return hydras_run_job(task_function, config, "hydra.sweep.dir", "hydra.sweep.subdir", hydra_context)
    callbacks = hydra_context.callbacks
    old_cwd = os.getcwd()
    orig_hydra_cfg = HydraConfig.instance().cfg
    if folder_needs_hydra_config(config):
        HydraConfig.instance().set_config(config)
    output_dir = os.path.join(str(OmegaConf.select(config, "hydra.sweep.dir")), str(OmegaConf.select(config, "hydra.sweep.subdir")))
    with read_write(config.hydra.runtime):
        with open_dict(config.hydra.runtime):
            config.hydra.runtime.output_dir = os.path.abspath(output_dir)
    HydraConfig.instance().set_config(config)
    _chdir = None
    try:
        ret = JobReturn()
        task_cfg = copied(config)
        with read_write(task_cfg):
            with open_dict(task_cfg):
                del task_cfg["hydra"]
        ret.cfg = task_cfg
        hydra_cfg = copy.deepcopy(HydraConfig.instance().cfg)
        assert isinstance(hydra_cfg, DictConfig)
        ret.hydra_cfg = hydra_cfg
        overrides = OmegaConf.to_container(config.hydra.overrides.task)
        assert isinstance(overrides, list)
        ret.overrides = overrides
        Path(str(output_dir)).mkdir(parents=True, exist_ok=True)
        _chdir = bool(hydra_cfg.hydra.job.chdir)  # None: False from version_base 1.2 on (before: Hydra's run_job, above)
        if _chdir:
            os.chdir(output_dir)
            ret.working_dir = output_dir
        else:
            ret.working_dir = os.getcwd()
        configure_log(config.hydra.job_logging, config.hydra.verbose)
        if config.hydra.output_subdir is not None:
            hydra_output = Path(config.hydra.runtime.output_dir) / Path(config.hydra.output_subdir)
            _save_config(task_cfg, "config.yaml", hydra_output)
            _save_config(hydra_cfg, "hydra.yaml", hydra_output)
            _save_config(config.hydra.overrides.task, "overrides.yaml", hydra_output)
        with env_override(hydra_cfg.hydra.job.env_set):
            callbacks.on_job_start(config=config, task_function=task_function)
            try:
                ret.return_value = task_function(task_cfg)
                ret.status = JobStatus.COMPLETED
            except Exception as e:
                ret.return_value = e
                ret.status = JobStatus.FAILED
        ret.task_name = JobRuntime.instance().get("name")
        _flush_loggers()
        callbacks.on_job_end(config=config, job_return=ret)
        return ret
    finally:
        HydraConfig.instance().cfg = orig_hydra_cfg
        if _chdir:
            os.chdir(old_cwd)


def _save_config(cfg: Any, filename: str, output_dir: Path) -> None:
    output_dir.mkdir(parents=True, exist_ok=True)
    with open(str(output_dir / filename), "w", encoding="utf-8") as file:
        file.write(OmegaConf.to_yaml(cfg))


def _flush_loggers() -> None:
    """Every handler of every logger flushed (Hydra's run_job does so before ``on_job_end``)."""
    loggers = [logging.getLogger(), *(lg for lg in logging.Logger.manager.loggerDict.values() if isinstance(lg, logging.Logger))]
    for handler in {h for lg in loggers for h in lg.handlers}:
        try:
            handler.flush()
        except Exception:
            pass
