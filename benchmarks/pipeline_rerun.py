"""Re-running an unchanged pipeline vs its first run (wall and CPU time, same process).

    python benchmarks/pipeline_rerun.py [PIPELINE] [overrides...]
    python benchmarks/pipeline_rerun.py paper_table3 dataset=tidy dataset.root=../shared/data/real

Runs PIPELINE twice into a fresh temporary outputs folder (so the first run computes every
job) and prints the seconds of both runs, the ratio, and the jobs reused by the second run.
Target: the re-run takes a small fraction (< 20 %) of the first run.
"""
from __future__ import annotations

import resource
import sys
import tempfile
import time
from pathlib import Path


def cpu_s() -> float:
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> int:
    from gaitexp.pipelines.runner import run_pipeline
    from gaitexp.pipelines.spec import find_spec

    name = sys.argv[1] if len(sys.argv) > 1 else "paper_table3"
    extra = sys.argv[2:]
    spec = find_spec(name)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        rows = []
        for attempt in ("first", "re-run"):
            w0, c0 = time.perf_counter(), cpu_s()
            rep = run_pipeline(spec, extra=extra, outputs=out, mlflow=False)
            rows.append((attempt, time.perf_counter() - w0, cpu_s() - c0, rep.count("ran"), rep.count("reused")))
    print(f"\n{name} {' '.join(extra)}")
    print(f"{'run':<8} {'wall s':>8} {'cpu s':>8} {'ran':>4} {'reused':>6}")
    for r in rows:
        print(f"{r[0]:<8} {r[1]:8.1f} {r[2]:8.1f} {r[3]:4d} {r[4]:6d}")
    print(f"re-run / first: wall {rows[1][1] / rows[0][1]:.1%}, cpu {rows[1][2] / rows[0][2]:.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
