"""Batch estimation + smoothing throughput (samples/s) against the per-sample streaming loop.

Usage::

    python benchmarks/batch_estimation.py [--samples 1000000] [--loop-samples 100000]
        [--estimator piecewise_sigmoid] [--smoother kalman_adaptive] [--repeats 3]
        [--publish docs/results/tables]

The input is a synthetic 200 Hz thigh-angle stream (a Bovi-like LW shape with stride-to-
stride duration and amplitude jitter plus sensor noise, heel strikes at the cycle
starts). The batch path is ``estimator.estimate`` + ``smoother.smooth`` on the whole
stream; the reference is the very same maths run one sample at a time through the
streaming twins (``estimator.online().update`` and ``smoother.online().update``) in a
Python loop, in the same run. A first batch call on a short stream is timed on its own:
it compiles the Numba kernels, or loads them from the on-disk cache (the one-off cost a
job pays). The batch time is the best of ``--repeats`` calls. With ``--loop-samples`` <
``--samples`` the loop runs on the first part of the stream and its time is scaled
linearly (stated in the output); the outputs of both paths are compared on the looped
part. The last line is a one-line summary; ``--publish DIR`` also writes the result as
``DIR/batch_estimation/batch_estimation.md`` (for docs/results/cost_per_sample.md).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402

from gaitexp.estimators.adaptive_oscillator import AdaptiveOscillatorEstimator
from gaitexp.estimators.atan2 import Atan2Estimator
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.estimators.time_based import TimeBasedEstimator
from gaitexp.trials.profiles import ModeProfile
from gaitexp.smoothers.kalman import KalmanSmoother
from gaitexp.smoothers.kalman_adaptive import AdaptiveKalmanSmoother
from gaitexp.smoothers.none import NoSmoother

ESTIMATORS = {
    "piecewise_sigmoid": PiecewiseSigmoidEstimator,
    "atan2_int": lambda: Atan2Estimator(partner="integral"),
    "atan2_dot": lambda: Atan2Estimator(partner="derivative"),
    "time_based": TimeBasedEstimator,
    "adaptive_oscillator": AdaptiveOscillatorEstimator,
}
SMOOTHERS = {"none": NoSmoother, "kalman": KalmanSmoother, "kalman_adaptive": AdaptiveKalmanSmoother}
GRID = np.linspace(0, 1, 101)


def lw_thigh(s):
    """Bovi-like LW thigh angle (deg): stance fall, swing rise, late-swing retraction."""
    s = np.asarray(s, float)
    return np.where(s < 0.55, 22 - 37 * np.sin(np.pi / 2 * s / 0.55) ** 2,
                    np.where(s < 0.86, -15 + 43 * np.sin(np.pi / 2 * (s - 0.55) / 0.31) ** 2,
                             28 - 6 * np.sin(np.pi / 2 * (s - 0.86) / 0.14) ** 2))


def make_stream(n: int, rate_hz: float = 200.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    n_cyc = int(t[-1] / 0.8) + 2
    dur = np.clip(rng.normal(1.1, 0.05, n_cyc), 0.8, 1.5)
    hs_t = np.concatenate([[0.0], np.cumsum(dur)])
    cyc = np.searchsorted(hs_t, t, side="right") - 1
    s = (t - hs_t[cyc]) / dur[cyc]
    amp = rng.normal(1.0, 0.05, n_cyc)[cyc]
    phi = amp * lw_thigh(s) + rng.normal(0, 0.3, n)
    resets = np.flatnonzero(np.diff(cyc) > 0) + 1
    return t, phi, resets, s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--loop-samples", type=int, default=100_000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--estimator", default="piecewise_sigmoid", choices=sorted(ESTIMATORS))
    ap.add_argument("--smoother", default="kalman_adaptive", choices=sorted(SMOOTHERS))
    ap.add_argument("--publish", type=Path, default=None, metavar="DIR",
                    help="also write the result to DIR/batch_estimation/batch_estimation.md (e.g. docs/results/tables)")
    args = ap.parse_args()

    prof = ModeProfile(mode="*", phase=GRID, curves={"thigh_deg": lw_thigh(GRID)[None, :]}, duration_s=np.array([1.1]))
    profiles = {"*": prof, "LW": prof}
    est = ESTIMATORS[args.estimator]().fit(profiles)
    sm = SMOOTHERS[args.smoother]().fit(profiles)
    t, phi, resets, s_true = make_stream(args.samples)
    labels = np.full(len(t), "LW", dtype=object)

    w0 = time.perf_counter()  # first call: compile or load the compiled kernels
    k = int(np.searchsorted(resets, 2000))
    sm.smooth(t[:2000], est.estimate(t[:2000], phi[:2000], resets[:k], labels[:2000]).s_hat, resets[:k], labels[:2000])
    first_call_s = time.perf_counter() - w0
    best = None
    for _ in range(max(args.repeats, 1)):
        c0 = time.process_time()
        t0 = time.perf_counter()
        r = est.estimate(t, phi, resets, labels)
        t1 = time.perf_counter()
        out = sm.smooth(t, r.s_hat, resets, labels)
        t2 = time.perf_counter()
        cpu = time.process_time() - c0
        if best is None or t2 - t0 < best[2] - best[0]:
            best = (t0, t1, t2, cpu)
    t0, t1, t2, batch_cpu_s = best
    batch_s = t2 - t0

    m = min(args.loop_samples, len(t))
    hs = np.zeros(m, dtype=bool)
    hs[resets[resets < m]] = True
    on_e, on_s = est.online("LW"), sm.online("LW")
    loop_hat = np.empty(m)
    loop_tilde = np.empty(m)
    c3 = time.process_time()
    t3 = time.perf_counter()
    for i in range(m):
        sh = on_e.update(t[i], phi[i], hs[i], "LW")[0]
        loop_hat[i] = sh
        loop_tilde[i] = on_s.update(t[i], sh, hs[i], "LW")[0]
    t4 = time.perf_counter()
    loop_s = (t4 - t3) * len(t) / m
    loop_cpu_s = (time.process_time() - c3) * len(t) / m
    diff = float(np.nanmax(np.abs(loop_tilde - out.s_tilde[:m])))
    diff_hat = float(np.nanmax(np.abs(loop_hat - r.s_hat[:m])))
    rmse = float(np.sqrt(np.nanmean((out.s_tilde - s_true) ** 2)) * 100)

    print(f"samples: {len(t):,} ({len(resets) + 1:,} cycles at 200 Hz); {args.estimator} + {args.smoother}")
    print(f"first batch call (compile / load compiled kernels, 2,000 samples): {first_call_s:.2f} s")
    print(f"batch:  estimate {t1 - t0:.3f} s + smooth {t2 - t1:.3f} s = {batch_s:.3f} s "
          f"({len(t) / batch_s / 1e6:.2f} M samples/s, best of {max(args.repeats, 1)}; "
          f"CPU {batch_cpu_s:.3f} s = {len(t) / batch_cpu_s / 1e6:.2f} M samples per CPU-second)")
    scaled = "" if m == len(t) else f" (loop run on {m:,} samples, time scaled x{len(t) / m:.1f})"
    print(f"loop:   {loop_s:.2f} s{scaled} ({len(t) / loop_s / 1e6:.3f} M samples/s; "
          f"{len(t) / loop_cpu_s / 1e6:.3f} M samples per CPU-second)")
    print(f"machine load average: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"max |batch - loop| s_hat {diff_hat:.2e}, s_tilde {diff:.2e} on the looped samples; s_tilde RMSE vs truth {rmse:.2f} %")
    print(f"SUMMARY {args.estimator} + {args.smoother}: batch {len(t) / batch_s / 1e6:.1f} M samples/s "
          f"({len(t) / batch_cpu_s / 1e6:.1f} M per CPU-s) vs per-sample loop {len(t) / loop_s / 1e6:.3f} M samples/s "
          f"({loop_s / batch_s:.0f}x), first call {first_call_s:.2f} s, max diff {diff:.1e}")
    if args.publish:
        lines = ["| estimator + smoother | samples | batch: wall (estimate + smooth) | batch: M samples/s (per CPU-second) "
                 "| per-sample loop: M samples/s (per CPU-second) | loop / batch wall | first batch call | max abs(batch - loop), s_hat / s_tilde |",
                 "|---|---|---|---|---|---|---|---|",
                 f"| {args.estimator} + {args.smoother} | {len(t):,} | {(t1 - t0) * 1e3:.0f} + {(t2 - t1) * 1e3:.0f} ms "
                 f"| {len(t) / batch_s / 1e6:.1f} ({len(t) / batch_cpu_s / 1e6:.1f}) | {len(t) / loop_s / 1e6:.3f} ({len(t) / loop_cpu_s / 1e6:.3f}) "
                 f"| {loop_s / batch_s:.0f}x | {first_call_s:.2f} s | {diff_hat:.1e} / {diff:.1e} |"]
        print("published", publish_table(args.publish, "batch_estimation", "batch_estimation", lines, Path(__file__).name))


if __name__ == "__main__":
    main()
