"""Sweeps through the real CLI: parallel safety, failure isolation, resume, determinism.

Every test runs ``gaitexp -m`` in its own folder against a fresh SQLite store
(``outputs/mlflow.db``) on a tiny synthetic dataset, and checks the store with a real
MlflowClient.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from gaitexp.tracking.audit import audit_store, job_runs
from gaitexp.tracking.config_hash import HASH_TAG, config_hash

GAITEXP = Path(sys.executable).parent / "gaitexp"
TINY = ["dataset=synthetic", "dataset.n_subjects=2", "dataset.strides_per_mode=5", "dataset.modes=[LW]",
        "figures.enabled=false"]  # fmt: skip
JOBLIB = ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]


def sweep(cwd: Path, args: list[str], name: str, fault: str | None = None, timeout: float = 600):
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "HYDRA_FULL_ERROR": "0"}
    env.pop("GAITEXP_FAULT", None)
    if fault:
        env["GAITEXP_FAULT"] = fault
    argv = [str(GAITEXP), "-m", *TINY, *args, f"hydra.sweep.dir={cwd / name}"]
    proc = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    summary_file = cwd / name / "sweep_summary.json"
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else None
    return proc, summary


def store(cwd: Path) -> str:
    return f"sqlite:///{cwd / 'outputs' / 'mlflow.db'}"


def children(cwd: Path, parent_id: str) -> list:
    return [r for r in job_runs(store(cwd), "gaitexp") if r.data.tags.get("mlflow.parentRunId") == parent_id]


def check_run_matches_its_job(run) -> None:
    """No param or tag leaked from another job: the run's seed and hash are its own config's."""
    out = Path(run.data.tags["gaitexp.output_dir"])
    cfg = OmegaConf.load(out / "config.yaml")
    assert run.data.params["seed"] == str(cfg.seed)
    assert f"seed={cfg.seed}" in run.data.tags["gaitexp.overrides"]
    # the code version the run computed with (the tests may run while the source tree changes)
    assert run.data.tags[HASH_TAG] == config_hash(cfg, code=run.data.tags["gaitexp.code_version"])
    assert json.loads((out / "gaitexp_job.json").read_text())["run_id"] == run.info.run_id


def test_failing_job_is_isolated_and_resume_runs_only_it(tmp_path):
    proc, s = sweep(tmp_path, ["seed=0,1,2", *JOBLIB], "first", fault="raise@seed=1")
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "gaitexp sweep summary" in proc.stdout + proc.stderr
    assert (s["expected"], s["finished"], s["failed"], s["skipped"], s["lost"]) == (3, 2, 1, 0, 0), s
    assert "InjectedFault" in s["failures"][0]["error"]

    runs = children(tmp_path, s["parent_run_id"])
    by_status = {r.info.status: [] for r in runs}
    for r in runs:
        by_status[r.info.status].append(r)
    assert sorted((k, len(v)) for k, v in by_status.items()) == [("FAILED", 1), ("FINISHED", 2)]
    failed = by_status["FAILED"][0]
    assert failed.data.params["seed"] == "1" and "InjectedFault" in failed.data.tags["gaitexp.error"]
    assert (Path(failed.data.tags["gaitexp.output_dir"]) / "error.txt").is_file()
    for r in by_status["FINISHED"]:
        check_run_matches_its_job(r)
        assert "s_tilde.rmse.all" in r.data.metrics
    from mlflow.tracking import MlflowClient

    parent = MlflowClient(tracking_uri=store(tmp_path)).get_run(s["parent_run_id"])
    assert parent.info.status == "FAILED" and parent.data.metrics["sweep.failed"] == 1
    # the summary counts the parent's children by status (read with the results table)
    assert "mlflow runs    FAILED 1, FINISHED 2" in (tmp_path / "first" / "sweep_summary.txt").read_text()

    # the fault is gone: the resumed sweep runs only the failed job
    proc2, s2 = sweep(tmp_path, ["seed=0,1,2", *JOBLIB], "resume")
    assert proc2.returncode == 0, proc2.stderr[-2000:]
    assert (s2["finished"], s2["failed"], s2["skipped"], s2["lost"]) == (1, 0, 2, 0), s2
    assert (proc2.stdout + proc2.stderr).count("skipped (already finished: ") == 2
    assert "mlflow runs    FINISHED 1\n" in (tmp_path / "resume" / "sweep_summary.txt").read_text()  # skipped runs are not its children
    audit = audit_store(store(tmp_path), "gaitexp")
    assert audit.finished_hashes == 3 and audit.duplicates == 0 and not audit.unfinished_hashes
    assert audit.by_status == {"FINISHED": 3, "FAILED": 1}
    # the parents read like results tables: children named by the varying seed, the failed one last;
    # the resumed sweep's table also lists the two earlier runs it skipped
    table1 = parent.data.tags["mlflow.note.content"]
    rows1 = [line for line in table1.splitlines() if line.startswith("| ") and "](#/experiments/" in line]
    assert len(rows1) == 3 and "[seed=1]" in rows1[-1] and rows1[-1].rstrip(" |").endswith("FAILED")
    parent2 = MlflowClient(tracking_uri=store(tmp_path)).get_run(s2["parent_run_id"])
    rows2 = [line for line in parent2.data.tags["mlflow.note.content"].splitlines() if "](#/experiments/" in line and line.startswith("| ")]
    assert sorted(r.split("[")[1].split("]")[0] for r in rows2) == ["seed=0", "seed=1", "seed=2"]
    assert sum("earlier run, skipped" in r for r in rows2) == 2
    assert parent2.data.params["seed"] == "0,1,2"


@pytest.mark.slow
def test_parallel_8_jobs_fresh_store_no_lost_no_mixed_params(tmp_path):
    proc, s = sweep(tmp_path, ["seed=range(8)", *JOBLIB], "p8")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "ParallelCheckSweeper" in (tmp_path / "p8" / "multirun.yaml").read_text()  # the default sweeper
    assert (s["finished"], s["failed"], s["lost"]) == (8, 0, 0)
    runs = children(tmp_path, s["parent_run_id"])
    assert len(runs) == 8 and {r.info.status for r in runs} == {"FINISHED"}
    assert sorted(int(r.data.params["seed"]) for r in runs) == list(range(8))
    for r in runs:
        check_run_matches_its_job(r)
    audit = audit_store(store(tmp_path), "gaitexp")
    assert audit.sweeps == 1 and audit.job_runs == 8 and audit.duplicates == 0


def _metrics_by_seed(cwd: Path, parent_id: str) -> dict[str, dict[str, float]]:
    return {r.data.params["seed"]: r.data.metrics for r in children(cwd, parent_id)}


@pytest.mark.slow
def test_same_config_and_seed_same_metrics_with_1_or_2_workers(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir(), two.mkdir()
    p1, s1 = sweep(one, ["seed=0,1,2"], "serial")
    p2, s2 = sweep(two, ["seed=0,1,2", *JOBLIB], "parallel")
    assert p1.returncode == 0 and p2.returncode == 0, (p1.stderr[-1500:], p2.stderr[-1500:])
    m1, m2 = _metrics_by_seed(one, s1["parent_run_id"]), _metrics_by_seed(two, s2["parent_run_id"])
    assert sorted(m1) == ["0", "1", "2"] and m1.keys() == m2.keys()
    for seed in m1:
        assert m1[seed] == m2[seed], f"seed {seed}: metrics differ between 1 and 2 workers"
    assert m1["0"] != m1["1"]  # the seed does change the synthetic data


@pytest.mark.slow
def test_quick_check_sweep_runs_the_jobs_basic_runs(tmp_path):
    """hydra/sweeper=quick_check (first job checked up front) launches the jobs Hydra's basic
    sweeper does: the same sweep under basic finds every job already finished (same hashes)."""
    grid = ["estimator=piecewise_sigmoid,atan2_int", "seed=0,1", "smoother.sigma_b=0.2", *JOBLIB]
    p1, s1 = sweep(tmp_path, [*grid, "hydra/sweeper=quick_check"], "quick")
    assert p1.returncode == 0 and (s1["finished"], s1["lost"]) == (4, 0), p1.stderr[-2000:]
    p2, s2 = sweep(tmp_path, [*grid, "hydra/sweeper=basic"], "basic")
    assert p2.returncode == 0 and (s2["finished"], s2["skipped"], s2["lost"]) == (0, 4, 0), p2.stderr[-2000:]
    for job in range(4):
        a, b = (json.loads((tmp_path / d / str(job) / "gaitexp_job.json").read_text()) for d in ("quick", "basic"))
        assert (a["overrides"], a["config_hash"]) == (b["overrides"], b["config_hash"]) and b["status"] == "skipped"
    for r in children(tmp_path, s1["parent_run_id"]):
        check_run_matches_its_job(r)


def test_default_sweeper_checks_every_job_on_the_workers_before_any_runs(tmp_path):
    """The default sweeper (parallel_check) composes every job up front on the joblib workers:
    a bad value in the last job stops the sweep before any job runs, with the error Hydra's basic
    sweeper gives. (Valid jobs under it: ``test_parallel_8_jobs_fresh_store_no_lost_no_mixed_params``.)"""
    grid = ["seed=0,1,2,x3", *JOBLIB]
    errors = {}
    for name, extra in (("parallel", []), ("basic", ["hydra/sweeper=basic"])):
        proc, s = sweep(tmp_path, [*grid, *extra], name)
        assert proc.returncode != 0, proc.stderr[-2000:]
        assert not any((tmp_path / name / str(j)).exists() for j in range(4)), f"{name}: a job ran"
        errors[name] = [ln for ln in proc.stderr.splitlines() if "x3" in ln]
    assert errors["parallel"] == errors["basic"] and errors["basic"][0] == "Error merging override seed=x3", errors


def test_job_list_sweep_runs_heterogeneous_jobs_in_one_multirun(tmp_path):
    """hydra/sweeper=job_list: jobs no cartesian product expresses, side by side on joblib; each
    job's run is named by what varies between the jobs; the same job as a basic sweep is skipped."""
    import yaml

    jobs = [["estimator=atan2_int", "seed=3", "hydra.sweep.subdir=a/0"],
            ["estimator=piecewise_sigmoid", "smoother=none", "seed=0", "hydra.sweep.subdir=b/0"]]  # fmt: skip
    (tmp_path / "jobs.yaml").write_text(yaml.safe_dump(jobs))
    args = ["hydra/sweeper=job_list", f"hydra.sweeper.jobs_file={tmp_path / 'jobs.yaml'}", *JOBLIB]
    proc, s = sweep(tmp_path, args, "listed")
    assert proc.returncode == 0 and (s["expected"], s["finished"], s["lost"]) == (2, 2, 0), proc.stderr[-2000:]
    recs = [json.loads((tmp_path / "listed" / d / "0" / "gaitexp_job.json").read_text()) for d in ("a", "b")]
    assert ["estimator=atan2_int" in r["overrides"] and "seed=3" in r["overrides"] for r in recs] == [True, False]
    runs = {r.data.tags["mlflow.runName"]: r for r in children(tmp_path, s["parent_run_id"])}
    assert len(runs) == 2 and all("estimator" in n or "atan2" in n or "piecewise" in n for n in runs), list(runs)
    for r in runs.values():
        check_run_matches_its_job(r)
    p2, s2 = sweep(tmp_path, ["estimator=atan2_int", "seed=3"], "basic")  # the first job, as a CLI sweep
    assert p2.returncode == 0 and (s2["finished"], s2["skipped"]) == (0, 1), p2.stderr[-2000:]
    bad, _ = sweep(tmp_path, ["hydra/sweeper=job_list", "seed=1,2"], "sweep_axis")
    assert bad.returncode != 0 and "job_list" in bad.stderr


def test_unchanged_sweep_is_answered_from_the_store_without_launching(tmp_path):
    """A sweep whose jobs are all FINISHED in the store launches none of them, on the basic and
    on the joblib launcher: each job's folder gets its skipped record (the earlier run's id), the
    summary and the parent's table count them; one new job makes the sweep launch again."""
    p1, s1 = sweep(tmp_path, ["seed=0,1"], "first")
    assert p1.returncode == 0 and s1["finished"] == 2, p1.stderr[-2000:]
    first = {j: json.loads((tmp_path / "first" / str(j) / "gaitexp_job.json").read_text()) for j in range(2)}
    for name, extra in (("again", []), ("again_joblib", JOBLIB)):
        proc, s = sweep(tmp_path, ["seed=0,1", *extra], name)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert (s["finished"], s["skipped"], s["failed"], s["lost"]) == (0, 2, 0, 0), s
        for j in range(2):
            rec = json.loads((tmp_path / name / str(j) / "gaitexp_job.json").read_text())
            assert rec["answered_before_launch"] and rec["status"] == "skipped"
            assert (rec["run_id"], rec["config_hash"], rec["overrides"]) == (first[j]["run_id"], first[j]["config_hash"], first[j]["overrides"])
            assert not (tmp_path / name / str(j) / "config.yaml").exists(), f"{name}: job {j} was launched"
        rows = (tmp_path / name / "sweep_results.md").read_text()
        assert rows.count("earlier run, skipped") == 2
    p3, s3 = sweep(tmp_path, ["seed=0,1,2", *JOBLIB], "one_more")
    assert p3.returncode == 0 and (s3["finished"], s3["skipped"], s3["lost"]) == (1, 2, 0), p3.stderr[-2000:]
    assert (tmp_path / "one_more" / "2" / "config.yaml").is_file()
    audit = audit_store(store(tmp_path), "gaitexp")
    assert audit.finished_hashes == 3 and audit.duplicates == 0
