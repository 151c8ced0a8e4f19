"""Job-level behaviour: a trial the segmenter cannot handle is reported and skipped, not fatal."""
import numpy as np
import pandas as pd
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from gaitexp.entry.app import conf_dir
from gaitexp.engine.prepared import prepare
from gaitexp.schemas import register_all
from gaitexp.segmentation.base import Segmenter
from gaitexp.trials.trial import Trial, TrialError
from gaitexp.datasets.testing import gait_frame


class _Picky(Segmenter):
    def detect(self, trial):
        if trial.trial == "bad":
            raise TrialError(f"{trial.trial}: column foot_acc_up_mps2: missing")
        return trial.heel_strike_idx


def test_segmentation_error_skips_only_that_trial():
    good = Trial(gait_frame(seed=1), subject="S1", trial="good")
    bad = Trial(gait_frame(seed=2), subject="S1", trial="bad")
    prepared, summary = prepare([good, bad], _Picky(), ["LW"])
    assert [p.trial.trial for p in prepared] == ["good"]
    assert summary["segmentation_skipped"][0]["problem"].startswith("segmentation: bad: column foot_acc_up_mps2")
    assert np.isfinite(prepared[0].truth.s_true).any()


def test_run_job_in_process_is_deterministic():
    from gaitexp.engine.job import run_job

    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["dataset.n_subjects=2", "dataset.strides_per_mode=5", "dataset.modes=[LW,SA]"])
    GlobalHydra.instance().clear()
    a, b = run_job(cfg), run_job(cfg)
    assert a.metrics.equals(b.metrics)
    assert set(a.metrics["mode"]) >= {"LW", "SA", "all"}


def test_trial_converts_columns_without_changing_the_callers_frame():
    frame = gait_frame(seed=3)
    frame["heel_strike"] = frame["heel_strike"].astype(int)  # a lab export's 0/1 flags
    frame["mode"] = frame["mode"].astype(object)
    before = frame.copy()
    trial = Trial(frame, subject="S1", trial="t")
    assert trial.data["heel_strike"].dtype == bool and trial.data is not frame
    assert (trial.heel_strike_idx == np.flatnonzero(before["heel_strike"].to_numpy() != 0)).all()
    assert frame.equals(before)  # the caller's columns keep their dtypes and values
    shifted = frame.set_axis(frame.index + 100)  # any index: the trial's rows are numbered 0..n-1
    assert Trial(shifted, subject="S1", trial="t").data.index.equals(trial.data.index)


def test_concat_block_mode_column_matches_each_trials_labels():
    from gaitexp.engine.folds import concat_block

    a, b = Trial(gait_frame(seed=4), subject="S1", trial="a"), Trial(gait_frame(seed=5), subject="S2", trial="b")
    b.data["mode"] = np.where(np.arange(len(b)) < len(b) // 2, "RA", "LW")  # another label set, str dtype
    prepared, _ = prepare([a, b], _Picky(), ["LW", "RA"])
    block = concat_block(prepared)
    assert isinstance(block["mode"], pd.Categorical) and block["mode"].codes.dtype == np.int8  # 1 B per sample
    assert list(block["mode"]) == list(a.mode) + list(b.mode)
    first_seen = list(dict.fromkeys(list(a.mode) + list(b.mode)))
    assert list(block["mode"].categories) == first_seen  # as label_column orders the traces' labels


def test_concat_block_keeps_non_str_mode_labels_as_they_are():
    from gaitexp.engine.folds import concat_block

    a = Trial(gait_frame(seed=4), subject="S1", trial="a")
    a.data["mode"] = np.where(np.arange(len(a)) < len(a) // 2, 1, 2)  # integer labels: models are keyed by them
    prepared, _ = prepare([a], _Picky(), [1, 2])
    block = concat_block(prepared)
    assert block["mode"].dtype == object and set(block["mode"]) == {1, 2}


def test_run_starts_marks_the_first_sample_of_every_run():
    from gaitexp.trials.label_columns import run_starts

    assert run_starts(np.array([], dtype=np.int8)).tolist() == []
    assert run_starts(np.array([3, 3, 1, 1, 1, 3])).tolist() == [0, 2, 5]
    assert run_starts(np.array(["LW", "LW", "RA", "LW"], dtype=object)).tolist() == [0, 2, 3]
