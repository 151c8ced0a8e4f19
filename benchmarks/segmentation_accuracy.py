"""Heel-strike detection accuracy of `segmentation=thigh` and `segmentation=foot_acc` on real data.

Usage::

    python benchmarks/segmentation_accuracy.py [--data ../shared/data/real] [--tol 0.2] [--subjects AB01,AB02,AB03]

For every labelled *steady* stride (mode LW/RA/RD/SA/SD, heel strike h to the next one of
the same leg) the stride's opening heel strike h counts as **hit** when a detection lies
within ``[h - tol, h + tol]``; the lag is the nearest such detection minus h (positive =
detected late). **False** detections are detections inside a steady stride farther than
``tol`` from both its heel strikes (i.e. extra heel strikes mid-stride); **double** counts
windows holding more than one detection. ``reset err %`` is the RMS of lag / stride duration
over the hits: the circular phase error the detector puts into every phase reset (the phase
restarts at 0 that much too early or late). The labelled heel strikes are themselves
estimates (pelvis IMU for hipexo, shank gyro for xsens; see shared/data/README.md).

Prints a Markdown table per (segmenter, source, mode) and writes it, with a CSV, to
``outputs/segmentation_accuracy.{md,csv}``.
"""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from gaitexp.datasets.tidy import TidyDataset
from gaitexp.segmentation import FootAccSegmenter, ThighSegmenter
from gaitexp.trial import STEADY_MODES, Trial

HERE = Path(__file__).resolve()
DEFAULT_DATA = HERE.parents[1].parent / "shared" / "data" / "real"


def match(trial: Trial, det: np.ndarray, tol: float) -> list[dict]:
    """One row per labelled steady stride: hit, lag, false and double detections."""
    t = trial.time_s
    hs = trial.heel_strike_idx
    modes = trial.mode
    td = t[np.asarray(det, dtype=int)] if len(det) else np.empty(0)
    rows = []
    for a, b in zip(hs[:-1], hs[1:]):
        mode = str(modes[a])
        if mode not in STEADY_MODES:
            continue
        near = td[np.abs(td - t[a]) <= tol]
        inside = td[(td > t[a] + tol) & (td < t[b] - tol)]
        lag = float(near[np.argmin(np.abs(near - t[a]))] - t[a]) if len(near) else np.nan
        rows.append(
            {
                "mode": mode,
                "hit": len(near) > 0,
                "double": len(near) > 1,
                "false": int(len(inside)),
                "lag_s": lag,
                "lag_pct": 100.0 * lag / float(t[b] - t[a]),
                "stride_s": float(t[b] - t[a]),
            }
        )
    return rows


def summarise(df: pd.DataFrame) -> pd.DataFrame:
    def agg(g: pd.DataFrame) -> pd.Series:
        lag = g["lag_s"].dropna()
        q1, q3 = (lag.quantile(0.25), lag.quantile(0.75)) if len(lag) else (np.nan, np.nan)
        return pd.Series(
            {
                "strides": len(g),
                "hit_%": 100.0 * g["hit"].mean(),
                "false": int(g["false"].sum()),
                "false_per_100": 100.0 * g["false"].sum() / len(g),
                "double": int(g["double"].sum()),
                "lag_median_ms": 1000 * lag.median() if len(lag) else np.nan,
                "reset_err_pct": float(np.sqrt(np.mean(g["lag_pct"].dropna() ** 2))) if len(lag) else np.nan,
                "lag_iqr_ms": 1000 * (q3 - q1),
                "lag_q1_ms": 1000 * q1,
                "lag_q3_ms": 1000 * q3,
            }
        )

    keys = ["segmenter", "source", "mode"]
    out = df.groupby(keys, sort=False).apply(agg, include_groups=False).reset_index()
    tot = df.groupby(["segmenter", "source"], sort=False).apply(agg, include_groups=False).reset_index()
    tot["mode"] = "all steady"
    return pd.concat([out, tot], ignore_index=True).sort_values(["segmenter", "source", "mode"], kind="stable")


def to_markdown(s: pd.DataFrame) -> str:
    lines = [
        "| segmenter | source | mode | strides | hit % | false (per 100) | double | lag median ms | lag IQR ms [q1, q3] | reset err % |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for d in s.to_dict("records"):
        lines.append(
            f"| {d['segmenter']} | {d['source']} | {d['mode']} | {d['strides']} | {d['hit_%']:.1f} | "
            f"{d['false']} ({d['false_per_100']:.1f}) | {d['double']} | {d['lag_median_ms']:.0f} | "
            f"{d['lag_iqr_ms']:.0f} [{d['lag_q1_ms']:.0f}, {d['lag_q3_ms']:.0f}] | {d['reset_err_pct']:.1f} |"
        )
    return "\n".join(lines)


def segmenters() -> dict[str, object]:
    return {
        "thigh": ThighSegmenter(),
        # the detector before the swing-dependent delay and the retraction-end event
        "thigh(fixed delay)": ThighSegmenter(delay_s=0.14, delay_s_per_deg=0.0, turn_deg=0.0),
        "foot_acc": FootAccSegmenter(),
        "foot_acc(crossing)": FootAccSegmenter(mark="crossing"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--tol", type=float, default=0.2, help="hit window half-width, s")
    ap.add_argument("--out", default=str(HERE.parents[1] / "outputs"))
    ap.add_argument("--subjects", default="", help="comma-separated subjects (default: all)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if not Path(args.data).is_dir():
        print(f"no data at {args.data}", file=sys.stderr)
        return 1
    t0 = time.time()
    ds = TidyDataset(args.data, subjects=[s for s in args.subjects.split(",") if s] or None)
    trials = ds.load()
    rows = []
    for tr in trials:
        src = tr.source.replace("xsens_tum", "xsens")
        for name, seg in segmenters().items():
            if name.startswith("foot_acc") and tr.column("foot_acc_up_mps2") is None:
                continue
            det = seg.detect(tr)
            for r in match(tr, det, args.tol):
                rows.append({"segmenter": name, "source": src, **r})
    df = pd.DataFrame(rows)
    s = summarise(df)
    md = to_markdown(s)
    header = (
        f"# Heel-strike detection accuracy on {args.data}\n\n"
        f"{len(trials)} trials (skipped {len(ds.skipped_)}), hit window +-{args.tol:.2f} s around each labelled "
        "heel strike opening a steady stride; lag = detection - label (+ = late). Defaults of "
        "conf/segmentation/{thigh,foot_acc}.yaml; `foot_acc(crossing)` = `mark: crossing` (no look-ahead); "
        "`thigh(fixed delay)` = the thigh detector with a fixed 0.14 s delay and no retraction-end event.\n\n"
    )
    print(header + md)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "segmentation_accuracy.md").write_text(header + md + "\n")
    s.to_csv(out / "segmentation_accuracy.csv", index=False)
    print(f"\nwrote {out / 'segmentation_accuracy.md'} ({time.time() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
