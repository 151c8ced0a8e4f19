"""dataset=camargo2021 on a fixture tree in the dataset's real layout (MATLAB tables via mat-io)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitexp.cycles import cycles_from_heel_strikes
from gaitexp.datasets.camargo2021 import Camargo2021Dataset, map_label, ramp_resets, stride_modes
from gaitexp.datasets.testing import camargo_tables, thigh_of_phase, write_camargo_trial, write_subject_info
from gaitexp.segmentation import FootAccSegmenter, ThighSegmenter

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
    assert map_label("RampDescent-Walk") == "RD-LW" and map_label("stand-walk") == "transition"
    assert map_label("turn1") == "unknown" and map_label("turn1", {"turn1": "LW"}) == "LW"
    modes = np.array(["LW"] * 5 + ["RA"] * 5 + ["stand"] * 5, dtype=object)
    assert stride_modes(modes, np.array([0, 7, 12])).tolist() == ["LW-RA"] * 7 + ["transition"] * 5 + ["stand"] * 3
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
