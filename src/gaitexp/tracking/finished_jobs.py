"""Jobs a sweep need not launch: their identity already has a FINISHED run in the store.

A sweep composes every job before it launches any (its sweeper's check). From that composed
config the job's identity is known -- the config hash ``execute_job`` computes, over the
task config (the ``hydra`` node dropped, as Hydra's ``run_job`` drops it) and the input
files' fingerprints -- and so is the store's answer. When every job of a batch is FINISHED
in the store, the sweeper writes each job's ``skipped`` record (what the job would have
written, ``gaitexp_job.json`` in its folder) and launches nothing: an unchanged re-run costs
the check's composes and one look-up per job, not a multirun.
"""
from __future__ import annotations

import logging
import math
import time
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig, open_dict

from .config_hash import code_version, config_hash, input_fingerprints
from .store_writer import answer
from .sweep_summary import write_job_status

log = logging.getLogger("gaitexp")


def job_output_dir(sweep_config: DictConfig, job_num: int) -> Path:
    """The folder Hydra's ``run_job`` gives job ``job_num`` of a sweep (``hydra.sweep.dir`` /
    ``hydra.sweep.subdir``), the job's number set on ``sweep_config`` as the launchers set it
    (in place: a copy would lose the resolved ``${now:}`` values the config carries)."""
    with open_dict(sweep_config):
        sweep_config.hydra.job.num = job_num
        sweep_config.hydra.job.id = job_num
    return Path(str(sweep_config.hydra.sweep.dir)) / str(sweep_config.hydra.sweep.subdir)


def job_identity(sweep_config: DictConfig, job_num: int, memo: dict | None = None):
    """(tracker, config hash) of a job about to be launched, or None: tracking off, no resume,
    or the identity cannot be computed here (the job then decides itself, as before). The hash
    is the one the job computes on its task config (the composed config without ``hydra``,
    which the hash leaves out: no copy of the config is made). ``memo``: the batch's input
    fingerprints (``input_fingerprints``)."""
    try:
        tracker = instantiate(sweep_config.tracking)
        if not (tracker.enabled and tracker.resume):
            return None
        return tracker, config_hash(sweep_config, inputs=input_fingerprints(sweep_config, memo))
    except Exception as exc:  # the launched job meets the same problem and reports it
        log.debug("job #%s: no store answer before launch: %s", job_num, exc)
        return None


def finished_record(sweep_config: DictConfig, job_num: int) -> dict | None:
    """The ``skipped`` record of job ``job_num`` when the store holds its identity FINISHED
    (its ``pooled`` value included), else None (see ``job_identity``)."""
    t0 = time.perf_counter()
    ident = job_identity(sweep_config, job_num)
    if ident is None:
        return None
    tracker, chash = ident
    try:
        found = answer(tracker.find_finished(chash))
    except Exception as exc:
        log.debug("job #%s: no store answer before launch: %s", job_num, exc)
        return None
    return skipped_record(sweep_config, job_num, tracker, chash, found, t0)


def identity_item(sweep_config: DictConfig, job_num: int, memo: dict | None = None) -> tuple[dict, str, dict] | None:
    """(the job's tracker settings, its config hash, the ``skipped`` record it would write, its
    run id and pooled value still unknown) for a look-up by the sweep's store writer, or None
    (see ``job_identity``). Computed where the job was composed (the driver, or a joblib worker)."""
    t0 = time.perf_counter()
    ident = job_identity(sweep_config, job_num, memo)
    if ident is None:
        return None
    tracker, chash = ident
    from .writer_client import tracker_settings

    try:
        settings = tracker_settings(sweep_config)
    except Exception as exc:  # the launched job meets the same problem and reports it
        log.debug("job #%s: no store answer before launch: %s", job_num, exc)
        return None
    return settings, chash, skipped_record(sweep_config, job_num, tracker, chash, ("", math.nan), t0)


def writer_answers(sweep_configs: list[DictConfig], first_num: int, writer) -> list[dict] | None:
    """The batch's resume look-ups in one request to the sweep's store writer (``writer_client``):
    each job later takes its answer instead of asking the store itself. The ``skipped`` records
    when every job is FINISHED in the store, else None."""
    memo: dict = {}  # the batch's input files, fingerprinted once per dataset setting
    items = [None if in_fresh_store(writer, cfg) else identity_item(cfg, first_num + i, memo) for i, cfg in enumerate(sweep_configs)]
    return answers_of(writer, items)


def in_fresh_store(writer, sweep_config: DictConfig) -> bool:
    """Whether the job's store is one this sweep creates (the writer's ``fresh``): it holds no run
    to resume, so the job's identity is not computed here (~8 ms a job: the tracker instantiated,
    the config hashed); the job finds nothing there either and runs."""
    fresh = getattr(writer, "fresh", None)
    if not fresh:
        return False
    try:
        from .writer_client import store_uri, tracker_settings

        return store_uri(tracker_settings(sweep_config)) in fresh
    except Exception:  # the identity's own look-up reports the problem (or the job does)
        return False


def answers_of(writer, items: list) -> list[dict] | None:
    """``identity_item``s looked up in one request to the writer (whose client keeps each
    answer for its job); the ``skipped`` records when every job is FINISHED, else None."""
    known = [it for it in items if it is not None]
    if not known:
        return None
    try:
        writer.look_up([(settings, chash) for settings, chash, _ in known])
    except Exception as exc:
        log.debug("no store answers before launch: %s", exc)
        return None
    found = [writer.answer(settings, chash) for settings, chash, _ in known]
    if len(known) < len(items) or not all(found):
        return None
    return [{**rec, "run_id": run_id, "pooled": pooled if math.isfinite(pooled) else None}
            for (_, _, rec), (run_id, pooled) in zip(known, found)]  # fmt: skip


def skipped_record(sweep_config: DictConfig, job_num: int, tracker, chash: str, found, t0: float) -> dict | None:
    """What a job found FINISHED in the store (``found``: run id, pooled value) writes, or None."""
    if found is None:
        return None
    run_id, pooled = found
    return {
        "job_num": job_num, "overrides": " ".join(sweep_config.hydra.overrides.task),
        "task_overrides": list(sweep_config.hydra.overrides.task), "config_hash": chash,
        "output_dir": str(job_output_dir(sweep_config, job_num)), "compute_s": 0.0, "io_s": 0.0,
        "tracking_s": time.perf_counter() - t0, "tracking_uri": tracker.uri, "code_version": code_version(),
        "status": "skipped", "run_id": run_id, "pooled": pooled if math.isfinite(pooled) else None,
        "answered_before_launch": True,
    }  # fmt: skip


def write_answers(records: list[dict]) -> None:
    """Each answered job's record in its folder, logged as the job itself logs a skip."""
    for rec in records:
        out = Path(rec["output_dir"])
        write_job_status(out, rec)
        log.info("job #%s %s: skipped (already finished: %s)", rec["job_num"], rec["overrides"], rec["run_id"])


def pooled_value(record: dict) -> float:
    v = record.get("pooled")
    return math.nan if v is None else float(v)
