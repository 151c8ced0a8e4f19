"""One job's wall time with ``traces.parquet`` started before the job scores its traces (the job
folder's default) against written after the finished job, alternating in one process.

    python benchmarks/traces_write_overlap.py --root DATA [--pairs 10] [--out result.json] [--publish docs/results/tables]
    python benchmarks/traces_write_overlap.py --from-json result.json --publish docs/results/tables

``DATA`` is a tidy folder, e.g. the eight copies of the shared recordings ``cost_per_sample.py
--workdir W`` leaves in ``W/data`` (12.3 M samples). Both variants run ``execute_job`` on the same
composed config (``tracking=none``), the prepared-data cache filled by an uncounted first job,
so what differs is only when the traces writer starts: "early" hands the complete traces to
the job folder before ``compute_metrics`` (``run_job``'s ``on_traces``), "after" calls
``write_outputs`` once the job has returned. The pairs alternate which variant runs first;
whole-job subprocess runs cannot resolve a change of this size on a noisy VM.
"""
from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402


def measure(root: Path, pairs: int, work: Path) -> dict:
    import gaitexp
    from gaitexp.tracking.job_folder import write_outputs
    from gaitexp.tracking.job_runner import execute_job

    cfg = gaitexp.compose(["dataset=tidy", f"dataset.root={root}", "tracking=none", f"cache.dir={work / 'cache'}"])

    def ctx(out: Path) -> dict:
        return {"output_dir": out, "sweep_dir": None, "overrides": "", "job_num": 0, "multirun": False}

    first = execute_job(cfg, ctx(work / "first"))  # fills the prepared cache, loads the compiled kernels
    samples = len(first.result.traces)
    del first
    runs: dict[str, list[float]] = {"early": [], "after": []}
    for i in range(pairs):
        for name in ("early", "after") if i % 2 == 0 else ("after", "early"):
            out = work / f"{name}{i}"
            t0 = time.perf_counter()
            execute_job(cfg, ctx(out)) if name == "early" else execute_job(cfg, ctx(out), write_outputs)
            runs[name].append(time.perf_counter() - t0)
            shutil.rmtree(out)
        print(f"pair {i + 1}: early {runs['early'][-1]:.2f} s, after {runs['after'][-1]:.2f} s", flush=True)
    return {"root": str(root), "samples": samples, "pairs": pairs, "runs": runs}


def publish(result: dict, dest: Path, argv: str) -> Path:
    early, after = result["runs"]["early"], result["runs"]["after"]
    better = sum(e < a for e, a in zip(early, after))
    lines = ["| samples | pairs | early: median (min-max) | after: median (min-max) | early faster in | median of pair differences |",
             "|---|---|---|---|---|---|",
             f"| {result['samples']:,} | {result['pairs']} | {statistics.median(early):.2f} s ({min(early):.2f}-{max(early):.2f}) "
             f"| {statistics.median(after):.2f} s ({min(after):.2f}-{max(after):.2f}) | {better} of {len(early)} pairs "
             f"| {statistics.median(a - e for e, a in zip(early, after)):.2f} s |"]  # fmt: skip
    return publish_table(dest, "cost_per_sample", "traces_write_overlap", lines, Path(__file__).name, argv)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, help="a tidy dataset folder")
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--publish", type=Path, default=None, help="write cost_per_sample/traces_write_overlap.md under this folder")
    ap.add_argument("--from-json", type=Path, default=None, metavar="FILE", help="no measuring: publish a saved --out FILE")
    args = ap.parse_args()
    if args.from_json:
        result = json.loads(args.from_json.read_text())
        argv = result.get("argv") or f"--from-json {args.from_json.name} --publish {args.publish}"
    else:
        if args.root is None:
            sys.exit("--root DATA is needed (a tidy folder)")
        work = Path(tempfile.mkdtemp(prefix="gaitexp_traces_overlap_"))
        try:
            result = measure(args.root.resolve(), args.pairs, work)
        finally:
            shutil.rmtree(work, ignore_errors=True)
        argv = result["argv"] = " ".join(sys.argv[1:])
        if args.out:
            args.out.write_text(json.dumps(result, indent=2))
    early, after = result["runs"]["early"], result["runs"]["after"]
    print(f"{result['samples']:,} samples, {result['pairs']} pairs: early median {statistics.median(early):.2f} s, "
          f"after median {statistics.median(after):.2f} s")  # fmt: skip
    if args.publish:
        print("published", publish(result, args.publish, argv))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
