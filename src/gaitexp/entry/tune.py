"""Pick the smoother's noise parameters per mode on the training subjects, score held-out.

After the grid sweep of ``+experiment=tune_smoother`` (see that file):

    python -m gaitexp.entry.tune --sweep-dir outputs/tune_smoother --held-out SYN05,SYN06

1. reads every job of the sweep from MLflow (finished and skipped ones alike, through the
   run ids in the jobs' ``gaitexp_job.json``), i.e. ``s_tilde.rmse.<mode>`` on the
   training subjects for each grid point;
2. per mode, the grid point with the lowest training RMSE;
3. runs each selected setting, and the sweep's base setting (smoother defaults), on all
   subjects with the sweep's protocol -- each a Hydra multirun of ``gaitexp`` under
   ``<sweep-dir>/held_out/`` (the engine every sweep uses, resumable, logged) -- and reads the
   held-out subjects' rows of the metrics table (mean over held-out subjects of s_tilde RMSE, %).

Writes ``tune_result.json`` and ``tune_result.md`` into the sweep folder and prints the table.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from ..tracking.sweep_summary import read_job_records

TUNED = ("smoother.sigma_b", "smoother.sigma_d1", "smoother.sigma_d2")
SIGNAL, METRIC = "s_tilde", "RMSE"


def grid_results(sweep_dir: Path) -> tuple[list[dict], dict]:
    """[{params, metrics}] for every job of the sweep that has a FINISHED run; and the sweep config."""
    from mlflow.tracking import MlflowClient

    cfg = OmegaConf.load(Path(sweep_dir) / "multirun.yaml")
    uri = cfg.tracking.uri or f"sqlite:///{Path(cfg.tracking.root).expanduser().resolve() / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    rows = []
    for rec in read_job_records(sweep_dir):
        if rec.get("status") not in ("finished", "skipped") or not rec.get("run_id"):
            continue
        run = client.get_run(rec["run_id"])
        rows.append({"params": {k: float(run.data.params[k]) for k in TUNED}, "metrics": dict(run.data.metrics)})
    return rows, cfg


def select_per_mode(rows: list[dict]) -> dict[str, dict]:
    """mode -> {params, train_rmse} of the grid point with the lowest training s_tilde RMSE."""
    prefix = f"{SIGNAL}.{METRIC.lower()}."
    modes = sorted({k[len(prefix):] for r in rows for k in r["metrics"] if k.startswith(prefix)} - {"all"})
    best = {}
    for mode in modes:
        scored = [(r["metrics"][prefix + mode], r) for r in rows if np.isfinite(r["metrics"].get(prefix + mode, np.nan))]
        if scored:
            value, row = min(scored, key=lambda x: x[0])
            best[mode] = {"params": row["params"], "train_rmse": float(value)}
    return best


def held_out_rmse(sweep_dir: Path, sweep_cfg, params: dict[str, float] | None, held_out: list[str]) -> dict[str, float]:
    """mode -> mean over held-out subjects of s_tilde RMSE (%), all subjects in the dataset.

    The setting runs as a one-job Hydra multirun of ``gaitexp`` (the engine every sweep
    uses): the grid sweep's own overrides, ``dataset.subjects=null`` and ``params`` (which
    take precedence over the experiment's ``hydra.sweeper.params``); resumable like any
    sweep, logged as an MLflow run."""
    import pandas as pd

    from .app import run_cli
    from ..tracking.sweep_summary import read_job_records

    keep = [o for o in sweep_cfg.hydra.overrides.task if o.split("=", 1)[0].lstrip("+~") not in (*TUNED, "dataset.subjects")]
    setting = [f"{k}={v}" for k, v in (params or {}).items()]
    tag = "defaults" if not params else "_".join(f"{k.split('.')[-1]}{v:g}" for k, v in params.items())
    out = Path(sweep_dir) / "held_out" / tag
    run_cli(["-m", *keep, "dataset.subjects=null", *setting, f"hydra.sweep.dir={out}"])
    rec = next((r for r in read_job_records(out) if r.get("status") in ("finished", "skipped")), None)
    if rec is None:
        raise SystemExit(f"held-out run {out} did not finish (see its error.txt)")
    m = pd.read_parquet(Path(rec["output_dir"]) / "metrics.parquet") if rec["status"] == "finished" else _run_metrics(rec)
    sel = m[(m["signal"] == SIGNAL) & (m["metric"] == METRIC) & m["subject"].isin(held_out) & (m["mode"] != "all")]
    return {mode: float(g["value"].mean()) for mode, g in sel.groupby("mode")}


def _run_metrics(rec: dict):
    """metrics.parquet of the FINISHED run a skipped job was matched to."""
    import pandas as pd

    from ..tracking.job_runner import run_dirs

    d = next(p for p in run_dirs(rec) if (p / "metrics.parquet").is_file())
    return pd.read_parquet(d / "metrics.parquet")


def tune(sweep_dir: Path, held_out: list[str]) -> dict:
    rows, cfg = grid_results(sweep_dir)
    if not rows:
        raise SystemExit(f"{sweep_dir}: no finished grid job found")
    best = select_per_mode(rows)
    base = held_out_rmse(sweep_dir, cfg, None, held_out)
    cache: dict[tuple, dict[str, float]] = {}
    table = []
    for mode, b in best.items():
        key = tuple(b["params"][k] for k in TUNED)
        if key not in cache:
            cache[key] = held_out_rmse(sweep_dir, cfg, b["params"], held_out)
        table.append({
            "mode": mode, **{k.split(".")[-1]: v for k, v in b["params"].items()}, "train_rmse": b["train_rmse"],
            "held_out_rmse_tuned": cache[key].get(mode, float("nan")), "held_out_rmse_default": base.get(mode, float("nan")),
        })  # fmt: skip
    result = {"sweep_dir": str(sweep_dir), "grid_jobs": len(rows), "held_out": held_out, "per_mode": table,
              "default_params": {k: float(OmegaConf.select(cfg, k)) for k in TUNED}}  # fmt: skip
    return result


def to_markdown(result: dict) -> str:
    d = result["default_params"]
    lines = [
        f"Smoother tuning: {result['grid_jobs']} grid jobs, held-out subjects {', '.join(result['held_out'])}; "
        f"defaults sigma_b={d['smoother.sigma_b']}, sigma_d1={d['smoother.sigma_d1']}, sigma_d2={d['smoother.sigma_d2']}",
        "",
        "| mode | sigma_b | sigma_d1 | sigma_d2 | train RMSE % | held-out RMSE % (tuned) | held-out RMSE % (default) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in result["per_mode"]:
        lines.append(
            f"| {r['mode']} | {r['sigma_b']:g} | {r['sigma_d1']:g} | {r['sigma_d2']:g} | {r['train_rmse']:.2f} | "
            f"{r['held_out_rmse_tuned']:.2f} | {r['held_out_rmse_default']:.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep-dir", type=Path, required=True)
    ap.add_argument("--held-out", required=True, help="comma-separated held-out subjects, e.g. SYN05,SYN06")
    args = ap.parse_args(argv)
    from ..schemas import register_all

    register_all()
    result = tune(args.sweep_dir, [s.strip() for s in args.held_out.split(",") if s.strip()])
    (args.sweep_dir / "tune_result.json").write_text(json.dumps(result, indent=2))
    md = to_markdown(result)
    (args.sweep_dir / "tune_result.md").write_text(md + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
