"""Heel-strike detection accuracy of `segmentation=thigh` and `segmentation=foot_acc` on real data.

Usage::

    python benchmarks/segmentation_accuracy.py [--data ../shared/data/real] [--tol 0.2] [--subjects AB01,AB02,AB03]
    python benchmarks/segmentation_accuracy.py --publish docs/results/tables   # for docs/results/thigh_segmentation.md

For every labelled *steady* stride (mode LW/RA/RD/SA/SD, heel strike h to the next one of
the same leg) the stride's opening heel strike h counts as **hit** when a detection lies
within ``[h - tol, h + tol]``; the lag is the nearest such detection minus h (positive =
detected late). **False** detections are detections inside a steady stride farther than
``tol`` from both its heel strikes (i.e. extra heel strikes mid-stride); **double** counts
windows holding more than one detection. ``reset err %`` is the RMS of lag / stride duration
over the hits: the circular phase error the detector puts into every phase reset (the phase
restarts at 0 that much too early or late). The labelled heel strikes are themselves
estimates (pelvis IMU for hipexo, shank gyro for xsens; see shared/data/README.md).

A second table sets the thigh detector beside its fixed-delay variant, and a third gives,
per mode, the time from the thigh's swing maximum to the labelled heel strike and the swing
amplitude (the maximum minus the minimum before it), which is why the delay depends on the swing.

Prints the Markdown tables and writes them, with a CSV of the per-(segmenter, source, mode)
summary, to ``outputs/segmentation_accuracy.{md,csv}``. ``--publish DIR`` also writes them to
``DIR/segmentation_accuracy/NAME.{md,csv}`` (NAME = ``segmentation_accuracy``, or
``segmentation_accuracy_<subjects>`` with ``--subjects``), the Markdown file starting with a
provenance note naming this command, for the results pages to copy.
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
            f"| {d['segmenter']} | {d['source']} | {d['mode']} | {int(d['strides'])} | {d['hit_%']:.1f} | "
            f"{int(d['false'])} ({d['false_per_100']:.1f}) | {int(d['double'])} | {d['lag_median_ms']:.0f} | "
            f"{d['lag_iqr_ms']:.0f} [{d['lag_q1_ms']:.0f}, {d['lag_q3_ms']:.0f}] | {d['reset_err_pct']:.1f} |"
        )
    return "\n".join(lines)


def compare_markdown(s: pd.DataFrame, new: str = "thigh", old: str = "thigh(fixed delay)") -> str:
    """The thigh detector beside its fixed-delay variant, one row per (source, mode)."""
    lines = [
        "| source | mode | strides | hit % thigh (fixed 0.14 s) | false /100 thigh (fixed) | "
        "lag ms thigh, median [q1, q3] | lag ms fixed, median [q1, q3] | reset err % thigh (fixed) |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    a = s[s["segmenter"] == new].set_index(["source", "mode"])
    b = s[s["segmenter"] == old].set_index(["source", "mode"])
    for key in a.index:
        if key not in b.index:
            continue
        x, y = a.loc[key], b.loc[key]
        lag = lambda d: f"{d['lag_median_ms']:+.0f} [{d['lag_q1_ms']:+.0f}, {d['lag_q3_ms']:+.0f}]"
        lines.append(
            f"| {key[0]} | {key[1]} | {int(x['strides'])} | {x['hit_%']:.1f} ({y['hit_%']:.1f}) | "
            f"{x['false_per_100']:.1f} ({y['false_per_100']:.1f}) | {lag(x)} | {lag(y)} | "
            f"{x['reset_err_pct']:.1f} ({y['reset_err_pct']:.1f}) |"
        )
    return "\n".join(lines)


def swing_to_heel_strike(trial: Trial) -> list[dict]:
    """Per labelled heel strike opening a steady stride whose previous stride has the same mode:
    the time from the thigh maximum of that previous stride's second half (to 10 % of the stride
    past the heel strike) to the heel strike, and the swing = that maximum minus the minimum
    between the previous heel strike and the maximum."""
    t, th, hs, modes = trial.time_s, trial.thigh_deg, trial.heel_strike_idx, trial.mode
    rows = []
    for prev, h, nxt in zip(hs[:-2], hs[1:-1], hs[2:]):
        mode = str(modes[h])
        if mode not in STEADY_MODES or str(modes[prev]) != mode:
            continue
        n = h - prev
        lo, hi = prev + int(0.4 * n), min(len(th), h + int(0.1 * n) + 1)
        k = lo + int(np.nanargmax(th[lo:hi]))
        swing = float(th[k] - np.nanmin(th[prev:k + 1]))
        rows.append({"mode": mode, "after_max_s": float(t[h] - t[k]), "swing_deg": swing})
    return rows


def swing_markdown(df: pd.DataFrame) -> str:
    lines = [
        "| source | mode | strides | time from thigh maximum to heel strike, median s | 90th percentile s | swing median deg |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for (src, mode), g in df.groupby(["source", "mode"], sort=True):
        lines.append(
            f"| {src} | {mode} | {len(g)} | {g['after_max_s'].median():.3f} | {g['after_max_s'].quantile(0.9):.3f} | "
            f"{g['swing_deg'].median():.0f} |"
        )
    return "\n".join(lines)


def command_line(argv: list[str]) -> str:
    """This run's command for the provenance note, without where it wrote its files."""
    keep, skip = [], False
    for a in argv:
        if skip:
            skip = False
            continue
        if a in ("--publish", "--out"):
            skip = True
            continue
        if a.startswith(("--publish=", "--out=")):
            continue
        keep.append(a)
    return " ".join(["python benchmarks/segmentation_accuracy.py", *keep])


def segmenters() -> dict[str, object]:
    return {
        "thigh": ThighSegmenter(),
        # the detector before the swing-dependent delay and the retraction-end event
        "thigh(fixed delay)": ThighSegmenter(delay_s=0.14, delay_s_per_deg=0.0, turn_deg=0.0),
        "foot_acc": FootAccSegmenter(),  # mark: crossing, the streaming twin's events
        "foot_acc(peak)": FootAccSegmenter(mark="peak"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA))
    ap.add_argument("--tol", type=float, default=0.2, help="hit window half-width, s")
    ap.add_argument("--out", default=str(HERE.parents[1] / "outputs"))
    ap.add_argument("--subjects", default="", help="comma-separated subjects (default: all)")
    ap.add_argument("--publish", default="", metavar="DIR",
                    help="also write the tables to DIR/segmentation_accuracy/ with a provenance note (e.g. docs/results/tables)")
    argv = sys.argv[1:] if argv is None else list(argv)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if not Path(args.data).is_dir():
        print(f"no data at {args.data}", file=sys.stderr)
        return 1
    t0 = time.time()
    ds = TidyDataset(args.data, subjects=[s for s in args.subjects.split(",") if s] or None)
    trials = ds.load()
    rows, swings = [], []
    for tr in trials:
        src = tr.source.replace("xsens_tum", "xsens")
        swings += [{"source": src, **r} for r in swing_to_heel_strike(tr)]
        for name, seg in segmenters().items():
            if name.startswith("foot_acc") and tr.column("foot_acc_up_mps2") is None:
                continue
            det = seg.detect(tr)
            for r in match(tr, det, args.tol):
                rows.append({"segmenter": name, "source": src, **r})
    df = pd.DataFrame(rows)
    s = summarise(df)
    subjects = sorted({tr.subject for tr in trials})
    md = (
        "**The thigh detector (`segmentation=thigh`) vs its fixed 0.14 s delay**, steady strides\n\n"
        + compare_markdown(s)
        + "\n\n**Every detector**, steady strides\n\n"
        + to_markdown(s)
        + "\n\n**Time from the thigh's swing maximum to the labelled heel strike**, steady strides\n\n"
        + swing_markdown(pd.DataFrame(swings))
    )
    header = (
        f"# Heel-strike detection accuracy on {Path(args.data).name}/ ({', '.join(subjects)})\n\n"
        f"{len(trials)} trials (skipped {len(ds.skipped_)}), hit window +-{args.tol:.2f} s around each labelled "
        "heel strike opening a steady stride; lag = detection - label (+ = late). Defaults of "
        "conf/segmentation/{thigh,foot_acc}.yaml (foot_acc: `mark: crossing`, no look-ahead); `foot_acc(peak)` = `mark: peak` "
        "(the impact peak, a 30 ms look-ahead); "
        "`thigh(fixed delay)` = the thigh detector with a fixed 0.14 s delay and no retraction-end event.\n\n"
    )
    print(header + md)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "segmentation_accuracy.md").write_text(header + md + "\n")
    s.to_csv(out / "segmentation_accuracy.csv", index=False)
    if args.publish:
        from gaitexp.tracking.config_hash import code_version

        target = Path(args.publish) / "segmentation_accuracy"
        target.mkdir(parents=True, exist_ok=True)
        stem = "segmentation_accuracy" + ("_" + "_".join(x for x in args.subjects.split(",") if x) if args.subjects else "")
        note = f"<!-- written by `{command_line(argv)}`, gaitexp {code_version()} -->\n"
        (target / f"{stem}.md").write_text(note + header + md + "\n")
        s.to_csv(target / f"{stem}.csv", index=False)
        print(f"published {target / stem}.md|csv", file=sys.stderr)
    print(f"\nwrote {out / 'segmentation_accuracy.md'} ({time.time() - t0:.1f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
