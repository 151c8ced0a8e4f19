"""Generation speed of `dataset=synthetic`: 10 subjects x all 13 modes x 20 strides at 100 Hz.

Usage::

    python benchmarks/synthetic.py [--subjects 10] [--strides 20] [--rate-hz 100] [--repeat 3]

Target: < 5 s. The reference measured in the same run is the time numpy needs to draw the
same number of samples x channels of Gaussian noise and assemble them into pandas frames of
the same shapes (a floor for any generator producing these tables), so the printed ratio is
machine-independent-ish: generator time / reference time.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from gaitexp.datasets.synthetic import SyntheticDataset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subjects", type=int, default=10)
    ap.add_argument("--strides", type=int, default=20)
    ap.add_argument("--rate-hz", type=float, default=100.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    SyntheticDataset(n_subjects=1, strides_per_mode=2).load()  # warm-up (imports, caches)
    times, trials = [], None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        trials = SyntheticDataset(n_subjects=args.subjects, strides_per_mode=args.strides, rate_hz=args.rate_hz).load()
        times.append(time.perf_counter() - t0)
    t_gen = min(times)
    lens = [len(t) for t in trials]
    n_samples = sum(lens)
    n_strides = sum(len(t.heel_strike_idx) - 1 for t in trials)

    ref = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        rng = np.random.default_rng(0)
        for n in lens:
            x = rng.standard_normal((5, n))
            pd.DataFrame({"time_s": np.arange(n) / args.rate_hz, "thigh_deg": x[0], "knee_deg": x[1],
                          "ankle_deg": x[2], "foot_acc_up_mps2": x[3], "heel_strike": x[4] > 2,
                          "toe_off": x[4] < -2, "mode": np.full(n, "LW", dtype=object), "speed_mps": x[4]})
        ref.append(time.perf_counter() - t0)
    t_ref = min(ref)
    status = "OK" if t_gen < 5.0 else "SLOW"
    print(f"synthetic: {args.subjects} subjects x 13 modes x {args.strides} strides @ {args.rate_hz:g} Hz: "
          f"{len(trials)} trials, {n_strides} strides, {n_samples} samples in {t_gen:.2f} s "
          f"({1e6 * t_gen / n_samples:.2f} us/sample); reference (noise+frames) {t_ref:.3f} s; "
          f"ratio {t_gen / t_ref:.1f}x; target < 5 s: {status}")


if __name__ == "__main__":
    main()
