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
