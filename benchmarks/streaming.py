"""Streaming cost per sample: estimator + smoother + controller step (PhaseTracker), CPython.

Fits the paper pipeline (piecewise_sigmoid + kalman + virtual_constraint_pd) on a small
synthetic set, then replays a 1-hour stream (default 100 Hz = 360 000 samples, the
recorded trials looped with continuous time) one sample at a time:

* time: every sample's ``update`` + ``step`` is timed with ``perf_counter_ns``; reported as
  median and 99th percentile in microseconds (timer overhead measured in the same run and
  subtracted);
* memory: a second full replay under ``tracemalloc`` (which slows Python down, so it is not
  timed), snapshots after 1 minute and at the end of the hour; the traced growth in between
  is reported (constant memory = no growth attributable to the streaming code).

Usage: python benchmarks/streaming.py [--hours 1.0] [--rate-hz 100]
Last line: ``median_us=X p99_us=Y``.
"""
from __future__ import annotations

import argparse
import gc
import math
import time
import tracemalloc

import numpy as np

from gaitexp.control.pd import VirtualConstraintPD
from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.datasets.synthetic import SyntheticDataset
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.trials.profiles import build_profiles
from gaitexp.smoothers.kalman import KalmanSmoother
from gaitexp.segmentation import FootAccSegmenter, ThighSegmenter
from gaitexp.streaming import PhaseTracker


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--smoother", choices=("kalman", "realtime"), default="kalman",
                    help="realtime: +experiment=realtime's tracker (kalman_fused, wrap, reset_lag, reset_anchor=thigh_max)")
    args = ap.parse_args()

    trials = SyntheticDataset(n_subjects=1, strides_per_mode=8, modes=["LW", "SA", "SD"], rate_hz=args.rate_hz, seed=0).load()
    prof = build_profiles([(t, cycles_from_heel_strikes(t)) for t in trials])
    est, ctl = PiecewiseSigmoidEstimator().fit(prof), VirtualConstraintPD().fit(prof)
    if args.smoother == "realtime":
        from gaitexp.smoothers.kalman_fused import FusedKalmanSmoother

        sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(), wrap=True, reset_lag=True,
                                 reset_anchor="thigh_max", sigma_time0=0.06).fit(prof)
    else:
        sm = KalmanSmoother().fit(prof)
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
        for i in range(n_samples):
            j = i % n_base
            t_s = i * dt
            hs = None if use_trigger else hs_rec[j]
            a = clock()
            update(t_s, thigh[j], hs, mode[j], acc[j])
            u = clock()
            step(t_s, knee[i % 997], 0.0)
            b = clock()
            if timed:
                times[i] = b - a
                times_update[i] = u - a
            if i == snapshot_at:
                snap = tracemalloc.take_snapshot()
        return times, times_update, snap

    # 1) time: the full replay, recorded heel strikes, no tracing
    gc.collect()
    times, _, _ = replay(PhaseTracker(est, sm, ctl), n, True, False)
    # 2) time with the foot-IMU trigger (segmentation=foot_acc's twin) / the thigh trigger deciding
    trig = PhaseTracker(est, sm, ctl, trigger=FootAccSegmenter().online())
    t_trig, u_trig, _ = replay(trig, min(n, 200000), True, True)
    thigh_trig = PhaseTracker(est, sm, ctl, trigger=ThighSegmenter().online(args.rate_hz))
    t_thigh, u_thigh, _ = replay(thigh_trig, min(n, 200000), True, True)
    # 3) memory: the full replay again under tracemalloc, snapshot after 1 minute and at the end
    warm = int(60.0 * args.rate_hz)
    tracemalloc.start()
    mem_tracker = PhaseTracker(est, sm, ctl, trigger=FootAccSegmenter().online())
    _, _, base_mem = replay(mem_tracker, n, False, True, snapshot_at=warm)
    end_mem = tracemalloc.take_snapshot()
    tracemalloc.stop()
    diff = end_mem.compare_to(base_mem, "filename")
    ours = ("streaming", "estimators", "smoothers", "control")
    growth = sum(d.size_diff for d in diff if any(k in d.traceback[0].filename for k in ours))
    total_growth = sum(d.size_diff for d in diff)

    us = (times - overhead_ns) / 1000.0
    us_trig = (t_trig - overhead_ns) / 1000.0
    us_thigh = (t_thigh - overhead_ns) / 1000.0
    print(f"samples={n} ({args.hours:g} h at {args.rate_hz:g} Hz), timer overhead {overhead_ns:.0f} ns subtracted")
    print(f"recorded heel strikes: median {np.median(us):.2f} us, p99 {np.percentile(us, 99):.2f} us, max {us.max():.1f} us")
    print(f"foot-IMU trigger ({len(us_trig)} samples, {trig.trigger.n_events} heel strikes): "
          f"median {np.median(us_trig):.2f} us, p99 {np.percentile(us_trig, 99):.2f} us; "
          f"tracker + trigger alone median {np.median((u_trig - overhead_ns) / 1000.0):.2f} us")
    print(f"thigh trigger ({len(us_thigh)} samples, {thigh_trig.trigger.n_events} heel strikes): "
          f"median {np.median(us_thigh):.2f} us, p99 {np.percentile(us_thigh, 99):.2f} us; "
          f"tracker + trigger alone median {np.median((u_thigh - overhead_ns) / 1000.0):.2f} us")
    print(f"tracemalloc growth minute 1 -> hour end ({n - warm} samples): gaitexp streaming code {growth} B, "
          f"all traced {total_growth} B ({total_growth / max(1, n - warm):.5f} B/sample)")
    print(f"median_us={np.median(us):.2f} p99_us={np.percentile(us, 99):.2f}")


if __name__ == "__main__":
    main()
