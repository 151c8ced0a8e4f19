"""Sweeps against a remote MLflow server (REST), and through the submitit launcher locally."""
from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .test_sweep import JOBLIB, check_run_matches_its_job, sweep

MLFLOW = Path(sys.executable).parent / "mlflow"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def mlflow_server(tmp_path):
    port = _free_port()
    srv_dir = tmp_path / "server"
    srv_dir.mkdir()
    proc = subprocess.Popen(
        [str(MLFLOW), "server", "--backend-store-uri", f"sqlite:///{srv_dir / 'mlflow.db'}",
         "--artifacts-destination", str(srv_dir / "artifacts"), "--host", "127.0.0.1", "--port", str(port),
         "--workers", "1"],
        cwd=srv_dir, stdout=open(srv_dir / "server.log", "w"), stderr=subprocess.STDOUT,
    )  # fmt: skip
    uri = f"http://127.0.0.1:{port}"
    import requests

    deadline = time.time() + 600
    while time.time() < deadline:
        try:
            if requests.get(f"{uri}/health", timeout=2).ok:
                break
        except requests.RequestException:
            pass
        if proc.poll() is not None:
            pytest.fail("mlflow server exited at start-up:\n" + (srv_dir / "server.log").read_text()[-2000:])
        time.sleep(1)
    else:
        proc.terminate()
        pytest.fail("mlflow server did not come up:\n" + (srv_dir / "server.log").read_text()[-2000:])
    yield uri
    proc.terminate()
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()


def _children(uri: str, parent: str) -> list:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name("gaitexp")
    return client.search_runs([exp.experiment_id], filter_string=f"tags.`mlflow.parentRunId` = '{parent}'")


@pytest.mark.slow
def test_parallel_sweep_and_resume_on_a_remote_server(tmp_path, mlflow_server):
    args = ["seed=0,1,2", *JOBLIB, f"tracking.uri={mlflow_server}"]
    proc, s = sweep(tmp_path, args, "remote")
    assert proc.returncode == 0, proc.stderr[-3000:]
    runs = _children(mlflow_server, s["parent_run_id"])
    assert len(runs) == 3 and {r.info.status for r in runs} == {"FINISHED"}
    for r in runs:
        check_run_matches_its_job(r)
        assert "s_tilde.rmse.all" in r.data.metrics
    assert not (tmp_path / "outputs" / "mlflow.db").exists()  # nothing went to the local default store
    proc2, s2 = sweep(tmp_path, args, "remote_again")
    assert proc2.returncode == 0 and (s2["finished"], s2["skipped"]) == (0, 3), s2


@pytest.mark.slow
def test_submitit_local_launcher_sweep(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher", reason="hydra-submitit-launcher not installed")
    proc, s = sweep(tmp_path, ["seed=0,1", "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=20"], "sub")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (s["finished"], s["failed"], s["lost"]) == (2, 0, 0), s
