"""Sweeps on a real one-node SLURM cluster (``hydra/launcher=submitit_slurm``) into a SQLite store.

The cluster (munged, mariadbd, slurmdbd, slurmctld, slurmd; ``slurm_cluster.py``) is started
once for this module on this machine and stopped by PID at its end; the tests skip, with the
reason, where it cannot start (not root, SLURM or MariaDB not installed: ``.ci/run`` installs
them). Jobs are array tasks of one SLURM job; their folders and the store are under the
test's folder (a local filesystem is a shared one on one node).
"""
from __future__ import annotations

import re
import threading
import time
from pathlib import Path

import pytest

from gaitexp.tracking.audit import audit_store

from .slurm_cluster import PARTITION, OneNodeCluster, why_not_startable
from .test_sweep import check_run_matches_its_job, children, store, sweep

pytestmark = [pytest.mark.slurm, pytest.mark.slow]
SLURM = ["hydra/launcher=submitit_slurm", f"hydra.launcher.partition={PARTITION}", "hydra.launcher.timeout_min=10",
         "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=1"]  # fmt: skip


@pytest.fixture(scope="module")
def cluster():
    reason = why_not_startable()
    if reason:
        pytest.skip(f"no SLURM test cluster: {reason}")
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher", reason="hydra-submitit-launcher not installed (.[slurm])")
    c = OneNodeCluster().start()  # binaries there but no cluster: an error with the daemons' logs, not a skip
    try:
        yield c
    finally:
        c.stop()


@pytest.fixture
def on_cluster(cluster, monkeypatch):
    monkeypatch.setenv("SLURM_CONF", str(cluster.conf))  # for the driver's sbatch / sacct, passed on to the jobs
    return cluster


def _array_tasks(sweep_dir: Path) -> list[str]:
    """The SLURM ids (``JOB_TASK``) of the sweep's jobs, from submitit's folder."""
    return sorted(p.name for p in (sweep_dir / ".submitit").iterdir() if re.fullmatch(r"\d+_\d+", p.name))


def _parent(cwd: Path, run_id: str):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=store(cwd)).get_run(run_id)


def _table_rows(parent) -> list[str]:
    """The child rows of the parent run's results table (its description)."""
    note = parent.data.tags["mlflow.note.content"]
    return [ln for ln in note.splitlines() if ln.startswith("| ") and "](#/experiments/" in ln]


def test_slurm_sweep_runs_each_job_once_into_the_sqlite_store(tmp_path, on_cluster):
    proc, s = sweep(tmp_path, ["seed=0,1,2,3", *SLURM], "slurm", timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:] + on_cluster.logs()
    assert (s["expected"], s["finished"], s["failed"], s["skipped"], s["lost"]) == (4, 4, 0, 0, 0), s
    tasks = _array_tasks(tmp_path / "slurm")
    array_job = tasks[0].split("_")[0]
    assert [t.split("_")[1] for t in tasks] == ["0", "1", "2", "3"] and {t.split("_")[0] for t in tasks} == {array_job}
    assert sorted(on_cluster.ended(array_job)) == [(f"{array_job}_{i}", "COMPLETED") for i in range(4)]

    runs = children(tmp_path, s["parent_run_id"])
    assert len(runs) == 4 and {r.info.status for r in runs} == {"FINISHED"}
    assert sorted(int(r.data.params["seed"]) for r in runs) == [0, 1, 2, 3]
    for r in runs:
        check_run_matches_its_job(r)
        assert "s_tilde.rmse.all" in r.data.metrics
    audit = audit_store(store(tmp_path), "gaitexp")
    assert (audit.sweeps, audit.job_runs, audit.duplicates) == (1, 4, 0)
    parent = _parent(tmp_path, s["parent_run_id"])
    rows = _table_rows(parent)
    assert parent.info.status == "FINISHED" and parent.data.metrics["sweep.finished"] == 4
    assert sorted(r.split("[")[1].split("]")[0] for r in rows) == [f"seed={i}" for i in range(4)]
    assert all(r.rstrip(" |").endswith("FINISHED") for r in rows), rows


def _hanging_task(sweep_dir: Path, timeout_s: float) -> str:
    """The SLURM id of the job whose log says it hangs (``GAITEXP_FAULT=hang@...``)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for log in sweep_dir.glob(".submitit/*_*/*_log.*"):
            if "-> hanging" in log.read_text(errors="replace"):
                return log.parent.name
        time.sleep(0.5)
    raise AssertionError(f"no job of {sweep_dir} started hanging within {timeout_s:.0f} s")


def test_cancelled_job_is_reported_failed_and_resume_runs_only_it(tmp_path, on_cluster):
    """The first job hangs and is cancelled: the driver still collects the second (Hydra's
    submitit launcher would stop at the first job without a result)."""
    args = ["seed=0,1", *SLURM]
    first: dict = {}
    driver = threading.Thread(target=lambda: first.update(out=sweep(tmp_path, args, "first", fault="hang@seed=0", timeout=900)))
    driver.start()
    try:
        task = _hanging_task(tmp_path / "first", timeout_s=600)
        on_cluster.scancel(task)
    finally:
        driver.join(timeout=900)
    proc, s = first["out"]
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert task.endswith("_0") and on_cluster.ended(task) == [(task, "CANCELLED by 0")]
    assert (s["expected"], s["finished"], s["failed"], s["lost"], s["interrupted"]) == (2, 1, 1, 0, False), s
    (failure,) = s["failures"]
    assert "seed=0" in failure["overrides"] and "JobTerminated: SIGTERM from SLURM" in failure["error"], failure
    runs = children(tmp_path, s["parent_run_id"])
    status = {r.data.params["seed"]: r.info.status for r in runs}
    assert status == {"0": "FAILED", "1": "FINISHED"}, status
    failed = next(r for r in runs if r.info.status == "FAILED")
    assert "JobTerminated" in failed.data.tags["gaitexp.error"]
    parent = _parent(tmp_path, s["parent_run_id"])
    assert parent.info.status == "FAILED" and len(_table_rows(parent)) == 2

    proc2, s2 = sweep(tmp_path, args, "resume", timeout=900)  # no fault: only the cancelled job runs again
    assert proc2.returncode == 0, proc2.stderr[-3000:]
    assert (s2["finished"], s2["failed"], s2["skipped"], s2["lost"]) == (1, 0, 1, 0), s2
    (rerun,) = children(tmp_path, s2["parent_run_id"])
    assert rerun.data.params["seed"] == "0" and rerun.info.status == "FINISHED"
    check_run_matches_its_job(rerun)
    audit = audit_store(store(tmp_path), "gaitexp")
    assert audit.finished_hashes == 2 and audit.duplicates == 0 and not audit.unfinished_hashes
    assert audit.by_status == {"FINISHED": 2, "FAILED": 1}
    assert len(_table_rows(_parent(tmp_path, s2["parent_run_id"]))) == 2  # the earlier run, skipped, and the new one
