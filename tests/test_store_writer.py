"""The basic launcher's MLflow writer process (``tracking.writer=process``): every job's run logged
once, FINISHED once, its record completed; a writer that dies mid-sweep loses no run and logs
none twice (the driver does what it left undone)."""
from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from gaitexp.tracking.audit import audit_store, job_runs
from gaitexp.tracking.store_writer import JOB_TOKEN_TAG

from .test_sweep import check_run_matches_its_job, store, sweep


def job_records(sweep_dir: Path) -> list[dict]:
    return [json.loads(f.read_text()) for f in sorted(sweep_dir.rglob("gaitexp_job.json"))]


def check_every_job_finished_once(cwd: Path, n: int) -> list:
    audit = audit_store(store(cwd), "gaitexp")
    assert audit.by_status == {"FINISHED": n} and audit.finished_hashes == n, audit
    assert not audit.duplicated_hashes and not audit.unfinished_hashes, audit
    runs = [r for r in job_runs(store(cwd), "gaitexp") if r.data.tags.get("gaitexp.kind") != "sweep"]
    for run in runs:
        check_run_matches_its_job(run)
    return runs


def test_basic_launcher_sweep_logs_each_job_once_through_the_writer(tmp_path):
    proc, s = sweep(tmp_path, ["seed=0,1,2"], "w")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (s["finished"], s["failed"], s["lost"]) == (3, 0, 0), s
    assert "store writer" in proc.stdout + proc.stderr
    runs = check_every_job_finished_once(tmp_path, 3)
    assert all(r.data.tags.get(JOB_TOKEN_TAG) for r in runs)  # logged by the writer
    recs = job_records(tmp_path / "w")
    assert len(recs) == 3 and all(r["status"] == "finished" and "run_pending" not in r and r["writer_s"] > 0 for r in recs)
    assert {r.data.tags["mlflow.parentRunId"] for r in runs} == {s["parent_run_id"]}

    proc, inline = sweep(tmp_path, ["seed=0,1,2,3", "tracking.writer=inline"], "inline")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (inline["finished"], inline["skipped"]) == (1, 3), inline  # the writer's runs resume an inline sweep
    new = [r for r in job_runs(store(tmp_path), "gaitexp") if r.data.params.get("seed") == "3"]
    assert len(new) == 1 and JOB_TOKEN_TAG not in new[0].data.tags


def test_a_dead_writer_loses_no_run_and_logs_none_twice(tmp_path):
    # the writer dies right after it terminated seed=1's run, before that job's record and reply
    proc, s = sweep(tmp_path, ["seed=range(4)"], "faulty", fault="writer_exit@seed=1")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert "killing the store writer" in out and "unanswered" in out
    assert (s["finished"], s["failed"], s["lost"], s["skipped"]) == (4, 0, 0, 0), s
    runs = check_every_job_finished_once(tmp_path, 4)
    assert len({r.data.tags["gaitexp.pid"] for r in runs}) == 2  # the writer's runs, then the driver's
    assert all("run_pending" not in r for r in job_records(tmp_path / "faulty"))

    proc, again = sweep(tmp_path, ["seed=range(4)"], "again")
    assert proc.returncode == 0 and (again["finished"], again["skipped"]) == (0, 4), again
    assert sum(bool(r.get("answered_before_launch")) for r in job_records(tmp_path / "again")) == 4


def test_in_process_sweep_after_mlflow_was_imported_starts_a_fresh_writer(tmp_path, monkeypatch):
    """``run_cli`` in a process that has MLflow's stores open, ``tracking.writer=process``: the
    writer is a fresh interpreter (a fork would share the stores' SQLite connections), and the
    sweep is logged as from the CLI."""
    import mlflow.tracking  # noqa: F401

    from gaitexp.entry.app import run_cli
    from gaitexp.tracking import writer_client

    from .test_sweep import TINY

    started = []
    monkeypatch.setattr(writer_client, "ForkedWriter", lambda: started.append("fork"))
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings(record=True) as caught:  # Hydra turns a raising callback into a warning
        warnings.simplefilter("always")
        summary = run_cli(["-m", *TINY, "seed=0,1", "tracking.writer=process", f"hydra.sweep.dir={tmp_path / 'inproc'}"])
    assert not [w for w in caught if "Callback" in str(w.message)], [str(w.message) for w in caught]
    assert summary is not None and (summary.finished, summary.failed, summary.lost) == (2, 0, 0)
    assert started == []
    runs = check_every_job_finished_once(tmp_path, 2)
    assert all(r.data.tags.get(JOB_TOKEN_TAG) for r in runs)


def test_auto_writer_logs_inline_where_it_cannot_fork(tmp_path, monkeypatch):
    """``tracking.writer=auto`` (the default) in a process that has imported MLflow: no writer
    process at all, each job logs its own run (no job token), every job FINISHED once."""
    import mlflow.tracking  # noqa: F401

    from gaitexp.entry.app import run_cli
    from gaitexp.tracking import writer_client

    from .test_sweep import TINY

    started = []
    monkeypatch.setattr(writer_client, "StoreWriter", lambda *a, **k: started.append("writer"))
    monkeypatch.chdir(tmp_path)
    summary = run_cli(["-m", *TINY, "seed=0,1", f"hydra.sweep.dir={tmp_path / 'inproc'}"])
    assert summary is not None and (summary.finished, summary.failed, summary.lost) == (2, 0, 0)
    assert started == []
    runs = check_every_job_finished_once(tmp_path, 2)
    assert not any(r.data.tags.get(JOB_TOKEN_TAG) for r in runs)


@pytest.mark.slow  # two joblib sweeps (~15-40 s); CI runs -m slow
def test_joblib_sweep_logs_through_the_writer_and_its_workers_never_import_mlflow(tmp_path):
    """``hydra/launcher=joblib``: the workers spool their runs (``run_spool.py``), the writer logs
    each once; the jobs' processes never import MLflow; a partial resume skips in the workers
    from the sweeper's answers, a full one launches nothing."""
    from .test_sweep import JOBLIB

    proc, s = sweep(tmp_path, ["seed=0,1,2,3", *JOBLIB], "w")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (s["finished"], s["failed"], s["lost"]) == (4, 0, 0), s
    runs = check_every_job_finished_once(tmp_path, 4)
    assert all(r.data.tags.get(JOB_TOKEN_TAG) for r in runs)  # logged by the writer
    writer_pids = {r.data.tags["gaitexp.pid"] for r in runs}
    job_pids = {r.data.tags["gaitexp.job_pid"] for r in runs}
    assert len(writer_pids) == 1 and not writer_pids & job_pids and 1 <= len(job_pids) <= 2, (writer_pids, job_pids)
    recs = job_records(tmp_path / "w")
    assert len(recs) == 4 and all(r["status"] == "finished" and "run_pending" not in r for r in recs), recs
    assert not any(r["mlflow_imported"] for r in recs), recs
    assert not (tmp_path / "w" / ".gaitexp_store_writer").exists()  # the spool, gone when the sweep ends
    assert {r.data.tags["mlflow.parentRunId"] for r in runs} == {s["parent_run_id"]}

    proc, more = sweep(tmp_path, ["seed=range(6)", *JOBLIB], "more")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (more["finished"], more["skipped"]) == (2, 4), more
    check_every_job_finished_once(tmp_path, 6)
    assert not any(r["mlflow_imported"] for r in job_records(tmp_path / "more") if r["status"] == "finished")

    proc, again = sweep(tmp_path, ["seed=range(6)", *JOBLIB], "again")
    assert proc.returncode == 0 and (again["finished"], again["skipped"]) == (0, 6), again
    assert sum(bool(r.get("answered_before_launch")) for r in job_records(tmp_path / "again")) == 6


@pytest.mark.slow  # two joblib sweeps (~15-40 s); CI runs -m slow
def test_a_dead_writer_in_a_joblib_sweep_loses_no_spooled_run(tmp_path):
    from .test_sweep import JOBLIB

    proc, s = sweep(tmp_path, ["seed=range(5)", *JOBLIB], "faulty", fault="writer_exit@seed=1")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    assert "killing the store writer" in out
    assert (s["finished"], s["failed"], s["lost"], s["skipped"]) == (5, 0, 0, 0), s
    runs = check_every_job_finished_once(tmp_path, 5)
    assert len({r.data.tags["gaitexp.pid"] for r in runs}) == 2  # the writer's runs, then the driver's
    assert all("run_pending" not in r for r in job_records(tmp_path / "faulty"))


def test_a_worker_takes_only_its_own_drivers_spool(tmp_path):
    """A spool whose owner is not this process's parent (left by an earlier, killed sweep in the
    same folder) is not used; a spool with a request pending is kept."""
    import os

    from gaitexp.tracking import run_spool

    d = run_spool.create(tmp_path)  # owned by this process: not by its parent
    assert run_spool.owned_by_parent(tmp_path) is None
    (d / run_spool.OWNER_FILE).write_text(json.dumps({"driver_pid": os.getppid()}))
    assert run_spool.owned_by_parent(tmp_path) == d
    run_spool.remove_owner(tmp_path)
    assert run_spool.owned_by_parent(tmp_path) is None
    req = run_spool.put(d, {"op": "log"}, 3)
    assert run_spool.pending(d) == [req] and req.name.startswith("00000003-")
    run_spool.remove(d)
    assert d.is_dir()  # a request not logged is kept
    req.unlink()
    run_spool.remove(d)
    assert not d.exists()


@pytest.mark.parametrize("argv, may", [
    (["-m", "seed=0,1"], True), (["--multirun", "hydra/launcher=joblib", "seed=0,1"], True),
    (["seed=0"], False), (["-m", "seed=0,1", "tracking=none"], False), (["-m", "seed=0,1", "tracking.writer=inline"], False),
    (["-m", "seed=0,1", "hydra/launcher=ray_local"], False), (["-m", "--cfg", "job"], False), (["-m", "--help"], False),
])  # fmt: skip
def test_the_command_line_tells_whether_a_spare_writer_may_serve(argv, may):
    from gaitexp.tracking.writer_client import may_use_writer

    assert may_use_writer(argv) is may


def test_a_spare_writer_no_sweep_takes_is_ended(tmp_path):
    """A multirun whose config wants no writer although its command line did not say so: the
    writer forked at the command's start is ended, the runs are logged inline."""
    proc, s = sweep(tmp_path, ["seed=0,1", "tracking.writer='inline'"], "spare")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (s["finished"], s["failed"], s["lost"]) == (2, 0, 0), s
    assert "store writer" not in proc.stdout + proc.stderr
    runs = check_every_job_finished_once(tmp_path, 2)
    assert not any(r.data.tags.get(JOB_TOKEN_TAG) for r in runs)  # logged by the jobs, not by a writer
