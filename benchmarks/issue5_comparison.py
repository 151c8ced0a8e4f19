"""Estimator x smoother comparison on real data, in one process (same maths as the CLI multirun).

Usage::

    /work/venv/bin/python benchmarks/issue5_comparison.py [--data ../shared/data/real]
        [--protocols in_sample,loso] [--out outputs/issue5]

Equivalent to ``gaitexp -m dataset=tidy dataset.root=... estimator=... smoother=...
evaluation=in_sample,loso`` (it calls ``job.prepare`` / ``build_profiles`` / the configured
estimator and smoother exactly as ``job.run_fold`` does) but loads the data once and
shares each fold's estimate among the smoothers, so the whole grid runs in minutes on a
busy machine. Writes ``comparison.csv`` (one row per estimator x smoother x protocol: s_tilde
RMSE pooled, circular, per mode, early stance 0-20 %, late swing 80-100 %, tuning subjects
AB01-AB03 vs the others) and ``phase_bins.parquet`` (``evaluation.phase_bins`` per combo).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from gaitexp import job
from gaitexp.app import conf_dir
from gaitexp.evaluation.phase_bins import phase_bin_errors
from gaitexp.profiles import build_profiles
from gaitexp.schemas import register_all

HERE = Path(__file__).resolve()
DEFAULT_DATA = HERE.parents[1].parent / "shared" / "data" / "real"
ESTIMATORS = [("piecewise_sigmoid", []), ("piecewise_sigmoid", ["estimator.retraction=false"]), ("atan2_int", []),
              ("atan2_int", ["estimator.integral_center=mean"]), ("atan2_dot", []), ("time_based", []),
              ("adaptive_oscillator", [])]
SMOOTHERS = ["none", "kalman", "kalman_adaptive"]
TUNING = {"AB01", "AB02", "AB03"}
MODES = ("LW", "RA", "RD", "SA", "SD")


def compose_cfg(data: Path, overrides):
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=["dataset=tidy", f"dataset.root={data}", "tracking=none", *overrides])


def rms(x) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if len(x) else float("nan")


def score(t: pd.DataFrame) -> dict:
    e = (t["s_tilde"] - t["s_true"]) * 100
    ec = ((t["s_tilde"] - t["s_true"] + 0.5) % 1.0 - 0.5) * 100
    tsel = t["subject"].isin(TUNING)
    r = {"all": rms(e), "all_circ": rms(ec), "s_hat_all": rms((t["s_hat"] - t["s_true"]) * 100),
         "early": rms(e[t["s_true"] < 0.2]), "late": rms(e[t["s_true"] >= 0.8]),
         "tuning_subjects": rms(e[tsel]), "other_subjects": rms(e[~tsel]),
         "other_early": rms(e[~tsel & (t["s_true"] < 0.2)])}
    for m in MODES:
        r[m] = rms(e[t["mode"] == m])
    r["transitions"] = rms(e[t["mode"].str.contains("-")])
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--protocols", default="in_sample,loso")
    ap.add_argument("--out", type=Path, default=Path("outputs/issue5"))
    args = ap.parse_args()
    register_all()
    cfg = compose_cfg(args.data, [])
    ds = instantiate(cfg.dataset)
    trials = ds.load()
    prep, _ = job.prepare(trials, instantiate(cfg.segmentation), job.scored_modes(ds, trials))
    subjects = sorted({p.trial.subject for p in prep})
    rows, bins = [], []
    for proto in args.protocols.split(","):
        folds = [("all", subjects, subjects)] if proto == "in_sample" else \
            [(s, [o for o in subjects if o != s], [s]) for s in subjects]
        acc: dict = {}
        for fold, train_s, test_s in folds:
            train = [p for p in prep if p.trial.subject in train_s]
            test = [p for p in prep if p.trial.subject in test_s]
            profiles = build_profiles([(p.trial, p.truth) for p in train])
            b = job.concat_block(test)
            for name, extra in ESTIMATORS:
                est = instantiate(compose_cfg(args.data, [f"estimator={name}", *extra]).estimator).fit(profiles)
                r = est.estimate(b["time_s"], b["thigh_deg"], b["resets"], b["mode"])
                for sm_name in SMOOTHERS:
                    sm = instantiate(compose_cfg(args.data, [f"smoother={sm_name}"]).smoother).fit(profiles)
                    out = sm.smooth(b["time_s"], r.s_hat, b["resets"], b["mode"])
                    label = name + (f"[{','.join(e.split('.', 1)[1] for e in extra)}]" if extra else "")
                    ok = np.isfinite(b["s_true"])
                    acc.setdefault((label, sm_name), []).append(pd.DataFrame(
                        {"s_true": b["s_true"][ok], "s_hat": r.s_hat[ok], "s_tilde": out.s_tilde[ok],
                         "mode": b["mode"][ok].astype(str), "subject": b["subject"][ok].astype(str)}))
            print(f"{proto} fold {fold} done {time.strftime('%X')}", flush=True)
        for (label, sm_name), parts in acc.items():
            t = pd.concat(parts, ignore_index=True)
            rows.append({"estimator": label, "smoother": sm_name, "evaluation": proto, **score(t)})
            bins.append(phase_bin_errors(t).assign(estimator=label, smoother=sm_name, evaluation=proto))
    args.out.mkdir(parents=True, exist_ok=True)
    df = pd.DataFrame(rows)
    df.to_csv(args.out / "comparison.csv", index=False)
    pd.concat(bins, ignore_index=True).to_parquet(args.out / "phase_bins.parquet", index=False)
    best = df.sort_values("all").groupby("evaluation").head(1)
    for r in best.itertuples():
        print(f"SUMMARY {r.evaluation}: best {r.estimator} + {r.smoother}, s_tilde RMSE {r.all:.2f} %")


if __name__ == "__main__":
    main()
