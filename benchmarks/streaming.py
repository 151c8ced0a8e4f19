"""Streaming cost per sample: tracker (estimator + smoother, + the heel-strike trigger) and
controller tick (PhaseTracker.update / .step), CPython.

Fits piecewise_sigmoid + virtual_constraint_pd and each smoother (``kalman``: the paper's;
``realtime``: ``+experiment=realtime``'s kalman_fused, its settings read from
``conf/experiment/realtime.yaml``: wrap, reset_lag, reset_anchor=thigh_max, mid_stride_anchor=thigh_min
and the device's noise) on a small synthetic set, then replays a 1-hour stream (default
100 Hz = 360 000 samples, the trials looped with continuous time) one sample at a time, with
the recorded heel strikes and with the foot-IMU and thigh triggers (the segmenters' twins; the
thigh one with the device's settings, ``conf/trigger_settings/thigh_realtime.yaml``); and
``+experiment=realtime_hmm``'s trigger-free tracker (``phase_hmm``: estimator=phase_hmm,
smoother=none, heel strikes where its phase wraps: ``PhaseTracker(..., heel_strikes_from_phase=True)``),
which reads no heel strike:

* time: each sample's ``update`` and ``update`` + ``step`` timed with ``perf_counter_ns``;
  median and 99th percentile in microseconds (timer overhead measured in the same run and
  subtracted);
* memory: a full replay under ``tracemalloc`` (not timed), snapshots after 1 minute and at
  the end; the traced growth in between (constant memory = no growth from gaitexp's code).

Usage: python benchmarks/streaming.py [--hours 1.0] [--rate-hz 100] [--smoother kalman|realtime|phase_hmm|all]
    [--publish docs/results/tables]     # writes streaming_step/streaming_step.md
Last line: ``median_us=X p99_us=Y`` (kalman, recorded heel strikes, with the controller tick).
"""
from __future__ import annotations

import argparse
import gc
import math
import os
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import yaml

from gaitexp.control.pd import VirtualConstraintPD
from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.datasets.synthetic import SyntheticDataset
from gaitexp.estimators.phase_hmm import PhaseHmmEstimator
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.trials.profiles import build_profiles
from gaitexp.smoothers.kalman import KalmanSmoother
from gaitexp.smoothers.kalman_fused import FusedKalmanSmoother
from gaitexp.smoothers.none import NoSmoother
from gaitexp.segmentation import FootAccSegmenter, ThighSegmenter
from gaitexp.schemas.conf_tree import conf_dir
from gaitexp.streaming import PhaseTracker

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--smoother", choices=("kalman", "realtime", "phase_hmm", "all"), default="all",
                    help="kalman: the paper's; realtime: +experiment=realtime's tracker (kalman_fused, wrap, reset_lag, "
                         "reset_anchor=thigh_max, mid_stride_anchor=thigh_min); phase_hmm: +experiment=realtime_hmm's "
                         "trigger-free tracker; all: each")
    ap.add_argument("--publish", metavar="DIR", help="write DIR/streaming_step/streaming_step.md")
    args = ap.parse_args()

    trials = SyntheticDataset(n_subjects=1, strides_per_mode=8, modes=["LW", "SA", "SD"], rate_hz=args.rate_hz, seed=0).load()
    prof = build_profiles([(t, cycles_from_heel_strikes(t)) for t in trials])
    est, ctl = PiecewiseSigmoidEstimator().fit(prof), VirtualConstraintPD().fit(prof)
    smoothers = {}
    if args.smoother in ("kalman", "all"):
        smoothers["kalman"] = KalmanSmoother().fit(prof)
    if args.smoother in ("realtime", "all"):
        # the experiment's smoother settings as written in its file (thigh_estimator: ${estimator} is the estimator here)
        rt = yaml.safe_load((conf_dir() / "experiment" / "realtime.yaml").read_text())["smoother"]
        rt.pop("thigh_estimator", None)
        smoothers["realtime"] = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(), **rt).fit(prof)
    thigh_settings = yaml.safe_load((conf_dir() / "trigger_settings" / "thigh_realtime.yaml").read_text())
    # one long stream: the trials back to back, plain Python floats / bools / str
    thigh = [float(v) for tr in trials for v in tr.thigh_deg]
    acc = [float(v) for tr in trials for v in tr.column("foot_acc_up_mps2")]
    mode = [str(v) for tr in trials for v in tr.mode]
    hs_rec = [bool(v) for tr in trials for v in tr.data["heel_strike"]]
    n_base = len(thigh)
    n = int(round(args.hours * 3600.0 * args.rate_hz))
    dt = 1.0 / args.rate_hz
    knee = [20.0 + 10.0 * math.sin(0.01 * i) for i in range(997)]  # stand-in encoder readings

    clock = time.perf_counter_ns
    ovh = []  # timer overhead: two back-to-back clock reads
    for _ in range(20000):
        a = clock()
        b = clock()
        ovh.append(b - a)
    overhead_ns = float(np.median(ovh))

    def replay(tracker, n_samples, timed: bool, use_trigger: bool, snapshot_at: int = -1):
        update, step = tracker.update, tracker.step
        times = np.empty(n_samples if timed else 0, dtype=np.int64)
        times_update = np.empty(n_samples if timed else 0, dtype=np.int64)  # tracker (+ trigger) alone
        snap = None
        n_reported = 0  # heel strikes the tracker reported (restarts), counted outside the timed calls
        for i in range(n_samples):
            j = i % n_base
            t_s = i * dt
            hs = None if use_trigger else hs_rec[j]
            a = clock()
            ph = update(t_s, thigh[j], hs, mode[j], acc[j])
            u = clock()
            step(t_s, knee[i % 997], 0.0)
            b = clock()
            n_reported += ph[4]
            if timed:
                times[i] = b - a
                times_update[i] = u - a
            if i == snapshot_at:
                snap = tracemalloc.take_snapshot()
        return times, times_update, snap, n_reported

    def pct(ns, q):
        return float(np.percentile((ns - overhead_ns) / 1000.0, q))

    rows, last = [], None
    for sm_name, sm in smoothers.items():
        # 1) recorded heel strikes (no trigger); 2) the foot-IMU trigger (segmentation=foot_acc's twin);
        # 3) the thigh trigger (segmentation=thigh's twin) deciding the heel strikes
        for path, trigger, n_run in (("recorded heel strikes", None, n),
                                     ("foot-IMU trigger", FootAccSegmenter().online(), min(n, 200000)),
                                     ("thigh trigger", ThighSegmenter(**thigh_settings).online(args.rate_hz), min(n, 200000))):
            gc.collect()
            tracker = PhaseTracker(est, sm, ctl, trigger=trigger)
            t_all, t_upd, _, _ = replay(tracker, n_run, True, trigger is not None)
            n_hs = trigger.n_events if trigger is not None else sum(hs_rec[i % n_base] for i in range(n_run))
            rows.append((sm_name, path, n_run, n_hs, pct(t_upd, 50), pct(t_upd, 99), pct(t_all, 50), pct(t_all, 99)))
            print(f"{sm_name:9s} {path:22s} {n_run} samples, {n_hs} heel strikes: tracker{' + trigger' if trigger else ''} "
                  f"median {rows[-1][4]:.2f} us (p99 {rows[-1][5]:.2f}); with the controller tick median {rows[-1][6]:.2f} us "
                  f"(p99 {rows[-1][7]:.2f})")
        last = sm
    if args.smoother in ("phase_hmm", "all"):  # 4) no trigger: the phase filtered from the thigh, heel strikes where it wraps
        gc.collect()
        tracker = PhaseTracker(PhaseHmmEstimator().fit(prof), NoSmoother().fit(prof), ctl, heel_strikes_from_phase=True)
        t_all, t_upd, _, n_hs = replay(tracker, min(n, 200000), True, True)
        rows.append(("phase_hmm", "where its phase wraps (no trigger)", len(t_all), n_hs, pct(t_upd, 50), pct(t_upd, 99),
                     pct(t_all, 50), pct(t_all, 99)))
        print(f"phase_hmm, heel strikes where the phase wraps, {len(t_all)} samples, {n_hs} heel strikes: tracker median {rows[-1][4]:.2f} us "
              f"(p99 {rows[-1][5]:.2f}); with the controller tick median {rows[-1][6]:.2f} us (p99 {rows[-1][7]:.2f})")
    # 5) memory: a full replay under tracemalloc, snapshot after 1 minute and at the end (the last Kalman tracker)
    growth = total_growth = None
    if last is not None:
        warm = int(60.0 * args.rate_hz)
        tracemalloc.start()
        mem_tracker = PhaseTracker(est, last, ctl, trigger=FootAccSegmenter().online())
        _, _, base_mem, _ = replay(mem_tracker, n, False, True, snapshot_at=warm)
        end_mem = tracemalloc.take_snapshot()
        tracemalloc.stop()
        diff = end_mem.compare_to(base_mem, "filename")
        ours = ("streaming", "estimators", "smoothers", "control", "segmentation")
        growth = sum(d.size_diff for d in diff if any(k in d.traceback[0].filename for k in ours))
        total_growth = sum(d.size_diff for d in diff)
        print(f"tracemalloc growth minute 1 -> hour end ({n - warm} samples): gaitexp streaming code {growth} B, "
              f"all traced {total_growth} B ({total_growth / max(1, n - warm):.5f} B/sample)")
    load = os.getloadavg()[0]
    if args.publish:
        lines = [f"**One streaming step, CPython, {args.rate_hz:g} Hz** (timer overhead {overhead_ns:.0f} ns subtracted; "
                 f"load average {load:.1f}): `PhaseTracker.update` (estimator + smoother + trigger) and with "
                 "`step` (the virtual-constraint PD tick)", "",
                 "| smoother | heel strikes | samples | tracker (+ trigger) median µs | p99 µs | with the controller tick median µs | p99 µs |",
                 "|---|---|--:|--:|--:|--:|--:|"]
        lines += [f"| {r[0]} | {r[1]} | {r[2]} | {r[4]:.2f} | {r[5]:.2f} | {r[6]:.2f} | {r[7]:.2f} |" for r in rows]
        if last is not None:
            lines += ["", f"Traced memory growth from minute 1 to the end of the {args.hours:g} h replay (foot-IMU trigger, "
                      f"`{list(smoothers)[-1]}`): gaitexp's streaming code {growth} B, everything traced {total_growth} B."]
        print(publish_table(Path(args.publish), "streaming_step", "streaming_step", lines, "streaming.py"))
    first = rows[0]
    print(f"median_us={first[6]:.2f} p99_us={first[7]:.2f}")


if __name__ == "__main__":
    main()
