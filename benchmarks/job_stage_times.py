"""Wall time of the stages of one ``gaitexp`` job, without a profiler's overhead.

    python benchmarks/job_stage_times.py [gaitexp overrides...]
    python benchmarks/job_stage_times.py dataset=tidy dataset.root=../shared/data/real tracking=none

Runs the job exactly as ``gaitexp OVERRIDES`` (this process), with ``time.perf_counter``
timers around its stages (loading, repair, the prepared-data cache entries, cycles, profiles,
the per-fold block, the estimator + smoother stream, metrics, the job folder with its traces,
phase bins and figures), summed over calls; indented names are
parts of the one above. Printed to stderr at exit, with the process time since the timers
were set (after Python's own start-up). Two runs on datasets of different size give each
stage's marginal cost (e.g. ``cost_per_sample.py``'s tidy copies).
"""
from __future__ import annotations

import atexit
import functools
import sys
import time

T0 = time.perf_counter()
TOTALS: dict[str, float] = {}


def timed(owner, name: str, label: str) -> None:
    f = getattr(owner, name)

    @functools.wraps(f)
    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            TOTALS[label] = TOTALS.get(label, 0.0) + time.perf_counter() - t

    setattr(owner, name, wrapper)


def report() -> None:
    for label, s in TOTALS.items():
        print(f"{label:<34} {s:6.2f} s", file=sys.stderr)
    print(f"{'process (since the timers were set)':<34} {time.perf_counter() - T0:6.2f} s", file=sys.stderr)


def main() -> None:
    import gaitexp.datasets.repair as repair
    import gaitexp.datasets.tidy as tidy
    import gaitexp.job as job
    import gaitexp.outputs as outputs
    import gaitexp.figures as figures
    import gaitexp.prepared_cache as prepared_cache
    import gaitexp.tracking.compact_traces as compact_traces
    import gaitexp.tracking.job_runner as job_runner

    timed(tidy.TidyDataset, "load", "tidy.load")
    timed(tidy.TidyDataset, "read_trial", "  read_trial")
    timed(repair, "clean_trial_columns", "    clean_trial_columns")
    tidy.clean_trial_columns = repair.clean_trial_columns
    timed(job, "prepare", "prepare")
    timed(job, "cycles_from_heel_strikes", "  cycles_from_heel_strikes")
    timed(job, "run_fold", "run_fold")
    timed(job, "build_profiles", "  build_profiles")
    timed(job, "concat_block", "  concat_block")
    timed(job, "run_stream", "  run_stream")
    timed(job, "compute_metrics", "compute_metrics")
    timed(prepared_cache, "_write", "prepared-data cache entries written")
    timed(prepared_cache, "input_fingerprints", "input file fingerprints")
    timed(job, "run_job", "run_job (all of the above and more)")
    timed(outputs, "write_outputs", "write_outputs")
    timed(compact_traces, "write_traces", "  write_traces")
    outputs_mods = __import__("gaitexp.evaluation.phase_bins", fromlist=["x"])
    timed(outputs_mods, "phase_bin_errors", "  phase_bin_errors")
    timed(outputs_mods, "phase_bin_figure", "  phase_bin_figure")
    timed(figures, "phase_vs_truth", "  phase_vs_truth")
    timed(job_runner, "execute_job", "execute_job (run_job, files, MLflow)")
    atexit.register(report)
    from gaitexp.app import main as gaitexp_main

    sys.argv = ["gaitexp", *sys.argv[1:]]
    gaitexp_main()


if __name__ == "__main__":
    main()
