"""End to end through the real `gaitexp` CLI: output files, MLflow runs, parallel multirun."""
import json
from pathlib import Path

import mlflow
import numpy as np
import pandas as pd
import pytest

from .conftest import SHARED_DATA, require_shared_data, run_cli

SMALL = ["dataset.n_subjects=2", "dataset.strides_per_mode=6", "dataset.modes=[LW,RA,SD]"]
TRACE_COLUMNS = [
    "time_s", "subject", "trial", "mode", "s_true", "s_hat", "s_tilde", "thigh_deg",
    "knee_deg", "knee_desired_deg", "ankle_deg", "ankle_desired_deg",
]  # fmt: skip


def store(cwd: Path) -> str:
    return f"sqlite:///{cwd / 'outputs' / 'mlflow.db'}"


def job_dirs(cwd: Path, kind: str = "runs") -> list[Path]:
    return sorted(p.parent for p in (cwd / "outputs" / kind).rglob("metrics.parquet"))


def check_job_outputs(out: Path, signals=("s_hat", "s_tilde", "knee", "ankle")) -> tuple[pd.DataFrame, pd.DataFrame]:
    traces = pd.read_parquet(out / "traces.parquet")
    metrics = pd.read_parquet(out / "metrics.parquet")
    assert list(traces.columns[: len(TRACE_COLUMNS)]) == TRACE_COLUMNS
    scored = np.isfinite(traces["s_true"])
    assert scored.mean() > 0.5
    for col in ("s_true", "s_hat", "s_tilde"):
        v = traces.loc[scored, col]
        assert v.notna().all() and v.between(0, 1).all(), col
    assert list(metrics.columns) == ["mode", "subject", "signal", "metric", "value"]
    assert set(signals) <= set(metrics["signal"])
    assert set(metrics["metric"]) >= {"ME", "RMSE", "r"}
    assert metrics["value"].notna().all()
    assert ((metrics["mode"] == "all") & (metrics["subject"] == "all")).any()
    assert (out / "config.yaml").is_file() and (out / "gaitexp_job.json").is_file()
    assert list(out.glob("*.png"))
    return traces, metrics


def test_default_job_writes_outputs_and_mlflow_run(tmp_path: Path):
    run_cli(SMALL, cwd=tmp_path)
    (out,) = job_dirs(tmp_path)
    _, metrics = check_job_outputs(out)
    assert not (out / ".hydra").exists()  # hydra.output_subdir: null (conf/config.yaml); the overrides are in the record
    assert json.loads((out / "gaitexp_job.json").read_text())["task_overrides"] == SMALL
    client = mlflow.tracking.MlflowClient(tracking_uri=store(tmp_path))
    exp = client.get_experiment_by_name("gaitexp")
    runs = client.search_runs([exp.experiment_id])
    assert len(runs) == 1
    run = runs[0]
    assert run.info.status == "FINISHED"
    pooled = metrics.query("mode == 'all' and subject == 'all' and signal == 's_tilde' and metric == 'RMSE'")
    assert run.data.metrics["s_tilde.rmse.all"] == pytest.approx(float(pooled["value"].iloc[0]))
    assert {"s_tilde.rmse.LW", "s_hat.me.RA", "knee.rmse.SD"} <= set(run.data.metrics)  # headline set (tracking/headline_metrics.py)
    assert run.data.params["estimator.retraction"] == "True"
    assert run.data.tags["gaitexp.overrides"].startswith("dataset.n_subjects=2")
    assert "mlflow.source.git.commit" in run.data.tags
    arts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"traces.parquet", "metrics.parquet", "config.yaml", "summary.json"} <= arts and ".hydra" not in arts
    # the same store through the fluent search API, as a user would
    mlflow.set_tracking_uri(store(tmp_path))
    df = mlflow.search_runs(experiment_names=["gaitexp"])
    assert "metrics.s_tilde.rmse.all" in df.columns and len(df) == 1


def test_parallel_multirun_parent_and_children(tmp_path: Path):
    run_cli(["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "estimator.retraction=true,false", *SMALL,
             "hydra.output_subdir=.hydra"], cwd=tmp_path)  # fmt: skip
    dirs = job_dirs(tmp_path, "multirun")
    assert len(dirs) == 2
    assert all((d / ".hydra" / "overrides.yaml").is_file() for d in dirs)  # Hydra's folder, asked for
    client = mlflow.tracking.MlflowClient(tracking_uri=store(tmp_path))
    exp = client.get_experiment_by_name("gaitexp")
    runs = client.search_runs([exp.experiment_id])
    parents = [r for r in runs if r.data.tags.get("gaitexp.kind") == "sweep"]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    assert len(parents) == 1 and len(children) == 2
    assert all(c.data.tags["mlflow.parentRunId"] == parents[0].info.run_id for c in children)
    assert all(c.info.status == "FINISHED" for c in children) and parents[0].info.status == "FINISHED"
    assert sorted(c.data.params["estimator.retraction"] for c in children) == ["False", "True"]
    assert all("s_tilde.rmse.all" in c.data.metrics for c in children)


@pytest.mark.slow
def test_eight_parallel_jobs_on_fresh_store(tmp_path: Path):
    run_cli(["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=4", "seed=range(8)", *SMALL, "figures.enabled=false"],
            cwd=tmp_path, timeout=900)
    client = mlflow.tracking.MlflowClient(tracking_uri=store(tmp_path))
    exp = client.get_experiment_by_name("gaitexp")
    runs = client.search_runs([exp.experiment_id])
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    assert len(children) == 8 and len({r.data.tags["mlflow.parentRunId"] for r in children}) == 1
    assert all(r.info.status == "FINISHED" for r in children)
    assert sorted(int(r.data.params["seed"]) for r in children) == list(range(8))


@pytest.mark.slow
@pytest.mark.real_data
def test_tidy_real_recordings(tmp_path: Path):
    require_shared_data()
    run_cli(["dataset=tidy", f"dataset.root={SHARED_DATA / 'real'}", "tracking=none"], cwd=tmp_path, timeout=600)
    (out,) = job_dirs(tmp_path)
    traces, metrics = check_job_outputs(out, signals=("s_hat", "s_tilde", "knee"))  # no ankle in these files
    assert traces["subject"].nunique() >= 7
    lw = metrics.query("mode == 'LW' and subject == 'all' and signal == 's_tilde' and metric == 'RMSE'")["value"]
    assert 1.0 < float(lw.iloc[0]) < 15.0


@pytest.mark.parametrize("user_value, expected", [(None, "0"), ("1", "1")])
def test_numpy_huge_pages_off_unless_the_user_sets_them(user_value, expected):
    """`import gaitexp` before NumPy: madvise huge pages off by default, a user's setting kept."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    if user_value is not None:
        env["NUMPY_MADVISE_HUGEPAGE"] = user_value
    code = "import gaitexp, os, sys; print(os.environ['NUMPY_MADVISE_HUGEPAGE'], 'numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout.split()
    assert out == [expected, "True"]
