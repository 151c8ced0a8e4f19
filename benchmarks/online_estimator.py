"""Per-sample cost of the streaming estimators: `piecewise_online` vs `piecewise_sigmoid` (reference).

Usage::

    python benchmarks/online_estimator.py [--data ../shared/data/real] [--files 40]

Streams the first ``--files`` real recordings (hipexo + xsens; a synthetic stream when the
data is absent) sample by sample through each estimator's ``online()`` twin and times every
``update`` call with ``perf_counter_ns``. Reports median / p99 / max per sample, the median
of heel-strike samples alone (where `piecewise_online` re-calibrates), the ratio to the
reference measured in the same run, and the streaming state size. Writes
``outputs/online_estimator.md``. Target: median < 10 us per sample for the estimator alone.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.estimators.piecewise_online import PiecewiseOnlineEstimator
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.trials.profiles import build_profiles

HERE = Path(__file__).resolve()
DEFAULT_DATA = HERE.parents[1].parent / "shared" / "data" / "real"


def load_stream(data: Path, n_files: int):
    if data.is_dir():
        from gaitexp.datasets.tidy import TidyDataset

        trials = TidyDataset(root=str(data), pattern="**/*").load()
        step = max(len(trials) // n_files, 1)
        trials = trials[::step][:n_files]
    else:  # synthetic fallback: the test generator
        import sys

        sys.path.insert(0, str(HERE.parents[1]))
        from tests.test_piecewise_online import synthetic_trial

        trials = [synthetic_trial(["LW"] * 20 + ["SD"] * 10, seed=i) for i in range(4)]
    return trials


def time_updates(online, t, x, hs) -> np.ndarray:
    out = np.empty(len(t), dtype=np.int64)
    clock = time.perf_counter_ns
    upd = online.update
    for i, (a, b, c) in enumerate(zip(t, x, hs)):
        t0 = clock()
        upd(a, b, c)
        out[i] = clock() - t0
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--files", type=int, default=40)
    ap.add_argument("--out", type=Path, default=HERE.parents[1] / "outputs" / "online_estimator.md")
    args = ap.parse_args()
    trials = load_stream(args.data, args.files)
    profiles = build_profiles([(tr, cycles_from_heel_strikes(tr)) for tr in trials])
    ests = {
        "piecewise_sigmoid (reference, model_by=global)": PiecewiseSigmoidEstimator(model_by="global").fit(profiles),
        "piecewise_online": PiecewiseOnlineEstimator().fit(profiles),
    }
    t = np.concatenate([tr.time_s for tr in trials]).tolist()
    x = np.concatenate([tr.thigh_deg for tr in trials]).tolist()
    hs_arr = np.concatenate([np.isin(np.arange(len(tr)), tr.heel_strike_idx) | (np.arange(len(tr)) == 0) for tr in trials])
    hs = hs_arr.tolist()
    rows, ref_med = [], None
    for name, est in ests.items():
        on = est.online()
        time_updates(on, t[:2000], x[:2000], hs[:2000])  # warm-up
        on = est.online()
        ns = time_updates(on, t, x, hs)
        med = float(np.median(ns)) / 1e3
        ref_med = med if ref_med is None else ref_med
        state = on.state_nbytes() if hasattr(on, "state_nbytes") else float("nan")
        rows.append((name, med, np.percentile(ns, 99) / 1e3, ns.max() / 1e3, np.median(ns[hs_arr]) / 1e3, med / ref_med, state))
    lines = [
        f"Streaming estimator cost, {len(t)} samples of {len(trials)} recordings, {int(hs_arr.sum())} heel strikes",
        "",
        "| estimator | median us/sample | p99 us | max us | median us at heel strike | median / reference | state bytes |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [f"| {r[0]} | {r[1]:.2f} | {r[2]:.2f} | {r[3]:.1f} | {r[4]:.1f} | {r[5]:.2f} | {r[6]:.0f} |" for r in rows]
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)


if __name__ == "__main__":
    main()
