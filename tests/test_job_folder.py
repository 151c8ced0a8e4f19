"""The job folder: traces.parquet written on a thread (from the moment the traces exist) beside the other files, complete or raised."""
from __future__ import annotations

import pandas as pd
import pytest

import gaitexp
from gaitexp.tracking import job_folder as outputs
from gaitexp.engine.job import run_job
from gaitexp.tracking import compact_traces

FILES = ("traces.parquet", "metrics.parquet", "config.yaml", "summary.json", "models.pkl", "phase_bins.parquet",
         "phase_bin_error.png", "phase_vs_truth.png")  # fmt: skip


@pytest.fixture(scope="module")
def job():
    cfg = gaitexp.compose(["tracking=none", "dataset.n_subjects=2", "dataset.strides_per_mode=5", "dataset.modes=[LW,SA]"])
    return run_job(cfg), cfg


def test_every_file_is_written_and_the_traces_read_back_whole(job, tmp_path):
    result, cfg = job
    outputs.write_outputs(result, cfg, tmp_path)
    assert all((tmp_path / f).is_file() for f in FILES)
    back = pd.read_parquet(tmp_path / "traces.parquet")
    pd.testing.assert_frame_equal(back, compact_traces.compact(result.traces), check_categorical=False)


def test_an_error_writing_the_traces_is_raised_after_the_other_files(job, tmp_path, monkeypatch):
    result, cfg = job

    def full_disk(traces, path, *a, **k):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(compact_traces, "write_traces", full_disk)
    with pytest.raises(OSError, match="No space left"):
        outputs.write_outputs(result, cfg, tmp_path)
    assert (tmp_path / "metrics.parquet").is_file() and (tmp_path / "phase_vs_truth.png").is_file()


def _ctx(out):
    return {"output_dir": out, "sweep_dir": None, "overrides": "", "job_num": 0, "multirun": False}


def test_the_job_folder_starts_the_traces_before_scoring_and_writes_the_same_files(job, tmp_path, monkeypatch):
    """execute_job hands the complete traces to the folder before they are scored (on_traces);
    the folder holds the same files, byte for byte, as write_outputs of the finished result."""
    import gaitexp.engine.job as job_module
    from gaitexp.tracking.job_runner import execute_job

    result, cfg = job
    events = []
    real_start, real_metrics = outputs.JobFolder.start_traces, job_module.compute_metrics
    monkeypatch.setattr(outputs.JobFolder, "start_traces", lambda self, t: events.append(("traces", t)) or real_start(self, t))
    monkeypatch.setattr(job_module, "compute_metrics", lambda t, *a: events.append(("metrics", t)) or real_metrics(t, *a))
    got = execute_job(cfg, _ctx(tmp_path / "engine")).result
    assert [e for e, _ in events] == ["traces", "metrics"] and events[0][1] is events[1][1] is got.traces
    outputs.write_outputs(got, cfg, tmp_path / "after")
    for f in ("traces.parquet", "metrics.parquet", "phase_bins.parquet", "summary.json", "models.pkl"):
        assert (tmp_path / "engine" / f).read_bytes() == (tmp_path / "after" / f).read_bytes(), f
    pd.testing.assert_frame_equal(got.traces, result.traces)


def test_a_job_failing_after_its_traces_started_leaves_its_error_not_its_traces(job, tmp_path, monkeypatch):
    import gaitexp.engine.job as job_module
    from gaitexp.tracking.job_runner import execute_job

    _, cfg = job

    def broken_metrics(traces, *a):
        raise ValueError("metrics broke")

    monkeypatch.setattr(job_module, "compute_metrics", broken_metrics)
    with pytest.raises(ValueError, match="metrics broke"):
        execute_job(cfg, _ctx(tmp_path))
    assert (tmp_path / "error.txt").is_file() and not (tmp_path / "traces.parquet").exists()
    assert not list(tmp_path.glob(".tmp*")) and not list(tmp_path.glob("*.parquet"))
