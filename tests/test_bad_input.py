"""Every row of docs/bad_input.md: a one-line TrialError or a counted repair, never a NaN in a metric."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.datasets.repair import clean_trial_frame
from gaitexp.datasets.testing import gait_frame
from gaitexp.datasets.tidy import TidyDataset
from gaitexp.segmentation import FootAccSegmenter
from gaitexp.trials.trial import TrialError


def load_one(tmp_path, df, name="S01_walk_R.csv", **kw):
    path = tmp_path / name
    if name.endswith(".csv"):
        df.to_csv(path, index=False)
    else:
        df.to_parquet(path)
    ds = TidyDataset(str(tmp_path), **kw)
    return ds.read_trial(path)


def assert_one_line(exc: pytest.ExceptionInfo, *needles: str) -> None:
    msg = str(exc.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, msg


def no_nan_in_valid_cycles(trial, idx=None):
    ct = cycles_from_heel_strikes(trial, idx)
    valid = ct.cycle_id >= 0
    assert np.all(np.isfinite(trial.thigh_deg[valid]))
    assert np.all(np.isfinite(ct.s_true[valid]))
    return ct


def test_short_nan_run_is_interpolated(tmp_path):
    df = gait_frame()
    df.loc[300:305, "thigh_deg"] = np.nan  # 6 samples
    tr = load_one(tmp_path, df)
    assert tr.repairs["thigh_deg_nan_interpolated"] == 6
    assert np.all(np.isfinite(tr.thigh_deg))
    ct = no_nan_in_valid_cycles(tr)
    assert ct.counts()["nan"] == 0


def test_long_nan_run_rejects_its_cycle(tmp_path):
    df = gait_frame()
    df.loc[700:760, "thigh_deg"] = np.nan  # 61 samples = 0.3 s, inside the 3rd cycle
    tr = load_one(tmp_path, df)
    assert tr.repairs["thigh_deg_nan_long_runs"] == 1
    ct = no_nan_in_valid_cycles(tr)
    assert ct.counts()["nan"] == 1
    assert ct.counts()["ok"] == len(ct.table) - 1


def test_time_gap_dropout_rejects_cycle(tmp_path):
    df = gait_frame()
    df = df.drop(index=range(500, 540)).reset_index(drop=True)  # 0.2 s of samples lost
    tr = load_one(tmp_path, df)
    assert tr.repairs["time_gaps"] == 1
    ct = no_nan_in_valid_cycles(tr)
    assert ct.counts()["gap"] == 1


def test_frozen_sensor_flatline_becomes_nan(tmp_path):
    df = gait_frame()
    df.loc[900:960, "thigh_deg"] = df.loc[900, "thigh_deg"]  # sensor froze for 0.3 s
    tr = load_one(tmp_path, df)
    assert tr.repairs["thigh_deg_flatline_samples"] == 60
    ct = no_nan_in_valid_cycles(tr)
    assert ct.counts()["nan"] == 1


def test_exact_duplicate_rows_dropped(tmp_path):
    df = gait_frame()
    df = pd.concat([df.iloc[:400], df.iloc[399:402], df.iloc[402:]], ignore_index=True)
    tr = load_one(tmp_path, df)
    assert tr.repairs["duplicate_rows_dropped"] == 1
    assert len(tr) == len(gait_frame()) + 1 or len(tr) == len(gait_frame())


def test_duplicated_timestamp_with_other_values_is_error(tmp_path):
    df = gait_frame()
    dup = df.iloc[[400]].copy()
    dup["thigh_deg"] += 3.0
    df = pd.concat([df.iloc[:401], dup, df.iloc[401:]], ignore_index=True)
    with pytest.raises(TrialError) as exc:
        load_one(tmp_path, df)
    assert_one_line(exc, "S01_walk_R.csv", "time_s", "duplicated timestamp")


def test_decreasing_timestamps_is_error(tmp_path):
    df = gait_frame()
    df.loc[600, "time_s"] = df.loc[590, "time_s"]
    with pytest.raises(TrialError) as exc:
        load_one(tmp_path, df)
    assert_one_line(exc, "S01_walk_R.csv", "time_s", "decreasing timestamp")


def test_spikes_repaired_by_median(tmp_path):
    df = gait_frame()
    clean = df["thigh_deg"].to_numpy().copy()
    df.loc[[200, 650, 651, 1200], "thigh_deg"] += [40.0, -35.0, -30.0, 90.0]
    tr = load_one(tmp_path, df)
    assert tr.repairs["thigh_deg_spikes_repaired"] == 4
    assert np.max(np.abs(tr.thigh_deg - clean)) < 1.0


def test_radians_auto_converted(tmp_path):
    df = gait_frame()
    deg = df["thigh_deg"].to_numpy().copy()
    df["thigh_deg"] = np.radians(deg)
    tr = load_one(tmp_path, df)
    assert tr.repairs["thigh_deg_rad_to_deg"] == 1
    np.testing.assert_allclose(tr.thigh_deg, deg, atol=1e-6)


def test_radians_declared_deg_is_error(tmp_path):
    df = gait_frame()
    df["thigh_deg"] = np.radians(df["thigh_deg"])
    with pytest.raises(TrialError) as exc:
        load_one(tmp_path, df, thigh_unit="deg")
    assert_one_line(exc, "S01_walk_R.csv", "thigh_deg", "looks like radians")


def test_missing_required_column_is_error(tmp_path):
    df = gait_frame().drop(columns=["heel_strike"])
    with pytest.raises(TrialError) as exc:
        load_one(tmp_path, df)
    assert_one_line(exc, "S01_walk_R.csv", "heel_strike", "missing")


def test_missing_mapped_column_is_error(tmp_path):
    df = gait_frame().rename(columns={"thigh_deg": "ThighAngle"})
    with pytest.raises(TrialError) as exc:
        load_one(tmp_path, df, columns={"thigh": "Thigh"})
    assert_one_line(exc, "S01_walk_R.csv", "Thigh", "missing")


def test_empty_file_is_error(tmp_path):
    (tmp_path / "S01_empty_R.csv").write_text("")
    ds = TidyDataset(str(tmp_path))
    with pytest.raises(TrialError) as exc:
        ds.read_trial(tmp_path / "S01_empty_R.csv")
    assert_one_line(exc, "S01_empty_R.csv", "empty")


def test_header_only_file_is_error(tmp_path):
    (tmp_path / "S01_hdr_R.csv").write_text("time_s,thigh_deg,heel_strike,mode\n")
    with pytest.raises(TrialError) as exc:
        TidyDataset(str(tmp_path)).read_trial(tmp_path / "S01_hdr_R.csv")
    assert_one_line(exc, "S01_hdr_R.csv", "time_s", "no samples")


def test_truncated_parquet_is_error(tmp_path):
    path = tmp_path / "S01_cut_R.parquet"
    gait_frame().to_parquet(path)
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(TrialError) as exc:
        TidyDataset(str(tmp_path)).read_trial(path)
    assert_one_line(exc, "S01_cut_R.parquet", "unreadable")


def test_truncated_csv_last_line_dropped(tmp_path):
    path = tmp_path / "S01_cut_R.csv"
    gait_frame().to_csv(path, index=False)
    text = path.read_text()
    path.write_text(text[: len(text) - 25])  # cut inside the last line
    tr = TidyDataset(str(tmp_path)).read_trial(path)
    assert tr.repairs["trailing_rows_dropped"] == 1
    assert len(tr) == len(gait_frame()) - 1


def test_no_heel_strike_is_error(tmp_path):
    df = gait_frame()
    df["heel_strike"] = False
    with pytest.raises(TrialError) as exc:
        load_one(tmp_path, df)
    assert_one_line(exc, "S01_walk_R.csv", "heel_strike", "0 heel strike")


def test_all_nan_thigh_is_error(tmp_path):
    df = gait_frame()
    df["thigh_deg"] = np.nan
    with pytest.raises(TrialError) as exc:
        load_one(tmp_path, df)
    assert_one_line(exc, "S01_walk_R.csv", "thigh_deg", "no finite value")


def test_missing_labels_and_flags_counted():
    df = gait_frame()
    df["mode"] = df["mode"].astype(object)
    df.loc[10:14, "mode"] = None
    df["heel_strike"] = df["heel_strike"].astype(object)
    df.loc[20:22, "heel_strike"] = None
    out, rep = clean_trial_frame(df, "x.csv")
    assert rep["mode_missing_as_unknown"] == 5
    assert rep["heel_strike_nan_as_false"] == 3
    assert (out["mode"].iloc[10:15] == "unknown").all()


def test_one_bad_file_does_not_abort_folder(tmp_path):
    gait_frame(seed=1).to_csv(tmp_path / "S01_a_R.csv", index=False)
    gait_frame(seed=2).drop(columns=["mode"]).to_csv(tmp_path / "S01_b_R.csv", index=False)
    (tmp_path / "S01_c_L.csv").write_text("")
    gait_frame(seed=3).to_parquet(tmp_path / "S02_a_L.parquet")
    ds = TidyDataset(str(tmp_path))
    trials = ds.load()
    assert sorted(t.key for t in trials) == ["S01/S01_a_R/R", "S02/S02_a_L/L"]
    assert len(ds.skipped_) == 2
    problems = {s["file"].split("/")[-1]: s["problem"] for s in ds.skipped_}
    assert "mode" in problems["S01_b_R.csv"] and "empty" in problems["S01_c_L.csv"]


def test_foot_acc_without_column_is_error_or_fallback(tmp_path):
    tr = load_one(tmp_path, gait_frame(foot_acc=False))
    with pytest.raises(TrialError) as exc:
        FootAccSegmenter().detect(tr)
    assert_one_line(exc, "foot_acc_up_mps2", "missing")
    seg = FootAccSegmenter(fallback="thigh")
    assert len(seg.detect(tr)) >= 5 and seg.report_["n_fallback_thigh"] == 1


def test_segmenters_survive_nan_runs(tmp_path):
    from gaitexp.segmentation import ThighSegmenter

    df = gait_frame(duration_s=10)
    df.loc[700:900, ["thigh_deg", "foot_acc_up_mps2"]] = np.nan
    tr = load_one(tmp_path, df)
    for seg in (ThighSegmenter(), FootAccSegmenter()):
        idx = seg.detect(tr)
        assert len(idx) >= 6
        no_nan_in_valid_cycles(tr, idx)


def _camargo_tree(root):
    from gaitexp.datasets.testing import camargo_tables, write_camargo_trial

    write_camargo_trial(root, "AB10", "d1", "treadmill", "treadmill_01_01", camargo_tables(treadmill_speed=1.0, seed=1),
                        skip=("gcLeft",))
    write_camargo_trial(root, "AB10", "d1", "treadmill", "treadmill_02_01", camargo_tables(treadmill_speed=1.0, seed=2))
    return root


def test_camargo_missing_sensor_skips_only_that_side(tmp_path):
    from gaitexp.datasets.camargo2021 import Camargo2021Dataset

    ds = Camargo2021Dataset(str(_camargo_tree(tmp_path)))
    keys = sorted(t.key for t in ds.load())
    assert keys == ["AB10/treadmill_01_01/R", "AB10/treadmill_02_01/L", "AB10/treadmill_02_01/R"]
    (skip,) = ds.skipped_
    assert "gcLeft" in skip["file"] and "missing (sensor gcLeft)" in skip["problem"]


def test_camargo_unreadable_mat_is_skipped(tmp_path):
    from gaitexp.datasets.camargo2021 import Camargo2021Dataset

    root = _camargo_tree(tmp_path)
    bad = root / "AB10/d1/treadmill/ik/treadmill_02_01.mat"
    bad.write_bytes(bad.read_bytes()[:300])  # truncated download
    ds = Camargo2021Dataset(str(root), sides=["R"])
    assert [t.key for t in ds.load()] == ["AB10/treadmill_01_01/R"]
    (skip,) = ds.skipped_
    assert skip["file"].endswith("treadmill_02_01.mat") and "unreadable .mat" in skip["problem"]
    assert "\n" not in skip["problem"]


def test_spike_repair_leaves_fast_motion_at_25_hz_alone():
    """Regression: a per-sample threshold 'repaired' genuine knee motion at 25 Hz."""
    from gaitexp.datasets.repair import repair_spikes

    t = np.arange(0, 10, 1 / 25)
    knee = 35 - 30 * np.cos(2 * np.pi * t / 1.1) + 10 * np.sin(4 * np.pi * t / 1.1)
    _, n = repair_spikes(knee, window=5, threshold=5.0)
    assert n == 0
    t200 = np.arange(0, 10, 1 / 200)
    slow = 20 * np.sin(2 * np.pi * t200 / 1.1)
    slow[[300, 1200]] += [12.0, -9.0]
    fixed, n = repair_spikes(slow, window=5, threshold=5.0)
    # replaced by the running median: off by at most about one sample's motion (0.57 deg here)
    assert n == 2 and np.max(np.abs(fixed - 20 * np.sin(2 * np.pi * t200 / 1.1))) < 1.0


def test_spike_repair_equals_two_running_medians():
    """The Hampel repair (MAD taken only near candidates) equals running median + running MAD everywhere."""
    from scipy.ndimage import median_filter

    from gaitexp.datasets.repair import repair_spikes

    def reference(x, window, threshold):
        x = np.array(x, dtype=float)
        window = int(window) | 1
        finite = np.isfinite(x)
        xf = pd.Series(x).ffill().bfill().to_numpy()
        med = median_filter(xf, size=window, mode="nearest")
        bound = np.maximum(threshold, 3.0 * 1.4826 * median_filter(np.abs(xf - med), size=window, mode="nearest"))
        spikes = finite & (np.abs(x - med) > bound)
        x[spikes] = med[spikes]
        return x, int(spikes.sum())

    rng = np.random.default_rng(1)
    n_spikes = 0
    for _ in range(300):
        n = int(rng.integers(12, 300))
        x = np.cumsum(rng.normal(0, rng.choice([0.1, 2.0, 8.0]), n))
        k = int(rng.integers(0, 6))
        x[rng.integers(0, n, k)] += rng.normal(0, 30, k)
        if rng.random() < 0.3:
            x[rng.integers(0, n, 3)] = np.nan
        window, threshold = int(rng.choice([3, 4, 5, 7, 9])), float(rng.choice([0.0, 0.5, 5.0]))
        got, want = repair_spikes(x, window, threshold), reference(x, window, threshold)
        assert got[1] == want[1]
        np.testing.assert_array_equal(got[0], want[0])
        n_spikes += got[1]
    assert n_spikes > 100
