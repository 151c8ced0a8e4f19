"""Trial.from_columns (a loader's arrays) against Trial(data=frame); label codes read from a file's dictionary."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from gaitexp.datasets.repair import Labels
from gaitexp.datasets.testing import gait_frame
from gaitexp.datasets.tidy import TidyDataset
from gaitexp.trials.trial import Trial, TrialError

FIELDS = {"subject": "S1", "trial": "t", "side": "L", "source": "lab", "path": "/data/S1_t.parquet"}


def _columns(frame: pd.DataFrame) -> dict:
    return {c: frame[c].to_numpy().copy() for c in frame.columns}


@pytest.mark.parametrize("flags, labels", [(bool, "categorical"), (int, "object"), (float, "str")])
def test_from_columns_makes_the_trial_a_frame_makes(flags, labels):
    frame = gait_frame(seed=1)
    frame["heel_strike"] = frame["heel_strike"].astype(flags)
    cols = _columns(frame)
    cols["mode"] = {"categorical": pd.Categorical(frame["mode"]), "object": frame["mode"].to_numpy(dtype=object),
                    "str": frame["mode"].to_numpy(dtype=str)}[labels]  # fmt: skip
    a = Trial.from_columns(cols, **FIELDS)
    b = Trial(data=pd.DataFrame(cols), **FIELDS)
    pd.testing.assert_frame_equal(a.data, b.data, check_exact=True)
    assert a.data["heel_strike"].dtype == bool and a.rate_hz == b.rate_hz == pytest.approx(200.0)
    assert (a.key, a.source, a.path, a.meta, a.repairs) == (b.key, b.source, b.path, {}, {})
    assert a.meta is not Trial.from_columns(cols, **FIELDS).meta  # each trial its own dict


def test_from_columns_keeps_a_given_rate():
    assert Trial.from_columns(_columns(gait_frame()), rate_hz=123.0, **FIELDS).rate_hz == 123.0


@pytest.mark.parametrize("field", ["subjekt", "data"])
def test_from_columns_rejects_unknown_fields_as_the_constructor_does(field):
    with pytest.raises(TypeError, match=field):
        Trial.from_columns(_columns(gait_frame()), **{**FIELDS, field: "x"})


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda c: c.pop("heel_strike"), "missing required column.*heel_strike"),
        (lambda c: c.__setitem__("thigh_deg", c["thigh_deg"][:-3]), "column thigh_deg: .* rows, time_s has"),
        (lambda c: c["time_s"].__setitem__(5, np.nan), "column time_s: non-finite"),
        (lambda c: c["time_s"].__setitem__(5, c["time_s"][4]), "column time_s: timestamps not strictly increasing"),
        (lambda c: [c.__setitem__(k, v[:1]) for k, v in list(c.items())], "column time_s: fewer than 2 samples"),
    ],
)
def test_from_columns_rejects_what_a_frame_is_rejected_for(change, message):
    cols = _columns(gait_frame())
    change(cols)
    with pytest.raises(TrialError, match=f"^/data/S1_t.parquet: {message}"):
        Trial.from_columns(cols, **FIELDS)


def _dictionary_labels(values: list, dictionary: list) -> pa.DictionaryArray:
    return pa.DictionaryArray.from_arrays(
        pa.array([None if v is None else dictionary.index(v) for v in values], type=pa.int32()), pa.array(dictionary)
    )


@pytest.mark.parametrize("dictionary", [["LW", "SA", "stand"], ["stand", "LW", "RD", "SA"], ["RD", "SA", "LW", "stand"]])
def test_dictionary_labels_are_numbered_as_dictionary_encode_numbers_them(dictionary):
    """In order of first appearance, unused names dropped, missing values -1: whatever order a file's dictionary has."""
    values = ["stand", None, "LW", "LW", "SA", "stand", None, "SA", "LW"]
    got = Labels.of(_dictionary_labels(values, dictionary))
    want = Labels.of(pa.array(values))  # plain strings: dictionary_encode
    assert got.names == want.names == ["stand", "LW", "SA"]
    assert got.codes.tolist() == want.codes.tolist() == [0, -1, 1, 1, 2, 0, -1, 2, 1]


def test_tidy_labels_alike_from_plain_categorical_and_renamed_columns(tmp_path):
    frame = gait_frame(mode=["SA", "LW", "SA", "RA"], duration_s=6.0)
    frame.to_csv(tmp_path / "S1_plain_L.csv", index=False)
    frame.to_parquet(tmp_path / "S1_plain_R.parquet")
    frame.assign(mode=pd.Categorical(frame["mode"], categories=["RA", "LW", "SA", "SD"])).to_parquet(tmp_path / "S1_cat_R.parquet")
    frame.rename(columns={"mode": "Activity"}).to_parquet(tmp_path / "S1_renamed_R.parquet")
    plain = {t.trial: t for t in TidyDataset(str(tmp_path), pattern="S1_[cp]*").load()}
    (renamed,) = TidyDataset(str(tmp_path), pattern="S1_renamed*", columns={"mode": "Activity"}).load()
    for trial in [*plain.values(), renamed]:
        mode = trial.data["mode"]
        assert list(mode.cat.categories) == ["SA", "LW", "RA"]  # first appearance in the file
        assert (mode.astype(str).to_numpy() == frame["mode"].to_numpy()).all()


def test_parquet_with_int_labels_reads_as_before(tmp_path):
    frame = gait_frame()
    frame["mode"] = np.where(frame["mode"] == "LW", 3, 7)
    pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), tmp_path / "S1_int_R.parquet")
    (trial,) = TidyDataset(str(tmp_path)).load()
    assert set(trial.data["mode"].astype(str)) == {"3"}


def test_present_modes_are_the_labels_samples_have():
    from gaitexp.evaluation.protocols import present_modes

    frame = gait_frame(mode=["LW", "SA"])
    frame["mode"] = pd.Categorical(frame["mode"], categories=["SA", "LW", "RD"])  # RD: a category no sample has
    trials = [Trial(frame, subject="S1", trial="a"), Trial(gait_frame(mode="RA"), subject="S1", trial="b")]
    assert trials[1].data["mode"].dtype == "str"
    assert present_modes(trials) == ["LW", "RA", "SA"] == sorted({m for t in trials for m in pd.unique(t.data["mode"])})


def _accessors(t: Trial) -> dict:
    return {"time_s": t.time_s, "thigh_deg": t.thigh_deg, "hs": t.heel_strike_idx, "mode": t.mode, "len": len(t),
            "knee": t.column("knee_deg"), "absent": t.column("speed_mps"), "columns": t.columns,
            "mode_column": np.asarray(t.mode_column)}  # fmt: skip


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        if a[k] is None or isinstance(a[k], (int, list)):
            assert a[k] == b[k], k
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_a_column_trial_builds_its_frame_only_when_data_is_used():
    frame = gait_frame(seed=2)
    cols = _columns(frame)
    cols["mode"] = pd.Categorical(frame["mode"])
    lazy = Trial.from_columns(cols, **FIELDS)
    eager = Trial(data=pd.DataFrame(cols), **FIELDS)
    got = _accessors(lazy)
    assert "_frame" not in lazy.__dict__  # the accessors read the arrays
    _same(got, _accessors(eager))
    assert isinstance(lazy.data, pd.DataFrame) and "_columns" not in lazy.__dict__
    _same(_accessors(lazy), got)  # the same through the frame


def test_a_change_made_through_data_is_what_the_accessors_read():
    t = Trial.from_columns(_columns(gait_frame(seed=3)), **FIELDS)
    t.data["thigh_deg"] = t.data["thigh_deg"] + 1.0
    t.data["heel_strike"] = False
    t.data = t.data.assign(speed_mps=1.25)
    np.testing.assert_array_equal(t.thigh_deg, gait_frame(seed=3)["thigh_deg"].to_numpy() + 1.0)
    assert len(t.heel_strike_idx) == 0 and t.column("speed_mps")[0] == 1.25 and "speed_mps" in t.columns


def test_pickled_trials_keep_their_form_and_old_pickles_still_load():
    import pickle

    lazy = Trial.from_columns(_columns(gait_frame(seed=4)), **FIELDS)
    back = pickle.loads(pickle.dumps(lazy, protocol=5))
    assert "_columns" in back.__dict__ and "_frame" not in back.__dict__
    _same(_accessors(back), _accessors(lazy))
    eager = Trial(data=gait_frame(seed=4), **FIELDS)
    state = {k: v for k, v in eager.__dict__.items() if k != "_frame"} | {"data": eager.data}  # a pickle's state before
    old = Trial.__new__(Trial)
    old.__setstate__(state)
    pd.testing.assert_frame_equal(old.data, eager.data)
    _same(_accessors(old), _accessors(eager))
