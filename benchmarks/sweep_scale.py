"""Sweep at scale: a 200-job multirun with 2 joblib workers on a fresh SQLite store.

Reports finished / lost / duplicated runs (from the store, not from the sweep's own
bookkeeping), the sweep's wall time, and the per-job overhead of the sweep machinery
against a reference measured in the same run: the same 200 job configs computed
in-process in a loop (compose + ``run_job``, no outputs, no tracking).

    per-job overhead = (workers x sweep wall - loop compute) / jobs

i.e. worker-seconds per job not spent computing (process start-up, Hydra, outputs,
MLflow, locking, waiting). Target: well under 1 s. ``steady_overhead_s_per_job`` is the same
between the first and the last job's end: what each additional job costs, without the fixed
start-up (fresh store, worker imports) and summary. ``compose_s_per_job`` (one Hydra compose,
measured in the loop) is what ``--sweeper basic`` adds per job in the driver, serially,
before the first job starts (``parallel_check`` spreads it over the workers), and what every
worker spends per job before it computes;
``bare_hydra_compose_s`` is the same for a one-key Hydra app (Hydra's own config only): the
floor of the per-job compose any Hydra launcher pays. ``hydra_floor_steady_s_per_job`` is the
steady overhead of a sweep of the same number of jobs of that one-key app, with a task that
only writes its end time, on the same launcher and workers, in the same run: what Hydra's
joblib launcher costs per job before gaitexp does anything (the job's compose in the worker,
its plugin set-up, ``run_job``'s config files and logging, loky's dispatch).
``steady_above_loop_s_per_job`` is the steady overhead less the loop's compose per job: what
the sweep adds per job over running the same jobs in a loop (which composes each one too).

    python benchmarks/sweep_scale.py [--jobs 200] [--workers 2] [--sweeper parallel_check|basic|quick_check] [--out result.json]
    python benchmarks/sweep_scale.py --from-json a.json b.json --publish docs/results/tables [--table NAME]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402

TINY = ["dataset=synthetic", "dataset.n_subjects=2", "dataset.strides_per_mode=5", "dataset.modes=[LW]",
        "figures.enabled=false"]  # fmt: skip


def loop_reference(n_jobs: int) -> tuple[float, float, float]:
    """(wall s, compute s, compose s) of the same jobs run one after another in this process."""
    from hydra import compose, initialize_config_dir

    from gaitexp.entry.app import conf_dir
    from gaitexp.engine.job import run_job
    from gaitexp.schemas import register_all

    register_all()
    t0 = time.perf_counter()
    compute = composing = 0.0
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        for seed in range(n_jobs):
            tc = time.perf_counter()
            cfg = compose("config", [*TINY, f"seed={seed}"])
            tr = time.perf_counter()
            run_job(cfg)
            compute += time.perf_counter() - tr
            composing += tr - tc
    return time.perf_counter() - t0, compute, composing


def bare_hydra_compose_s(n: int = 20) -> float:
    """Seconds per compose of a one-key Hydra app (Hydra's own config only), with its
    ``hydra`` node as a launcher's worker composes it: the floor of any per-job compose."""
    from hydra import compose, initialize_config_dir

    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "config.yaml").write_text("a: 1\n")
        with initialize_config_dir(d, version_base="1.3"):
            compose("config", [], return_hydra_config=True)
            t0 = time.perf_counter()
            for seed in range(n):
                compose("config", [f"+seed={seed}"], return_hydra_config=True)
            return (time.perf_counter() - t0) / n


NOOP_APP = """import json, os, time
import hydra
from hydra.core.hydra_config import HydraConfig


@hydra.main(config_path=".", config_name="config", version_base="1.3")
def task(cfg):
    with open(os.path.join(HydraConfig.get().runtime.output_dir, "gaitexp_job.json"), "w") as f:
        json.dump({"ended_unix": time.time(), "compute_s": 0.0}, f)


if __name__ == "__main__":
    task()
"""


def hydra_floor_steady_s(work: Path, n_jobs: int, workers: int, overrides: list[str]) -> float | None:
    """Steady overhead per job of a sweep of a no-op one-key Hydra app (same launcher, jobs and
    workers): Hydra's own per-job cost, measured like gaitexp's (``steady_overhead``)."""
    from gaitexp.tracking.sweep_summary import read_job_records, steady_overhead

    app = work / "noop_app"
    app.mkdir(parents=True, exist_ok=True)
    (app / "config.yaml").write_text("a: 1\nhydra:\n  job:\n    chdir: false\n")
    (app / "noop_app.py").write_text(NOOP_APP)
    sweep = work / "noop_sweep"
    argv = [sys.executable, str(app / "noop_app.py"), "-m", f"+seed=range({n_jobs})", "hydra/launcher=joblib",
            f"hydra.launcher.n_jobs={workers}", f"hydra.sweep.dir={sweep}", *overrides]  # fmt: skip
    proc = subprocess.run(argv, cwd=work, capture_output=True, text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    if proc.returncode != 0:
        print(f"no-op Hydra sweep failed ({proc.returncode}): {proc.stderr[-2000:]}", flush=True)
        return None
    return steady_overhead(read_job_records(sweep), workers)


def above_loop(r: dict) -> float | None:
    """Steady overhead per job beyond what the in-process loop spends per job outside its
    computation (one compose): what the sweep machinery adds over running the jobs in a loop."""
    steady = r.get("steady_overhead_s_per_job")
    return None if steady is None else steady - r["compose_s_per_job"]


def ratio(r: dict) -> float | None:
    """Steady overhead per job over Hydra's floor measured in the same run (the figure a busy machine inflates least)."""
    steady, floor = r.get("steady_overhead_s_per_job"), r.get("hydra_floor_steady_s_per_job")
    return steady / floor if steady is not None and floor else None


def publish(results: list[dict], dest: Path, argv: str, table: str = "sweep_scale") -> Path:
    """``sweep_scale/<table>.md``: one row per saved run (``--out`` files, in the order given)."""

    def s(v, fmt=".3f"):
        return "n/a" if v is None else format(v, fmt)

    lines = ["| run | jobs / workers / sweeper | finished / lost / duplicated | sweep wall | loop wall "
             "| compose/job (loop) | steady overhead/job | Hydra's floor/job (no-op app) | steady / floor | above the floor "
             "| above the loop (compose in both) | job's tracking + files (in the job, mean) | load average (1 min, at the end) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for i, r in enumerate(results, 1):
        sweeper = r["sweeper"] + (f" {r['overrides']}" if r.get("overrides") else "")
        lines.append(
            f"| {r.get('label') or i} | {r['jobs']} / {r['workers']} / {sweeper} | {r['finished_runs']} / {r['lost']} / {r['duplicated']} "
            f"| {r['sweep_wall_s']:.1f} s | {r['loop_wall_s']:.1f} s | {r['compose_s_per_job']:.3f} s "
            f"| {s(r.get('steady_overhead_s_per_job'))} s | {s(r.get('hydra_floor_steady_s_per_job'))} s | {s(ratio(r), '.2f')} "
            f"| {s(r.get('steady_above_hydra_floor_s_per_job'))} s | {s(above_loop(r))} s | {s(r.get('in_job_tracking_io_s_mean'))} s "
            f"| {s(r.get('load_avg_1min'), '.1f')} on {r.get('cpus', '?')} cores |"
        )  # fmt: skip
    return publish_table(dest, "sweep_scale", table, lines, Path(__file__).name, argv)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--from-json", type=Path, nargs="+", default=None, metavar="FILE",
                    help="no measuring: write the --publish table from saved --out files (one row each)")
    ap.add_argument("--publish", type=Path, default=None, help="write sweep_scale/<--table>.md under this folder")
    ap.add_argument("--table", default="sweep_scale", help="file name (no suffix) of the --publish table")
    ap.add_argument("--label", default=None, help="the run's name in a published table (kept in --out)")
    ap.add_argument("--jobs", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--workdir", type=Path, default=None,
                    help="keep the stores and outputs here (default: a temporary folder, removed when the run finishes)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--sweeper", default="parallel_check",
                    help="hydra/sweeper entry: parallel_check (gaitexp's default: every job checked up front on the "
                         "workers), basic (Hydra's: checked in the driver), quick_check (first job of a batch checked)")  # fmt: skip
    ap.add_argument("overrides", nargs="*", help="extra overrides for the sweep, e.g. hydra.launcher.batch_size=8")
    args = ap.parse_args()
    if args.from_json:
        if args.publish is None:
            sys.exit("--from-json needs --publish")
        saved = [json.loads(f.read_text()) for f in args.from_json]
        # the measuring command when one run is published (as the other benchmarks do), else the files
        argv = saved[0].get("argv") if len(saved) == 1 else None
        if not argv:
            argv = "--from-json " + " ".join(f.name for f in args.from_json) + f" --publish {args.publish}"
            argv += f" --table {args.table}" if args.table != "sweep_scale" else ""
        print("published", publish(saved, args.publish, argv, args.table))
        return 0
    work = args.workdir or Path(tempfile.mkdtemp(prefix="gaitexp_sweep_scale_"))
    work.mkdir(parents=True, exist_ok=True)
    if (work / "outputs" / "mlflow.db").exists():
        sys.exit(f"{work}/outputs/mlflow.db exists: the benchmark needs a fresh store")
    sweep_dir = work / "sweep"
    gaitexp = Path(sys.executable).parent / "gaitexp"
    argv = [str(gaitexp), "-m", *TINY, f"seed=range({args.jobs})", "hydra/launcher=joblib",
            f"hydra.launcher.n_jobs={args.workers}", f"hydra.sweep.dir={sweep_dir}", f"hydra/sweeper={args.sweeper}", *args.overrides]  # fmt: skip
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    env.pop("GAITEXP_FAULT", None)
    print(f"sweep: {args.jobs} jobs, {args.workers} joblib workers, sweeper {args.sweeper}, fresh store in {work}", flush=True)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, cwd=work, capture_output=True, text=True, env=env)
    sweep_wall = time.perf_counter() - t0
    (work / "sweep.log").write_text(proc.stdout + proc.stderr)

    from gaitexp.tracking.audit import audit_store

    audit = audit_store(f"sqlite:///{work / 'outputs' / 'mlflow.db'}", "gaitexp")
    summary = json.loads((sweep_dir / "sweep_summary.json").read_text())
    print("reference: the same jobs in-process in a loop ...", flush=True)
    loop_wall, loop_compute, loop_compose = loop_reference(args.jobs)
    bare_compose = bare_hydra_compose_s()
    print("reference: a no-op Hydra app swept the same way ...", flush=True)
    hydra_launcher_overrides = [o for o in args.overrides if o.startswith("hydra.launcher.")]
    floor = hydra_floor_steady_s(work, args.jobs, args.workers, hydra_launcher_overrides)

    finished = audit.by_status.get("FINISHED", 0)
    result = {
        "label": args.label, "argv": " ".join(sys.argv[1:]), "jobs": args.jobs, "workers": args.workers, "sweeper": args.sweeper, "overrides": " ".join(args.overrides),
        "exit_code": proc.returncode,
        "finished_runs": finished, "distinct_finished_configs": audit.finished_hashes,
        "lost": args.jobs - audit.finished_hashes, "duplicated": finished - audit.finished_hashes,
        "failed_runs": audit.by_status.get("FAILED", 0), "sweep_parent_runs": audit.sweeps,
        "sweep_wall_s": sweep_wall, "sweep_reported_wall_s": summary["wall_s"],
        "in_sweep_compute_s": summary["compute_s_total"], "in_job_tracking_io_s_mean": summary["tracking_s_mean"],
        "loop_wall_s": loop_wall, "loop_compute_s": loop_compute, "compose_s_per_job": loop_compose / args.jobs,
        "bare_hydra_compose_s": bare_compose,
        "overhead_s_per_job_vs_loop": (args.workers * sweep_wall - loop_compute) / args.jobs,
        "overhead_s_per_job_in_sweep": summary["overhead_s_per_job"],
        "steady_overhead_s_per_job": summary.get("steady_overhead_s_per_job"),
        "hydra_floor_steady_s_per_job": floor,
        "steady_above_hydra_floor_s_per_job": (
            summary["steady_overhead_s_per_job"] - floor if floor is not None and summary.get("steady_overhead_s_per_job") is not None else None
        ),
        "speedup_vs_loop": loop_wall / sweep_wall, "load_avg_1min": os.getloadavg()[0], "cpus": os.cpu_count(),
    }  # fmt: skip
    result["steady_above_loop_s_per_job"] = above_loop(result)
    w = max(len(k) for k in result)
    for k, v in result.items():
        print(f"  {k:<{w}}  {v:.3f}" if isinstance(v, float) else f"  {k:<{w}}  {v}")
    if args.out:
        args.out.write_text(json.dumps(result, indent=2))
    ok = result["lost"] == 0 and result["duplicated"] == 0 and proc.returncode == 0
    print("OK" if ok else f"FAIL: runs lost or duplicated (see {work / 'sweep.log'})")
    if ok and args.workdir is None:  # the sweep's store and job folders; a failed run keeps them
        shutil.rmtree(work)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
