"""traces.parquet: written one row group at a time, read back equal to the compact table."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from gaitexp.tracking.compact_traces import compact, write_traces


def test_row_groups_read_back_as_one_table(tmp_path):
    rng = np.random.default_rng(0)
    n = 1050
    s_true = rng.random(n)
    s_true[rng.random(n) < 0.2] = np.nan
    traces = pd.DataFrame({
        "time_s": np.arange(n) / 100.0,
        "subject": pd.Categorical(np.where(np.arange(n) < 600, "AB01", "AB02")),
        "mode": pd.Categorical(rng.choice(["LW", "RA", "SD"], n)),
        "s_true": s_true,
        "s_hat": rng.random(n),
        "foot_acc_up_mps2": np.full(n, np.nan),
        "heel_strike_detected": rng.random(n) < 0.05,
    })  # fmt: skip
    path = write_traces(traces, tmp_path / "traces.parquet", row_group_rows=100)
    assert pq.ParquetFile(path).metadata.num_row_groups == 11
    back = pd.read_parquet(path)
    expected = compact(traces)
    assert list(back.columns) == list(expected.columns) and "foot_acc_up_mps2" not in back
    assert back["s_hat"].dtype == np.float32 and back["time_s"].dtype == np.float64
    pd.testing.assert_frame_equal(back, expected, check_categorical=False)
    assert back["subject"].astype(str).tolist() == traces["subject"].astype(str).tolist()


def test_row_group_statistics_skip_row_groups_by_subject_not_by_per_sample_labels(tmp_path):
    n = 1000
    traces = pd.DataFrame({
        "time_s": np.arange(n) / 100.0,
        "subject": pd.Categorical(np.repeat(["AB01", "AB02", "AB03", "AB04"], n // 4)),
        "mode": pd.Categorical(np.tile(["LW", "RA"], n // 2)),
        "side": pd.Categorical(np.tile(["L", "L", "R", "R"], n // 4)),
        "s_hat": np.linspace(0, 1, n),
    })  # fmt: skip
    path = write_traces(traces, tmp_path / "traces.parquet", row_group_rows=250)
    meta = pq.ParquetFile(path).metadata
    names = [meta.schema.column(i).name for i in range(meta.num_columns)]
    stats = {name: meta.row_group(1).column(i).statistics for i, name in enumerate(names)}
    assert stats["subject"].has_min_max and (stats["subject"].min, stats["subject"].max) == ("AB02", "AB02")
    assert stats["s_hat"].has_min_max and stats["time_s"].has_min_max
    assert all(stats[c] is None or not stats[c].has_min_max for c in ("mode", "side"))
    one = pq.ParquetDataset(path, filters=[("subject", "==", "AB03")]).read()
    assert one.num_rows == 250 and set(one.column("subject").to_pylist()) == {"AB03"}


def test_a_streamed_jobs_traces_keep_the_signals_the_device_read(tmp_path):
    """With ``heel_strike_rt`` (the plant streamed) foot_acc_up_mps2 is kept, exact for float32 recordings."""
    n = 300
    acc = (9.8 + np.random.default_rng(1).normal(0, 3, n)).astype(np.float32).astype(float)
    traces = pd.DataFrame({"time_s": np.arange(n) / 100.0, "s_hat": np.linspace(0, 1, n), "foot_acc_up_mps2": acc,
                           "heel_strike_rt": np.arange(n) % 100 == 0})
    back = pd.read_parquet(write_traces(traces, tmp_path / "traces.parquet"))
    assert np.array_equal(back["foot_acc_up_mps2"].to_numpy(float), acc)
    assert "foot_acc_up_mps2" not in compact(traces.drop(columns="heel_strike_rt"))
