"""What re-running a pipeline costs as a user types it: the first run, an unchanged re-run, re-runs after a change.

    python benchmarks/pipeline_rerun.py [--pipeline paper_table3] [--case NAME=OVERRIDES ...] [-j N]
        [--cwd DIR] [--publish docs/results/tables]

Per case (default ``synthetic``: the default dataset; ``real``: ``dataset=tidy
dataset.root=../shared/data/real``, left out when that folder is not there from ``--cwd``,
the working folder of every run, default the project root), in a fresh temporary MLflow
store and outputs folder, ``gaitexp-pipeline run PIPELINE OVERRIDES`` as a subprocess (the
console script's entry point, interpreter start included; wall and CPU time, user + system
with children, from ``os.wait4``), four times:

1. ``first``: every job computed;
2. ``unchanged``: every job FINISHED in the store, the outs written from them by this code: kept;
3. ``store written since``: another experiment created in the store first (a sweep of
   someone else): every job looked up in the store, the outs kept;
4. ``an output deleted``: every job reused from the store, the outs written again; their
   tables compared byte for byte with the first run's.

Ratios are to the first run of the same case (same machine state). Target (issue: cheap
re-runs): ``unchanged`` of ``paper_table3`` <= 3 s, on both cases.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from published_table import publish_table  # noqa: E402

ENTRY = "import sys; sys.argv[0] = 'gaitexp-pipeline'; import gaitexp.pipelines.cli as c; c.cli()"
CASES = {"synthetic": "", "real": "dataset=tidy dataset.root=../shared/data/real"}
STEPS = ("first", "unchanged", "store written since", "an output deleted")


def command(args: list[str], cwd: Path) -> dict:
    """One ``gaitexp-pipeline`` command: wall, CPU, its stderr; exits on failure."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE.parent / "src"), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep),
           "PYTHONWARNINGS": "ignore"}  # fmt: skip
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", ENTRY, *args], cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)  # fmt: skip
    err = proc.stderr.read()
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"gaitexp-pipeline {' '.join(args)} failed:\n{err[-3000:]}")
    return {"wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "err": err, "load": os.getloadavg()[0]}


def tables(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.glob("tables/*"))}


def measure(pipeline: str, overrides: list[str], workers: int | None, cwd: Path) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="pipeline_rerun_") as tmp:
        uri = f"sqlite:///{Path(tmp) / 'mlflow.db'}"
        args = ["run", pipeline, *overrides, f"tracking.uri={uri}", "--outputs", str(Path(tmp) / "out")]
        args += [] if workers is None else ["-j", str(workers)]
        out = Path(tmp) / "out" / pipeline
        first_tables = None
        for step in STEPS:
            if step == "store written since":
                from mlflow.tracking import MlflowClient

                MlflowClient(tracking_uri=uri).create_experiment("another_sweep")
            elif step == "an output deleted":
                next(out.glob("tables/*.csv")).unlink()
            r = command(args, cwd)
            kept = "unchanged (" in r["err"]
            same = None if step == "first" else tables(out) == first_tables
            first_tables = tables(out) if step == "first" else first_tables
            rows.append({"step": step, **{k: r[k] for k in ("wall_s", "cpu_s", "load")}, "kept": kept, "same_tables": same})
            print(f"  {step:<20} wall {r['wall_s']:6.1f} s  CPU {r['cpu_s']:6.1f} s  outs kept {kept}  "
                  f"tables as the first run's {same}  (load {r['load']:.1f})", flush=True)  # fmt: skip
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pipeline", default="paper_table3")
    ap.add_argument("--case", action="append", metavar="NAME=OVERRIDES", help="a dataset case (default: synthetic and real)")
    ap.add_argument("-j", "--jobs", type=int, default=None, help="the command's -j (default: its own, the CPUs)")
    ap.add_argument("--cwd", type=Path, default=HERE.parent, help="working folder of every run (default: the project root)")
    ap.add_argument("--publish", type=Path, default=None, help="write pipeline_rerun/pipeline_rerun.md under this folder")
    args = ap.parse_args()
    cases = dict(c.split("=", 1) for c in args.case) if args.case else dict(CASES)
    if not args.case and not (args.cwd / ".." / "shared" / "data" / "real").is_dir():
        print(f"real: left out (no ../shared/data/real from {args.cwd})")
        cases.pop("real")
    results, ok = {}, True
    for name, ov in cases.items():
        print(f"{args.pipeline} {name} ({ov or 'default dataset'}):", flush=True)
        results[name] = rows = measure(args.pipeline, ov.split(), args.jobs, args.cwd)
        ok &= rows[1]["kept"] and rows[2]["kept"] and not rows[3]["kept"] and all(r["same_tables"] for r in rows[1:])
    lines = ["| case | run | wall | CPU | of the first run's CPU | outs kept | tables byte-identical to the first run's | load average (1 min) |",
             "|---|---|--:|--:|--:|---|---|--:|"]  # fmt: skip
    for name, rows in results.items():
        for r in rows:
            same = "-" if r["same_tables"] is None else ("yes" if r["same_tables"] else "NO")
            lines.append(f"| {name} | {r['step']} | {r['wall_s']:.1f} s | {r['cpu_s']:.1f} s | {r['cpu_s'] / rows[0]['cpu_s']:.3f} | "
                         f"{'yes' if r['kept'] else 'no'} | {same} | {r['load']:.1f} |")  # fmt: skip
    print("\n".join(lines))
    if args.publish:
        print("published", publish_table(args.publish, "pipeline_rerun", "pipeline_rerun", lines, Path(__file__).name))
    if not ok:
        print("WARNING: an unchanged re-run did not keep its outs, a changed one did, or a table differs from the first run's")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
