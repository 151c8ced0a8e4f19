"""Markdown tables of an estimator x smoother x evaluation multirun, for exploring a CLI sweep
(the results page docs/results/estimators_by_smoother.md comes from pipelines/estimators_by_smoother.yaml).

Usage::

    python benchmarks/multirun_tables.py SWEEP_DIR [--train AB01,AB02,AB03] [--bins]

Reads every job folder's ``traces.parquet`` (+ its overrides, ``gaitexp_job.json``) and prints, per
evaluation protocol, the smoothed-phase (s_tilde) RMSE in % of the cycle per mode and
pooled, its circular twin, the early-stance (0-20 % true phase) and late-swing (80-100 %)
RMSE, and the pooled RMSE on the tuning subjects (``--train``) vs the others. With
``--bins`` it also prints the per-phase-bin s_tilde RMSE (from ``phase_bins.parquet``).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from gaitexp.pipelines.results import job_overrides

KEYS = ("estimator", "estimator.retraction", "smoother", "evaluation")
MODES = ("LW", "RA", "RD", "SA", "SD")


def rms(e: pd.Series) -> float:
    return float(np.sqrt(np.mean(np.square(e)))) if len(e) else float("nan")


def job_rows(root: Path, train: set[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows, bins = [], []
    for d in sorted((p for p in root.iterdir() if p.name.isdigit()), key=lambda p: int(p.name)):
        if not (d / "traces.parquet").is_file():
            continue
        ov = dict(x.split("=", 1) for x in job_overrides(d) if "=" in x)
        key = {k: ov.get(k, "") for k in KEYS}
        tr = pd.read_parquet(d / "traces.parquet", columns=["s_true", "s_hat", "s_tilde", "mode", "subject"])
        tr = tr[np.isfinite(tr["s_true"]) & np.isfinite(tr["s_tilde"])]
        e = (tr["s_tilde"] - tr["s_true"]) * 100
        ec = ((tr["s_tilde"] - tr["s_true"] + 0.5) % 1.0 - 0.5) * 100
        tsel = tr["subject"].isin(train)
        r = dict(key, job=d.name, all=rms(e), all_circ=rms(ec), s_hat_all=rms((tr["s_hat"] - tr["s_true"]) * 100),
                 early=rms(e[tr["s_true"] < 0.2]), late=rms(e[tr["s_true"] >= 0.8]),
                 tuning_subjects=rms(e[tsel]), other_subjects=rms(e[~tsel]))
        for m in MODES:
            r[m] = rms(e[tr["mode"] == m])
        r["transitions"] = rms(e[tr["mode"].str.contains("-")])
        rows.append(r)
        if (d / "phase_bins.parquet").is_file():
            b = pd.read_parquet(d / "phase_bins.parquet")
            bins.append(b.assign(**key, job=d.name))
    return pd.DataFrame(rows), (pd.concat(bins, ignore_index=True) if bins else pd.DataFrame())


def markdown(df: pd.DataFrame, cols: list[str]) -> str:
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"
    body = ""
    for _, r in df.iterrows():
        body += "| " + " | ".join(f"{r[c]:.2f}" if isinstance(r[c], float) else str(r[c]) for c in cols) + " |\n"
    return head + body


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", type=Path)
    ap.add_argument("--train", default="AB01,AB02,AB03")
    ap.add_argument("--bins", action="store_true")
    args = ap.parse_args()
    df, bins = job_rows(args.sweep, set(args.train.split(",")))
    df.to_csv(args.sweep / "multirun_table.csv", index=False)
    ident = [k for k in KEYS if k != "evaluation" and df[k].astype(bool).any()]
    for ev, g in df.groupby("evaluation", sort=False):
        g = g.sort_values("all")
        print(f"\n### evaluation={ev or 'in_sample'}: s_tilde RMSE (% cycle), sorted by pooled\n")
        print(markdown(g, ident + ["all", "all_circ", *MODES, "transitions", "early", "late",
                                   "tuning_subjects", "other_subjects", "s_hat_all"]))
    if args.bins and len(bins):
        b = bins[(bins["signal"] == "s_tilde")]
        for (ev, mode), g in b.groupby(["evaluation", "mode"]):
            if mode not in ("all", *MODES):
                continue
            p = g.pivot_table(index=ident, columns="lo_pct", values="RMSE")
            p.columns = [f"{c:.0f}" for c in p.columns]
            print(f"\n### per-phase-bin s_tilde RMSE, evaluation={ev or 'in_sample'}, mode={mode} (bin start, % cycle)\n")
            print(markdown(p.reset_index(), list(p.reset_index().columns)))


if __name__ == "__main__":
    main()
