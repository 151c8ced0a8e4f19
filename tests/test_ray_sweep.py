"""A small sweep on a local Ray cluster (hydra/launcher=ray_local): every run arrives in MLflow."""
from __future__ import annotations

import pytest

pytest.importorskip("ray", reason="ray not installed (pip install -e .[ray])")
pytest.importorskip("hydra_plugins.hydra_ray_launcher", reason="hydra-ray-launcher not installed")

from gaitexp.tracking.audit import audit_store  # noqa: E402

from .test_sweep import check_run_matches_its_job, children, store, sweep  # noqa: E402


@pytest.mark.ray
@pytest.mark.slow
def test_ray_local_cluster_sweep_lands_every_run_in_mlflow(tmp_path):
    proc, s = sweep(tmp_path, ["seed=0,1,2,3", "hydra/launcher=ray_local"], "ray", timeout=900)
    if proc.returncode != 0 and "timed out during startup" in proc.stderr:
        # ray.init waits a hard-coded 30 s for its raylet; on an overloaded machine that can pass.
        # The resume then runs the (lost) jobs, which is itself part of what this test checks.
        proc, s = sweep(tmp_path, ["seed=0,1,2,3", "hydra/launcher=ray_local"], "ray_retry", timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert (s["expected"], s["finished"], s["failed"], s["lost"]) == (4, 4, 0, 0), s
    runs = children(tmp_path, s["parent_run_id"])
    assert len(runs) == 4 and {r.info.status for r in runs} == {"FINISHED"}
    assert sorted(int(r.data.params["seed"]) for r in runs) == [0, 1, 2, 3]
    for r in runs:
        check_run_matches_its_job(r)
    assert audit_store(store(tmp_path), "gaitexp").duplicates == 0

    # resume on Ray: nothing left to run
    proc2, s2 = sweep(tmp_path, ["seed=0,1,2,3", "hydra/launcher=ray_local"], "ray_again", timeout=900)
    assert proc2.returncode == 0, proc2.stderr[-3000:]
    assert (s2["finished"], s2["skipped"]) == (0, 4), s2
