"""Where a realtime job's circular s̃ error sits: irregular recorded strides, gross restarts, the rest.

Reads one or more job folders' ``traces.parquet`` (``keep: [traces]``) and sorts every scored
sample (finite ``s_true``) into one of three classes:

* **irregular stride**: the sample lies in a recorded stride (recorded heel strike to the next,
  where ``s_true`` wraps) whose duration is outside ``[--short, --long]`` x the median recorded
  stride of its trial (a pause, a turn or a missing label inside the stride: the true phase is
  interpolated over it, so no tracker follows it; the recorded-event oracle is off there too);
* **gross restart**: not irregular, and in the interval from a heel strike the tracker reset on
  (``heel_strike_detected``) to the next one, where ``--after-s`` (0.15 s) after the reset the
  circular error of s̃ is above ``--gross-pct`` (15 % of the cycle: the mid-stride anchor's gate,
  so the anchor leaves such a restart alone);
* **rest**: everything else: restarts off by less than that, the tracker's own drift.

For each class it prints the share of the scored samples, the share of the squared circular error
and the class's circular RMSE, and the job's pooled circular RMSE had the gross-restart intervals
the rest's error (what a trigger without gross restarts would reach, everything else unchanged);
``--per-mode`` adds each mode's share of the squared error per class.

    python benchmarks/thigh_error_budget.py outputs/.../hipexo_streaming_loso/0 outputs/.../hipexo_recorded_loso/0
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from gaitexp.evaluation.metrics import circular_error

CLASSES = ("irregular stride", "gross restart", "rest")
COLUMNS = ["time_s", "trial", "mode", "s_true", "s_tilde", "heel_strike_detected"]


def trial_classes(t: np.ndarray, s_true: np.ndarray, s_tilde: np.ndarray, detected: np.ndarray, *,
                  short: float = 0.6, long: float = 1.4, gross_pct: float = 15.0,
                  after_s: float = 0.15, err_pct: np.ndarray | None = None) -> np.ndarray:
    """The class index (into ``CLASSES``) of every sample of one trial; -1 where ``s_true`` is not finite.
    ``err_pct``: the circular error of s̃ in % (computed here when not given)."""
    n = len(t)
    scored = np.isfinite(s_true)
    err = circular_error(s_tilde, s_true) * 100.0 if err_pct is None else err_pct
    cls = np.full(n, 2, dtype=int)
    # recorded strides: s_true wraps at each recorded heel strike
    starts = np.flatnonzero(scored[1:] & scored[:-1] & (np.diff(s_true) < -0.5)) + 1
    if len(starts) > 1:
        dur = np.diff(t[starts])
        med = float(np.median(dur))
        for a, b, d in zip(starts[:-1], starts[1:], dur):
            if not short * med <= d <= long * med:
                cls[a:b] = 0
    det = np.flatnonzero(np.asarray(detected, bool))
    bounds = np.r_[det, n]
    for a, b in zip(bounds[:-1], bounds[1:]):
        k = int(np.searchsorted(t, t[a] + after_s))
        if k < b and np.isfinite(err[k]) and abs(err[k]) > gross_pct:
            seg = cls[a:b]
            seg[seg == 2] = 1
    cls[~scored] = -1
    return cls


def sample_classes(traces: pd.DataFrame, **kw) -> pd.DataFrame:
    """``mode``, ``err_pct`` and ``class`` of every scored sample of a job's traces."""
    missing = [c for c in COLUMNS if c not in traces.columns]
    if missing:
        raise SystemExit(f"traces.parquet: no column(s) {', '.join(missing)} (a realtime job with detected heel strikes?)")
    out = []
    for _, g in traces.groupby("trial", sort=False, observed=True):
        g = g.sort_values("time_s")
        t, s, st = (g[c].to_numpy(float) for c in ("time_s", "s_true", "s_tilde"))
        err = circular_error(st, s) * 100.0
        cls = trial_classes(t, s, st, g["heel_strike_detected"].to_numpy(bool), err_pct=err, **kw)
        keep = cls >= 0
        out.append(pd.DataFrame({"mode": g["mode"].astype(str).to_numpy()[keep],
                                 "err_pct": err[keep],
                                 "class": np.asarray(CLASSES)[cls[keep]]}))
    return pd.concat(out, ignore_index=True)


def budget(samples: pd.DataFrame) -> pd.DataFrame:
    """Per class: % of the scored samples, share of the squared error, circular RMSE (%)."""
    sq = samples["err_pct"] ** 2
    total = float(sq.sum())
    rows = {}
    for c in CLASSES:
        k = samples["class"] == c
        rows[c] = {"samples_pct": 100.0 * float(k.mean()), "sq_error_share": float(sq[k].sum()) / total if total else 0.0,
                   "rmse_circ_pct": float(np.sqrt(sq[k].mean())) if k.any() else float("nan")}
    rows["all"] = {"samples_pct": 100.0, "sq_error_share": 1.0, "rmse_circ_pct": float(np.sqrt(sq.mean()))}
    return pd.DataFrame(rows).T


def budget_per_mode(samples: pd.DataFrame) -> pd.DataFrame:
    """Share of the job's squared error per mode (rows) and class (columns), and each mode's circular RMSE."""
    sq = samples["err_pct"] ** 2
    share = (sq.groupby([samples["mode"], samples["class"]]).sum() / float(sq.sum())).unstack("class")
    share = share.reindex(columns=list(CLASSES)).fillna(0.0)
    share["rmse_circ_pct"] = np.sqrt(sq.groupby(samples["mode"]).mean())
    return share.sort_values("rmse_circ_pct", ascending=False)


def gross_at_rest_pct(samples: pd.DataFrame) -> float:
    """Pooled circular RMSE had the gross-restart intervals the rest's mean squared error."""
    sq = samples["err_pct"] ** 2
    gross = samples["class"] == "gross restart"
    rest = samples["class"] == "rest"
    return float(np.sqrt((sq[~gross].sum() + gross.sum() * sq[rest].mean()) / len(sq)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job_dirs", type=Path, nargs="+", help="realtime job folders holding traces.parquet")
    ap.add_argument("--short", type=float, default=0.6, help="irregular below this x the trial's median stride")
    ap.add_argument("--long", type=float, default=1.4, help="irregular above this x the trial's median stride")
    ap.add_argument("--gross-pct", type=float, default=15.0)
    ap.add_argument("--after-s", type=float, default=0.15)
    ap.add_argument("--per-mode", action="store_true", help="also the squared-error share per mode and class")
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args()
    res = {}
    for job in a.job_dirs:
        path = job / "traces.parquet"
        if not path.exists():
            raise SystemExit(f"{path}: no traces.parquet (run the job with keep: [traces])")
        s = sample_classes(pd.read_parquet(path, columns=COLUMNS), short=a.short, long=a.long,
                           gross_pct=a.gross_pct, after_s=a.after_s)
        tab = budget(s)
        print(f"{job}\n{tab.round(3).to_string()}\ngross-restart intervals at the rest's error: {gross_at_rest_pct(s):.2f} %\n")
        if a.per_mode:
            print(f"share of the squared error per mode and class\n{budget_per_mode(s).round(3).to_string()}\n")
        res[str(job)] = {"budget": tab.round(4).to_dict(orient="index"), "gross_at_rest_pct": round(gross_at_rest_pct(s), 4)}
    if a.json:
        a.json.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
