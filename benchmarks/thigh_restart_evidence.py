"""What the thigh estimator's phase says after a gross restart (reads one thigh-only realtime job's ``traces.parquet``).

A restart (a heel strike the tracker reset on, ``heel_strike_detected``) is *gross* when s̃ is
off by more than ``--gross`` (0.10) of the cycle at that sample. The stride clock then carries
the error until the mid-stride anchor or the next restart. Could the tracker notice it earlier,
from the thigh estimator's phase ŝ disagreeing with s̃? Per stride (restart to restart) this
reports:

* **by fifth of the stride**: the median over strides of the RMS error of s̃ and of ŝ against
  the true phase, gross and other restarts apart, and each group's share of the squared s̃ error;
* **consistent disagreement**: in a window of the running stride's stance (s̃ in
  [``--window``], stage 0) the median of ŝ − s̃ (D) against the median error of s̃ (e): their
  correlation, and the best gated correction e + g·D (applied where |D| > th and the spread of
  ŝ − s̃ in the window is below sd) over a small grid, as the change of the squared error in the
  window (weighted by the stride's length). A negative change is what a detector that
  re-anchors the stride clock on ŝ could gain at most there.

    python benchmarks/thigh_restart_evidence.py /path/to/jobs/hipexo_batch_loso/0 [--json out.json]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from gaitexp.evaluation.metrics import circular_error

COLUMNS = ["trial", "s_true", "s_hat", "s_tilde", "heel_strike_detected", "stage"]


def rms(x) -> float:
    """RMS over the finite values (NaN: none, e.g. an unscored part of a stride)."""
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if len(x) else float("nan")


def strides(traces: pd.DataFrame, gross: float, window: tuple[float, float]) -> pd.DataFrame:
    rows = []
    for _, g in traces.groupby("trial", sort=False, observed=True):
        st, sh, sx = (g[c].to_numpy(float) for c in ("s_true", "s_hat", "s_tilde"))
        stage = g["stage"].to_numpy()
        det = np.flatnonzero(g["heel_strike_detected"].to_numpy(bool))
        for a, b in zip(det[:-1], det[1:]):
            if not np.isfinite(st[a]):
                continue
            e, eh = circular_error(sx[a:b], st[a:b]), circular_error(sh[a:b], st[a:b])
            q = np.linspace(0, b - a, 6).astype(int)
            rec = {"gross": abs(e[0]) > gross, "n": b - a}
            for i in range(5):
                part = slice(q[i], max(q[i + 1], q[i] + 1))
                rec[f"s_tilde_{i}"], rec[f"s_hat_{i}"] = rms(e[part]), rms(eh[part])
                rec[f"sse_{i}"] = float(np.nansum(e[part] ** 2))
            k = a + np.flatnonzero((sx[a:b] >= window[0]) & (sx[a:b] < window[1]) & (stage[a:b] == 0)
                                   & np.isfinite(st[a:b]) & np.isfinite(sh[a:b]))
            if len(k) >= 5:
                dis = circular_error(sh[k], sx[k])
                rec.update(e_w=float(np.median(circular_error(sx[k], st[k]))), d_w=float(np.median(dis)), d_sd=float(np.std(dis)))
            rows.append(rec)
    return pd.DataFrame(rows)


def report(r: pd.DataFrame) -> dict:
    total = float(sum(r[f"sse_{i}"].sum() for i in range(5)))
    out = {"n_strides": len(r), "gross_pct": 100.0 * float(r.gross.mean()), "by_fifth": {}}
    for name, grp in (("gross", r[r.gross]), ("other", r[~r.gross])):
        out["by_fifth"][name] = {
            "s_tilde_rms_pct": [100.0 * float(grp[f"s_tilde_{i}"].median()) for i in range(5)],
            "s_hat_rms_pct": [100.0 * float(grp[f"s_hat_{i}"].median()) for i in range(5)],
            "sse_share_pct": [100.0 * float(grp[f"sse_{i}"].sum()) / total for i in range(5)]}
    w = r.dropna(subset=["e_w", "d_w"])
    base = float((w.e_w ** 2 * w.n).sum())
    best = (0.0, None)
    for th in (0.03, 0.05, 0.07, 0.1):
        for sd in (0.02, 0.04, 1.0):
            for g in (0.3, 0.5, 0.7, 1.0):
                on = (w.d_w.abs() > th) & (w.d_sd < sd)
                e2 = np.where(on, w.e_w + g * w.d_w, w.e_w)
                change = 100.0 * (float((e2 ** 2 * w.n).sum()) / base - 1.0)
                if change < best[0]:
                    best = (change, {"th": th, "sd": sd, "gain": g, "applied_pct": 100.0 * float(on.mean())})
    out["disagreement"] = {"n_strides": len(w), "corr_d_minus_e": float(np.corrcoef(w.d_w, -w.e_w)[0, 1]),
                           "corr_gross": float(np.corrcoef(w[w.gross].d_w, -w[w.gross].e_w)[0, 1]),
                           "best_sse_change_pct": best[0], "best_rule": best[1]}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("job_dir", type=Path)
    ap.add_argument("--gross", type=float, default=0.10)
    ap.add_argument("--window", type=float, nargs=2, default=(0.2, 0.45))
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    path = a.job_dir / "traces.parquet"
    traces = pd.read_parquet(path, columns=COLUMNS)
    res = report(strides(traces, a.gross, tuple(a.window)))
    print(f"{res['n_strides']} strides, {res['gross_pct']:.1f} % restarted off by > {100 * a.gross:.0f} % of the cycle")
    for name, v in res["by_fifth"].items():
        print(f"{name:>6}: s̃ RMS % by fifth " + " ".join(f"{x:5.1f}" for x in v["s_tilde_rms_pct"])
              + " | ŝ " + " ".join(f"{x:5.1f}" for x in v["s_hat_rms_pct"])
              + " | share of s̃ sq. error % " + " ".join(f"{x:4.1f}" for x in v["sse_share_pct"]))
    d = res["disagreement"]
    print(f"stance window {a.window[0]}-{a.window[1]}: corr(ŝ - s̃, -error of s̃) {d['corr_d_minus_e']:.2f} "
          f"(gross restarts {d['corr_gross']:.2f}); best gated re-anchoring on ŝ changes the window's squared "
          f"error by {d['best_sse_change_pct']:.1f} % ({d['best_rule']})")
    if a.json:
        a.json.write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
