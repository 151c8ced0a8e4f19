"""Hydra callback: a multirun is one MLflow parent run; each job becomes its child.

At the end of every multirun the sweep summary (finished / failed / skipped / lost jobs,
wall time, per-job overhead) is printed, written to ``sweep_summary.{txt,json}`` in the
sweep folder and logged to the parent run (metrics ``sweep.*`` + the two files). The
parent ends FINISHED when every job finished or was skipped, FAILED otherwise.

The parent run reads like the sweep's results table: named by the sweep's axes, params =
the axes (``estimator`` = ``atan2_int,atan2_dot``) and the fixed overrides, start = the
sweep's start; its description is the table of children, best first (updated as children
finish, complete at the end, incl. the earlier runs a resumed sweep skipped), with the
same table as CSV / Markdown and a comparison figure as artifacts (no figure with
``figures.enabled=false``, which turns every figure of the sweep off). The varying keys are
written to ``gaitexp_sweep_axes.json`` in the sweep folder, where each job reads them to
name its run (``run_names.py``).

Hydra 1.3 has no "multirun failed" hook: when a launcher raises (a killed joblib worker
surfaces as ``TerminatedWorkerError``) or the user presses Ctrl-C, ``on_multirun_end`` is
never called. ``gaitexp.entry.app.main`` then calls ``abort_active_sweep()``, which writes the
summary of what did finish and ends the parent KILLED. ``last_summary()`` gives the app
the outcome for its exit code.
"""
from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

from hydra.experimental.callback import Callback
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from .run_names import job_list_axes, sweep_axes, write_sweep_axes
from .sweep_summary import SUMMARY_JSON, SUMMARY_TXT, SweepSummary, read_job_records, summarise

log = logging.getLogger(__name__)

_ACTIVE: dict = {}  # the multirun in progress in this (driver) process
_LAST: dict = {}


def _process_start() -> float:
    """When this (driver) process started, Unix seconds: the sweep's true start."""
    try:
        import psutil

        return float(psutil.Process().create_time())
    except Exception:
        return time.time()


def last_summary() -> SweepSummary | None:
    """Summary of the last multirun this process ran (None if none)."""
    return _LAST.get("summary")


def _finish(config: DictConfig, interrupted: bool) -> SweepSummary:
    from . import writer_client

    sweep_dir = Path(config.hydra.sweep.dir)
    writer = writer_client.active(sweep_dir)
    if writer is None:
        return _summarise(config, interrupted, instantiate(config.tracking))
    try:
        writer.drain()  # every job's run and record written
        return _summarise(config, interrupted, writer.tracker())
    finally:
        writer_client.stop(sweep_dir)


def _summarise(config: DictConfig, interrupted: bool, tracker) -> SweepSummary:
    sweep_dir = Path(config.hydra.sweep.dir)
    parent = tracker.parent_of(sweep_dir)
    wall_s = time.perf_counter() - _ACTIVE.get("t0", time.perf_counter())
    recs = read_job_records(sweep_dir)
    summary = summarise(sweep_dir, config, wall_s, parent_run_id=parent, interrupted=interrupted, records=recs)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    if parent:  # the results table first: the same read of the children gives the summary's counts
        try:
            skipped = {r["run_id"] for r in recs if r.get("status") == "skipped" and r.get("run_id")}
            extra = tuple(r["run_id"] for r in recs if r.get("run_id"))
            figure = bool(OmegaConf.select(config, "figures.enabled", default=True))  # figures.enabled=false: none drawn
            summary.store_children = tracker.refresh_parent(
                parent, extra, final=True, out_dir=sweep_dir, skipped_ids=skipped, figure=figure
            ).children
        except Exception as exc:
            log.error("sweep summary: cannot write the results table of parent run %s: %s", parent, exc)
            try:
                summary.store_children = tracker.children(parent)
            except Exception as exc2:  # the summary must survive a store problem
                log.warning("sweep summary: cannot count the parent's child runs: %s", exc2)
    (sweep_dir / SUMMARY_TXT).write_text(summary.table() + "\n")
    (sweep_dir / SUMMARY_JSON).write_text(summary.to_json())
    print(summary.table(), file=sys.stderr if not summary.ok else sys.stdout, flush=True)
    status = "KILLED" if interrupted else ("FINISHED" if summary.failed == 0 and summary.lost == 0 else "FAILED")
    try:
        tracker.end_parent(
            sweep_dir, status=status, metrics=summary.metrics(),
            artifacts=(sweep_dir / SUMMARY_TXT, sweep_dir / SUMMARY_JSON),
        )  # fmt: skip
    except Exception as exc:
        log.error("sweep summary: cannot close the mlflow parent run %s: %s", parent, exc)
    link = tracker.experiment_link() if parent else None
    if link:
        print(f"mlflow ui: {link}", flush=True)
    _LAST["summary"] = summary
    _ACTIVE.clear()
    return summary


class MlflowSweepCallback(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        _LAST.clear()
        _ACTIVE.update({"t0": time.perf_counter(), "config": config})
        from . import run_spool, writer_client

        # first: the writer is forked from a process with no other thread (MLflow's import and store: there)
        writer = writer_client.start(config) if writer_client.wanted(config) else None
        if writer is None:  # a writer the command forked at its start, not needed by this multirun
            writer_client.drop_spare()
        sweep_dir = Path(config.hydra.sweep.dir)
        if writer is None:  # a spool an earlier sweep here left: not this sweep's, its workers log themselves
            run_spool.remove_owner(sweep_dir)
        try:  # joblib workers start and import the job stack (MLflow only without a writer) while the store opens
            from .early_workers import start_workers_early

            start_workers_early(config, inline_tracking=writer is None)
        except Exception as exc:  # the sweeper starts them itself
            log.debug("workers not started early: %s", exc)
        tracker = None if writer else instantiate(config.tracking)
        overrides = " ".join(config.hydra.overrides.task)
        axes = {"varying": [], "swept": {}, "fixed": {}}
        try:
            params = OmegaConf.select(config, "hydra.sweeper.params", default=None) or {}
            jobs_file = OmegaConf.select(config, "hydra.sweeper.jobs_file", default=None)
            if jobs_file:  # hydra/sweeper=job_list: the command line's overrides + each listed job's (last: it wins)
                from .sweep_expansion import read_jobs

                common = list(config.hydra.overrides.task)
                axes = job_list_axes([common + j for j in read_jobs(jobs_file)])
            else:
                axes = sweep_axes(list(config.hydra.overrides.task), dict(params))
        except Exception as exc:  # an unusual sweeper: jobs then name their runs by all their overrides
            log.warning("could not read the sweep's axes: %s", exc)
        write_sweep_axes(sweep_dir, axes)
        name = "sweep: " + (" × ".join(axes["varying"]) or "one job")
        if axes.get("varying_by_name"):  # jobs of several experiments (gaitexp-pipeline run all)
            name = f"sweep of {len(axes['varying_by_name'])} experiments: " + ", ".join(axes["varying_by_name"])
        parent_args = dict(params={**axes["fixed"], **axes["swept"]}, start_time=_process_start(), name=name)
        if writer is not None:  # both in the writer, while this process composes the jobs
            writer.call("reap_stale", wait=False)
            writer.start_parent(sweep_dir, {"gaitexp.overrides": overrides}, **parent_args)
            if writer_client.uses_spool(config):  # the joblib workers' runs: through the spool
                writer.open_spool(sweep_dir)
            if bool(OmegaConf.select(config, "figures.enabled", default=True)):  # the end's comparison figure
                writer.send({"op": "import", "modules": ["matplotlib.figure", "matplotlib.backends.backend_agg"]}, wait=False)
            log.info("sweep %s: mlflow store and parent run in the store writer (pid %s, %s)", sweep_dir, writer.proc.pid,
                     writer.kind)  # fmt: skip
            return
        try:
            reaped = tracker.reap_stale()
            if reaped:
                log.info("marked %d stale RUNNING run(s) of dead processes KILLED", reaped)
        except Exception as exc:
            log.warning("could not check for stale runs: %s", exc)
        self.parent_id = tracker.start_parent(sweep_dir, {"gaitexp.overrides": overrides}, **parent_args)
        log.info("sweep %s: mlflow parent run %s", sweep_dir, self.parent_id)

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        _finish(config, interrupted=False)


def abort_active_sweep() -> SweepSummary | None:
    """Summarise and close the multirun in progress after its launcher raised (None if none)."""
    config = _ACTIVE.get("config")
    if config is None:
        return None
    try:
        return _finish(config, interrupted=True)
    except Exception as exc:
        log.error("could not summarise the interrupted sweep: %s", exc)
        return None
