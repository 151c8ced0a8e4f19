"""The job folder: traces.parquet written on a thread beside the other files, complete or raised."""
from __future__ import annotations

import pandas as pd
import pytest

import gaitexp
from gaitexp import outputs
from gaitexp.job import run_job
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
