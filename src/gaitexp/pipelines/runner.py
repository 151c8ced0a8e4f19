"""Run a pipeline: compose every job, reuse cached ones, run the rest, then write the outs.

Jobs run in-process through Hydra's compose API (``run_job(cfg)``); with ``workers > 1``
pending jobs run in a process pool (spawned workers). Every job's outputs go to the job
cache (see :mod:`.cache`); the pipeline folder ``<outputs>/NAME/`` gets ``jobs.csv``,
``pipeline.json``, ``tables/`` and ``figures/``.
"""
from __future__ import annotations

import json
import logging
import os
import pickle
import shutil
import sys
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path

import pandas as pd
from omegaconf import OmegaConf

from .cache import DONE, JobCache, code_version, job_key
from .spec import JobSpec, PipelineError, PipelineSpec

log = logging.getLogger(__name__)

DEFAULT_OUTPUTS = Path("outputs/pipelines")
KEEPABLE = {"traces", "models", "phase_bins"}  # phase_bins is always written (it is small)


@dataclass
class PlannedJob:
    spec: JobSpec
    cfg: object  # composed DictConfig
    key: str
    facts: dict
    status: str = "pending"  # pending | reused | ran | failed
    info: dict = field(default_factory=dict)
    seconds: float = 0.0  # wall time of the job's computation (when it ran, also for reused jobs)
    cpu_seconds: float = 0.0
    error: str = ""


@dataclass
class RunReport:
    name: str
    out_dir: Path
    jobs: list[PlannedJob]
    missing: list[tuple[str, str]] = field(default_factory=list)
    artefacts: list[Path] = field(default_factory=list)
    seconds: float = 0.0
    outs_key: str = ""
    outs_reused: bool = False  # tables/figures were up to date (nothing re-rendered)

    def count(self, status: str) -> int:
        return sum(j.status == status for j in self.jobs)


def _fmt_s(sec: float) -> str:
    return f"{sec:.1f} s" if sec < 90 else f"{int(sec // 60)} min {sec % 60:02.0f} s"


def compose_jobs(spec: PipelineSpec, jobs: list[JobSpec], skip_missing: bool = False):
    """Compose every job config up front, so a missing config entry fails before any work."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from ..app import _register_resolvers, conf_dir
    from ..schemas import register_all

    register_all()
    _register_resolvers()
    composed, missing = [], []
    if GlobalHydra.instance().is_initialized():
        GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        for js in jobs:
            try:
                cfg = compose("config", overrides=list(js.overrides))
                OmegaConf.to_container(cfg, resolve=True)  # resolution errors surface here
            except Exception as exc:  # hydra: MissingConfigException, ConfigCompositionException, ...
                msg = " ".join(str(exc).split())
                missing.append((js.label, msg))
                continue
            composed.append((js, cfg))
    if missing and not skip_missing:
        lines = "\n".join(f"  - job {label!r}: {msg}" for label, msg in missing)
        raise PipelineError(
            f"pipeline {spec.name}: {len(missing)} of {len(jobs)} job(s) cannot be composed:\n{lines}\n"
            f"(a config entry it names does not exist yet? see `ls conf/*/`; "
            f"--skip-missing runs the others and marks these as missing in the tables)"
        )
    return composed, missing


def execute_job(cfg_container: dict, dest: str, keep: list[str]) -> dict:
    """Run one job and write its cache entry (top level: picklable for a process pool)."""
    from ..job import run_job

    logging.getLogger("gaitexp").setLevel(logging.ERROR)  # per-file skips are counted in summary.json
    t0, c0 = time.perf_counter(), time.process_time()
    cfg = OmegaConf.create(cfg_container)
    result = run_job(cfg)
    dest = Path(dest)
    tmp = dest.with_name(f"{dest.name}.tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    result.metrics.to_parquet(tmp / "metrics.parquet", index=False)
    if "traces" in keep:
        result.traces.to_parquet(tmp / "traces.parquet", index=False)
    try:  # per-phase-bin error profile, as `gaitexp` writes it
        from ..evaluation.phase_bins import phase_bin_errors

        phase_bin_errors(result.traces).to_parquet(tmp / "phase_bins.parquet", index=False)
    except ImportError:  # pragma: no cover - older gaitexp
        pass
    for name, value in vars(result).items():  # other DataFrames other stages add to the result
        if isinstance(value, pd.DataFrame) and name not in ("traces", "metrics"):
            value.to_parquet(tmp / f"{name}.parquet", index=False)
    if "models" in keep:
        with open(tmp / "models.pkl", "wb") as fh:
            pickle.dump(result.models, fh)
    (tmp / "summary.json").write_text(json.dumps(result.summary, indent=2, default=str))
    (tmp / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    seconds = time.perf_counter() - t0
    info = {"seconds": seconds, "cpu_seconds": time.process_time() - c0, "code": code_version(), "pid": os.getpid(),
            "n_trials": result.summary.get("n_trials"), "n_trials_scored": result.summary.get("n_trials_scored")}
    (tmp / DONE).write_text(json.dumps(info))
    shutil.rmtree(dest, ignore_errors=True)
    os.replace(tmp, dest)
    return info


def _log_mlflow(pipeline: str, job: PlannedJob, entry: Path) -> None:
    """Log a newly computed job as an MLflow run (if the job's tracking is enabled)."""
    from hydra.utils import instantiate

    from ..evaluation.metrics import mlflow_metrics
    from ..tracking.mlflow_store import flatten

    tracker = instantiate(job.cfg.tracking)
    if not getattr(tracker, "enabled", False):
        return
    metrics = mlflow_metrics(pd.read_parquet(entry / "metrics.parquet"))
    tags = {
        "gaitexp.pipeline": pipeline,
        "gaitexp.method": job.spec.label,
        "gaitexp.overrides": " ".join(job.spec.overrides),
        "gaitexp.cache_key": job.key,
    }
    params = flatten(OmegaConf.to_container(job.cfg, resolve=True))
    tracker.log_job(job.spec.label, params, metrics, tags, entry, skip_artifacts=("traces.parquet", "models.pkl"))  # no hash: no dedupe


class Progress:
    def __init__(self, total: int, stream=None):
        self.total, self.done, self.t0, self.stream = total, 0, time.perf_counter(), stream or sys.stderr

    def tick(self, job: PlannedJob) -> None:
        self.done += 1
        extra = f" ({_fmt_s(job.seconds)})" if job.status == "ran" else ""
        n, k = job.info.get("n_trials"), job.info.get("n_trials_scored")
        if n is not None and k is not None and k < n:
            extra += f" [{k} of {n} trials scored, see summary.json]"
        if job.status == "failed":
            extra = f": {job.error.splitlines()[-1] if job.error else 'failed'}"
        print(
            f"[{self.done}/{self.total}] {job.status:<6} {job.spec.label}{extra} | elapsed "
            f"{_fmt_s(time.perf_counter() - self.t0)}",
            file=self.stream,
            flush=True,
        )


def run_pipeline(
    spec: PipelineSpec,
    extra: list[str] | tuple[str, ...] = (),
    outputs: Path = DEFAULT_OUTPUTS,
    workers: int | None = None,
    skip_missing: bool = False,
    force: bool = False,
    mlflow: bool = True,
    stream=None,
) -> RunReport:
    from .outs import validate_outs, write_outs
    from .results import records_from_cache

    stream = stream or sys.stderr
    t0 = time.perf_counter()
    validate_outs(spec)
    keep = keep_of(spec)
    bad = set(keep) - KEEPABLE
    if bad:
        raise PipelineError(f"pipeline {spec.name}: keep {sorted(bad)} unknown (use {sorted(KEEPABLE)})")
    if not any(o.split("=", 1)[0].lstrip("+") == "name" for o in extra):
        extra = [*extra, f"name={spec.name}"]  # MLflow experiment of the pipeline's runs
    jobs = spec.expand(extra)
    composed, missing = compose_jobs(spec, jobs, skip_missing=skip_missing)
    outputs = Path(outputs)
    cache = JobCache(outputs / ".cache")
    planned = []
    for js, cfg in composed:
        key, facts = job_key(cfg, spec.deps)
        planned.append(PlannedJob(js, cfg, key, facts))
    progress = Progress(len(planned), stream)
    print(f"pipeline {spec.name}: {len(planned)} job(s), code {code_version()}", file=stream, flush=True)
    pending: dict[str, list[PlannedJob]] = {}
    for job in planned:
        if not force and cache.has(job.key, keep):
            job.status = "reused"
            info = cache.info(job.key)
            job.seconds, job.cpu_seconds, job.info = info.get("seconds", 0.0), info.get("cpu_seconds", 0.0), info
            progress.tick(job)
        else:
            pending.setdefault(job.key, []).append(job)  # identical jobs run once
    n_workers = max(1, min(workers or _cpus(), len(pending)))

    def finish(group: list[PlannedJob], info: dict | None, error: str = "") -> None:
        for k, job in enumerate(group):
            job.status = "failed" if error else ("ran" if k == 0 else "reused")
            job.seconds, job.cpu_seconds = (info or {}).get("seconds", 0.0), (info or {}).get("cpu_seconds", 0.0)
            job.error, job.info = error, info or {}
            if not error and k == 0 and mlflow:
                try:
                    _log_mlflow(spec.name, job, cache.path(job.key))
                except Exception as exc:  # tracking must never lose a computed job
                    print(f"  (mlflow logging failed: {type(exc).__name__}: {exc})", file=stream)
            progress.tick(job)

    args = {key: (OmegaConf.to_container(g[0].cfg, resolve=True), str(cache.path(key)), keep) for key, g in pending.items()}
    if n_workers == 1:
        for key, group in pending.items():
            try:
                finish(group, execute_job(*args[key]))
            except Exception:
                finish(group, None, traceback.format_exc())
    elif pending:
        with ProcessPoolExecutor(max_workers=n_workers, mp_context=get_context("spawn")) as pool:
            futs = {pool.submit(execute_job, *args[key]): key for key in pending}
            for fut in as_completed(futs):
                group = pending[futs[fut]]
                try:
                    finish(group, fut.result())
                except Exception:
                    finish(group, None, traceback.format_exc())
    out_dir = outputs / spec.name
    report = RunReport(spec.name, out_dir, planned, missing)
    failed = [j for j in planned if j.status == "failed"]
    out_dir.mkdir(parents=True, exist_ok=True)
    previous = _read_json(out_dir / "pipeline.json")
    report.outs_key = outs_key(spec, planned, missing)
    _write_manifest(spec, report, extra)
    if failed:
        (out_dir / "errors.txt").write_text("\n\n".join(f"== {j.spec.label}\n{j.error}" for j in failed))
        raise PipelineError(
            f"pipeline {spec.name}: {len(failed)} job(s) failed ({', '.join(j.spec.label for j in failed)}); "
            f"tracebacks in {out_dir / 'errors.txt'}"
        )
    old = [out_dir / a for a in previous.get("artefacts", [])]
    if not force and previous.get("outs_key") == report.outs_key and old and all(p.is_file() for p in old):
        report.artefacts, report.outs_reused = old, True  # same jobs, spec and writers: outs are up to date
    else:
        records = records_from_cache([(j.spec, j.key) for j in planned], cache)
        report.artefacts = write_outs(spec, records, out_dir, missing=missing)
    report.seconds = time.perf_counter() - t0
    _write_manifest(spec, report, extra)
    return report


def outs_key(spec: PipelineSpec, planned: list[PlannedJob], missing) -> str:
    """Fingerprint of what the outs are made from: the spec file, the job keys and labels,
    the missing jobs and the pipeline machinery's own code (table/figure writers)."""
    import hashlib

    h = hashlib.sha256(spec.path.read_bytes())
    for j in planned:
        h.update(f"{j.spec.label}={j.key};".encode())
    h.update(repr(list(missing)).encode())
    for p in sorted(Path(__file__).resolve().parent.rglob("*")):
        if p.is_file() and p.suffix in (".py", ".csv"):
            h.update(p.read_bytes())
    return h.hexdigest()[:20]


def _read_json(p: Path) -> dict:
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError):
        return {}


def keep_of(spec: PipelineSpec) -> list[str]:
    """Job outputs the pipeline keeps: its ``keep`` plus what its outs need."""
    return sorted(set(spec.keep) | {k for o in spec.outs for k in _needs(o)})


def _needs(out: dict) -> list[str]:
    from .outs import WRITERS

    w = WRITERS.get(out["kind"])
    return list(getattr(w, "needs", ())) if w else []


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1


def _write_manifest(spec: PipelineSpec, report: RunReport, extra) -> None:
    rows = [
        {
            "label": j.spec.label,
            "status": j.status,
            "seconds": round(j.seconds, 3),
            "cpu_seconds": round(j.cpu_seconds, 3),
            "key": j.key,
            "overrides": " ".join(j.spec.overrides),
            "n_input_files": j.facts.get("n_input_files", 0),
        }
        for j in report.jobs
    ] + [{"label": label, "status": "missing", "seconds": 0.0, "key": "", "overrides": msg} for label, msg in report.missing]
    pd.DataFrame(rows).to_csv(report.out_dir / "jobs.csv", index=False)
    manifest = {
        "pipeline": spec.name,
        "spec": str(spec.path),
        "extra_overrides": list(extra),
        "code": code_version(),
        "seconds": round(report.seconds, 3),
        "cpu_seconds_of_jobs_run": round(sum(j.cpu_seconds for j in report.jobs if j.status == "ran"), 3),
        "jobs": {"total": len(report.jobs), "ran": report.count("ran"), "reused": report.count("reused"), "missing": len(report.missing)},
        "outs_key": report.outs_key,
        "outs_reused": report.outs_reused,
        "artefacts": [str(p.relative_to(report.out_dir)) for p in report.artefacts],
    }
    (report.out_dir / "pipeline.json").write_text(json.dumps(manifest, indent=2))
