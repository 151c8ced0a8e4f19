"""What the linear s̃ RMSE of a realtime job can reach, given where its phase wraps (reads job folders).

The linear error (the paper's) counts a sample between the tracker's wrap and the recorded heel
strike as an error of up to 100 % of the cycle; the circular error wraps it away. Per job, over
its scored samples (finite ``s_true`` and ``s_tilde`` in ``traces.parquet``):

* linear and circular s̃ RMSE, and the share of samples on the wrong side of the wrap
  (|s̃ - s| > 0.5);
* one sample per stride: the sample period over the median stride (recorded heel strikes:
  where ``s_true`` restarts), the share of samples a wrap one sample off the recorded heel
  strike in every stride puts on the wrong side;
* the linear RMSE with that one-sample offset and the job's circular error,
  sqrt(share + circular^2), against the target; and the wrong-side share the target allows,
  target^2 - circular^2, in samples per stride.

    gaitexp-pipeline run realtime dataset=tidy dataset.root=../shared/data/real   # the jobs read here
    python benchmarks/linear_error_floor.py [--jobs-dir outputs/pipelines/realtime/jobs] [--publish docs/results/tables]
    python benchmarks/linear_error_floor.py --job LABEL=JOB_DIR:TARGET_PCT [...]      # other job folders

By default the realtime pipeline's device jobs, against the real-time targets of the linear
error: 5 % with the foot IMU (Xsens), 8 % with the thigh alone (HipExo, LOSO).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from published_table import publish_table  # noqa: E402

#: realtime pipeline job -> linear s̃ RMSE target (%)
DEVICE_JOBS = {"xsens_streaming": 5.0, "xsens_hmm": 5.0, "hipexo_streaming_loso": 8.0, "hipexo_hmm_loso": 8.0}


def floor_row(job_dir: Path) -> dict:
    tr = pd.read_parquet(job_dir / "traces.parquet", columns=["time_s", "s_true", "s_tilde", "trial", "side"])
    t, s, est = (tr[c].to_numpy(float) for c in ("time_s", "s_true", "s_tilde"))
    ok = np.isfinite(s) & np.isfinite(est)
    if not ok.any():
        raise SystemExit(f"{job_dir / 'traces.parquet'}: no sample with a finite s_true and s_tilde to score")
    e = est[ok] - s[ok]
    circ = (e + 0.5) % 1.0 - 0.5
    dt = np.diff(t)
    same = (tr["trial"].to_numpy()[1:] == tr["trial"].to_numpy()[:-1]) & (tr["side"].to_numpy()[1:] == tr["side"].to_numpy()[:-1])
    period_s = float(np.median(dt[same & (dt > 0)]))
    restart = np.flatnonzero(same & (np.diff(s) < -0.5)) + 1  # recorded heel strikes inside a scored stretch
    stride = np.diff(t[restart])
    stride = stride[(stride > 0.4) & (stride < 2.5) & np.isin(restart[1:] - 1, np.flatnonzero(ok))]
    stride_s = float(np.median(stride))
    return {"linear": float(np.sqrt(np.mean(e**2))), "circular": float(np.sqrt(np.mean(circ**2))),
            "wrong_side": float(np.mean(np.abs(e) > 0.5)), "period_s": period_s, "stride_s": stride_s}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs-dir", default="outputs/pipelines/realtime/jobs", help="the realtime pipeline's job folders")
    ap.add_argument("--job", action="append", metavar="LABEL=DIR:TARGET_PCT", help="other job folders instead")
    ap.add_argument("--publish", metavar="DIR")
    args = ap.parse_args()
    lines = ["**Linear s̃ RMSE against where the phase wraps** (scored samples; % of the cycle; one sample = the "
             "sample period over the median stride)", "",
             "| job | linear RMSE % | circular RMSE % | samples on the wrong side of the wrap % | one sample per stride % "
             "| linear RMSE % if every wrap were one sample off, this circular error | linear target % "
             "| wrong side the target allows, samples per stride |",
             "|---|--:|--:|--:|--:|--:|--:|--:|"]
    jobs = [(label, Path(args.jobs_dir) / label / "0", target) for label, target in DEVICE_JOBS.items()]
    if args.job:
        jobs = [(spec.split("=", 1)[0], Path(spec.split("=", 1)[1].rsplit(":", 1)[0]), spec.rsplit(":", 1)[1])
                for spec in args.job]
    for label, path, target in jobs:
        r = floor_row(path)
        one = r["period_s"] / r["stride_s"]
        tgt = float(target) / 100.0
        allowed = max(tgt**2 - r["circular"] ** 2, 0.0)
        lines.append(f"| {label} | {100 * r['linear']:.2f} | {100 * r['circular']:.2f} | {100 * r['wrong_side']:.2f} "
                     f"| {100 * one:.2f} | {100 * np.sqrt(one + r['circular'] ** 2):.2f} | {float(target):.1f} "
                     f"| {allowed / one:.2f} |")
    print("\n".join(lines))
    if args.publish:
        print(publish_table(Path(args.publish), "linear_error_floor", "linear_error_floor", lines, "linear_error_floor.py"))


if __name__ == "__main__":
    main()
