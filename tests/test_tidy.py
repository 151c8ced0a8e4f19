"""dataset=tidy: Parquet and CSV, column mapping, units, several files per subject, identity."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from gaitexp.datasets.testing import gait_frame
from gaitexp.datasets.tidy import TidyDataset

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def test_parquet_and_csv_read_alike(tmp_path):
    df = gait_frame()
    df.to_parquet(tmp_path / "S01_walk_L.parquet")
    df.to_csv(tmp_path / "S01_walk2_L.csv", index=False)
    trials = TidyDataset(str(tmp_path)).load()
    assert len(trials) == 2
    a, b = trials
    assert a.side == b.side == "L" and a.subject == b.subject == "S01"
    np.testing.assert_allclose(a.thigh_deg, b.thigh_deg, atol=1e-9)
    assert (a.heel_strike_idx == b.heel_strike_idx).all()
    assert a.repairs == {} and b.repairs == {}
    assert a.data["heel_strike"].dtype == bool


def test_column_mapping_and_units(tmp_path):
    df = gait_frame()
    lab = df.rename(
        columns={"time_s": "Time", "thigh_deg": "ThighAngle", "knee_deg": "Knee", "heel_strike": "HS", "mode": "Activity"}
    )
    lab["Time"] = lab["Time"] * 1000.0
    lab["ThighAngle"] = np.radians(lab["ThighAngle"])
    lab["HS"] = lab["HS"].astype(int)
    lab = lab.drop(columns=["ankle_deg"])
    lab.to_csv(tmp_path / "lab_export.csv", index=False)
    ds = TidyDataset(
        str(tmp_path),
        columns={"time": "Time", "thigh": "ThighAngle", "knee": "Knee", "heel_strike": "HS", "mode": "Activity"},
        thigh_unit="rad",
        time_unit="ms",
        default_side="L",
    )
    (tr,) = ds.load()
    np.testing.assert_allclose(tr.thigh_deg, df["thigh_deg"], atol=1e-9)
    np.testing.assert_allclose(tr.time_s, df["time_s"], atol=1e-9)
    assert "thigh_deg_rad_to_deg" not in tr.repairs  # declared, not guessed
    assert tr.column("knee_deg") is not None and tr.side == "L"
    assert len(tr.heel_strike_idx) == df["heel_strike"].sum()


def test_unknown_mapping_key_is_config_error(tmp_path):
    with pytest.raises(ValueError, match="unknown key"):
        TidyDataset(str(tmp_path), columns={"thighs": "X"})


def test_default_mode_for_unlabelled_files(tmp_path):
    gait_frame().drop(columns=["mode"]).to_csv(tmp_path / "S03_a_R.csv", index=False)
    (tr,) = TidyDataset(str(tmp_path), default_mode="LW").load()
    assert set(tr.mode) == {"LW"}


def test_several_files_per_subject_and_identity(tmp_path):
    # subject folders, side in the name, one from a column, one from metadata, one from a side-car
    for subj in ("AB01", "AB02"):
        (tmp_path / subj).mkdir()
        for k, side in enumerate(("left", "right")):
            gait_frame(seed=k).to_csv(tmp_path / subj / f"trial{k}_{side}.csv", index=False)
    df = gait_frame(seed=9)
    df["subject"], df["side"] = "AB03", "L"
    df.to_csv(tmp_path / "AB02" / "other.csv", index=False)
    table = pa.Table.from_pandas(gait_frame(seed=5))
    md = {b"curation": json.dumps({"subject": "AB04", "side": "R", "source": "lab", "rate_hz": 200.0}).encode()}
    pq.write_table(table.replace_schema_metadata({**(table.schema.metadata or {}), **md}), tmp_path / "x.parquet")
    gait_frame(seed=6).to_csv(tmp_path / "y.csv", index=False)
    (tmp_path / "y.json").write_text(json.dumps({"subject": "AB05", "side": "L"}))
    ds = TidyDataset(str(tmp_path), subject_regex=r"^(AB\d\d)/")
    keys = sorted(t.key for t in ds.load())
    assert keys == [
        "AB01/trial0_left/L",
        "AB01/trial1_right/R",
        "AB02/trial0_left/L",
        "AB02/trial1_right/R",
        "AB03/other/L",
        "AB04/x/R",
        "AB05/y/L",
    ]
    src = {t.subject: t.source for t in ds.load()}
    assert src["AB04"] == "lab"
    # subject selection
    assert {t.subject for t in TidyDataset(str(tmp_path), subjects=["AB01"], subject_regex=r"^(AB\d\d)/").load()} == {"AB01"}


def test_a_home_relative_root_names_subjects_by_their_folders(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))
    for subj in ("AB01", "AB02"):
        (tmp_path / "data" / subj).mkdir(parents=True)
        gait_frame(seed=1).to_csv(tmp_path / "data" / subj / "walk_left.csv", index=False)
    ds = TidyDataset("~/data", subject_regex=r"^(AB\d\d)/")
    assert sorted(t.key for t in ds.load()) == ["AB01/walk_left/L", "AB02/walk_left/L"]


def test_same_stem_in_two_folders_stays_unique(tmp_path):
    for d in ("day1", "day2"):
        (tmp_path / d).mkdir()
        gait_frame().to_csv(tmp_path / d / "S01_walk_R.csv", index=False)
    keys = [t.key for t in TidyDataset(str(tmp_path)).load()]
    assert len(set(keys)) == 2


@pytest.mark.real_data
def test_real_data_loads_without_repairs():
    root = DATA / "real"
    if not root.is_dir():
        pytest.skip("../shared/data absent")
    ds = TidyDataset(str(root), pattern="*/*_1_L.parquet")
    trials = ds.load()
    assert len(trials) >= 10 and not ds.skipped_
    assert ds.repairs_ == {}  # clean curated data: no spikes/flatlines flagged
    assert {t.source for t in trials} >= {"hipexo"}


def test_trials_keep_only_trial_columns_unless_asked(tmp_path):
    import pandas as pd

    df = gait_frame()
    df["hip_deg"] = np.linspace(0.0, 1.0, len(df), dtype=np.float32)
    df["mode_code"] = np.int8(1)
    df.to_parquet(tmp_path / "S01_walk_L.parquet")
    (plain,) = TidyDataset(str(tmp_path)).load()
    assert "hip_deg" not in plain.data and "mode_code" not in plain.data
    assert isinstance(plain.data["mode"].dtype, pd.CategoricalDtype) and plain.data["thigh_deg"].dtype == np.float64
    assert plain.data["mode"].astype(str).tolist() == df["mode"].astype(str).tolist()
    (kept,) = TidyDataset(str(tmp_path), keep_columns=["hip_deg"]).load()
    np.testing.assert_array_equal(kept.column("hip_deg"), df["hip_deg"].to_numpy(dtype=float))
    np.testing.assert_array_equal(kept.thigh_deg, plain.thigh_deg)


def test_duplicate_stamp_compares_columns_not_loaded(tmp_path):
    """A repeated row that differs only in a column the trials do not keep is still an error."""
    import pandas as pd

    from gaitexp.trials.trial import TrialError

    df = gait_frame()
    df["hip_deg"] = np.arange(len(df), dtype=float)
    dup = df.iloc[[400]].copy()
    dup["hip_deg"] += 1.0
    pd.concat([df.iloc[:401], dup, df.iloc[401:]], ignore_index=True).to_parquet(tmp_path / "S01_walk_L.parquet")
    ds = TidyDataset(str(tmp_path))
    with pytest.raises(TrialError):
        ds.load()
    assert "duplicated timestamp" in ds.skipped_[0]["problem"]
    pd.concat([df.iloc[:401], df.iloc[[400]], df.iloc[401:]], ignore_index=True).to_parquet(tmp_path / "S01_walk_L.parquet")
    (tr,) = TidyDataset(str(tmp_path)).load()
    assert tr.repairs["duplicate_rows_dropped"] == 1 and len(tr) == len(df)
