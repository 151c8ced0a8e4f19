"""The `gaitexp` command: a Hydra app running one job (or a multirun sweep of jobs).

Outputs of every job, in its Hydra output folder: ``traces.parquet``, ``metrics.parquet``,
``summary.json``, ``config.yaml`` (composed, resolved), ``.hydra/`` and PNG figures; the
same files are logged to MLflow as one run (a child of the sweep's parent run).
"""
from __future__ import annotations

import json
import logging
import sys
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from .schemas import register_all

log = logging.getLogger("gaitexp")


def conf_dir() -> Path:
    """The project's ``conf/`` folder (src layout: two levels above the package)."""
    here = Path(__file__).resolve()
    for cand in (here.parent / "conf", here.parents[2] / "conf"):
        if (cand / "config.yaml").is_file():
            return cand
    raise FileNotFoundError("gaitexp: cannot find conf/config.yaml (install with `pip install -e .` from a clone)")


def group_listing() -> str:
    """`gaitexp --help` body: every config group with its entries (schemas hidden)."""
    root = conf_dir()
    lines = []
    for group in sorted(p for p in root.iterdir() if p.is_dir()):
        entries = sorted(f.stem for f in group.glob("*.yaml"))
        lines.append(f"  {group.name}: {', '.join(entries)}")
    return "\n".join(lines)


def _register_resolvers() -> None:
    if not OmegaConf.has_resolver("gaitexp_groups"):
        OmegaConf.register_new_resolver("gaitexp_groups", lambda: group_listing())


def _job_context() -> dict:
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    return {
        "output_dir": Path(hc.runtime.output_dir),
        "sweep_dir": Path(hc.sweep.dir) if multirun else None,
        "overrides": " ".join(hc.overrides.task),
        "job_num": hc.job.num if multirun else 0,
        "multirun": multirun,
    }


def write_outputs(result, cfg: DictConfig, out: Path) -> None:
    from .figures import phase_vs_truth

    out.mkdir(parents=True, exist_ok=True)
    result.traces.to_parquet(out / "traces.parquet", index=False)
    result.metrics.to_parquet(out / "metrics.parquet", index=False)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    (out / "summary.json").write_text(json.dumps(result.summary, indent=2, default=str))
    if cfg.figures.enabled:
        phase_vs_truth(result.traces, out / "phase_vs_truth.png", n_cycles=cfg.figures.n_cycles, dpi=cfg.figures.dpi)
    extra = getattr(result, "figure_writers", None) or []
    for writer in extra:
        writer(out)


def task(cfg: DictConfig) -> float:
    from .evaluation.metrics import mlflow_metrics
    from .job import run_job
    from .tracking.mlflow_store import flatten

    ctx = _job_context()
    out = ctx["output_dir"]
    tracker = instantiate(cfg.tracking)
    params = flatten(OmegaConf.to_container(cfg, resolve=True))
    tags = {"gaitexp.overrides": ctx["overrides"], "gaitexp.job_num": str(ctx["job_num"])}
    parent = tracker.parent_of(ctx["sweep_dir"])
    run_name = ctx["overrides"] or "default"
    try:
        result = run_job(cfg)
        write_outputs(result, cfg, out)
    except Exception as exc:
        (out / "error.txt").write_text(traceback.format_exc())
        log.error("job failed: %s: %s", type(exc).__name__, exc)
        tracker.log_job(
            run_name, params, {}, {**tags, "gaitexp.error": f"{type(exc).__name__}: {exc}"[:5000]},
            out, parent_run_id=parent, status="FAILED",
        )
        raise
    metrics = mlflow_metrics(result.metrics)
    skip = () if tracker.log_traces else ("traces.parquet",)
    run_id = tracker.log_job(run_name, params, metrics, tags, out, parent_run_id=parent, skip_artifacts=skip)
    pooled = metrics.get("s_tilde.rmse.all", float("nan"))
    log.info("s_tilde RMSE (all) = %.2f %%  |  outputs: %s  |  mlflow run %s", pooled, out, run_id)
    return float(pooled)


def main() -> None:
    register_all()
    _register_resolvers()
    app = hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(task)
    try:
        app()
    except SystemExit:
        raise
    except Exception:  # hydra already printed the error
        sys.exit(1)


if __name__ == "__main__":
    main()
