"""The `gaitexp` command: a Hydra app running one job (or a multirun sweep of jobs).

Outputs of every job, in its Hydra output folder: ``traces.parquet``, ``metrics.parquet``,
``summary.json``, ``config.yaml`` (composed, resolved), ``gaitexp_job.json`` (its overrides,
status, timings) and PNG figures (Hydra's ``.hydra/`` with ``hydra.output_subdir=.hydra``); the
same files are logged to MLflow as one run (a child of the sweep's parent run).
"""
from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from ..schemas import register_all
from ..schemas.conf_tree import conf_dir

log = logging.getLogger("gaitexp")


def group_listing() -> str:
    """`gaitexp --help` body: every config group with its entries (schemas hidden)."""
    root = conf_dir()
    groups: dict[str, list[str]] = {}
    for f in sorted(root.rglob("*.yaml")):
        group = f.parent.relative_to(root).as_posix()
        if group != ".":
            groups.setdefault(group, []).append(f.stem)
    names = {"experiment": "+experiment (bundles)", "hydra/launcher": "hydra/launcher (gaitexp's own; also joblib, ...)"}
    return "\n".join(f"  {names.get(g, g)}: {', '.join(e)}" for g, e in sorted(groups.items()))


def _register_resolvers() -> None:
    if not OmegaConf.has_resolver("gaitexp_groups"):
        OmegaConf.register_new_resolver("gaitexp_groups", lambda: group_listing())


def _job_context() -> dict:
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    return {
        "output_dir": Path(hc.runtime.output_dir),
        "sweep_dir": Path(hc.sweep.dir) if multirun else None,
        "overrides": " ".join(hc.overrides.task),
        "task_overrides": list(hc.overrides.task),  # what .hydra/overrides.yaml holds (hydra.output_subdir)
        "job_num": hc.job.num if multirun else 0,
        "multirun": multirun,
    }


def task(cfg: DictConfig) -> float:
    """One job; tracking, resume and failure isolation live in ``tracking/job_runner.py``."""
    from ..tracking.job_runner import tracked_job

    return tracked_job(cfg, _job_context())


def run_cli(argv: list[str]):
    """``gaitexp ARGV`` in this process (the shell command's code path); returns the multirun's
    ``SweepSummary`` (None for a single run). Raises ``SystemExit`` where the command would exit."""
    from hydra.core.global_hydra import GlobalHydra

    from ..tracking.callbacks import abort_active_sweep, last_summary

    register_all()
    _register_resolvers()
    app = hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(task)
    saved = sys.argv
    sys.argv = ["gaitexp", *argv]
    try:
        if GlobalHydra.instance().is_initialized():
            GlobalHydra.instance().clear()
        app()
    except SystemExit:
        if abort_active_sweep() is not None:  # a launcher raised mid-multirun
            raise SystemExit(1) from None
        raise
    except BaseException:  # not reported by hydra (HYDRA_FULL_ERROR=1, Ctrl-C, start-up errors)
        import traceback

        traceback.print_exc()
        abort_active_sweep()
        raise SystemExit(1) from None
    finally:
        sys.argv = saved
        GlobalHydra.instance().clear()
    return last_summary()


def main() -> None:
    """The ``gaitexp`` command (a process that exits afterwards; in Python use :func:`run_cli`)."""
    from .command_exit import end_command, start_command

    start_command()  # the cycle collector's pace for a process that runs jobs
    from ..tracking import writer_client

    if writer_client.may_use_writer(sys.argv[1:]):  # MLflow imported in the sweep's writer while Hydra starts
        writer_client.fork_spare()
    try:
        summary = run_cli(sys.argv[1:])
    finally:
        end_command()  # idle joblib workers let go, no cycle collection over every object at exit
    if summary is not None and not summary.ok:
        print(f"gaitexp: sweep incomplete: {summary.failed} failed, {summary.lost} lost job(s)", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
