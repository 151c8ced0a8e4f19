"""Wall and CPU time of ``gaitexp-pipeline run all`` on the synthetic default, cold and warm.

Usage::

    python benchmarks/run_all_time.py [--repeats 3] [--src after=src] [--src before=/path/to/older/src]
        [--out result.json] [--publish docs/results/tables] [-- extra overrides]
    python benchmarks/run_all_time.py --from-json result.json --publish docs/results/tables

Per repeat and per ``--src`` (a package source folder put first on ``PYTHONPATH``, e.g. a
``git worktree`` of an older commit; the sources alternate, so "before" and "after" share the
machine's state), one *cold* run: a fresh MLflow store, prepared-data cache and outputs
folder in a temporary directory. An uncounted run per source comes first (it compiles that
source's Numba kernels, once per machine and checkout).
After the last repeat, one *warm* run per source on its last store: every job is reused
(and a pipeline whose outs were written from those runs by the same code keeps them); then
one more after another experiment was created in that store (*warm, store written since*:
every job looked up in the store again).
Each run is the command as a user types it, as a subprocess (its console-script entry
point: ``pipelines.cli.cli``; ``entry.pipeline_cli`` and its ``main`` in older sources); wall time, CPU time (user
+ system, children included) and exit code come from ``os.wait4``. Every cold run's tables
(``*/tables/*.csv``) are compared with the first source's first cold run: the largest
numeric difference is printed (0 or ~1e-14: the same numbers).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from published_table import publish_table  # noqa: E402

ENTRY = """import sys; sys.argv[0] = 'gaitexp-pipeline'
try:
    import gaitexp.pipelines.cli as c
except ImportError:  # sources older than the pipelines' own command module
    import gaitexp.entry.pipeline_cli as c
c.cli() if hasattr(c, 'cli') else sys.exit(c.main())"""


def descendants(pid: int) -> dict[int, str]:
    """Processes below ``pid`` now (Linux ``/proc``): pid -> command line."""
    parent, cmd = {}, {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            parent[int(d.name)] = int(stat[stat.rindex(")") + 2 :].split()[1])
            cmd[int(d.name)] = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, ValueError):  # gone meanwhile
            continue
    out, todo = {}, [pid]
    while todo:
        p = todo.pop()
        for child, ppid in parent.items():
            if ppid == p and child not in out:
                out[child] = cmd.get(child, "")
                todo.append(child)
    return out


def watch_workers(pid: int, seen: set, stop: threading.Event, every_s: float = 0.25) -> None:
    """Add the pid of every loky worker process started below ``pid`` to ``seen`` until ``stop``."""
    while not stop.wait(every_s):
        seen.update(p for p, c in descendants(pid).items() if "LokyProcess" in c)


def run(src: str, work: Path, extra: list[str]) -> dict:
    """``gaitexp-pipeline run all`` with its store, cache and outputs under ``work``; also counts
    the loky worker processes it started (two workers: 2 unless loky replaced some)."""
    env = {**os.environ, "PYTHONPATH": str(Path(src).resolve()), "PYTHONWARNINGS": "ignore"}
    env.pop("GAITEXP_FAULT", None)
    argv = [sys.executable, "-c", ENTRY, "run", "all", f"tracking.uri=sqlite:///{work / 'mlflow.db'}",
            f"cache.dir={work / 'cache'}", "--outputs", str(work / "out"), *extra]  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=work, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    workers, stop = set(), threading.Event()
    watcher = threading.Thread(target=watch_workers, args=(proc.pid, workers, stop), daemon=True)
    watcher.start()
    err = proc.stderr.read()
    stop.set()
    watcher.join()
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise SystemExit(f"run all failed ({src}, exit {code}):\n{err[-3000:]}")
    return {"wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "load_avg_1min": os.getloadavg()[0],
            "worker_processes": len(workers)}  # fmt: skip


def write_store(db: Path) -> None:
    """Another experiment in the store (as a sweep of someone else writes it)."""
    from mlflow.tracking import MlflowClient

    MlflowClient(tracking_uri=f"sqlite:///{db}").create_experiment("another_sweep")


def tables(out: Path) -> dict[str, object]:
    import pandas as pd

    return {str(p.relative_to(out)): pd.read_csv(p) for p in sorted(out.glob("*/tables/*.csv"))}


def max_diff(ref: dict, new: dict) -> float:
    """Largest absolute difference of the numeric cells of the same tables (inf: they differ otherwise)."""
    import numpy as np
    import pandas as pd

    if ref.keys() != new.keys():
        return float("inf")
    worst = 0.0
    for name, a in ref.items():
        b = new[name]
        if list(a.columns) != list(b.columns) or a.shape != b.shape:
            return float("inf")
        for col in a.columns:
            x, y = pd.to_numeric(a[col], errors="coerce"), pd.to_numeric(b[col], errors="coerce")
            if not (x.isna() == y.isna()).all():
                return float("inf")
            if x.isna().all():  # text (or empty) cells: equal, missing in the same rows
                u, v = a[col].dropna().astype(str).to_numpy(), b[col].dropna().astype(str).to_numpy()
                if not (a[col].isna() == b[col].isna()).all() or not (u == v).all():
                    return float("inf")
                continue
            worst = max(worst, float(np.nanmax(np.abs(x.to_numpy(float) - y.to_numpy(float)))))
    return worst


def publish(results: dict, n_tables: int, diffs: dict, dest: Path, argv: str, table: str = "run_all_time") -> Path:
    names = list(results)
    lines = ["| run | " + " | ".join(f"{n}: wall / CPU / worker processes / load average (1 min)" for n in names) + " |",
             "|---|" + "---|" * len(names)]  # fmt: skip

    def cell(r: dict) -> str:
        load = f"{r['load_avg_1min']:.1f}" if "load_avg_1min" in r else "?"
        cpu = f"{r['cpu_s']:.1f}" if r["cpu_s"] < 20 else f"{r['cpu_s']:.0f}"
        return f"{r['wall_s']:.1f} s / {cpu} s / {r.get('worker_processes', '?')} / {load}"

    cold = [[r for r in results[n] if r["kind"] == "cold"] for n in names]
    for i in range(len(cold[0])):
        lines.append(f"| cold {i + 1} | " + " | ".join(cell(c[i]) for c in cold) + " |")
    for kind, head in (("warm", "warm"), ("warm_store_written", "warm, store written since")):
        warm = [[r for r in results[n] if r["kind"] == kind] for n in names]
        if all(warm):
            lines.append(f"| {head} | " + " | ".join(cell(w[0]) for w in warm) + " |")
    lines.append("| cold, median wall | " + " | ".join(f"{sorted(r['wall_s'] for r in c)[len(c) // 2]:.1f} s" for c in cold) + " |")
    lines.append(f"| tables vs {names[0]} cold 1 ({n_tables} tables), largest difference | "
                 + " | ".join(f"{diffs[n]:.1g}" for n in names) + " |")  # fmt: skip
    return publish_table(dest, "run_all_time", table, lines, Path(__file__).name, argv)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--src", action="append", help="NAME=PATH of a package source folder (default after=src)")
    ap.add_argument("--no-warmup", action="store_true", help="skip the uncounted first run per source (compiles its Numba kernels)")
    ap.add_argument("--workdir", type=Path, default=None,
                    help="keep the stores and outputs here (default: a temporary folder, removed when the run finishes)")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--publish", type=Path, default=None, help="write run_all_time/<--table>.md under this folder")
    ap.add_argument("--table", default="run_all_time", help="file name (no suffix) of the --publish table")
    ap.add_argument("--from-json", type=Path, default=None, metavar="FILE",
                    help="no measuring: write the --publish table from a saved --out FILE")
    ap.add_argument("extra", nargs="*", help="overrides for every run (after --)")
    args = ap.parse_args()
    if args.from_json:
        saved = json.loads(args.from_json.read_text())
        argv = saved.get("argv") or f"--from-json {args.from_json.name}"
        print("published", publish(saved["results"], saved["n_tables"], saved["table_max_diff"], args.publish, argv, args.table))
        return
    srcs = dict(s.split("=", 1) for s in (args.src or [f"after={HERE.parent / 'src'}"]))
    root = args.workdir or Path(tempfile.mkdtemp(prefix="gaitexp_run_all_"))
    results: dict[str, list] = {n: [] for n in srcs}
    ref, diffs, last = None, {n: 0.0 for n in srcs}, {}
    for name, src in ({} if args.no_warmup else srcs).items():
        (root / f"{name}_warmup").mkdir(parents=True)
        r = run(src, root / f"{name}_warmup", args.extra)
        print(f"[{name}] warm-up run (not counted: Numba kernels compiled or loaded): wall {r['wall_s']:.1f} s", flush=True)
    for i in range(args.repeats):
        for name, src in srcs.items():
            work = root / f"{name}_{i}"
            work.mkdir(parents=True)
            r = run(src, work, args.extra)
            got = tables(work / "out")
            ref = got if ref is None else ref
            diffs[name] = max(diffs[name], max_diff(ref, got))
            results[name].append({**r, "kind": "cold", "repeat": i})
            last[name] = work
            print(f"[{name}] cold {i + 1}: wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.0f} s, load {r['load_avg_1min']:.1f}, "
                  f"worker processes {r['worker_processes']}", flush=True)  # fmt: skip
    for name, src in srcs.items():
        r = run(src, last[name], args.extra)
        results[name].append({**r, "kind": "warm"})
        print(f"[{name}] warm: wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s, worker processes {r['worker_processes']}", flush=True)
        write_store(last[name] / "mlflow.db")
        r = run(src, last[name], args.extra)
        results[name].append({**r, "kind": "warm_store_written"})
        print(f"[{name}] warm, store written since: wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s", flush=True)
    for name in srcs:
        cold = sorted(r["wall_s"] for r in results[name] if r["kind"] == "cold")
        print(f"SUMMARY {name}: cold wall median {cold[len(cold) // 2]:.1f} s (min {cold[0]:.1f}, max {cold[-1]:.1f}); "
              f"tables vs the first run: largest difference {diffs[name]:.2g} over {len(ref)} tables")  # fmt: skip
    if args.out:
        args.out.write_text(json.dumps({"results": results, "table_max_diff": diffs, "n_tables": len(ref),
                                        "argv": " ".join(sys.argv[1:])}, indent=2))  # fmt: skip
    if args.publish:
        print("published", publish(results, len(ref), diffs, args.publish, " ".join(sys.argv[1:]), args.table))
    if args.workdir is None:  # ~0.6 GB of stores, caches and outputs per run; a run that fails keeps them
        shutil.rmtree(root)


if __name__ == "__main__":
    main()
