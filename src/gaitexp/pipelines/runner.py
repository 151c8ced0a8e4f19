"""Run a pipeline through the one engine: its jobs are one Hydra multirun of ``gaitexp``.

``run_pipeline`` expands every job set of the spec (``PipelineSpec.job_sets``) as Hydra's
basic sweeper would and hands the whole list to ``gaitexp.entry.app.run_cli(["-m", ...,
"hydra/sweeper=job_list"])`` -- the code path of ``gaitexp -m`` on the shell, under any Hydra
launcher (``-j N`` = joblib with N workers), so all jobs of a pipeline share the workers. Each job is an MLflow run; a job whose
identity (config hash + code version) already has a FINISHED run in the store -- from an
earlier pipeline, a CLI sweep or an interrupted run -- is *skipped* and its files are read
from that run. The pipeline folder ``<outputs>/NAME/`` gets ``jobs/`` (the Hydra sweep
folders, one per job: ``<set>/<i>``), ``jobs.yaml`` (the job list), ``jobs.csv``, ``pipeline.json``, ``tables/`` and ``figures/``.
"""
from __future__ import annotations

import json
import logging
import os
import re
import shutil
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
import yaml

from ..engine.launcher_pool import import_job_stack, launcher_pool
from .results import JobRecord, choices_from_overrides, read_json, read_yaml
from .spec import JobSet, PipelineError, PipelineSpec

log = logging.getLogger(__name__)

DEFAULT_OUTPUTS = Path("outputs/pipelines")
# A pipeline draws its own figures from its jobs' traces and metrics; a job's diagnostic PNGs
# (phase vs truth, error per phase bin: ~0.3 s of CPU per job, more than many jobs compute)
# are drawn only when asked for, e.g. `gaitexp-pipeline run NAME figures.enabled=true`.
# `figures` is not part of a job's identity, so such jobs are still shared and reused.
JOB_FIGURES_OFF = "figures.enabled=false"


@dataclass
class PipelineJob:
    label: str
    status: str  # ran | reused | failed | missing
    record: dict = field(default_factory=dict)  # the job's gaitexp_job.json
    overrides: list[str] = field(default_factory=list)
    error: str = ""
    identity: dict = field(default_factory=dict)  # config hash, dataset config, input fingerprints before launch

    @property
    def seconds(self) -> float:
        return float(self.record.get("compute_s", 0.0))


@dataclass
class RunReport:
    name: str
    out_dir: Path
    jobs: list[PipelineJob]
    artefacts: list[Path] = field(default_factory=list)
    seconds: float = 0.0
    spec: PipelineSpec | None = None  # what the outs are made from (set by run_pipelines_jobs)
    extra: list[str] = field(default_factory=list)  # the overrides every job got
    unchanged: bool = False  # every job FINISHED as when its outs were written, by this code: outs kept

    def count(self, status: str) -> int:
        return sum(j.status == status for j in self.jobs)

    @property
    def missing(self) -> list[PipelineJob]:
        return [j for j in self.jobs if j.status == "missing"]

    @property
    def failed(self) -> list[PipelineJob]:
        return [j for j in self.jobs if j.status == "failed"]


def fmt_s(sec: float) -> str:
    return f"{sec:.1f} s" if sec < 90 else f"{int(sec // 60)} min {sec % 60:02.0f} s"


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - non-Linux
        return os.cpu_count() or 1


def set_jobs(js: JobSet) -> list[list[str]]:
    """The override list of every job of a set, as Hydra's basic sweeper expands it."""
    from ..tracking.sweep_expansion import basic_sweep_jobs

    return basic_sweep_jobs(list(js.overrides))


def job_status(overrides: list[str], look_up: bool = True, warm: bool = False) -> tuple[str, object]:
    """What the engine would do with this job, decided before anything is launched:
    ``("error", reason)`` when its config cannot be composed; ``("finished", record)`` when the
    store already holds a FINISHED run of its identity (the check ``execute_job`` makes: the
    same config hash, so the job would be skipped); else ``("todo", {"config_hash": ...})``
    (the hash is "" when the job's input files cannot be read: the job itself reports that).
    Both carry ``identity``: the hash, the resolved dataset config and the input files'
    fingerprints it covers (what :mod:`.unchanged` checks again on a later run).
    ``warm``: the job will run in this (pool) process or its twin: import its modules now
    (:func:`~gaitexp.engine.launcher_pool.import_job_stack`)."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    from ..entry.api import compose

    try:
        cfg = compose(list(overrides))
        OmegaConf.to_container(cfg, resolve=True)
    except Exception as exc:  # hydra: MissingConfigException, ConfigCompositionException, ...
        return "error", " ".join(str(exc).split())
    from ..tracking.config_hash import code_version, config_hash, input_fingerprints
    from ..tracking.job_runner import OUTPUT_DIR_TAG

    if warm:
        import_job_stack(tracking=bool(cfg.tracking.get("enabled", True)))
    try:
        inputs = input_fingerprints(cfg)
        chash = config_hash(cfg, inputs=inputs)
        ident = {"config_hash": chash, "dataset": OmegaConf.to_container(cfg.dataset, resolve=True),
                 "inputs": [list(x) for x in inputs]}  # fmt: skip
    except Exception:
        return "todo", {"config_hash": "", "identity": {}}
    todo = {"config_hash": chash, "identity": ident}
    if not look_up:
        return "todo", todo
    try:
        tracker = instantiate(cfg.tracking)
        if not (tracker.enabled and tracker.resume):
            return "todo", todo
        run = tracker.find_finished(chash)
    except Exception:  # a store problem: the job itself reports it when it runs
        return "todo", todo
    if run is None:
        return "todo", todo
    return "finished", {
        "status": "skipped", "run_id": run.info.run_id, "config_hash": chash, "tracking_uri": tracker.uri,
        "code_version": code_version(), "output_dir": run.data.tags.get(OUTPUT_DIR_TAG, ""), "compute_s": 0.0,
        "identity": ident,
    }  # fmt: skip


def job_statuses(jobs: list[list[str]], workers: int = 1, look_up: bool = True, warm: bool = False) -> list[tuple[str, object]]:
    """:func:`job_status` of every job; with ``workers`` > 1 in that many joblib (loky)
    processes, the pool Hydra's joblib launcher then reuses for the jobs (imports done;
    ``warm``: the jobs' own modules too, for jobs that will run)."""
    if workers > 1 and len(jobs) > 1:
        from joblib import delayed

        return launcher_pool(min(workers, len(jobs)))(delayed(job_status)(ov, look_up, warm) for ov in jobs)
    return [job_status(ov, look_up) for ov in jobs]


def start_fresh_store(overrides: list[str]) -> threading.Thread | None:
    """When the jobs' MLflow store is a SQLite file that does not exist yet: create it in a
    thread of this process and return the thread (else None).

    Nothing can be looked up in a store that does not exist, so the up-front pass skips the
    look-ups, and the store (MLflow's import and schema, seconds) is made while the workers
    compose the jobs instead of by the first look-up, which the other worker waits for. A
    job with another store still checks it itself before it runs (``execute_job``)."""
    from hydra.utils import instantiate

    from ..entry.api import compose

    try:
        tracker = instantiate(compose(list(overrides)).tracking)
    except Exception:  # the pass reports an uncomposable job
        return None
    if not (tracker.enabled and tracker.resume and tracker.is_sqlite) or tracker.db_path.exists():
        return None

    def create() -> None:
        try:
            with tracker.lock():  # creates the schema of a fresh store
                pass
        except Exception as exc:  # the multirun opens the store again and reports it
            log.warning("MLflow store %s: could not be created ahead: %s", tracker.uri, exc)

    thread = threading.Thread(target=create, name="gaitexp-create-store", daemon=True)
    thread.start()
    return thread


def uncomposable(jobs: list[list[str]], workers: int = 1) -> dict[int, str]:
    """Index -> one-line reason of the jobs whose config cannot be composed."""
    return {i: msg for i, (kind, msg) in enumerate(job_statuses(jobs, workers, look_up=False)) if kind == "error"}


def engine_overrides(sweep_dir: Path, jobs_file: Path, workers: int, n_jobs: int, force: bool, mlflow: bool,
                     common: list[str]) -> list[str]:
    """The multirun's own overrides: the job list, where the sweep goes, its launcher, tracking switches."""
    ov = list(common) + ["hydra/sweeper=job_list", f"hydra.sweeper.jobs_file={jobs_file}", f"hydra.sweep.dir={sweep_dir}"]
    if workers > 1 and n_jobs > 1 and not any(o.startswith("hydra/launcher=") for o in common):  # Ray, SLURM: as given
        ov += ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={min(workers, n_jobs)}"]
    if not mlflow:
        ov.append("tracking=none")
    elif force:
        ov.append("tracking.resume=false")
    return ov


def run_jobs(listed: list[tuple[JobSet, list[str], str]], sweep_dir: Path, overrides: list[str]) -> list[PipelineJob]:
    """All listed jobs (set, overrides, job folder under ``sweep_dir``) as one Hydra multirun of
    ``gaitexp`` in this process (``hydra/sweeper=job_list``); their outcomes."""
    from ..entry.app import run_cli
    from ..tracking.sweep_summary import read_job_records

    sweep_dir.mkdir(parents=True, exist_ok=True)
    for old in sweep_dir.rglob("gaitexp_job.json"):  # a job's record is this run's, never a previous one's
        old.unlink()
    jobs_file = next(o.split("=", 1)[1] for o in overrides if o.startswith("hydra.sweeper.jobs_file="))
    Path(jobs_file).write_text(yaml.safe_dump([[*ov, f"hydra.sweep.subdir={sub}"] for _, ov, sub in listed]))
    try:
        run_cli(["-m", *overrides])
    except SystemExit as exc:
        if exc.code not in (0, None):
            log.warning("pipeline jobs in %s: gaitexp -m exited with %s", sweep_dir, exc.code)
    by_num = {int(r.get("job_num", -1)): r for r in read_job_records(sweep_dir)}
    jobs = []
    for num, (js, ov, _) in enumerate(listed):
        rec = by_num.get(num)
        if rec is None:  # no record: the job never ran to its end (its worker died)
            jobs.append(PipelineJob(js.job_label(ov), "failed", {}, ov, "no job record (worker killed or sweep interrupted)"))
            continue
        status = {"finished": "ran", "skipped": "reused"}.get(rec.get("status"), "failed")
        jobs.append(PipelineJob(js.job_label(ov), status, rec, ov, rec.get("error", "")))
    return jobs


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
    """The pipeline's jobs (:func:`run_pipelines_jobs`, one multirun; PipelineError when a job
    failed), then its tables and figures (:func:`write_pipeline_outs`)."""
    report = run_pipelines_jobs([spec], extra, outputs, workers, skip_missing, force, mlflow, stream)[0]
    raise_failed(report)
    return write_pipeline_outs(report)


@dataclass
class _Plan:
    spec: PipelineSpec
    extra: list[str]  # the overrides of every job: the CLI's + name=<pipeline> (+ tracking.log_traces)
    out_dir: Path
    planned: list[tuple[JobSet, list[list[str]]]]  # each job set and its jobs' override lists


def _plan(spec: PipelineSpec, extra, outputs: Path, stream) -> _Plan:
    from .outs import validate_outs

    validate_outs(spec)
    extra = list(extra)
    if not any(o.split("=", 1)[0].lstrip("+") == "name" for o in extra):
        extra.append(f"name={spec.name}")  # MLflow experiment of the pipeline's runs
    if needs_traces(spec) and not any(o.startswith("tracking.log_traces") for o in extra):
        extra.append("tracking.log_traces=true")  # a reused job's traces come from its run's artifacts
    sets = spec.job_sets(extra)
    if not any(_key(o).startswith("figures.") for js in sets for o in js.overrides):  # none asked for (CLI or spec)
        extra.append(JOB_FIGURES_OFF)
        sets = spec.job_sets(extra)
    print(f"pipeline {spec.name}: {spec.n_jobs()} job(s) in {len(sets)} set(s)", file=stream, flush=True)
    return _Plan(spec, extra, Path(outputs) / spec.name, [(js, set_jobs(js)) for js in sets])


def run_pipelines_jobs(
    specs: list[PipelineSpec],
    extra: list[str] | tuple[str, ...] = (),
    outputs: Path = DEFAULT_OUTPUTS,
    workers: int | None = None,
    skip_missing: bool = False,
    force: bool = False,
    mlflow: bool = True,
    stream=None,
) -> list[RunReport]:
    """The jobs of one or several pipelines as ONE Hydra multirun (``hydra/sweeper=job_list``).

    Every job is composed and looked up in the store first (one pass, in the launcher's
    pool): a job the store has FINISHED is reused, a job that several pipelines share (the
    same config hash) is launched once. One pipeline: the multirun is ``<outputs>/NAME/jobs/``
    (a job folder ``<set>/<i>`` each) with the pipeline's MLflow experiment as the parent's.
    Several: ``<outputs>/jobs/`` (``NAME/<set>/<i>``), parent run in the experiment
    ``pipelines``, each job's run in its pipeline's experiment. Reports per pipeline; a
    pipeline with a failed job is reported (``raise_failed``), not raised here."""
    stream = stream or sys.stderr
    t0 = time.perf_counter()
    workers = _cpus() if workers is None else max(1, int(workers))
    plans = [_plan(spec, extra, outputs, stream) for spec in specs]
    # a pipeline whose jobs are those of its last build, still FINISHED: not composed (its outs kept when current)
    kept = [noted_report(plan, t0) if mlflow and not force else None for plan in plans]
    flat = [(k, js, i, ov) for k, plan in enumerate(plans) if kept[k] is None
            for js, expanded in plan.planned for i, ov in enumerate(expanded)]  # fmt: skip
    # before any work is done; jobs that differ only in name= (the MLflow experiment, not part of
    # the identity: several pipelines' copies of one job) are composed and looked up once
    identity = [tuple(o for o in ov if _key(o) != "name") for *_, ov in flat]
    distinct = {key: ov for key, (*_, ov) in zip(identity, flat)}
    look_up, creating = mlflow and not force, None
    if look_up and distinct:
        creating = start_fresh_store(next(iter(distinct.values())))
        look_up = creating is None  # a store that does not exist yet holds no finished run
    try:
        # no look-up (a fresh store, --force, MLflow off): every composable job runs, in these workers
        found = dict(zip(distinct, job_statuses(list(distinct.values()), workers, look_up=look_up, warm=not look_up)))
    finally:
        if creating is not None:
            creating.join()
    statuses = [found[key] for key in identity]
    bad = [(plans[k].spec, js, ov, msg) for (k, js, _, ov), (kind, msg) in zip(flat, statuses) if kind == "error"]
    if bad and not skip_missing:
        names = sorted({spec.name for spec, *_ in bad})
        lines = "\n".join(f"  - {spec.name}: job {js.job_label(ov)!r}: {msg}" for spec, js, ov, msg in bad)
        raise PipelineError(
            f"pipeline {', '.join(names)}: {len(bad)} of {len(flat)} job(s) cannot be composed:\n"
            f"{lines}\n(a config entry it names does not exist yet? see `ls conf/*/`; "
            f"--skip-missing runs the others and marks these as missing in the tables)"
        )
    several = len(plans) > 1
    # the multirun's own overrides (its parent run's store and experiment): the non-sweep ones all jobs share
    if several:
        sweep_dir, jobs_file = Path(outputs) / "jobs", Path(outputs) / "jobs.yaml"
        common = [o for o in single_valued(extra) if _key(o) != "name"] + ["name=pipelines"]  # a job's own name wins
    else:
        sweep_dir, jobs_file = plans[0].out_dir / "jobs", plans[0].out_dir / "jobs.yaml"
        common = single_valued(plans[0].extra)
    slots: list[list] = [[] for _ in plans]  # per pipeline, in the spec order: a PipelineJob or ("run", n, label, ov, primary)
    listed, launch_of = [], {}  # jobs to launch: (set, overrides, folder under sweep_dir); hash -> index in listed
    for (k, js, i, ov), (kind, payload) in zip(flat, statuses):
        label = js.job_label(ov)
        if kind == "error":
            slots[k].append(PipelineJob(label, "missing", {}, ov, payload))
        elif kind == "finished":  # the store has it FINISHED: read from that run, not launched
            record = {key: v for key, v in payload.items() if key != "identity"}
            slots[k].append(PipelineJob(label, "reused", record, ov, identity=payload["identity"]))
        else:
            key = payload["config_hash"] or f"#{len(listed)}"  # no hash: never merged with another job
            primary = key not in launch_of
            if primary:
                launch_of[key] = len(listed)
                folder = re.sub(r"[^\w.+-]+", "_", js.label) or "sweep"
                sub = f"{plans[k].spec.name}/{folder}/{i}" if several else f"{folder}/{i}"
                listed.append((js, ov if several else [o for o in ov if o not in common], sub))
            slots[k].append(("run", launch_of[key], label, ov, primary, payload["identity"]))
    launched = []
    if listed:
        launched = run_jobs(listed, sweep_dir, engine_overrides(sweep_dir, jobs_file, workers, len(listed), force, mlflow, common))
    reports = []
    for plan, row, noted in zip(plans, slots, kept):
        if noted is not None:
            reports.append(noted)
            continue
        jobs = []
        for slot in row:
            if isinstance(slot, PipelineJob):
                jobs.append(slot)
                continue
            _, n, label, ov, primary, ident = slot
            job = launched[n]
            if primary:  # the launched job itself
                jobs.append(PipelineJob(label, job.status, job.record, ov, job.error, ident))
            else:  # the same job launched for another pipeline (or set): its run, reused
                jobs.append(PipelineJob(label, "reused" if job.status == "ran" else job.status, job.record, ov, job.error, ident))
        report = RunReport(plan.spec.name, plan.out_dir, jobs, spec=plan.spec, extra=plan.extra)
        report.seconds = time.perf_counter() - t0
        plan.out_dir.mkdir(parents=True, exist_ok=True)
        _write_manifest(plan.spec, report, plan.extra)
        if report.failed:
            (plan.out_dir / "errors.txt").write_text("\n\n".join(f"== {j.label}\n{j.error}" for j in report.failed))
        reports.append(report)
    return reports


def noted_report(plan: _Plan, t0: float) -> RunReport | None:
    """The pipeline's report from the note of its last build (:func:`.unchanged.current_build`)
    when its jobs are the noted ones, each still FINISHED: every job reused from that run, none
    composed; ``unchanged`` (outs kept) when its outs are as written too. Else None."""
    from .unchanged import current_build

    planned = [(js.job_label(ov), ov) for js, expanded in plan.planned for ov in expanded]
    try:
        found = current_build(plan.spec, planned, plan.out_dir)
    except (KeyError, TypeError, ValueError, IndexError) as exc:  # a note of another shape: not used
        log.info("pipeline %s: %s/pipeline.json not read (%s)", plan.spec.name, plan.out_dir, exc)
        found = None
    if found is None:
        return None
    built, outs_current = found
    keys = ("run_id", "config_hash", "tracking_uri", "output_dir", "code_version")
    jobs = []
    for j in built["jobs"]:
        ds = built["datasets"][j["dataset"]]
        ident = {"config_hash": j["config_hash"], "dataset": ds["config"], "inputs": ds["inputs"]}
        jobs.append(PipelineJob(j["label"], "reused", {"status": "skipped", **{k: j[k] for k in keys}}, j["overrides"], identity=ident))
    kept = [plan.out_dir / f for f, *_ in built["files"]] if outs_current else []
    report = RunReport(plan.spec.name, plan.out_dir, jobs, kept, spec=plan.spec, extra=plan.extra, unchanged=outs_current)
    report.seconds = time.perf_counter() - t0
    if not outs_current:
        _write_manifest(plan.spec, report, plan.extra)  # the outs are written again: the note goes until they are
    return report


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def single_valued(overrides) -> list[str]:
    """The overrides that are not sweeps (``k=a,b``, ``range(...)``): what every job shares."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(list(overrides))
    return [o.input_line for o in parsed if not o.is_sweep_override()]


def raise_failed(report: RunReport) -> None:
    """PipelineError naming the pipeline's failed jobs (their errors are in ``errors.txt``)."""
    failed = report.failed
    if failed:
        raise PipelineError(
            f"pipeline {report.name}: {len(failed)} job(s) failed ({', '.join(j.label for j in failed)}); "
            f"errors in {report.out_dir / 'errors.txt'} and each job folder's error.txt"
        )


def write_pipeline_outs(report: RunReport) -> RunReport:
    """The tables and figures of a pipeline whose jobs have run (:func:`run_pipelines_jobs`), and
    what they were made from (``built_from`` in ``pipeline.json``); an unchanged one's are kept."""
    from .outs import write_outs
    from .unchanged import build_record

    if report.unchanged:
        return report
    t0 = time.perf_counter()
    records = [job_record(j) for j in report.jobs if j.status in ("ran", "reused")]
    missing = [(j.label, j.error) for j in report.missing]
    report.artefacts = write_outs(report.spec, records, report.out_dir, missing=missing)
    report.seconds += time.perf_counter() - t0
    _write_manifest(report.spec, report, report.extra, build_record(report.spec, report.jobs, report.artefacts, report.out_dir))
    return report


def write_all_outs(reports: list[RunReport], workers: int | None = None) -> list[RunReport]:
    """:func:`write_pipeline_outs` of several pipelines, side by side in ``workers`` joblib
    (loky) processes: the pool the jobs ran in (imports done, store open)."""
    workers = _cpus() if workers is None else max(1, int(workers))
    todo = [i for i, r in enumerate(reports) if not r.unchanged]  # an unchanged pipeline's outs are kept
    if workers > 1 and len(todo) > 1:
        from joblib import delayed

        # the pipelines drawn from traces (curves, models, closed loop: the longest) first, so
        # that the last ones dispatched are short and neither worker waits long for the other
        order = sorted(todo, key=lambda i: (not (reports[i].spec and needs_traces(reports[i].spec)), -len(reports[i].jobs)))
        done = dict(zip(order, launcher_pool(min(workers, len(todo)))(delayed(write_pipeline_outs)(reports[i]) for i in order)))
        return [done.get(i, r) for i, r in enumerate(reports)]
    return [write_pipeline_outs(r) for r in reports]


def needs_traces(spec: PipelineSpec) -> bool:
    from .outs import WRITERS

    return "traces" in spec.keep or any("traces" in getattr(WRITERS.get(o["kind"]), "needs", ()) for o in spec.outs)


def publish(report: RunReport, dest: Path, extra) -> list[Path]:
    """Copy the run's tables (Markdown + CSV) to ``dest/<pipeline>/`` with a provenance note,
    for results pages to include (``gaitexp-pipeline run NAME ... --publish docs/results/tables``)."""
    from ..tracking.config_hash import code_version

    target = Path(dest) / report.name
    target.mkdir(parents=True, exist_ok=True)
    extra = [o for o in extra if not o.startswith(("name=", "tracking.", "hydra.", "figures."))]  # not what a table depends on
    code = read_json(report.out_dir / "pipeline.json").get("code") or code_version()  # the code the jobs ran
    note = (f"<!-- written by `gaitexp-pipeline run {report.name} {' '.join(extra)}`, gaitexp {code}; "
            f"jobs: {report.count('ran')} ran, {report.count('reused')} reused -->\n")
    out = []
    for p in sorted((report.out_dir / "tables").glob("*")):
        if p.suffix == ".md":
            (target / p.name).write_text(note + p.read_text())
        elif p.suffix == ".csv":
            shutil.copyfile(p, target / p.name)
        else:
            continue
        out.append(target / p.name)
    return out


def job_record(job: PipelineJob) -> JobRecord:
    """The job's files: its own folder when it ran; for a reused job, the finished run's
    artifacts and, as a fallback for files not logged (traces), that run's job folder."""
    from ..tracking.job_runner import run_dirs

    computed = job.record.get("status") == "finished"  # in this run (also when another pipeline launched it)
    dirs = [Path(job.record["output_dir"])] if computed else run_dirs(job.record)
    d = next((p for p in dirs if (p / "metrics.parquet").is_file()), None)
    if d is None:
        raise PipelineError(f"job {job.label!r}: no metrics.parquet in {', '.join(map(str, dirs)) or 'its run'}")
    cfg_file = d / "config.yaml"
    cfg = read_yaml(cfg_file) if cfg_file.is_file() else {}
    return JobRecord(
        label=job.label,
        metrics=pd.read_parquet(d / "metrics.parquet"),
        choices=choices_from_overrides(job.overrides),
        config=cfg or {},
        summary=read_json(d / "summary.json"),
        dir=d,
        alt_dirs=[p for p in dirs if p != d],
    )


def _write_manifest(spec: PipelineSpec, report: RunReport, extra, built_from: dict | None = None) -> None:
    from ..tracking.config_hash import code_version

    rows = [
        {
            "label": j.label,
            "status": j.status,
            "seconds": round(j.seconds, 3),
            "run_id": j.record.get("run_id", ""),
            "config_hash": j.record.get("config_hash", ""),
            "output_dir": j.record.get("output_dir", ""),
            "overrides": " ".join(j.overrides),
        }
        for j in report.jobs
    ]
    pd.DataFrame(rows).to_csv(report.out_dir / "jobs.csv", index=False)
    manifest = {
        "pipeline": spec.name,
        "spec": str(spec.path),
        "extra_overrides": list(extra),
        "code": ",".join(sorted({j.record.get("code_version", "") for j in report.jobs} - {""})) or code_version(),
        "seconds": round(report.seconds, 3),
        "jobs": {k: report.count(k) for k in ("ran", "reused", "failed", "missing")} | {"total": len(report.jobs)},
        "artefacts": [str(p.relative_to(report.out_dir)) for p in report.artefacts],
    }
    if built_from:  # what the outs were made from: a later unchanged run keeps them (unchanged.py)
        manifest["built_from"] = built_from
    (report.out_dir / "pipeline.json").write_text(json.dumps(manifest, indent=2))
