"""Fault test: jobs fail by design and one worker is killed mid-run; after a resume with the
faults removed every job is finished exactly once (one FINISHED run per config hash)."""
from __future__ import annotations

import pytest

from gaitexp.tracking.audit import audit_store, job_runs

from .test_sweep import JOBLIB, store, sweep

SEEDS = "seed=range(6)"


@pytest.mark.slow
def test_failed_and_killed_jobs_finish_exactly_once_after_resume(tmp_path):
    faults = "raise@seed=1;raise@seed=3;exit@seed=4"
    proc, s = sweep(tmp_path, [SEEDS, *JOBLIB], "faulty", fault=faults)
    assert proc.returncode != 0
    assert s is not None and s["interrupted"], "the killed worker must abort and the sweep be summarised"
    assert s["failed"] + s["lost"] >= 2 and s["finished"] + s["failed"] + s["lost"] + s["skipped"] == 6, s
    assert "TerminatedWorkerError" in proc.stderr or "terminated" in proc.stderr.lower()
    before = audit_store(store(tmp_path), "gaitexp")
    assert before.finished_hashes < 6 and before.duplicates == 0

    proc2, s2 = sweep(tmp_path, [SEEDS, *JOBLIB], "resume")
    assert proc2.returncode == 0, proc2.stderr[-3000:]
    assert s2["failed"] == 0 and s2["lost"] == 0 and s2["finished"] + s2["skipped"] == 6, s2
    assert s2["skipped"] == before.finished_hashes  # exactly the jobs that had finished
    after = audit_store(store(tmp_path), "gaitexp")
    assert after.finished_hashes == 6 and after.duplicates == 0 and not after.unfinished_hashes
    finished_seeds = sorted(
        int(r.data.params["seed"]) for r in job_runs(store(tmp_path), "gaitexp")
        if r.info.status == "FINISHED" and r.data.tags.get("gaitexp.kind") != "sweep"
    )  # fmt: skip
    assert finished_seeds == list(range(6))  # each job exactly once

    # a third pass has nothing to do
    proc3, s3 = sweep(tmp_path, [SEEDS, *JOBLIB], "again")
    assert proc3.returncode == 0 and (s3["finished"], s3["skipped"]) == (0, 6), s3
