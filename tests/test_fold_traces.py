"""FoldColumns: the job's columns filled fold by fold equal the concatenation of the fold blocks."""
import numpy as np
import pandas as pd
import pytest

from gaitexp.engine.fold_traces import FoldColumns
from gaitexp.trials.label_columns import LABEL_COLUMNS, concat_labels


def _block(n, seed, stage_dtype=np.int8):
    rng = np.random.default_rng(seed)
    return {
        "time_s": rng.uniform(size=n), "s_hat": rng.uniform(size=n), "stage": rng.integers(0, 3, n).astype(stage_dtype),
        "mode": pd.Categorical(rng.choice(["LW", "RA"], n)), "resets": np.array([0]), "trial_starts": np.array([0, n]),
    }  # fmt: skip


def test_columns_equal_the_concatenated_blocks_and_the_blocks_are_emptied():
    blocks = [_block(5, 1), _block(3, 2, np.int64), _block(4, 3)]  # a wider stage dtype in one fold: promoted
    expected = {k: np.concatenate([b[k] for b in blocks]) for k in ("time_s", "s_hat", "stage")}
    modes = [list(b["mode"]) for b in blocks]
    fc = FoldColumns(12, 3, LABEL_COLUMNS)
    for b in blocks:
        fc.add(b)
        assert b == {}
    cols = fc.columns(concat_labels)
    assert list(cols) == ["time_s", "s_hat", "stage", "mode"]
    for k, v in expected.items():
        np.testing.assert_array_equal(cols[k], v)
        assert cols[k].dtype == v.dtype
    assert list(cols["mode"]) == sum(modes, [])


def test_one_fold_keeps_its_arrays():
    b = _block(6, 4)
    t = b["time_s"]
    fc = FoldColumns(6, 1, LABEL_COLUMNS)
    fc.add(b)
    assert fc.columns(concat_labels)["time_s"] is t


def test_sample_counts_and_columns_are_checked():
    fc = FoldColumns(7, 2, LABEL_COLUMNS)
    fc.add(_block(5, 1))
    with pytest.raises(ValueError, match="hold more than the job's 7 samples"):
        fc.add(_block(3, 2))
    short = FoldColumns(9, 2, LABEL_COLUMNS)
    short.add(_block(5, 1))
    with pytest.raises(ValueError, match="fold blocks hold 5 samples, the job 9"):
        short.columns(concat_labels)
    lacking = FoldColumns(8, 2, LABEL_COLUMNS)
    lacking.add(_block(5, 1))
    b = _block(3, 2)
    del b["s_hat"]
    with pytest.raises(KeyError):
        lacking.add(b)
