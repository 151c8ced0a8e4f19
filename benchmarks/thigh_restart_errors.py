"""Where a thigh-only realtime job's restarts go wrong, per mode (reads one job's ``traces.parquet``).

For every heel strike the streaming tracker reported (``heel_strike_detected``) it takes the
circular phase error of s̃ at that sample (the restart error, % of the cycle) and sorts the
restarts into:

* **stance bump**: the true phase at the restart is in [0.2, 0.7] and the thigh maximum the
  trigger confirmed rose less than ``--bump-swing-deg`` (20°) from the minimum before it: a
  flexion bump in stance, not the swing maximum (in stair descent the thigh flexes 15-20° in
  early stance while the body is lowered onto the step);
* **late** (not in the bump class): reported 100-250 ms after the recorded heel strike (the
  trigger report counts such a restart as a miss *and* a false heel strike);
* the rest.

The trigger is re-run on the traces' ``thigh_deg`` (the signal the device read) with the job's
segmentation settings read from its ``config.yaml`` when present (else the defaults), to
get each confirmed maximum's swing.

    python benchmarks/thigh_restart_errors.py /path/to/jobs/hipexo_streaming_loso/0 [--json out.json]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from gaitexp.evaluation.metrics import circular_error
from gaitexp.segmentation.thigh import ThighSegmenter


def job_segmenter(job_dir: Path) -> ThighSegmenter:
    cfg = next((f for f in (job_dir / "config.yaml", job_dir / ".hydra" / "config.yaml") if f.exists()), None)
    if cfg is None:
        return ThighSegmenter()
    import yaml

    seg = dict((yaml.safe_load(cfg.read_text()) or {}).get("segmentation") or {})
    seg.pop("_target_", None)
    import inspect

    keys = set(inspect.signature(ThighSegmenter.__init__).parameters) - {"self"}
    return ThighSegmenter(**{k: v for k, v in seg.items() if k in keys})


def restarts(traces: pd.DataFrame, seg: ThighSegmenter) -> pd.DataFrame:
    rows = []
    for trial, g in traces.groupby("trial", sort=False):
        t = g["time_s"].to_numpy(float)
        x = g["thigh_deg"].to_numpy(float)
        s_true = g["s_true"].to_numpy(float)
        err = circular_error(g["s_tilde"].to_numpy(float), s_true) * 100.0
        det = g["heel_strike_detected"].to_numpy(bool)
        mode = g["mode"].astype(str).to_numpy()
        rec = np.flatnonzero(np.r_[False, np.diff(s_true) < -0.5])  # recorded heel strikes (true phase wraps)
        dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.005
        tw = seg.online(1.0 / dt)
        for i in range(len(t)):
            fired = tw.update(t[i], x[i])
            if not det[i] or not np.isfinite(s_true[i]):
                continue
            prev = rec[rec <= i]
            rows.append({"trial": trial, "subject": g["subject"].iloc[0], "mode": mode[i], "s_true": s_true[i],
                         "err_pct": err[i], "swing_deg": tw.maxima.swing_deg if fired else np.nan,
                         "after_hs_s": t[i] - t[prev[-1]] if len(prev) else np.nan})
    out = pd.DataFrame(rows)
    return out


def classify(r: pd.DataFrame, bump_swing_deg: float) -> pd.Series:
    bump = r["s_true"].between(0.2, 0.7) & (r["swing_deg"] < bump_swing_deg)
    late = ~bump & r["after_hs_s"].between(0.1, 0.25)
    return pd.Series(np.where(bump, "stance bump", np.where(late, "late", "other")), index=r.index)


def summary(r: pd.DataFrame) -> pd.DataFrame:
    def one(q):
        sse = float((q["err_pct"] ** 2).sum())
        out = {"restarts": len(q), "restart_rmse_pct": float(np.sqrt((q["err_pct"] ** 2).mean()))}
        for c in ("stance bump", "late"):
            k = q["class"] == c
            out[f"{c} n"] = int(k.sum())
            out[f"{c} sse share"] = float((q.loc[k, "err_pct"] ** 2).sum() / sse) if sse else 0.0
        big = q["err_pct"].abs() > 10
        out["|err|>10 %"] = float(big.mean())
        out["|err|>10 sse share"] = float((q.loc[big, "err_pct"] ** 2).sum() / sse) if sse else 0.0
        return pd.Series(out)

    per_mode = r.groupby("mode").apply(one)
    per_mode.loc["all"] = one(r)
    return per_mode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job_dir", type=Path, help="a realtime job folder holding traces.parquet")
    ap.add_argument("--bump-swing-deg", type=float, default=20.0)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    path = a.job_dir / "traces.parquet"
    if not path.exists():
        raise SystemExit(f"{path}: no traces.parquet (run the job with keep: [traces])")
    cols = ["time_s", "subject", "trial", "mode", "s_true", "s_tilde", "thigh_deg", "heel_strike_detected"]
    traces = pd.read_parquet(path, columns=cols)
    r = restarts(traces, job_segmenter(a.job_dir))
    r["class"] = classify(r, a.bump_swing_deg)
    tab = summary(r)
    with pd.option_context("display.width", 200, "display.max_columns", 20):
        print(tab.round(3).to_string())
    if a.json:
        a.json.write_text(json.dumps(tab.round(4).to_dict(orient="index"), indent=1))


if __name__ == "__main__":
    main()
