"""Do two joblib workers pay off? A real-data sweep on one worker and on two, a tiny sweep's
whole-command cost per job, and an unchanged re-run, in one run.

- ``real``: 24 jobs (4 estimators x 3 smoothers x ``evaluation=in_sample,loso``) on
  ``--data`` (default ``../shared/data/real``), MLflow on (a fresh SQLite store per run),
  warm caches (one warm-up sweep fills the prepared-data cache all runs share; Numba's kernel
  cache is the checkout's), figures as by default. Alternating pairs, the order swapped pair
  by pair: Hydra's basic launcher (the jobs in one process, their MLflow runs logged by the
  store writer process), ``hydra/launcher=joblib hydra.launcher.n_jobs=2`` (the workers' runs
  logged by the store writer too, through the run spool), and each with
  ``tracking.writer=inline`` (the runs logged in the jobs' processes). Per run: the command's wall time and CPU seconds (all its
  processes, sampled), the sum of in-job compute, wall and CPU (``sweep_summary.json``), the in-job tracking + files per job, the worker processes that ran
  jobs (distinct ``gaitexp.pid`` tags of the runs: more than the workers = loky replaced
  one) and loky's "A worker stopped" warnings, and the 1-min load average before and after.
- ``tiny``: 40 tiny synthetic jobs, basic launcher, ``figures.enabled=false``: wall of the
  whole command per job; references: the same with ``tracking.writer=inline`` (the MLflow runs
  logged in the command's process instead of the store writer's), ``tracking=none`` and a
  no-op task.
- ``rerun``: the real sweep again on the last basic run's store (every job FINISHED there):
  wall, jobs answered from the store without being launched.

    python benchmarks/sweep_workers.py [--pairs 2] [--data ../shared/data/real] [--out F.json]
    python benchmarks/sweep_workers.py --from-json F.json --publish docs/results/tables [--table NAME]

Targets (ratios within the run): two workers' wall <= 0.6 x the basic launcher's; no worker
replaced; two workers' in-job compute <= 1.2 x one's; tiny sweep <= 0.25 s per job.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REAL_AXES = ["dataset=tidy", "estimator=piecewise_sigmoid,atan2_int,atan2_dot,time_based",
             "smoother=kalman,kalman_adaptive,none", "evaluation=in_sample,loso"]  # fmt: skip
TINY = ["dataset=synthetic", "dataset.n_subjects=2", "dataset.strides_per_mode=5", "dataset.modes=[LW]",
        "figures.enabled=false"]  # fmt: skip
LAUNCHERS = {"basic": [], "joblib x2": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"],
             "basic, inline": ["tracking.writer=inline"],  # the basic launcher without the store writer process
             "joblib x2, inline": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "tracking.writer=inline"]}
TWO = "joblib x2"
TWO_INLINE = "joblib x2, inline"  # the workers log their own runs (each imports MLflow), the driver opens the store
LOKY_REPLACED = "A worker stopped while some jobs were given to the executor"
# gaitexp's config, schemas and sweeper with a task that does nothing: what Hydra and gaitexp's
# imports cost a sweep of these jobs before any job works (no MLflow: tracking=none, no callback)
NOOP_APP = """import hydra
from gaitexp.entry.app import _register_resolvers
from gaitexp.schemas import register_all
from gaitexp.schemas.conf_tree import conf_dir

if __name__ == "__main__":
    register_all()
    _register_resolvers()
    hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(lambda cfg: 0.0)()
"""
NOOP_OVERRIDES = ["tracking=none", "~hydra.callbacks.mlflow_sweep"]
# what a tracked command pays MLflow once beyond the no-op command: its client and SQLite store
# imported and a fresh store opened, after the modules the no-op command imports too
MLFLOW_OPEN = """import json, sys, time
import hydra, numpy, pandas, gaitexp.schemas  # the no-op command's imports: not counted
t0, w0 = time.process_time(), time.perf_counter()
from mlflow.tracking import MlflowClient
import mlflow.store.tracking.sqlalchemy_store
MlflowClient(tracking_uri="sqlite:///" + sys.argv[1]).search_experiments(max_results=1)
print(json.dumps({"cpu_s": time.process_time() - t0, "wall_s": time.perf_counter() - w0}))
"""


# one tiny job's MLflow run as gaitexp's tracker logs it (resume look-up, create, params + metrics,
# the job folder's files, terminal status), outside Hydra: its params, metrics, tags and folder
# are those of the tiny sweep's job 0, logged again under other config hashes into a fresh store
LOG_RUNS = """import json, sys, time
from pathlib import Path
from mlflow.tracking import MlflowClient
from gaitexp.tracking.mlflow_store import MlflowTracker
src, root, n = MlflowClient(tracking_uri=sys.argv[1]), sys.argv[2], int(sys.argv[3])
exp = src.get_experiment_by_name("gaitexp").experiment_id
run = src.search_runs([exp], filter_string="tags.`gaitexp.job_num` = '0'", max_results=1)[0]
folder = Path(run.data.tags["gaitexp.output_dir"])
keep = ("gaitexp.overrides", "gaitexp.job_num", "gaitexp.output_dir", "gaitexp.code_version")
tags = {k: v for k, v in run.data.tags.items() if k in keep}
tracker = MlflowTracker(root=root, experiment="gaitexp")
tracker.find_finished("warm-up")  # the fresh store made and opened: not counted
t0, w0 = time.process_time(), time.perf_counter()
for i in range(n):
    tracker.find_finished(f"h{i}")
    tracker.log_job(f"r{i}", run.data.params, run.data.metrics, tags, folder, config_hash=f"h{i}")
print(json.dumps({"cpu_s": (time.process_time() - t0) / n, "wall_s": (time.perf_counter() - w0) / n}))
"""


def log_run_cost(work: Path, uri: str, n: int = 20) -> dict:
    """CPU and wall per job of gaitexp's tracker logging the tiny sweep's job 0 again, ``n`` times."""
    (work / "log_runs.py").write_text(LOG_RUNS)
    env = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "PYTHONWARNINGS": "ignore"}
    out = subprocess.run([sys.executable, "log_runs.py", uri, str(work / "runs_alone"), str(n)], cwd=work, env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def mlflow_open_cost(work: Path) -> dict:
    """CPU and wall of MLflow's import and a fresh store's creation, in a process of its own."""
    (work / "mlflow_open.py").write_text(MLFLOW_OPEN)
    env = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "PYTHONWARNINGS": "ignore"}
    out = subprocess.run([sys.executable, "mlflow_open.py", str(work / "fresh" / "mlflow.db")], cwd=work, env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def job_pids(uri: str) -> int:
    """Distinct processes that ran the store's jobs (``gaitexp.job_pid`` tags; ``gaitexp.pid``,
    the process that logged the run, where a run has none)."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    exps = [e.experiment_id for e in client.search_experiments()]
    runs = client.search_runs(exps, max_results=5000) if exps else []
    return len({r.data.tags.get("gaitexp.job_pid", r.data.tags.get("gaitexp.pid")) for r in runs
                if r.data.tags.get("gaitexp.config_hash")})  # fmt: skip


def process_tree_cpu(proc: subprocess.Popen, every_s: float = 0.2) -> dict:
    """CPU seconds (user + system) of ``proc`` and all its descendants, sampled until it exits
    (a process's last ``every_s`` is missed): what the command cost, whatever the load. Returns
    the total, the command's own process's share (``parent_cpu_s``) and the timeline
    ``[(unix time, total CPU so far), ...]``."""
    import psutil

    last: dict[int, float] = {}
    root = psutil.Process(proc.pid)
    timeline = []
    while proc.poll() is None:
        try:
            tree = [root, *root.children(recursive=True)]
        except psutil.Error:
            tree = []
        for p in tree:
            try:
                t = p.cpu_times()
                last[p.pid] = t.user + t.system
            except psutil.Error:
                pass
        timeline.append((time.time(), sum(last.values())))
        time.sleep(every_s)
    return {"cpu_s": sum(last.values()), "parent_cpu_s": last.get(proc.pid), "timeline": timeline}


def cpu_at(timeline: list, unix: float) -> float:
    """Total CPU of the command at ``unix`` (the last sample before it)."""
    before = [c for t, c in timeline if t <= unix]
    return before[-1] if before else 0.0


def job_phase(records: list[dict], t0_unix: float, t1_unix: float, timeline: list) -> dict:
    """The command's serial parts around its jobs: from its start to the first job's start
    (imports, store, composes) and from the last job's end to its exit (summary, parent run),
    wall and CPU; a job starts ``compute_s + io_s + tracking_s`` before its record's end."""
    ran = [r for r in records if r.get("status") in ("finished", "failed") and r.get("ended_unix")]
    if not ran:
        return {}
    first = min(float(r["ended_unix"]) - float(r.get("compute_s", 0)) - float(r.get("io_s", 0)) - float(r.get("tracking_s", 0))
                for r in ran)  # fmt: skip
    last = max(float(r["ended_unix"]) for r in ran)
    total = timeline[-1][1] if timeline else 0.0
    return {
        "serial_wall_s": (first - t0_unix) + (t1_unix - last), "jobs_wall_s": last - first,
        "serial_cpu_s": cpu_at(timeline, first) + (total - cpu_at(timeline, last)),
        "jobs_cpu_s": cpu_at(timeline, last) - cpu_at(timeline, first),
    }  # fmt: skip


def sweep(work: Path, name: str, overrides: list[str], app: list[str] | None = None) -> dict:
    """One ``gaitexp -m`` in ``work`` (its store ``work/outputs/mlflow.db``): wall, summary, workers.
    ``app``: another command in gaitexp's place (the no-op reference)."""
    sweep_dir = work / name
    argv = [*(app or [str(Path(sys.executable).parent / "gaitexp")]), "-m", *overrides, f"hydra.sweep.dir={sweep_dir}"]
    env = {**os.environ, "PYTHONWARNINGS": "ignore::DeprecationWarning"}
    env.pop("GAITEXP_FAULT", None)
    load_before = os.getloadavg()[0]
    log_file = work / f"{name}.log"
    t0, t0_unix = time.perf_counter(), time.time()
    with open(log_file, "w") as log:
        proc = subprocess.Popen(argv, cwd=work, stdout=log, stderr=subprocess.STDOUT, text=True, env=env)
        cpu = process_tree_cpu(proc)
    wall, t1_unix = time.perf_counter() - t0, time.time()
    text = log_file.read_text()
    summary = json.loads((sweep_dir / "sweep_summary.json").read_text()) if (sweep_dir / "sweep_summary.json").is_file() else {}
    records = [json.loads(f.read_text()) for f in sweep_dir.rglob("gaitexp_job.json")]
    return {
        "name": name, "exit_code": proc.returncode, "wall_s": wall, "cpu_s": cpu["cpu_s"], "parent_cpu_s": cpu["parent_cpu_s"],
        **job_phase(records, t0_unix, t1_unix, cpu["timeline"]),
        "compute_cpu_s_total": summary.get("compute_cpu_s_total"), "load_before": load_before, "load_after": os.getloadavg()[0],
        "finished": summary.get("finished"), "skipped": summary.get("skipped"), "failed": summary.get("failed"),
        "lost": summary.get("lost"), "compute_s_total": summary.get("compute_s_total"),
        "tracking_io_s_mean": summary.get("tracking_s_mean"),
        "answered_before_launch": sum(bool(r.get("answered_before_launch")) for r in records),
        "loky_replaced_warnings": text.count(LOKY_REPLACED),
    }  # fmt: skip


def real_run(base: Path, k: int, launcher: str, data: Path, cache: Path) -> tuple[dict, Path]:
    work = base / f"real_{k}_{launcher.replace(' ', '').replace(',', '_')}"
    work.mkdir(parents=True)
    r = sweep(work, "sweep", [*REAL_AXES, f"dataset.root={data}", f"cache.dir={cache}", *LAUNCHERS[launcher]])
    r.update(launcher=launcher, pair=k, job_processes=job_pids(f"sqlite:///{work / 'outputs' / 'mlflow.db'}"))
    print(f"  pair {k} {launcher}: {r['wall_s']:.1f} s, compute {r['compute_s_total']:.1f} s, "
          f"{r['job_processes']} job process(es), load {r['load_before']:.1f}->{r['load_after']:.1f}", flush=True)  # fmt: skip
    return r, work


def measure(args) -> dict:
    base = Path(args.workdir or tempfile.mkdtemp(prefix="gaitexp_sweep_workers_"))
    base.mkdir(parents=True, exist_ok=True)
    cache = base / "cache"
    data = args.data.resolve()
    runs, last_basic, rerun = [], None, None
    if args.pairs:
        print(f"warm-up: the real sweep once (prepared-data cache in {cache})", flush=True)
        warm = base / "warm_up"
        warm.mkdir()
        sweep(warm, "sweep", [*REAL_AXES, f"dataset.root={data}", f"cache.dir={cache}", "tracking=none"])
    for k in range(1, args.pairs + 1):
        order = list(LAUNCHERS) if k % 2 else list(reversed(LAUNCHERS))
        for launcher in order:
            r, work = real_run(base, k, launcher, data, cache)
            runs.append(r)
            last_basic = work if launcher == "basic" else last_basic
    print("tiny: 40 synthetic jobs, basic launcher", flush=True)
    tiny_work = base / "tiny"
    tiny_work.mkdir()
    tiny = sweep(tiny_work, "sweep", [*TINY, "seed=range(40)"])
    print(f"  {tiny['wall_s']:.1f} s", flush=True)
    tiny_refs = {"untracked": sweep(tiny_work, "untracked", [*TINY, "seed=range(40)", "tracking=none"])}
    inline_work = base / "tiny_inline"  # the MLflow runs logged in the command's own process, a fresh store too
    inline_work.mkdir()
    tiny_refs["inline"] = sweep(inline_work, "sweep", [*TINY, "seed=range(40)", "tracking.writer=inline"])
    (tiny_work / "noop_app.py").write_text(NOOP_APP)
    tiny_refs["noop"] = sweep(tiny_work, "noop", [*TINY, "seed=range(40)", *NOOP_OVERRIDES],
                              app=[sys.executable, str(tiny_work / "noop_app.py")])  # fmt: skip
    tiny_refs["mlflow_open"] = mlflow_open_cost(tiny_work)
    tiny_refs["log_run"] = log_run_cost(tiny_work, f"sqlite:///{tiny_work / 'outputs' / 'mlflow.db'}")
    print(f"  tracking=none {tiny_refs['untracked']['wall_s']:.1f} s, no-op task {tiny_refs['noop']['wall_s']:.1f} s, "
          f"MLflow imported + a fresh store opened {tiny_refs['mlflow_open']['wall_s']:.1f} s", flush=True)  # fmt: skip
    if last_basic is not None:
        print("re-run: the real sweep on the last basic run's store", flush=True)
        rerun = sweep(last_basic, "rerun", [*REAL_AXES, f"dataset.root={data}", f"cache.dir={cache}"])
        print(f"  {rerun['wall_s']:.1f} s, {rerun['answered_before_launch']} answered before launch", flush=True)
    if args.workdir is None:
        shutil.rmtree(base, ignore_errors=True)
    return {"argv": " ".join(sys.argv[1:]), "cpus": os.cpu_count(), "real": runs, "tiny": tiny, "tiny_refs": tiny_refs,
            "rerun": rerun}  # fmt: skip


def ratios(result: dict) -> dict:
    """Per pair: two workers' wall and compute over the basic launcher's."""
    by_pair: dict[int, dict] = {}
    for r in result["real"]:
        by_pair.setdefault(r["pair"], {})[r["launcher"]] = r
    out = {"wall": [], "compute": [], "cpu": [], "compute_cpu": [], "bound": [], "wall_inline": [], "writer": [],
           "two_writer": [], "two_writer_cpu": []}  # fmt: skip
    for pair in sorted(by_pair):
        one, two, inline = by_pair[pair].get("basic"), by_pair[pair].get(TWO), by_pair[pair].get("basic, inline")
        two_inline = by_pair[pair].get(TWO_INLINE)
        if two and two_inline:
            out["two_writer"].append(two["wall_s"] / two_inline["wall_s"])
            if two.get("cpu_s") and two_inline.get("cpu_s"):
                out["two_writer_cpu"].append(two["cpu_s"] / two_inline["cpu_s"])
        if inline and two:
            out["wall_inline"].append(two["wall_s"] / inline["wall_s"])
        if inline and one:
            out["writer"].append(one["wall_s"] / inline["wall_s"])
        if one and two:
            out["wall"].append(two["wall_s"] / one["wall_s"])
            out["compute"].append(two["compute_s_total"] / one["compute_s_total"])
            if one.get("cpu_s") and two.get("cpu_s"):
                out["cpu"].append(two["cpu_s"] / one["cpu_s"])
            if one.get("serial_wall_s") is not None:
                out["bound"].append(two_core_bound(one) / one["wall_s"])
            if one.get("compute_cpu_s_total") and two.get("compute_cpu_s_total"):
                out["compute_cpu"].append(two["compute_cpu_s_total"] / one["compute_cpu_s_total"])
    return out


def two_core_bound(basic: dict) -> float:
    """The least wall two workers could take for a basic-launcher run's work on 2 cores: its
    serial parts (start-up before the first job, the end after the last) as they are, its job
    phase at best halved, and no faster than its CPU on two cores (no second interpreter, no
    extra CPU, perfect balance): ``serial wall + max(job phase wall, job phase CPU) / 2``."""
    return basic["serial_wall_s"] + max(basic["jobs_wall_s"], basic["jobs_cpu_s"]) / 2


def tiny_floor(tiny: dict, refs: dict) -> str:
    """CPU per job no tracked tiny sweep can go below: the no-op command (Hydra, gaitexp's imports,
    config and sweeper), the jobs' own compute and MLflow's one-off import and fresh store."""
    if not all(k in refs for k in ("noop", "mlflow_open")) or tiny.get("compute_cpu_s_total") is None:
        return "n/a"
    total = refs["noop"]["cpu_s"] + tiny["compute_cpu_s_total"] + refs["mlflow_open"]["cpu_s"]
    return f"{total / 40:.3f} s/job ({total:.1f} s)"


def secs(v) -> str:
    return "n/a" if v is None else f"{v:.1f} s"


def table(result: dict) -> list[str]:
    lines = ["| run | launcher | wall | CPU, all processes | in-job compute: wall (sum) | in-job compute: CPU (sum) "
             "| tracking + files per job (in-job) | finished / skipped / lost | processes that ran jobs | loky 'worker stopped' "
             "| load (1 min) before / after |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in result["real"]:
        lines.append(
            f"| pair {r['pair']} | {r['launcher']} | {r['wall_s']:.1f} s | {secs(r.get('cpu_s'))} | {r['compute_s_total']:.1f} s "
            f"| {secs(r.get('compute_cpu_s_total'))} | {r['tracking_io_s_mean']:.3f} s "
            f"| {r['finished']} / {r['skipped']} / {r['lost']} | {r['job_processes']} | {r['loky_replaced_warnings']} "
            f"| {r['load_before']:.1f} / {r['load_after']:.1f} |"
        )  # fmt: skip
    q = ratios(result)
    def fmt(xs: list[float]) -> str:
        return f"{', '.join(f'{x:.2f}' for x in xs)} (median {statistics.median(xs):.2f})" if xs else "n/a"

    t, re, refs = result["tiny"], result.get("rerun"), result.get("tiny_refs", {})
    two = [r for r in result["real"] if r["launcher"] in (TWO, TWO_INLINE)]
    basic = [r for r in result["real"] if r["launcher"] == "basic" and r.get("serial_wall_s") is not None]
    floor = tiny_floor(t, refs)
    lr = refs.get("log_run")
    run_alone = f"CPU {lr['cpu_s']:.3f} s, wall {lr['wall_s']:.3f} s" if lr else "n/a"
    per_job = ", ".join(f"{name} {refs[k]['wall_s'] / 40:.3f} s/job (CPU {refs[k]['cpu_s'] / 40:.3f})"
                        for k, name in (("inline", "`tracking.writer=inline`"), ("untracked", "`tracking=none`"),
                                        ("noop", "no-op task")) if k in refs)  # fmt: skip
    serial_two = ", ".join(f"{r['launcher']}: {r['serial_wall_s']:.1f} s / {r['serial_cpu_s']:.1f} s"
                           for r in two if r.get("serial_wall_s") is not None)  # fmt: skip
    serial = ", ".join(f"{r['serial_wall_s']:.1f} s / {r['serial_cpu_s']:.1f} s" for r in basic)
    split = ", ".join(f"{r['launcher']}: {r['parent_cpu_s']:.1f} s / {r['cpu_s'] - r['parent_cpu_s']:.1f} s"
                      for r in result["real"] if r["launcher"] in (TWO, TWO_INLINE) and r.get("parent_cpu_s"))  # fmt: skip
    lines += [
        "",
        "| question | measured | target |",
        "|---|---|---|",
        f"| two workers' wall / basic's (per pair) | {fmt(q['wall'])} | <= 0.6 |",
        f"| the same against the basic launcher with `tracking.writer=inline` (per pair) | {fmt(q['wall_inline'])} | |",
        f"| basic launcher's wall, store writer / inline (per pair) | {fmt(q['writer'])} | |",
        f"| two workers, store writer / inline (`tracking.writer=inline`): wall (per pair) | {fmt(q['two_writer'])} | |",
        f"| the same, CPU seconds, all processes (per pair) | {fmt(q['two_writer_cpu'])} | |",
        f"| two workers' in-job compute / basic's, wall (per pair) | {fmt(q['compute'])} | <= 1.2 |",
        f"| the same, CPU seconds (per pair) | {fmt(q['compute_cpu'])} | |",
        f"| two workers' CPU, all processes / basic's (per pair) | {fmt(q['cpu'])} | |",
        f"| loky workers replaced (two-worker runs: 'worker stopped' warnings; processes that ran jobs) "
        f"| {sum(r['loky_replaced_warnings'] for r in two)}; {', '.join(str(r['job_processes']) for r in two)} | 0; 2 |",
        f"| two-core bound: basic run's serial wall + max(its job phase's wall, CPU) / 2, over its wall (per pair) "
        f"| {fmt(q['bound'])} | |",
        f"| basic run's serial part: start-up before the first job + end after the last, wall / CPU (per pair) "
        f"| {serial or 'n/a'} | |",
        f"| two workers' serial part: start-up before the first job + end after the last, wall / CPU (per run) "
        f"| {serial_two or 'n/a'} | |",
        f"| two workers' CPU: the command's own process / its other processes (workers, store writer) "
        f"| {split or 'n/a'} | |",
        f"| 40 tiny jobs, basic launcher, figures off: whole command | {t['wall_s']:.1f} s = {t['wall_s'] / 40:.3f} s/job "
        f"(CPU, all processes: {secs(t.get('cpu_s'))}; load {t['load_before']:.1f} / {t['load_after']:.1f}) "
        f"| <= 0.25 s/job |",
        f"| the same 40 jobs, whole command: {per_job or 'n/a'} | in-job compute {secs(t.get('compute_s_total'))} "
        f"(CPU {secs(t.get('compute_cpu_s_total'))}) | |",
        f"| floor of a tracked tiny job, CPU: no-op command + in-job compute + MLflow imported and a fresh store "
        f"opened ({secs(refs.get('mlflow_open', {}).get('cpu_s'))}), per job | {floor} | <= 0.25 s/job |",
        f"| one tiny job's MLflow run logged by gaitexp's tracker alone (resume look-up + log_job, outside Hydra), "
        f"per job | {run_alone} | |",
    ]  # fmt: skip
    if re:
        lines.append(
            f"| unchanged re-run of the real sweep (basic launcher, every job FINISHED in the store) | {re['wall_s']:.1f} s "
            f"(CPU {secs(re.get('cpu_s'))}), {re['answered_before_launch']} of 24 answered before launch, {re['skipped']} skipped "
            f"(load {re['load_before']:.1f} / {re['load_after']:.1f}) | no multirun |"
        )  # fmt: skip
    return lines


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=2, help="alternating basic / two-worker pairs of the real sweep (0: the tiny sweep only)")
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data" / "real")
    ap.add_argument("--workdir", type=Path, default=None, help="keep the stores and sweeps here (default: a temporary folder)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--from-json", type=Path, default=None, metavar="FILE", help="no measuring: publish a saved --out file")
    ap.add_argument("--publish", type=Path, default=None, help="write sweep_workers/<--table>.md under this folder")
    ap.add_argument("--table", default="sweep_workers")
    args = ap.parse_args()
    if args.from_json:
        result = json.loads(args.from_json.read_text())
    else:
        if not args.data.is_dir():
            sys.exit(f"--data {args.data}: no such folder (the shared real recordings)")
        result = measure(args)
        if args.out:
            args.out.write_text(json.dumps(result, indent=2))
    print("\n".join(table(result)))
    if args.publish:
        print("published", publish_table(args.publish, "sweep_workers", args.table, table(result), Path(__file__).name, result["argv"]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
