"""One tracked job: resume check, computation, outputs, MLflow run, outcome record.

``tracked_job`` is what the Hydra task function runs. Per job, in order:

1. config hash of the composed config (``config_hash.py``); in a multirun with
   ``tracking.resume=true``, a FINISHED run with the same hash in the experiment means the
   job is *skipped* (logged "skipped (already finished: <run id>)", no new run);
2. the computation and the output files;
3. one MLflow run (FINISHED with metrics, or FAILED with the error as tag
   ``gaitexp.error`` and artifact ``error.txt``); in a resumable multirun deduplicated by
   hash under the store lock (a concurrent job with the same config finished first). A
   single run, or a multirun with ``tracking.resume=false``, always logs a new run: the user
   asked for it, e.g. after changing code the hash does not see;
4. ``gaitexp_job.json`` in the job folder (status, run id, hash, timings, sigmoid fits made
   and reused from an identical fit earlier in the worker) for the summary.

In a multirun a failing job does not raise (Hydra 1.3's sweepers re-raise the first failed
job after the batch and skip ``on_multirun_end``): it returns NaN, and the sweep summary
and the ``gaitexp`` exit code report it. A single run re-raises as usual.
"""
from __future__ import annotations

import logging
import os
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from . import faults, writer_client
from .config_hash import code_version, config_hash, input_fingerprints
from .freed_memory import release_freed_memory
from .mlflow_store import flatten
from .store_writer import POOLED_KEY, answer
from .run_names import current_job_name, hydra_choices, job_name, stage_params
from .sweep_summary import write_job_status
from .termination import JobTerminated, TerminationGuard, sigterm_fails_the_job

log = logging.getLogger("gaitexp")
POOLED_CIRC_KEY = "s_tilde.rmse_circ.all"
OUTPUT_DIR_TAG = "gaitexp.output_dir"  # the job folder a run's files were written to
CODE_TAG = "gaitexp.code_version"
JOB_PID_TAG = "gaitexp.job_pid"


@dataclass
class JobOutcome:
    """What one job left: its result (None when skipped or failed), status record, pooled s̃ RMSE."""

    result: object
    record: dict
    pooled: float


def tracked_job(cfg: DictConfig, ctx: dict) -> float:
    """The Hydra task of ``gaitexp`` (single run and every launcher of a multirun); the
    memory the job freed goes back to the OS before the worker's next job (``freed_memory``)."""
    pooled = execute_job(cfg, ctx).pooled  # the job's result is dropped here
    release_freed_memory()
    return pooled


def execute_job(cfg: DictConfig, ctx: dict, write: Callable[[object, DictConfig, Path], None] | None = None) -> JobOutcome:
    """Run one job: resume check, ``run_job``, the job folder, one MLflow run, status record.

    The job folder is ``job_folder.JobFolder``'s (its traces file written while the job scores
    them), or ``write(result, cfg, output_dir)`` after the job when given. Under SLURM a
    SIGTERM during the computation (scancel) fails the job (``termination.py``)."""
    with sigterm_fails_the_job() as guard:
        return _execute_job(cfg, ctx, write, guard)


def _ended(record: dict) -> dict:
    """The job's record as it ends: also whether its process has MLflow imported (a job whose
    run the store writer logs does not import it)."""
    record["mlflow_imported"] = "mlflow" in sys.modules
    return record


def _execute_job(cfg: DictConfig, ctx: dict, write: Callable[[object, DictConfig, Path], None] | None,
                 guard: TerminationGuard) -> JobOutcome:  # fmt: skip
    from ..engine import job as job_module
    from ..estimators.sigmoid import FIT_COUNTS
    from .job_folder import TRACES_FILE, JobFolder
    from .headline_metrics import job_metrics

    t_start, wall_start = time.perf_counter(), time.time()
    out: Path = ctx["output_dir"]
    multirun = bool(ctx["multirun"])
    tracker = instantiate(cfg.tracking)
    chash = config_hash(cfg, inputs=input_fingerprints(cfg))
    record = {
        "job_num": ctx["job_num"], "overrides": ctx["overrides"], "task_overrides": ctx.get("task_overrides"), "config_hash": chash,
        "output_dir": str(out), "compute_s": 0.0, "io_s": 0.0, "tracking_s": 0.0,
        "tracking_uri": getattr(tracker, "uri", None) if tracker.enabled else None,
        "code_version": code_version(),
    }  # fmt: skip

    resumable = multirun and tracker.resume
    writer = writer_client.active(ctx["sweep_dir"]) if multirun and tracker.enabled else None
    settings = writer_client.tracker_settings(cfg) if writer else None  # this job's store and experiment
    if resumable and tracker.enabled:
        existing = writer.find(settings, chash) if writer else answer(tracker.find_finished(chash))
        if existing is not None:
            rid, value = existing
            log.info("job #%s %s: skipped (already finished: %s)", ctx["job_num"], ctx["overrides"], rid)
            record.update(status="skipped", run_id=rid, tracking_s=time.perf_counter() - t_start)
            write_job_status(out, _ended(record))
            return JobOutcome(None, record, value)
    t_checked, cpu_checked = time.perf_counter(), time.process_time()

    choices = ctx.get("choices") or hydra_choices()
    params = {**flatten(OmegaConf.to_container(cfg, resolve=True)), **stage_params(cfg, choices)}
    tags = {
        "gaitexp.overrides": ctx["overrides"], "gaitexp.job_num": str(ctx["job_num"]),
        OUTPUT_DIR_TAG: str(Path(out).resolve()), CODE_TAG: code_version(),
        JOB_PID_TAG: str(os.getpid()),  # the process that ran the job (``gaitexp.pid``: the one that logged it)
    }  # fmt: skip
    parent = None if writer else tracker.parent_of(ctx["sweep_dir"])  # the writer knows the parent it created
    run_name = ctx.get("run_name") or current_job_name() or job_name(ctx["overrides"].split(), choices, None) or "default"
    t_computed = t_io = None
    fits_before = dict(FIT_COUNTS)
    folder = JobFolder(out) if write is None else None
    try:
        guard.arm()
        result = job_module.run_job(cfg, on_traces=folder.start_traces) if folder else job_module.run_job(cfg)
        t_computed = time.perf_counter()
        record["compute_cpu_s"] = time.process_time() - cpu_checked  # this process's CPU: the job's, whatever the machine's load
        record["sigmoid_fits"] = {k: FIT_COUNTS[k] - fits_before[k] for k in FIT_COUNTS}  # made / reused in this process
        faults.maybe_inject(cfg)
        folder.write(result, cfg) if folder else write(result, cfg, out)
        t_io = time.perf_counter()
        metrics = job_metrics(result.metrics)
        skip = () if tracker.log_traces else (TRACES_FILE,)
        guard.ending()
        run = dict(
            run_name=run_name, params=params, metrics=metrics, tags=tags, artifact_dir=out, parent_run_id=parent,
            skip_artifacts=skip, config_hash=chash, dedupe=resumable, start_time=wall_start + (t_checked - t_start),
            end_time=wall_start + (t_io - t_start),
        )  # fmt: skip
        if writer is not None:  # logged by the writer process while this one goes on (writer_client.py)
            return _hand_to_writer(writer, settings, run, record, ctx, (t_start, t_checked, t_computed, t_io), result, metrics)
        run_id, dup = tracker.log_job(**run)
        tracker.refresh_parent_soon(parent, ctx["sweep_dir"])
    except (Exception, JobTerminated) as exc:
        guard.ending()
        error = f"{type(exc).__name__}: {exc}"[:5000]
        if folder is not None and t_io is None:  # failed before its folder was complete
            folder.abandon()
        out.mkdir(parents=True, exist_ok=True)
        (out / "error.txt").write_text(traceback.format_exc())
        log.error("job #%s %s failed: %s", ctx["job_num"], ctx["overrides"], error)
        now = time.perf_counter()
        record.update(status="failed", error=error, run_id=None, compute_s=(t_computed or now) - t_checked)
        failed_run = dict(
            run_name=run_name, params=params, metrics={}, tags={**tags, "gaitexp.error": error}, artifact_dir=out,
            parent_run_id=parent, status="FAILED", config_hash=chash, start_time=wall_start + (t_checked - t_start),
        )  # fmt: skip
        if writer is not None:
            record.update(run_pending=True, tracking_s=time.perf_counter() - now + (t_checked - t_start), ended_unix=time.time())
            write_job_status(out, _ended(record))
            writer.log(settings, failed_run, record, ctx["sweep_dir"])
            return JobOutcome(None, record, float("nan"))
        try:
            record["run_id"] = tracker.log_job(**failed_run)[0]
        except Exception as track_exc:  # the store itself is the problem: the record still tells
            log.error("job #%s: could not log the FAILED run: %s", ctx["job_num"], track_exc)
        record["tracking_s"] = time.perf_counter() - now + (t_checked - t_start)
        write_job_status(out, _ended(record))
        if multirun:
            return JobOutcome(None, record, float("nan"))
        raise
    t_end = time.perf_counter()
    record.update(
        status="skipped" if dup else "finished", run_id=run_id, compute_s=t_computed - t_checked,
        io_s=t_io - t_computed, tracking_s=(t_checked - t_start) + (t_end - t_io),
    )  # fmt: skip
    write_job_status(out, _ended(record))
    pooled = float(metrics.get(POOLED_KEY, float("nan")))
    if dup:
        log.info("job #%s %s: skipped (already finished: %s, by a concurrent job)", ctx["job_num"], ctx["overrides"], run_id)
    else:
        circ = float(metrics.get(POOLED_CIRC_KEY, pooled))  # headline_metrics leaves the twin out where it equals the plain RMSE
        log.info("s_tilde RMSE (all) = %.2f %% (circular %.2f %%)  |  outputs: %s  |  mlflow run %s", pooled, circ, out, run_id)
        if not multirun and tracker.enabled:
            log.info("mlflow ui: %s", tracker.experiment_link())
    return JobOutcome(result, record, pooled)


def _hand_to_writer(writer, settings: dict, run: dict, record: dict, ctx: dict, times: tuple, result, metrics: dict) -> JobOutcome:
    """The job's run to the sweep's writer process; its record written now (``run_pending``: the
    writer adds the run id, or makes it ``skipped`` when a concurrent job finished the same config)."""
    t_start, t_checked, t_computed, t_io = times
    t_end = time.perf_counter()
    record.update(
        status="finished", run_id=None, run_pending=True, compute_s=t_computed - t_checked, io_s=t_io - t_computed,
        tracking_s=(t_checked - t_start) + (t_end - t_io), ended_unix=time.time(),
    )  # fmt: skip
    write_job_status(ctx["output_dir"], _ended(record))
    writer.log(settings, run, record, ctx["sweep_dir"])
    pooled = float(metrics.get(POOLED_KEY, float("nan")))
    circ = float(metrics.get(POOLED_CIRC_KEY, pooled))
    log.info("s_tilde RMSE (all) = %.2f %% (circular %.2f %%)  |  outputs: %s  |  mlflow run: logged by the store writer",
             pooled, circ, ctx["output_dir"])  # fmt: skip
    return JobOutcome(result, record, pooled)


def run_dirs(record: dict) -> list[Path]:
    """Local folders holding a finished run's files: its artifact folder, then its job folder."""
    from mlflow.tracking import MlflowClient

    uri = record.get("tracking_uri")
    run = MlflowClient(tracking_uri=uri).get_run(record["run_id"])
    out = []
    art = run.info.artifact_uri or ""
    if art.startswith("file://"):
        art = art[len("file://") :]
    if art and "://" not in art:
        out.append(Path(art))
    if run.data.tags.get(OUTPUT_DIR_TAG):
        out.append(Path(run.data.tags[OUTPUT_DIR_TAG]))
    return out
