"""Wall time of the stages of one ``gaitexp`` job, without a profiler's overhead.

    python benchmarks/job_stage_times.py [gaitexp overrides...]
    python benchmarks/job_stage_times.py dataset=tidy dataset.root=../shared/data/real tracking=none

Runs the job exactly as ``gaitexp OVERRIDES`` (this process), with ``time.perf_counter``
timers around its stages (loading, repair, the prepared-data cache entries, cycles, profiles,
the per-fold block, the estimator + smoother stream, the virtual constraints, metrics, the
job folder with its traces, phase bins and figures), summed over calls; indented names are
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
    import gaitexp.control.virtual_constraints as virtual_constraints
    import gaitexp.datasets.repair as repair
    import gaitexp.datasets.tidy as tidy
    import gaitexp.evaluation.phase_bins as phase_bins
    import gaitexp.tracking.job_figures as figures
    import gaitexp.engine.folds as folds
    import gaitexp.engine.job as job
    import gaitexp.engine.prepared as prepared
    import gaitexp.tracking.job_folder as outputs
    import gaitexp.engine.prepared_cache as prepared_cache
    import gaitexp.tracking.compact_traces as compact_traces
    import gaitexp.tracking.job_runner as job_runner

    for owner, name, label in (
        (tidy.TidyDataset, "load", "tidy.load"),
        (tidy.TidyDataset, "read_trial", "  read_trial"),
        (repair, "clean_trial_columns", "    clean_trial_columns"),
        (prepared_cache, "prepare_trials", "prepare"),
        (prepared, "cycles_from_heel_strikes", "  cycles_from_heel_strikes"),
        (job, "run_fold", "run_fold"),
        (folds, "build_profiles", "  build_profiles"),
        (folds, "concat_block", "  concat_block"),
        (folds, "run_stream", "  run_stream"),
        (virtual_constraints.VirtualConstraints, "desired", "  virtual constraints (desired)"),
        (job, "compute_metrics", "compute_metrics"),
        (prepared_cache, "_write", "prepared-data cache entries written"),
        (prepared_cache, "input_fingerprints", "input file fingerprints"),
        (job, "run_job", "run_job (all of the above and more)"),
        (outputs, "write_outputs", "write_outputs"),
        (compact_traces, "write_traces", "  write_traces"),
        (phase_bins, "phase_bin_errors", "  phase_bin_errors"),
        (figures, "phase_bin_figure", "  phase_bin_figure"),
        (figures, "phase_vs_truth", "  phase_vs_truth"),
        (job_runner, "execute_job", "execute_job (run_job, files, MLflow)"),
    ):
        timed(owner, name, label)
    tidy.clean_trial_columns = repair.clean_trial_columns  # the timed one, under tidy's own name for it
    atexit.register(report)
    from gaitexp.entry.app import main as gaitexp_main

    sys.argv = ["gaitexp", *sys.argv[1:]]
    gaitexp_main()


if __name__ == "__main__":
    main()
