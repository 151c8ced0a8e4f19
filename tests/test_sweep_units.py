"""Sweep machinery without subprocesses: config hash, fault rules, job counting, summary."""
from __future__ import annotations

import json

import pytest
from omegaconf import OmegaConf

from gaitexp.tracking import faults
from gaitexp.tracking.config_hash import config_hash, hashable_config
from gaitexp.tracking.sweep_summary import (
    JOB_STATUS_FILE, expected_jobs, n_workers, read_job_records, summarise, write_job_status,
)  # fmt: skip


def _cfg(**over):
    base = {"seed": 0, "smoother": {"sigma_b": 0.5, "sigma_d1": 0.05}, "tracking": {"uri": "sqlite:///a.db"}}
    return OmegaConf.merge(OmegaConf.create(base), OmegaConf.create(over))


def test_hash_ignores_tracking_and_key_order_but_sees_every_setting():
    a = config_hash(_cfg())
    assert a == config_hash(_cfg(tracking={"uri": "http://127.0.0.1:5000", "resume": False}))
    reordered = OmegaConf.create({"smoother": {"sigma_d1": 0.05, "sigma_b": 0.5}, "tracking": {}, "seed": 0})
    assert a == config_hash(reordered)
    assert a != config_hash(_cfg(seed=1))
    assert a != config_hash(_cfg(smoother={"sigma_b": 0.51}))
    assert len(a) == 64 and int(a, 16) >= 0


def test_hash_resolves_interpolations():
    cfg = OmegaConf.create({"seed": 3, "dataset": {"seed": "${seed}"}})
    assert hashable_config(cfg)["dataset"]["seed"] == 3
    assert config_hash(cfg) != config_hash(OmegaConf.create({"seed": 4, "dataset": {"seed": "${seed}"}}))


def test_sweep_config_hashes_like_its_task_config_without_being_copied_or_resolving_hydra():
    """The sweeper's check hashes a job's composed config (``hydra`` node included, never
    resolved: its ``hydra.job.num`` is not set yet) as the job hashes its task config."""
    import copy

    from omegaconf import open_dict, read_write

    cfg = OmegaConf.create({"seed": 3, "dataset": {"seed": "${seed}", "root": "???"}, "hydra": {"job": {"num": "???"},
                            "sweep": {"subdir": "${hydra.job.num}"}}, "name": "x", "mode": "???"})  # fmt: skip
    task = copy.deepcopy(cfg)
    with read_write(task), open_dict(task):
        del task["hydra"]
    plain = {k: v for k, v in OmegaConf.to_container(task, resolve=True).items() if k not in ("name",)}
    assert hashable_config(cfg) == plain == {"seed": 3, "dataset": {"seed": 3, "root": "???"}, "mode": "???"}
    assert config_hash(cfg, code="c") == config_hash(task, code="c")


def test_input_fingerprints_memo_reads_each_dataset_setting_once(monkeypatch, tmp_path):
    from gaitexp.engine import prepared_cache
    from gaitexp.tracking.config_hash import input_fingerprints

    calls = []
    monkeypatch.setattr(prepared_cache, "reads_files", lambda cls: True)
    monkeypatch.setattr(prepared_cache, "input_fingerprints", lambda ds: calls.append(ds) or [(str(ds.root), 1, 2)])
    cfg = lambda root: OmegaConf.create({"dataset": {"_target_": "types.SimpleNamespace", "root": root}})  # noqa: E731
    memo: dict = {}
    assert input_fingerprints(cfg("a"), memo) == [("a", 1, 2)] == input_fingerprints(cfg("a"), memo)
    assert input_fingerprints(cfg("b"), memo) == [("b", 1, 2)]
    assert len(calls) == 2
    input_fingerprints(cfg("a"))  # no memo: read again
    assert len(calls) == 3


def test_fault_rules_parse_and_match(monkeypatch):
    assert faults.rules("raise@seed=3; exit@smoother.sigma_b=0.5") == [
        ("raise", "seed", "3"), ("exit", "smoother.sigma_b", "0.5")
    ]  # fmt: skip
    with pytest.raises(ValueError, match="bad rule"):
        faults.rules("explode@seed=1")
    monkeypatch.setenv(faults.ENV, "raise@seed=3")
    faults.maybe_inject(_cfg(seed=2))  # no match: no-op
    with pytest.raises(faults.InjectedFault, match="seed=3"):
        faults.maybe_inject(_cfg(seed=3))
    monkeypatch.delenv(faults.ENV)
    faults.maybe_inject(_cfg(seed=3))


def _sweep_config(task, launcher="hydra._internal.core_plugins.basic_launcher.BasicLauncher", **launcher_kw):
    return OmegaConf.create({
        "hydra": {
            "sweeper": {"_target_": "hydra._internal.core_plugins.basic_sweeper.BasicSweeper", "params": None},
            "launcher": {"_target_": launcher, **launcher_kw},
            "overrides": {"task": task},
        }
    })  # fmt: skip


def test_expected_jobs_is_the_sweep_product():
    assert expected_jobs(_sweep_config(["seed=0,1,2", "smoother=kalman,none", "figures.enabled=false"])) == 6
    assert expected_jobs(_sweep_config(["seed=range(5)"])) == 5
    cfg = _sweep_config(["seed=0,1,2"])
    cfg.hydra.sweeper._target_ = "hydra_plugins.gaitexp_sweeper.parallel_check.ParallelCheckSweeper"  # the default
    assert expected_jobs(cfg) == 3
    cfg = _sweep_config(["seed=1"])
    cfg.hydra.sweeper._target_ = "hydra_plugins.some.OtherSweeper"
    assert expected_jobs(cfg) is None


def test_workers_from_launcher_config():
    assert n_workers(_sweep_config([])) == 1
    assert n_workers(_sweep_config([], launcher="hydra_plugins.x.JoblibLauncher", n_jobs=2)) == 2
    assert n_workers(_sweep_config([], launcher="hydra_plugins.x.RayLauncher")) is None


def test_summary_counts_records_and_lost_jobs(tmp_path):
    recs = [
        {"job_num": 0, "status": "finished", "compute_s": 1.0, "io_s": 0.1, "tracking_s": 0.1},
        {"job_num": 1, "status": "failed", "compute_s": 0.5, "error": "ValueError: bad", "overrides": "seed=1"},
        {"job_num": 2, "status": "skipped", "tracking_s": 0.05},
    ]
    for r in recs:
        write_job_status(tmp_path / str(r["job_num"]), r)
    (tmp_path / "3").mkdir()  # a job that started and was killed: no record
    assert not list(tmp_path.rglob(JOB_STATUS_FILE + ".tmp"))
    assert [r["job_num"] for r in read_job_records(tmp_path)] == [0, 1, 2]
    s = summarise(tmp_path, _sweep_config(["seed=0,1,2,3"]), wall_s=4.0)
    assert (s.expected, s.finished, s.failed, s.skipped, s.lost) == (4, 1, 1, 1, 1)
    assert s.overhead_s_per_job == pytest.approx((4.0 * 1 - 1.5) / 3)
    assert not s.ok
    table = s.table()
    assert "FAILED #1: seed=1: ValueError: bad" in table and "lost" in table
    assert json.loads(s.to_json())["lost"] == 1
    assert s.metrics()["sweep.failed"] == 1
    s.wall_s = 25.38856871500002  # the parent's seconds are logged to the millisecond
    m = s.metrics()
    assert m["sweep.wall_s"] == 25.389 and m["sweep.overhead_s_per_job"] == round((4.0 - 1.5) / 3, 3)
    assert all(v == round(v, 3) for v in m.values())


def test_steady_state_overhead_leaves_out_start_up():
    from gaitexp.tracking.sweep_summary import steady_overhead

    # 2 workers; results at 100 s (after a long start-up), then a pair every second
    recs = [{"ended_unix": 100.0 + i // 2, "compute_s": 0.25} for i in range(10)]
    # the second result came with the first: its computing was before the span
    assert steady_overhead(recs, 2) == pytest.approx((4.0 * 2 - 8 * 0.25) / 9)
    assert steady_overhead(recs[:4], 2) is None  # too few results to tell
    assert steady_overhead(recs, None) is None
    assert steady_overhead([{"compute_s": 1.0}] * 10, 2) is None  # records without end times
    stale = [{"ended_unix": 10.0, "compute_s": 0.25}]  # left in the folder by an earlier sweep
    assert steady_overhead(stale + recs, 2, since_unix=99.0) == steady_overhead(recs, 2)
    # the other worker's first job computed 9 s, all but 0.1 s of it before the first result
    slow_start = [{"ended_unix": 100.0, "compute_s": 9.0}, {"ended_unix": 100.1, "compute_s": 9.0}] + [
        {"ended_unix": 101.0 + i // 2, "compute_s": 0.25} for i in range(8)
    ]
    assert steady_overhead(slow_start, 2) == pytest.approx((4.0 * 2 - 0.1 - 8 * 0.25) / 9)


def test_concurrent_duplicate_is_not_left_finished(tmp_path):
    """Two jobs with one config: the one that checks last at termination ends KILLED, not FINISHED."""
    from gaitexp.tracking.audit import audit_store
    from gaitexp.tracking.mlflow_store import MlflowTracker

    tracker = MlflowTracker(root=str(tmp_path / "outputs"), experiment="dup")
    first, dup = tracker.log_job("a", {"seed": 0}, {"m": 1.0}, {}, None, config_hash="h")
    assert not dup
    real = tracker._search_hash
    calls = []

    def counted(client, exp_id, h):  # the second job started before the first had finished
        calls.append(h)
        return real(client, exp_id, h)

    tracker._search_hash = counted
    rid, dup = tracker.log_job("b", {"seed": 0}, {"m": 1.0}, {}, None, config_hash="h")
    assert (rid, dup) == (first, True) and len(calls) == 1  # one look-up per logged run: at termination
    audit = audit_store(tracker.uri, "dup")
    assert audit.by_status == {"FINISHED": 1, "KILLED": 1} and audit.duplicates == 0


def test_log_batches_respect_mlflow_limits_and_log_everything_once():
    from gaitexp.tracking.mlflow_store import _log_batches

    calls = []

    class Client:
        def log_batch(self, run_id, params, metrics):
            calls.append((list(params), list(metrics)))

    _log_batches(Client(), "r", [f"p{i}" for i in range(250)], [f"m{i}" for i in range(1950)])
    assert all(len(p) <= 100 and len(m) <= 1000 and len(p) + len(m) <= 1000 for p, m in calls)
    assert [x for p, _ in calls for x in p] == [f"p{i}" for i in range(250)]
    assert [x for _, m in calls for x in m] == [f"m{i}" for i in range(1950)]
    calls.clear()
    _log_batches(Client(), "r", [f"p{i}" for i in range(64)], [f"m{i}" for i in range(120)])
    assert [(len(p), len(m)) for p, m in calls] == [(64, 120)]  # one transaction for a typical job


@pytest.mark.parametrize(
    "multirun, resume, runs_after_two",
    [(True, True, 1), (True, False, 2), (False, True, 2)],
    ids=["sweep-resumes", "sweep-resume-off-logs-again", "single-run-always-logged"],
)
def test_repeated_job_is_skipped_only_in_a_resumable_sweep(tmp_path, monkeypatch, multirun, resume, runs_after_two):
    import pandas as pd

    import gaitexp.engine.job
    from gaitexp.engine.job import JobResult
    from gaitexp.tracking.audit import audit_store
    from gaitexp.tracking.job_runner import execute_job

    cfg = OmegaConf.create({
        "seed": 1,
        "tracking": {"_target_": "gaitexp.tracking.mlflow_store.MlflowTracker", "root": str(tmp_path / "outputs"),
                     "experiment": "rep", "resume": resume},
    })  # fmt: skip
    computed = []
    metrics = pd.DataFrame([{"mode": "all", "subject": "all", "signal": "s_tilde", "metric": "RMSE", "value": 1.5}])
    monkeypatch.setattr(gaitexp.engine.job, "run_job", lambda c: computed.append(c.seed) or JobResult(pd.DataFrame(), metrics))
    for i in range(2):
        ctx = {"output_dir": tmp_path / f"job{i}", "sweep_dir": None, "overrides": "seed=1", "job_num": 0,
               "multirun": multirun}  # fmt: skip
        value = execute_job(cfg, ctx, lambda r, c, o: None).pooled
        assert value == 1.5
    status = [json.loads((tmp_path / f"job{i}" / JOB_STATUS_FILE).read_text())["status"] for i in range(2)]
    audit = audit_store(f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}", "rep")
    assert audit.by_status == {"FINISHED": runs_after_two}
    assert status == (["finished", "skipped"] if runs_after_two == 1 else ["finished", "finished"])
    assert len(computed) == (1 if runs_after_two == 1 else 2)  # a skipped job does not compute


def test_parent_table_refresh_is_bounded_by_interval_and_by_its_own_cost(tmp_path, monkeypatch):
    import os
    import time as _time

    from gaitexp.tracking import mlflow_store as ms

    tracker = ms.MlflowTracker(uri=f"sqlite:///{tmp_path / 'mlflow.db'}", experiment="t")
    calls = []
    monkeypatch.setattr(tracker, "refresh_parent", lambda run_id: calls.append(run_id))
    stamp = tmp_path / ms.PARENT_TABLE_STAMP
    tracker.refresh_parent_soon("p", tmp_path)
    assert calls == ["p"] and float(stamp.read_text()) >= 0  # first child: refreshed, its cost noted
    tracker.refresh_parent_soon("p", tmp_path)
    assert len(calls) == 1  # within REFRESH_EVERY_S
    ago = _time.time() - (ms.REFRESH_EVERY_S + 1)
    stamp.write_text("10.0")  # the last refresh took 10 s: wait 10 / share, not the interval
    os.utime(stamp, (ago, ago))
    tracker.refresh_parent_soon("p", tmp_path)
    assert len(calls) == 1
    long_ago = _time.time() - (10.0 / ms.REFRESH_COST_SHARE + 1)
    os.utime(stamp, (long_ago, long_ago))
    tracker.refresh_parent_soon("p", tmp_path)
    assert len(calls) == 2


def test_basic_launcher_gets_the_config_the_check_composed():
    """parallel_check with Hydra's basic launcher: the check's compose of a job is handed to the
    launcher once (same object, no second compose); anything else goes to Hydra's loader."""
    from hydra_plugins.gaitexp_sweeper.composed_once import ComposedOnce

    class Loader:
        calls = 0

        def load_sweep_config(self, master_config, sweep_overrides):
            Loader.calls += 1
            return OmegaConf.create({"overrides": list(sweep_overrides)})

    master = OmegaConf.create({})
    memo = ComposedOnce(Loader())
    checked = memo.compose_for_launch(master, ["seed=1"])
    assert memo.load_sweep_config(master, ["seed=1"]) is checked and Loader.calls == 1
    again = memo.load_sweep_config(master, ["seed=1"])  # handed over once: the next one is composed
    assert again is not checked and Loader.calls == 2
    assert memo.load_sweep_config(OmegaConf.create({}), ["seed=2"]).overrides == ["seed=2"] and Loader.calls == 3


def test_final_parent_table_draws_the_comparison_figure_only_when_figures_are_on(tmp_path):
    from gaitexp.tracking import sweep_table as T
    from gaitexp.tracking.mlflow_store import MlflowTracker

    tracker = MlflowTracker(root=str(tmp_path / "outputs"), experiment="fig")
    parent = tracker.start_parent(tmp_path / "sweep", {})
    tracker.log_job("a", {"seed": 0}, {"s_tilde.rmse.all": 2.0, "s_tilde.rmse.LW": 2.0}, {}, None, parent_run_id=parent, config_hash="h")
    for figure, out in [(False, tmp_path / "off"), (True, tmp_path / "on")]:
        table = tracker.refresh_parent(parent, final=True, out_dir=out, figure=figure)
        assert len(table.rows) == 1 and (out / T.RESULTS_CSV).is_file()
        assert (out / T.COMPARISON_PNG).is_file() == figure
