"""dataset=camargo2021 on a fixture tree in the dataset's real layout (MATLAB tables via mat-io)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.datasets.camargo2021 import (
    Camargo2021Dataset,
    excluded_strides,
    load_mat_tables,
    map_label,
    ramp_resets,
    stride_modes,
)
from gaitexp.datasets.testing import camargo_tables, thigh_of_phase, write_camargo_trial, write_subject_info
from gaitexp.segmentation import FootAccSegmenter, ThighSegmenter
from gaitexp.trials.trial import PAPER_MODES, TrialError

STRIDE = 1.1


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("camargo")
    w = write_camargo_trial
    w(root, "AB06", "10_09_18", "levelground", "levelground_ccw_normal_01_01",
      camargo_tables(labels=[(0.0, "idle"), (0.8, "walk")], seed=1), version="v7.3")
    w(root, "AB06", "10_09_18", "ramp", "Ramp_1_L_01_01",
      camargo_tables(labels=[(0.0, "walk"), (2.5, "walk-rampascent"), (3.25, "rampascent")], seed=2))
    w(root, "AB06", "10_09_18", "stair", "stair_1_r_01_01",
      camargo_tables(labels=[(0.0, "stairdescent"), (3.45, "stairdescent-walk"), (4.3, "walk")], seed=3),
      skip=("gcLeft",))
    w(root, "AB06", "10_09_18", "treadmill", "Treadmill_01_01", camargo_tables(treadmill_speed=1.2, seed=4))
    w(root, "AB07", "11_01_18", "levelground", "LevelGround_cw_slow_01_01",
      camargo_tables(labels=[(0.0, "walk")], label_rate_hz=1000.0, seed=5), skip=("imu",))
    w(root, "AB07", "11_01_18", "levelground", "levelground_cw_fast_01_01", camargo_tables(seed=6))
    (root / "AB07/11_01_18/levelground/ik/levelground_cw_fast_01_01.mat").write_bytes(b"MATLAB 5.0 MAT-file garbage")
    w(root, "AB07", "11_01_18", "levelground", "levelground_cw_normal_01_02", camargo_tables(seed=7), skip=("ik",))
    write_subject_info(root, [
        {"Subject": "AB06", "Age": 21.0, "Gender": "M", "Height": 1.8, "Weight": 74.8},
        {"Subject": "AB07", "Age": 24.0, "Gender": "F", "Height": 1.65, "Weight": 60.0},
    ])
    return root


@pytest.fixture(scope="module")
def loaded(tree):
    ds = Camargo2021Dataset(str(tree))
    trials = ds.load()
    return ds, {t.key: t for t in trials}


def test_trials_found_and_bad_ones_reported(loaded):
    ds, trials = loaded
    assert sorted(trials) == [
        "AB06/levelground_ccw_normal_01_01/L",
        "AB06/levelground_ccw_normal_01_01/R",
        "AB06/ramp_1_l_01_01/L",
        "AB06/ramp_1_l_01_01/R",
        "AB06/stair_1_r_01_01/R",
        "AB06/treadmill_01_01/L",
        "AB06/treadmill_01_01/R",
        "AB07/levelground_cw_slow_01_01/L",
        "AB07/levelground_cw_slow_01_01/R",
    ]
    problems = " | ".join(s["problem"] for s in ds.skipped_)
    assert "gcLeft" in problems and "unreadable .mat" in problems and "sensor ik" in problems
    assert len(ds.skipped_) == 3
    assert trials["AB07/levelground_cw_slow_01_01/R"].meta["file_stem"] == "LevelGround_cw_slow_01_01"


def test_heel_strikes_from_gc_ramps(loaded):
    _, trials = loaded
    for key, tr in trials.items():
        off = 0.0 if tr.side == "R" else 0.5
        expect = (np.arange(1, 10) + off) * STRIDE
        expect = expect[expect < tr.time_s[-1]]
        got = tr.time_s[tr.heel_strike_idx]
        assert len(got) == len(expect), key
        np.testing.assert_allclose(got, expect, atol=0.0051)
        assert tr.data["toe_off"].sum() >= len(expect) - 1
        assert tr.rate_hz == pytest.approx(200.0)


def test_angle_signs(loaded):
    _, trials = loaded
    tr = trials["AB06/levelground_ccw_normal_01_01/R"]
    s = np.mod(tr.time_s / STRIDE, 1.0)
    # thigh = pelvis_tilt + hip_flexion recovers the global thigh angle (flexion +)
    np.testing.assert_allclose(tr.thigh_deg, thigh_of_phase(s), atol=0.5)
    late_swing = (s > 0.8) & (s < 0.87)
    assert tr.thigh_deg[late_swing].min() > 20  # flexed thigh before heel strike
    knee = tr.column("knee_deg")
    assert np.median(knee) > 0 and knee.max() > 50  # flexion + (OpenSim's knee_angle is negative)
    assert tr.meta["knee_sign"] == -1.0
    ankle = tr.column("ankle_deg")
    assert ankle[(s > 0.6) & (s < 0.64)].mean() < -8  # plantarflexion at push-off is negative


def test_modes_stride_level(loaded):
    _, trials = loaded
    def strides(key):
        tr = trials[key]
        return [str(tr.mode[i]) for i in tr.heel_strike_idx[:-1]]
    tr = trials["AB06/levelground_ccw_normal_01_01/R"]
    assert tr.mode[0] == "stand" and set(strides(tr.key)) == {"LW"}
    assert strides("AB06/ramp_1_l_01_01/R") == ["LW", "LW-RA", "RA", "RA"]
    assert strides("AB06/stair_1_r_01_01/R") == ["SD", "SD", "SD-LW", "LW"]
    tm = trials["AB06/treadmill_01_01/R"]
    assert set(tm.mode) == {"LW"} and np.allclose(tm.column("speed_mps"), 1.2)
    # mode is constant within every cycle, so no cycle is lost to a mode_change verdict
    for t in trials.values():
        assert cycles_from_heel_strikes(t).counts()["mode_change"] == 0


def test_conditions_resampled_and_mapped():
    assert map_label("walk-stairascent") == "LW-SA" and map_label("idle") == "stand"
    assert map_label("RampDescent-Walk") == "RD-LW" and map_label("idle-walk") == "transition"
    assert map_label("stand-walk") == "stand-LW" and map_label("Walk-Stand") == "LW-stand"
    # any label containing "turn" is a turn, as in the authors' scripts (contains(label,'turn'))
    assert {map_label(x) for x in ("turn1", "Turn2", "walk-turn", "turn")} == {"turn"}
    assert map_label("turn1", {"turn1": "LW"}) == "LW" and map_label("xyz") == "unknown"
    modes = np.array(["LW"] * 5 + ["RA"] * 5 + ["stand"] * 5, dtype=object)
    assert stride_modes(modes, np.array([0, 7, 12])).tolist() == ["LW-RA"] * 7 + ["transition"] * 5 + ["stand"] * 3
    modes = np.array(["LW"] * 4 + ["turn"] * 3 + ["LW"] * 3 + ["LW-stand"] * 2, dtype=object)
    hs = np.array([0, 5, 8, 12])
    assert stride_modes(modes, hs).tolist() == ["turn"] * 8 + ["LW-stand"] * 4
    assert excluded_strides(stride_modes(modes, hs), hs) == {"strides_excluded_turn": 2, "strides_excluded_LW-stand": 1}
    t = np.arange(10) / 10.0
    r = np.array([np.nan, np.nan, 0.0, 30, 60, 90, 10, 40, 70, 100])
    np.testing.assert_allclose(ramp_resets(t, r), [0.2, 0.6])


def test_foot_acc_from_imu(loaded):
    _, trials = loaded
    r = trials["AB06/levelground_ccw_normal_01_01/R"]
    acc = r.column("foot_acc_up_mps2")
    assert acc is not None and abs(np.median(acc) - 9.81) < 0.3  # g -> m/s^2, up positive
    assert trials["AB06/levelground_ccw_normal_01_01/L"].column("foot_acc_up_mps2") is None
    assert trials["AB07/levelground_cw_slow_01_01/R"].column("foot_acc_up_mps2") is None  # no imu file
    idx = FootAccSegmenter().detect(r)
    lag = r.time_s[idx] - r.time_s[r.heel_strike_idx][: len(idx)]
    assert len(idx) == len(r.heel_strike_idx) and np.all((lag >= 0) & (lag < 0.04))
    th = ThighSegmenter().detect(r)
    assert abs(len(th) - len(r.heel_strike_idx)) <= 1


def test_subject_info_metadata(loaded):
    _, trials = loaded
    m = trials["AB07/levelground_cw_slow_01_01/L"].meta
    assert m["weight"] == 60.0 and m["gender"] == "F" and m["ambulation"] == "levelground"


def test_selection_by_config(tree):
    ds = Camargo2021Dataset(str(tree), subjects=["AB06"], ambulation=["ramp", "stair"], sides=["R"])
    assert sorted(t.key for t in ds.load()) == ["AB06/ramp_1_l_01_01/R", "AB06/stair_1_r_01_01/R"]
    ds = Camargo2021Dataset(str(tree), trials=["LEVELGROUND_*"], exclude=["AB07/*"])
    assert {t.trial for t in ds.load()} == {"levelground_ccw_normal_01_01"}
    with pytest.raises(FileNotFoundError):
        Camargo2021Dataset(str(tree), trials=["nothing_*"]).load()


def test_config_entry_instantiates(tree):
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from gaitexp.schemas import register_all

    register_all()
    conf = Path(__file__).resolve().parents[1] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base=None):
        cfg = compose(overrides=["+dataset=camargo2021", f"dataset.root={tree}", "dataset.subjects=[AB06]",
                                 "dataset.ambulation=[treadmill]"])
    ds = instantiate(cfg.dataset)
    assert isinstance(ds, Camargo2021Dataset)
    assert {t.trial for t in ds.load()} == {"treadmill_01_01"}


# robustness on the real dataset's quirks ------------------------------------------------------

def write_old_table_version(path: Path, df) -> None:
    """A MATLAB table whose properties lack versionSavedFrom (older table versions), which
    mat-io cannot convert: it warns and returns the table unconverted."""
    import matio.utils.converters.mattables as mattables
    from matio import save_to_mat

    current = mattables.make_table_props

    def older_props():
        props = current()
        names = [n for n in props.dtype.names if n not in ("versionSavedFrom", "minCompatibleVersion")]
        old = np.empty((1, 1), dtype=[(n, object) for n in names])
        for n in names:
            old[n][0, 0] = props[n][0, 0]
        return old

    mattables.make_table_props = older_props
    try:
        save_to_mat(str(path), {"data": df}, version="v7")
    finally:
        mattables.make_table_props = current


TURN_LABELS = [(0.0, "idle"), (1.0, "stand-walk"), (2.0, "walk"), (4.5, "turn1"), (5.4, "walk"),
               (7.8, "walk-stand"), (9.0, "idle")]


@pytest.fixture(scope="module")
def quirks(tmp_path_factory):
    root = tmp_path_factory.mktemp("camargo_quirks")
    w = write_camargo_trial
    date = "12_01_18"
    w(root, "AB08", date, "levelground", "levelground_ccw_normal_01_01", camargo_tables(seed=11))
    old_ik = root / "AB08" / date / "levelground" / "ik" / "levelground_ccw_normal_01_01.mat"
    write_old_table_version(old_ik, camargo_tables(seed=11)["ik"]["data"])
    # ik only in ik_offset/, with turns and stand <-> walk in the conditions
    tables = camargo_tables(duration_s=10.0, labels=TURN_LABELS, seed=12)
    tables["ik_offset"] = tables.pop("ik")
    w(root, "AB08", date, "levelground", "levelground_cw_normal_01_01", tables)
    # both ik/ and ik_offset/: ik/ is read (ik_offset's hip angles are 5 deg off)
    tables = camargo_tables(seed=13)
    shifted = tables["ik"]["data"].copy()
    shifted[["hip_flexion_r", "hip_flexion_l"]] += 5.0
    tables["ik_offset"] = {"data": shifted}
    w(root, "AB08", date, "ramp", "ramp_1_r_01_01", tables)
    ds = Camargo2021Dataset(str(root), sides=["R", "L"])
    return ds, {t.key: t for t in ds.load()}, old_ik


def test_unconvertible_table_is_reported_as_such(quirks):
    ds, trials, old_ik = quirks
    assert "AB08/levelground_ccw_normal_01_01/R" not in trials
    (entry,) = [s for s in ds.skipped_ if "ccw" in s["file"]]
    assert entry["file"] == str(old_ik)
    problem = entry["problem"]
    assert "table not convertible" in problem and "versionSavedFrom" in problem and str(old_ik) in problem
    assert "no MATLAB table inside" not in problem and "\n" not in problem
    with pytest.raises(TrialError, match="table not convertible"):
        load_mat_tables(old_ik)
    assert len(ds.skipped_) == 1


def test_ik_offset_read_where_ik_is_absent(quirks):
    _, trials, _ = quirks
    tr = trials["AB08/levelground_cw_normal_01_01/R"]
    assert tr.meta["ik_sensor"] == "ik_offset" and tr.meta["file_stem"] == "levelground_cw_normal_01_01"
    s = np.mod(tr.time_s / STRIDE, 1.0)
    np.testing.assert_allclose(tr.thigh_deg, thigh_of_phase(s), atol=0.5)
    both = trials["AB08/ramp_1_r_01_01/R"]
    assert both.meta["ik_sensor"] == "ik"
    np.testing.assert_allclose(both.thigh_deg, thigh_of_phase(np.mod(both.time_s / STRIDE, 1.0)), atol=0.5)


def test_turn_and_stand_walk_strides_excluded_and_counted(quirks):
    ds, trials, _ = quirks
    def strides(tr):
        return [str(tr.mode[i]) for i in tr.heel_strike_idx[:-1]]
    right = trials["AB08/levelground_cw_normal_01_01/R"]
    # right heel strikes every 1.1 s from 1.1 s; turn from 4.5 to 5.4 s, walk-stand from 7.8 s
    assert strides(right) == ["stand-LW", "LW", "LW", "turn", "LW", "LW", "LW-stand", "LW-stand"]
    assert right.repairs["strides_excluded_turn"] == 1
    assert right.repairs["strides_excluded_stand-LW"] == 1 and right.repairs["strides_excluded_LW-stand"] == 2
    expected: dict[str, int] = {}
    for tr in trials.values():
        for label in strides(tr):
            if label not in PAPER_MODES:
                expected[f"strides_excluded_{label}"] = expected.get(f"strides_excluded_{label}", 0) + 1
    assert expected["strides_excluded_turn"] == 3  # the left leg has two strides with turn samples
    assert {k: v for k, v in ds.repairs_.items() if k.startswith("strides_excluded_")} == expected
