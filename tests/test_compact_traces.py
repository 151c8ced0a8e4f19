"""traces.parquet: written one row group at a time, read back equal to the compact table."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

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


def test_row_groups_converted_from_numpy_are_the_arrays_pandas_conversion_makes(tmp_path):
    import pyarrow as pa

    rng = np.random.default_rng(1)
    n = 1000
    s_true = rng.random(n)
    s_true[rng.random(n) < 0.3] = np.nan
    mode = pd.Categorical(rng.choice(["LW", "RA", None], n), categories=["LW", "RA", "SD"])  # a missing label too
    traces = pd.DataFrame({
        "time_s": np.arange(n) / 100.0, "trial": pd.Categorical(np.repeat([f"t{i}" for i in range(300)], 4)[:n]),
        "mode": mode, "s_true": s_true, "knee_deg": np.full(n, np.nan), "stage": rng.integers(0, 3, n).astype(np.int8),
        "heel_strike_detected": rng.random(n) < 0.05,
    })  # fmt: skip
    path = write_traces(traces, tmp_path / "traces.parquet", row_group_rows=128)
    got = pq.read_table(path)
    expected = pa.Table.from_pandas(compact(traces), preserve_index=False)
    def plain(column):  # a dictionary column as its strings (the file's dictionary type may differ)
        arr = column.combine_chunks()
        return arr.dictionary_decode().cast(pa.string()) if pa.types.is_dictionary(arr.type) else arr

    for name in expected.column_names:
        a, b = plain(got.column(name)), plain(expected.column(name))
        assert a.null_count == b.null_count, name  # NaN written as null, as pandas' conversion does
        assert a.equals(b.cast(a.type)), name


def test_the_job_folder_waits_for_its_traces_file_and_raises_the_first_error(tmp_path, monkeypatch):
    from types import SimpleNamespace

    import gaitexp.outputs as outputs
    import gaitexp.tracking.compact_traces as ct

    result = SimpleNamespace(traces=pd.DataFrame({"time_s": np.arange(50) / 100.0, "s_hat": np.linspace(0, 1, 50)}))
    monkeypatch.setattr(outputs, "_write_the_rest", lambda *a: None)
    outputs.write_outputs(result, None, tmp_path / "ok")
    assert pq.read_table(tmp_path / "ok" / "traces.parquet").num_rows == 50  # written when write_outputs returns

    def broken_rest(*a):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(outputs, "_write_the_rest", broken_rest)
    with pytest.raises(RuntimeError, match="figure failed"):
        outputs.write_outputs(result, None, tmp_path / "rest")
    assert (tmp_path / "rest" / "traces.parquet").is_file()  # the traces thread finished first

    def broken_traces(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(outputs, "_write_the_rest", lambda *a: None)
    monkeypatch.setattr(ct, "write_traces", broken_traces)
    with pytest.raises(OSError, match="disk full"):
        outputs.write_outputs(result, None, tmp_path / "traces")
