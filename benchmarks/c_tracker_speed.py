"""Exported C tracker vs Python streaming: ns per sample of update + controller tick, same run.

Fits a job in memory (default: the paper pipeline, piecewise_sigmoid + kalman +
virtual_constraint_pd, on a small synthetic set; pass other overrides after ``--``), exports
it with ``gaitexp-export c`` and builds a small C harness next to the exported sources
(``cc -std=c99 -O2``). Both sides run the same sample stream (the job's trials back to back
with continuous time, detected heel strikes, mode labels, recorded knee/ankle angles as
encoder inputs; for a streamed job, ``+experiment=realtime``, the foot acceleration, and
both sides run the job's heel-strike trigger: ``gaitexp_tracker_update_online`` against
``PhaseTracker`` with the segmentation's twin):

* C: the harness loads the stream into arrays (labels resolved to mode indices up front),
  then times ``gaitexp_tracker_update`` + ``gaitexp_controller_step`` over all samples with
  ``clock_gettime(CLOCK_MONOTONIC)`` around the whole loop, repeated ``--c-reps`` times
  (fresh tracker each repetition); no I/O inside the timed loop.
* Python: ``PhaseTracker.update`` + ``step`` over the same samples with ``perf_counter_ns``
  around the whole loop, ``--py-reps`` times.

Both report the best repetition (least disturbed by other load). The final s_tilde of both
sides is printed as a consistency check.

Usage: python benchmarks/c_tracker_speed.py [--c-reps 50] [--py-reps 3] [-- hydra overrides...]
Last line: ``c_ns_per_sample=X python_ns_per_sample=Y ratio=Z``.
"""
from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from hydra.core.global_hydra import GlobalHydra

from gaitexp.entry.app import conf_dir
from gaitexp.export.c_export import export_c
from gaitexp.export.c_trigger import online as online_trigger
from gaitexp.export.replay import compile_replay
from gaitexp.engine.job import run_job
from gaitexp.tracking.job_folder import write_outputs
from gaitexp.schemas import register_all
from gaitexp.streaming import PhaseTracker

DEFAULT = ["dataset.n_subjects=2", "dataset.strides_per_mode=10", "controller=virtual_constraint_pd"]

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "gaitexp_tracker.h"

int main(int argc, char **argv) {
    static char line[4096];
    size_t cap = 1 << 16, n = 0, i;
    int reps = argc > 1 ? atoi(argv[1]) : 10, r;
    double *t = malloc(cap * sizeof *t), *x = malloc(cap * sizeof *x), *kn = malloc(cap * sizeof *kn), *an = malloc(cap * sizeof *an);
    double *ac = malloc(cap * sizeof *ac);
    int *hs = malloc(cap * sizeof *hs), *md = malloc(cap * sizeof *md);
    double best = 1e300, check = 0.0, last = 0.0;
    if (!fgets(line, sizeof line, stdin)) return 2;
    while (fgets(line, sizeof line, stdin)) {
        char label[256];
        if (n == cap) {
            cap *= 2;
            t = realloc(t, cap * sizeof *t); x = realloc(x, cap * sizeof *x); kn = realloc(kn, cap * sizeof *kn);
            an = realloc(an, cap * sizeof *an); hs = realloc(hs, cap * sizeof *hs); md = realloc(md, cap * sizeof *md);
            ac = realloc(ac, cap * sizeof *ac);
        }
        if (sscanf(line, "%lf,%lf,%lf,%d,%255[^,],%lf,%lf", &t[n], &x[n], &ac[n], &hs[n], label, &kn[n], &an[n]) != 7) return 3;
        md[n] = gaitexp_mode_from_name(label);
        ++n;
    }
    for (r = 0; r < reps; ++r) {
        gaitexp_tracker tr;
        struct timespec a, b;
        double ns;
        gaitexp_tracker_init(&tr, GAITEXP_MODE_GLOBAL);
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (i = 0; i < n; ++i) {
#if GAITEXP_ONLINE_TRIGGER
            gaitexp_phase ph = gaitexp_tracker_update_online(&tr, t[i], (gaitexp_real)x[i], (gaitexp_real)ac[i], md[i]);
            (void)hs;
#else
            gaitexp_phase ph = gaitexp_tracker_update(&tr, t[i], (gaitexp_real)x[i], hs[i], md[i]);
            (void)ac;
#endif
            gaitexp_command cmd = gaitexp_controller_step(&tr, t[i], (gaitexp_real)kn[i], (gaitexp_real)an[i]);
            check += (double)ph.s_tilde + (double)cmd.knee_current_a;
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        ns = ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)n;
        if (ns < best) best = ns;
        last = (double)tr.last.s_tilde;
    }
    printf("%lu %.6f %.17g %.17g\n", (unsigned long)n, best, last, check);
    return 0;
}
"""


def compose_cfg(overrides):
    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["tracking=none", "figures.enabled=false", *overrides])
    GlobalHydra.instance().clear()
    return cfg


def one_stream(traces):
    """The job's trials back to back, time made continuous (one sample period between trials)."""
    parts, offset = [], 0.0
    for _, d in traces.groupby(["fold", "subject", "trial", "side"], sort=False):
        t = d["time_s"].to_numpy(float)
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
        parts.append((t - t[0] + offset, d))
        offset = float(t[-1] - t[0] + offset + dt)
    t = np.concatenate([p[0] for p in parts])
    col = lambda c: np.concatenate([p[1][c].to_numpy() for p in parts])  # noqa: E731
    knee = col("knee_deg").astype(float) if "knee_deg" in traces else np.zeros(len(t))
    ankle = col("ankle_deg").astype(float) if "ankle_deg" in traces else np.zeros(len(t))
    acc = col("foot_acc_up_mps2").astype(float) if "foot_acc_up_mps2" in traces else np.full(len(t), np.nan)
    return t, col("thigh_deg").astype(float), col("heel_strike_detected").astype(bool), col("mode").astype(str), knee, ankle, acc


def stream_table(t, x, hs, mode, knee, ankle, acc) -> str:
    """The harness's positional CSV (NaN written as nan, which strtod reads)."""
    return pd.DataFrame({"time_s": t, "thigh_deg": x, "foot_acc_up_mps2": acc, "heel_strike": hs.astype(int), "mode": mode,
                         "knee_deg": knee, "ankle_deg": ankle}).to_csv(index=False, float_format="%.17g", na_rep="nan")


def main() -> None:
    argv = sys.argv[1:]
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    ap = argparse.ArgumentParser()
    ap.add_argument("--c-reps", type=int, default=50)
    ap.add_argument("--py-reps", type=int, default=3)
    args = ap.parse_args(argv[: argv.index("--")] if "--" in argv else argv)
    overrides = extra or DEFAULT
    cfg = compose_cfg(overrides)
    result = run_job(cfg)
    fold = next(iter(result.models))
    fitted = result.models[fold]
    t, x, hs, mode, knee, ankle, acc = one_stream(result.traces[result.traces["fold"] == str(fold)])
    knee, ankle = np.nan_to_num(knee), np.nan_to_num(ankle)
    with tempfile.TemporaryDirectory(prefix="gaitexp_cbench_") as tmp:
        job, src = Path(tmp) / "job", Path(tmp) / "c"
        write_outputs(result, cfg, job)
        online = online_trigger(export_c(job, src, str(fold))["trigger"])
        harness = Path(tmp) / "harness.c"
        harness.write_text(HARNESS)
        (src / "gaitexp_replay.c").unlink()  # the harness has its own main
        exe = compile_replay(src, Path(tmp) / "harness", extra_sources=[harness])
        out = subprocess.run([str(exe), str(args.c_reps)], input=stream_table(t, x, hs, mode, knee, ankle, acc),
                             capture_output=True, text=True, check=True).stdout.split()
    n, c_ns, c_last = int(out[0]), float(out[1]), float(out[2])
    assert n == len(t)

    tl, xl, hl, ml, kl, al, acl = (v.tolist() for v in (t, x, hs, mode, knee, ankle, acc))
    py_best, py_last = math.inf, math.nan
    for _ in range(args.py_reps):
        trigger = instantiate(cfg.segmentation).online(1.0 / float(np.median(np.diff(t)))) if online else None
        tracker = PhaseTracker(fitted["estimator"], fitted["smoother"], fitted["controller"], trigger=trigger)
        upd, step = tracker.update, tracker.step
        t0 = time.perf_counter_ns()
        for i in range(n):
            upd(tl[i], xl[i], hl[i], ml[i], acl[i])
            step(tl[i], kl[i], al[i])
        py_best = min(py_best, (time.perf_counter_ns() - t0) / n)
        py_last = tracker.last.s_tilde
    print(f"config: {' '.join(overrides)}; fold {fold!r}; {n} samples; trigger {'in the tracker' if online else 'none (heel strikes given)'}; C best of {args.c_reps}, Python best of {args.py_reps}")
    print(f"final s_tilde: C {c_last:.17g}  Python {py_last:.17g}  (|diff| {abs(c_last - py_last):.3g})")
    print(f"c_ns_per_sample={c_ns:.1f} python_ns_per_sample={py_best:.1f} ratio={py_best / c_ns:.1f}")


if __name__ == "__main__":
    main()
