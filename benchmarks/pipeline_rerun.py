"""Re-running an unchanged pipeline vs its first run (wall and CPU time, same process).

    python benchmarks/pipeline_rerun.py [PIPELINE] [overrides...] [-j N]
    python benchmarks/pipeline_rerun.py paper_table3 dataset=tidy dataset.root=../shared/data/real

Runs PIPELINE twice through ``runner.run_pipeline`` into a fresh temporary outputs folder and
a fresh MLflow store (``tracking.uri=sqlite:///<tmp>/mlflow.db``), so the first run computes
every job and the second finds each job's FINISHED run and reuses it. Prints, per run, the
wall and CPU seconds, the runner's own ``RunReport.seconds`` and the jobs ran / reused, then
the ratio. Target: the re-run takes a small fraction (< 20 %) of the first run and reuses
every job.
"""
from __future__ import annotations

import argparse
import resource
import sys
import tempfile
import time
from pathlib import Path


def cpu_s() -> float:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv: list[str] | None = None) -> int:
    from gaitexp.pipelines.runner import run_pipeline
    from gaitexp.pipelines.spec import find_spec

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("pipeline", nargs="?", default="paper_table3")
    ap.add_argument("overrides", nargs="*", help="Hydra overrides appended to every job")
    ap.add_argument("-j", "--workers", type=int, default=1, help="joblib workers per job set (default 1)")
    args = ap.parse_args(argv)
    spec = find_spec(args.pipeline)
    with tempfile.TemporaryDirectory(prefix="pipeline_rerun_") as tmp:
        extra = [*args.overrides, f"tracking.uri=sqlite:///{Path(tmp) / 'mlflow.db'}"]
        rows = []
        for attempt in ("first", "re-run"):
            w0, c0 = time.perf_counter(), cpu_s()
            rep = run_pipeline(spec, extra, Path(tmp) / "outputs", args.workers)
            rows.append((attempt, time.perf_counter() - w0, cpu_s() - c0, rep.seconds, rep.count("ran"), rep.count("reused")))
    print(f"\n{spec.name} {' '.join(args.overrides)} ({spec.n_jobs()} job(s), -j {args.workers})")
    print(f"{'run':<8} {'wall s':>8} {'cpu s':>8} {'report s':>9} {'ran':>4} {'reused':>6}")
    for r in rows:
        print(f"{r[0]:<8} {r[1]:8.1f} {r[2]:8.1f} {r[3]:9.1f} {r[4]:4d} {r[5]:6d}")
    print(f"re-run / first: wall {rows[1][1] / rows[0][1]:.1%}, cpu {rows[1][2] / rows[0][2]:.1%}")
    if rows[1][4] or rows[1][5] != spec.n_jobs():
        print(f"WARNING: the re-run computed {rows[1][4]} job(s) and reused {rows[1][5]} of {spec.n_jobs()}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
