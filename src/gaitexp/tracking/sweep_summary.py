"""Per-job outcome records and the end-of-multirun summary table.

Every job writes ``gaitexp_job.json`` into its output folder (status finished / failed /
skipped, run id, config hash, error, compute / io / tracking seconds, end time). The summary reads
these records from the sweep folder, so it also works when the jobs ran in other
processes or machines (joblib, Ray, SLURM with a shared folder). A job that was expected
(basic sweeper: the cartesian product of the sweep overrides) but left no record is
*lost*: its worker was killed or the sweep was interrupted; a resume re-runs it.
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

JOB_STATUS_FILE = "gaitexp_job.json"
SUMMARY_JSON = "sweep_summary.json"
SUMMARY_TXT = "sweep_summary.txt"
SECONDS_SUFFIXES = ("_s", "_s_total", "_s_mean", "_s_per_job")  # metrics in seconds, logged to the ms


def write_job_status(out_dir: Path, record: dict) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = out_dir / (JOB_STATUS_FILE + ".tmp")
    tmp.write_text(json.dumps({**record, "ended_unix": record.get("ended_unix", time.time())}, indent=2, default=str))
    os.replace(tmp, out_dir / JOB_STATUS_FILE)  # atomic: a reader never sees half a record


def read_job_records(sweep_dir: Path) -> list[dict]:
    recs = []
    for f in sorted(Path(sweep_dir).rglob(JOB_STATUS_FILE)):
        try:
            recs.append(json.loads(f.read_text()))
        except (OSError, json.JSONDecodeError):
            continue
    return sorted(recs, key=lambda r: int(r.get("job_num", 0)))


def expected_jobs(config: DictConfig) -> int | None:
    """Number of jobs the basic sweeper launches for this multirun (None for other sweepers)."""
    target = str(OmegaConf.select(config, "hydra.sweeper._target_", default=""))
    if target.endswith("JobListSweeper"):
        from .sweep_expansion import read_jobs

        return len(read_jobs(OmegaConf.select(config, "hydra.sweeper.jobs_file", default=None)))
    from .sweep_expansion import basic_sweep_jobs, expands_like_basic

    if not expands_like_basic(target):
        return None

    params = OmegaConf.select(config, "hydra.sweeper.params", default=None) or {}
    return len(basic_sweep_jobs([f"{k}={v}" for k, v in params.items()] + list(config.hydra.overrides.task)))


def n_workers(config: DictConfig) -> int | None:
    """Parallel workers of the launcher, when the config says (basic: 1, joblib: n_jobs)."""
    target = str(OmegaConf.select(config, "hydra.launcher._target_", default=""))
    if target.endswith("BasicLauncher"):
        return 1
    n = OmegaConf.select(config, "hydra.launcher.n_jobs", default=None)
    if n is not None:
        n = int(n)
        return (os.cpu_count() or 1) + 1 + n if n < 0 else n  # joblib: -1 = all CPUs
    n = OmegaConf.select(config, "hydra.launcher.ray.init.num_cpus", default=None)
    return int(n) if n is not None else None


@dataclass
class SweepSummary:
    sweep_dir: str
    parent_run_id: str | None
    expected: int | None
    finished: int
    failed: int
    skipped: int
    lost: int
    wall_s: float
    workers: int | None
    compute_s_total: float
    tracking_s_mean: float
    overhead_s_per_job: float | None
    steady_overhead_s_per_job: float | None = None  # between the first and the last job's end
    compute_cpu_s_total: float | None = None  # the jobs' CPU seconds computing (records that have it)
    interrupted: bool = False
    failures: list[dict] = field(default_factory=list)
    store_children: dict[str, int] = field(default_factory=dict)

    @property
    def n_jobs(self) -> int:
        return self.finished + self.failed + self.skipped

    @property
    def ok(self) -> bool:
        return self.failed == 0 and self.lost == 0 and not self.interrupted

    def metrics(self) -> dict[str, float]:
        """The parent run's metrics: job counts, and times in seconds to the millisecond."""
        m = {
            "sweep.finished": self.finished, "sweep.failed": self.failed, "sweep.skipped": self.skipped,
            "sweep.lost": self.lost, "sweep.wall_s": self.wall_s, "sweep.compute_s_total": self.compute_s_total,
            "sweep.tracking_s_mean": self.tracking_s_mean,
        }  # fmt: skip
        if self.overhead_s_per_job is not None:
            m["sweep.overhead_s_per_job"] = self.overhead_s_per_job
        if self.steady_overhead_s_per_job is not None:
            m["sweep.steady_overhead_s_per_job"] = self.steady_overhead_s_per_job
        return {k: round(v, 3) if k.endswith(SECONDS_SUFFIXES) else v for k, v in m.items()}

    def to_json(self) -> str:
        return json.dumps({**asdict(self), "ok": self.ok}, indent=2, default=str)

    def table(self) -> str:
        exp = "?" if self.expected is None else str(self.expected)
        per = self.n_jobs or 1
        over = "n/a (worker count unknown)" if self.overhead_s_per_job is None else (
            f"{self.overhead_s_per_job:.3f} s/job  ((wall x workers - sum compute) / jobs)"
        )
        lines = [
            f"gaitexp sweep summary: {self.sweep_dir}" + (f"  (mlflow parent run {self.parent_run_id})" if self.parent_run_id else ""),
            f"  jobs expected  {exp:>6}" + ("   INTERRUPTED" if self.interrupted else ""),
            f"  finished       {self.finished:>6}",
            f"  failed         {self.failed:>6}",
            f"  skipped        {self.skipped:>6}   (a FINISHED run with the same config hash exists)",
            f"  lost           {self.lost:>6}   (no result: worker killed / sweep interrupted; resume re-runs them)",
            f"  wall time      {self.wall_s:>9.2f} s   workers: {self.workers if self.workers else '?'}",
            f"  compute        {self.compute_s_total / per:>9.3f} s/job   (sum {self.compute_s_total:.2f} s"
            + (f"; CPU {self.compute_cpu_s_total:.2f} s)" if self.compute_cpu_s_total is not None else ")"),
            f"  tracking + io  {self.tracking_s_mean:>9.3f} s/job   (in-job, mean)",
            f"  overhead       {over}",
        ]  # fmt: skip
        if self.steady_overhead_s_per_job is not None:
            lines.append(f"    steady state {self.steady_overhead_s_per_job:>9.3f} s/job  (same, from the first to the last job's end:"
                         " without start-up and summary)")  # fmt: skip
        if self.store_children:
            lines.append("  mlflow runs    " + ", ".join(f"{k} {v}" for k, v in sorted(self.store_children.items())))
        for f in self.failures:
            lines.append(f"  FAILED #{f.get('job_num')}: {f.get('overrides') or '(no overrides)'}: {f.get('error')}")
        return "\n".join(lines)


def steady_overhead(recs: list[dict], workers: int | None, since_unix: float = 0.0) -> float | None:
    """Per-job overhead between the first and the last job's end (n - 1 jobs ran in that span).

    Leaves out the fixed costs of a sweep (driver start-up, store creation, worker start-up
    up to the first result, the summary), i.e. what each additional job costs. Only the
    computing inside that span is subtracted: a job that ended ``d`` seconds after the first
    result counts at most ``d`` of its compute (another worker's first job, which computed
    mostly before the first result, e.g. while Numba kernels compiled, is not taken off the
    span). Records that ended before ``since_unix`` (left in a reused sweep folder by an
    earlier sweep) are ignored.
    """
    ends = sorted(
        (float(r["ended_unix"]), float(r.get("compute_s", 0.0)))
        for r in recs if float(r.get("ended_unix", -1.0)) >= since_unix
    )  # fmt: skip
    if not workers or len(ends) < 2 * workers + 1:
        return None
    first = ends[0][0]
    span = ends[-1][0] - first
    return (span * workers - sum(min(c, e - first) for e, c in ends[1:])) / (len(ends) - 1)


def summarise(sweep_dir: Path, config: DictConfig, wall_s: float, parent_run_id: str | None = None,
              interrupted: bool = False, records: list[dict] | None = None) -> SweepSummary:  # fmt: skip
    """The sweep's summary from its job records (``records``: already read by the caller)."""
    recs = read_job_records(sweep_dir) if records is None else records
    count = lambda s: sum(r.get("status") == s for r in recs)  # noqa: E731
    try:
        expected = expected_jobs(config)
    except Exception:  # an unusual sweeper config must never break the summary
        expected = None
    workers = n_workers(config)
    compute = float(sum(float(r.get("compute_s", 0.0)) for r in recs))
    cpu = [float(r["compute_cpu_s"]) for r in recs if r.get("compute_cpu_s") is not None]
    track = [float(r.get("tracking_s", 0.0)) + float(r.get("io_s", 0.0)) for r in recs]
    n = len(recs)
    overhead = (wall_s * workers - compute) / n if (workers and n) else None
    steady = steady_overhead(recs, workers, since_unix=time.time() - wall_s - 1.0)
    lost = max(0, expected - n) if expected is not None else 0
    failures = [{k: r.get(k) for k in ("job_num", "overrides", "error", "run_id")} for r in recs if r.get("status") == "failed"]
    return SweepSummary(
        sweep_dir=str(sweep_dir), parent_run_id=parent_run_id, expected=expected, finished=count("finished"),
        failed=count("failed"), skipped=count("skipped"), lost=lost, wall_s=float(wall_s), workers=workers,
        compute_s_total=compute, tracking_s_mean=(sum(track) / n) if n else 0.0, overhead_s_per_job=overhead,
        steady_overhead_s_per_job=steady, interrupted=interrupted, failures=failures,
        compute_cpu_s_total=sum(cpu) if cpu else None,
    )  # fmt: skip
