"""Time to draw a sweep's comparison figure at the sweep's end, in a fresh process.

    python benchmarks/sweep_comparison_figure.py [--runs 5,53,200] [--repeats 3] [--src after=src] [--src before=/path/to/older/src]
        [--publish docs/results/tables]

For every ``--src`` (a package source folder put first on ``PYTHONPATH``, e.g. a ``git
worktree`` of an older commit), N and repeat: a new Python process imports the source's
``gaitexp.tracking.sweep_table``, builds N finished child runs (pooled and five steady-mode
s̃ RMSEs, seeded random values, names as long as a sweep's) and times one
``comparison_figure`` call, the first of the process as at a sweep's end (matplotlib
imported by it). Sources alternate run by run; the median per source and N (and each run's
time) is printed, and with ``--publish DIR`` written to
``DIR/sweep_comparison_figure/sweep_comparison_figure.md``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402

CHILD = r"""
import json, random, sys, time
from pathlib import Path
from types import SimpleNamespace as NS
from gaitexp.tracking import sweep_table as T
n, out = int(sys.argv[1]), sys.argv[2]
random.seed(0)
runs = []
for i in range(n):
    m = {"s_tilde.rmse.all": random.random() * 5, **{f"s_tilde.rmse.{k}": random.random() * 5 for k in ("LW", "RA", "RD", "SA", "SD")}}
    runs.append(NS(info=NS(run_id=f"r{i:04d}", run_name=f"piecewise_sigmoid · kalman_adaptive · seed={i}", status="FINISHED"), data=NS(metrics=m)))
rows = T.rows_from_runs(runs)
t = time.perf_counter()
T.comparison_figure(rows, Path(out))
print(json.dumps({"s": time.perf_counter() - t}))
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="5,53,200")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--src", action="append", default=[], help="NAME=PATH of a package source folder (default after=src)")
    ap.add_argument("--publish", type=Path, default=None, help="write the table under this folder (docs/results/tables)")
    args = ap.parse_args()
    srcs = dict(s.split("=", 1) for s in (args.src or ["after=src"]))
    sizes = [int(n) for n in args.runs.split(",")]
    times: dict[tuple[str, int], list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            for _ in range(args.repeats):
                for name, path in srcs.items():
                    env = {**os.environ, "PYTHONPATH": os.path.abspath(path)}
                    png = os.path.join(tmp, f"{name}_{n}.png")
                    res = subprocess.run([sys.executable, "-c", CHILD, str(n), png], env=env, capture_output=True, text=True, check=True)
                    times.setdefault((name, n), []).append(json.loads(res.stdout.strip().splitlines()[-1])["s"])
    lines = ["| child runs | " + " | ".join(f"{name}: median (runs)" for name in srcs) + " |", "|---|" + "---|" * len(srcs)]
    for n in sizes:
        cells = [f"{statistics.median(times[(name, n)]):.2f} s ({', '.join(f'{t:.2f}' for t in times[(name, n)])})" for name in srcs]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    print("\n".join(lines))
    if args.publish is not None:
        print("published", publish_table(args.publish, "sweep_comparison_figure", "sweep_comparison_figure", lines, Path(__file__).name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
