"""The README's MLflow UI command serves the store on 127.0.0.1; a real REST client finds the run."""
import json
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from .conftest import run_cli

MLFLOW = Path(sys.executable).parent / "mlflow"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rest(base: str, path: str, payload: dict | None = None, method: str = "GET") -> dict:
    data = json.dumps(payload).encode() if payload is not None else None
    req = urllib.request.Request(base + path, data=data, method=method, headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=90) as resp:  # a loaded 2-core machine: workers start slowly
        return json.loads(resp.read().decode() or "{}")


def listening_addresses(port: int) -> set[str]:
    """IPv4 addresses listening on ``port`` (from /proc/net/tcp; IPv6 listeners count as '::')."""
    found = set()
    for table, v6 in (("/proc/net/tcp", False), ("/proc/net/tcp6", True)):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.split(":")
            if state == "0A" and int(p, 16) == port:
                found.add("::" if v6 else socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
    return found


@pytest.mark.slow
def test_mlflow_ui_serves_job_run_over_rest(tmp_path: Path):
    run_cli(["dataset.n_subjects=2", "dataset.strides_per_mode=5", "dataset.modes=[LW]", "figures.enabled=false"], cwd=tmp_path)
    port = free_port()
    # the README's command, with a free port
    cmd = [str(MLFLOW), "ui", "--backend-store-uri", "sqlite:///outputs/mlflow.db", "--host", "127.0.0.1", "--port", str(port)]
    server = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.time() + 240
        while True:
            try:
                with urllib.request.urlopen(base + "/health", timeout=2) as r:
                    if r.status == 200:
                        break
            except OSError:
                if server.poll() is not None or time.time() > deadline:
                    out = server.stdout.read() if server.poll() is not None else ""
                    pytest.fail(f"mlflow ui did not start: {out[-2000:]}")
                time.sleep(0.5)
        exp = rest(base, "/api/2.0/mlflow/experiments/get-by-name?experiment_name=gaitexp")["experiment"]
        runs = rest(base, "/api/2.0/mlflow/runs/search", {"experiment_ids": [exp["experiment_id"]]}, "POST")["runs"]
        assert len(runs) == 1
        info = runs[0]["info"]
        # its choices and overrides, never tracking.*/hydra.*/figures.*/cache.* keys
        assert info["run_name"] == "piecewise_sigmoid · kalman · n_subjects=2 · strides_per_mode=5 · modes=[LW]"
        tags = {t["key"]: t["value"] for t in exp.get("tags", [])}
        assert tags.get("mlflow.experimentKind") == "custom_model_development"  # its type in the UI: no inference
        run_tags = {t["key"]: t["value"] for t in runs[0]["data"]["tags"]}
        assert run_tags.get("mlflow.source.name") == "gaitexp" and run_tags.get("mlflow.user")
        params = {p["key"]: p["value"] for p in runs[0]["data"]["params"]}
        assert params["estimator"] == "piecewise_sigmoid" and params["smoother"] == "kalman"
        # the run lasts as long as the job's computation and outputs, not the logging at its end
        job = json.loads(next((tmp_path / "outputs" / "runs").rglob("gaitexp_job.json")).read_text())
        duration_s = (int(info["end_time"]) - int(info["start_time"])) / 1000
        assert duration_s == pytest.approx(job["compute_s"] + job["io_s"], rel=0.05, abs=0.05)
        metrics = {m["key"]: m["value"] for m in runs[0]["data"]["metrics"]}
        assert len(metrics) <= 80  # the headline set; the full table is metrics.parquet
        assert "s_tilde.rmse.all" in metrics and 0 < metrics["s_tilde.rmse.all"] < 50
        assert "s_tilde.rmse.LW" in metrics
        arts = rest(base, f"/api/2.0/mlflow/artifacts/list?run_id={runs[0]['info']['run_id']}")
        assert "traces.parquet" in {f["path"] for f in arts.get("files", [])}
        # bound to loopback only: every listening socket on the port is 127.0.0.1
        assert listening_addresses(port) == {"127.0.0.1"}
    finally:
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()


def test_an_older_experiment_gets_the_ui_tags_it_lacks_and_keeps_its_own(tmp_path: Path):
    from mlflow.tracking import MlflowClient

    from gaitexp.tracking.mlflow_store import EXPERIMENT_KIND, RESULTS_VIEW_KEY, MlflowTracker

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    bare = client.create_experiment("gaitexp")  # as an older gaitexp (or plain MLflow) left it: no UI tags
    own = client.create_experiment("mine", tags={"mlflow.experimentKind": "genai_development"})
    assert MlflowTracker(uri=uri).experiment_id(client) == bare
    tags = client.get_experiment(bare).tags
    assert tags["mlflow.experimentKind"] == EXPERIMENT_KIND
    assert f"mlflow.sharedViewState.{RESULTS_VIEW_KEY}" in tags and tags["mlflow.note.content"].startswith("gaitexp")
    assert MlflowTracker(uri=uri, experiment="mine").experiment_id(client) == own
    assert client.get_experiment(own).tags["mlflow.experimentKind"] == "genai_development"  # a user's choice stays
