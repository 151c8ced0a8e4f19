"""``traces.parquet`` written compactly: the columns a user reads, float32 signals, dictionary strings, zstd.

Kept: everything the figures, pipelines, benchmarks and tests read (time, ids, truth and
estimated phases, thigh/knee/ankle angles, desired and simulated joints, currents, events,
stage, fold). Dropped: ``DROPPED_COLUMNS`` (raw segmentation inputs that the dataset already
holds), except in a streamed job's traces (``STREAMED_MARK``): there they are signals the
device read, kept so a replay of the exported C tracker can be fed from the file (the
recordings store them as float32 already, so nothing is lost). Phases, angles, rates and currents are stored as float32 (~1e-7 of a cycle, ~1e-5
deg: far below any error the metrics report; the metrics are computed from the float64
traces before writing); ``time_s`` stays float64 (long recordings). String columns are
dictionary-encoded in the file (they read back as strings); float columns use
byte-stream-split encoding (no dictionary), which lets zstd compress them ~2x. zstd level 1:
on 12 M rows the file is 1.7% larger than at level 3 and ~10% faster to write. Row-group
statistics (min/max) are written for every column but the per-sample labels ``mode`` and
``side``: every row group holds all their values, so they cannot skip one, and their string
min/max cost ~0.1 s per 12 M rows each (subject, trial and fold keep theirs: a filter on
them reads only the row groups that hold them).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

DROPPED_COLUMNS = ("foot_acc_up_mps2",)
#: a column only a streamed job (plant phase_source=stream) has: its traces keep DROPPED_COLUMNS
STREAMED_MARK = "heel_strike_rt"
FLOAT64_COLUMNS = ("time_s",)
COMPRESSION = "zstd"
COMPRESSION_LEVEL = 1
#: columns written without row-group statistics (labels that vary within every row group)
NO_STATISTICS = ("mode", "side")
#: rows per Parquet row group (bounds the memory of the float32 copy written)
ROW_GROUP_ROWS = 1 << 18


def dropped_columns(traces: pd.DataFrame) -> tuple[str, ...]:
    """The columns left out of the file: none of a streamed job's device inputs."""
    return () if STREAMED_MARK in traces.columns else DROPPED_COLUMNS


def compact(traces: pd.DataFrame) -> pd.DataFrame:
    """The table as written: dropped columns out, float32 signals."""
    out = {}
    for col in traces.columns:
        if col in dropped_columns(traces):
            continue
        s = traces[col]
        if pd.api.types.is_float_dtype(s) and col not in FLOAT64_COLUMNS:
            s = s.astype(np.float32)
        out[col] = s
    return pd.DataFrame(out, index=traces.index)


def _column_sources(traces: pd.DataFrame, schema) -> dict:
    """Per written column, what its row groups are cut from: ``(codes, dictionary)`` of a
    categorical, the float64 values of a float32 signal (cast one row group at a time), or
    the column itself."""
    import pyarrow as pa

    out = {}
    for f in schema:
        s = traces[f.name]
        if pa.types.is_dictionary(f.type) and isinstance(s.dtype, pd.CategoricalDtype):
            cats = s.cat.categories.to_numpy(dtype=object)
            out[f.name] = ("dictionary", s.cat.codes.to_numpy(), pa.array(cats, type=f.type.value_type))
        elif pa.types.is_floating(f.type) and pd.api.types.is_float_dtype(s):
            out[f.name] = ("float", s.to_numpy(), f.type.to_pandas_dtype())
        else:
            out[f.name] = ("series", s, None)
    return out


def _row_group(sources: dict, schema, a: int, b: int):
    """Rows ``a:b`` as an Arrow table of ``schema``, built from the columns' NumPy values
    (NaN and missing labels as nulls, as ``pa.Table.from_pandas`` writes them); ~3x faster
    than ``from_pandas(compact(traces.iloc[a:b]))``, which first builds a pandas frame."""
    import pyarrow as pa

    arrays = []
    for f in schema:
        kind, values, extra = sources[f.name]
        if kind == "dictionary":
            arrays.append(pa.DictionaryArray.from_arrays(values[a:b], extra, from_pandas=True))
        elif kind == "float":
            x = values[a:b].astype(extra, copy=False)
            nan = np.isnan(x)
            arrays.append(pa.array(x, type=f.type, mask=nan if nan.any() else None))
        else:
            arrays.append(pa.array(values.iloc[a:b], type=f.type, from_pandas=True))
    return pa.Table.from_arrays(arrays, schema=schema)


def write_traces(traces: pd.DataFrame, path: Path, row_group_rows: int = ROW_GROUP_ROWS) -> Path:
    """Write ``compact(traces)`` as zstd Parquet, one row group of ``row_group_rows`` at a time
    (the float32 copy and its Arrow table exist for two row groups only); returns ``path``.

    Row group k is encoded and compressed on a second thread (Arrow's writer releases the GIL)
    while row group k + 1 is cut from the columns. For 12 M rows the writer's encoding and
    compression take ~2.2-2.5 s; cutting the row groups 0.4-0.7 s of CPU beside it (1.0-1.4 s
    through ``from_pandas(compact(...))``); the file is byte for byte the same."""
    from concurrent.futures import ThreadPoolExecutor

    import pyarrow as pa
    import pyarrow.parquet as pq

    n = len(traces)
    step = max(int(row_group_rows), 1)
    schema = pa.Table.from_pandas(compact(traces.iloc[:step]), preserve_index=False, nthreads=1).schema
    sources = _column_sources(traces, schema)
    floats = [f.name for f in schema if pa.types.is_floating(f.type)]
    strings = [f.name for f in schema if pa.types.is_string(f.type) or pa.types.is_large_string(f.type)
               or pa.types.is_dictionary(f.type)]  # fmt: skip
    with pq.ParquetWriter(
        path, schema, compression=COMPRESSION, compression_level=COMPRESSION_LEVEL,
        use_dictionary=strings, use_byte_stream_split=floats,
        write_statistics=[f.name for f in schema if f.name not in NO_STATISTICS],
    ) as writer, ThreadPoolExecutor(1, thread_name_prefix="traces-writer") as pool:  # fmt: skip
        pending = None
        for a in range(0, max(n, 1), step):
            chunk = _row_group(sources, schema, a, min(a + step, n))
            if pending is not None:
                pending.result()  # the previous row group is written (its error, if any, raised here)
            pending = pool.submit(writer.write_table, chunk, row_group_size=step)
            del chunk
        pending.result()
    return path
