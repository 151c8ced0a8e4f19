"""Nested subject-wise tuning (gaitexp.tuning.nested_cv) and kalman_fused's per-mode scales."""
import numpy as np
import pytest

from gaitexp.control.virtual_constraints import VirtualConstraints
from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.datasets.base import Dataset
from gaitexp.datasets.synthetic import SyntheticDataset
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.evaluation.protocols import LeaveOneSubjectOut
from gaitexp.engine.stages import Stages
from gaitexp.engine.job import evaluate_stages
from gaitexp.plant.none import NoPlant
from gaitexp.trials.profiles import build_profiles
from gaitexp.segmentation.events import EventSegmenter
from gaitexp.smoothers.kalman_fused import FusedKalmanSmoother
from gaitexp.tuning import nested_cv as N

from .conftest import tracked_phase

SYN = ["dataset=synthetic", "dataset.n_subjects=3", "dataset.strides_per_mode=5", "dataset.modes=[LW,SD]", "+experiment=best"]
GRID = {"thigh_noise_scale": [1.0, 4.0], "time_noise_scale": [0.5, 3.0]}


@pytest.fixture(scope="module")
def synthetic():
    trials = SyntheticDataset(n_subjects=2, strides_per_mode=6, modes=["LW", "SD"], seed=5).load()
    return trials, build_profiles([(t, cycles_from_heel_strikes(t)) for t in trials])


def test_mode_scales_change_only_their_modes_row(synthetic):
    _, prof = synthetic
    base = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator()).fit(prof)
    sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(),
                             mode_scales={"SD": {"thigh_noise_scale": 0.5, "time_noise_scale": 6.0}}).fit(prof)
    sd, lw = sm.noise_row("SD"), sm.noise_row("LW")
    np.testing.assert_array_equal(sm.thigh_sigma_[lw], base.thigh_sigma_[lw])
    np.testing.assert_allclose(sm.thigh_sigma_[sd], np.clip(0.5 * sm.thigh_raw_[sd], sm.sigma_thigh_min, sm.sigma_thigh_max))
    assert not np.allclose(sm.thigh_sigma_[sd], base.thigh_sigma_[sd])
    assert sm.time_slope_[sd] == pytest.approx(6.0 * sm.duration_cv_[sd])
    assert sm.time_slope_[lw] == pytest.approx(base.time_noise_scale * sm.duration_cv_[lw])
    with pytest.raises(ValueError, match="mode_scales.SD: unknown key"):
        FusedKalmanSmoother(mode_scales={"SD": {"gate": 2.0}})


def test_with_scales_equals_a_fresh_fit_with_those_settings(synthetic):
    trials, prof = synthetic
    settings = {"thigh_noise_scale": 3.0, "gate": 2.0, "mode_scales": {"LW": {"time_noise_scale": 0.2}}}
    a = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator()).fit(prof).with_scales(**settings)
    b = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(), **settings).fit(prof)
    np.testing.assert_array_equal(a.thigh_sigma_, b.thigh_sigma_)
    np.testing.assert_array_equal(a.time_slope_, b.time_slope_)
    t = trials[0]
    s_hat = PiecewiseSigmoidEstimator().fit(prof).estimate(t.time_s, t.thigh_deg, t.heel_strike_idx, t.mode).s_hat
    np.testing.assert_array_equal(a.smooth(t.time_s, s_hat, t.heel_strike_idx, t.mode).s_tilde,
                                  b.smooth(t.time_s, s_hat, t.heel_strike_idx, t.mode).s_tilde)
    with pytest.raises(ValueError, match="smooth_bins"):
        a.with_scales(smooth_bins=3)


def test_batch_equals_streaming_with_mode_scales(synthetic):
    trials, prof = synthetic
    est = PiecewiseSigmoidEstimator().fit(prof)
    sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(),
                             mode_scales={"SD": {"thigh_noise_scale": 8.0, "time_noise_scale": 0.3}}).fit(prof)
    for trial in trials[:2]:
        t, x, labels, resets = trial.time_s, trial.thigh_deg.astype(float), trial.mode, trial.heel_strike_idx
        b = sm.smooth(t, est.estimate(t, x, resets, labels).s_hat, resets, labels)
        out = tracked_phase(est, sm, t, x, resets, labels)
        np.testing.assert_allclose(out[:, 0], b.s_tilde, atol=1e-9, rtol=0)


@pytest.fixture(scope="module")
def nested():
    return N.nested_cv(SYN, GRID, per_mode=True)


def test_nested_cv_reports_outer_inner_and_choices_per_fold(nested):
    r = nested
    assert [f["held_out"] for f in r["folds"]] == ["SYN01", "SYN02", "SYN03"]
    for f in r["folds"]:
        assert set(f["settings"]["mode_scales"]) == {"LW", "SD"}
        for scales in f["settings"]["mode_scales"].values():
            assert scales["thigh_noise_scale"] in GRID["thigh_noise_scale"]
            assert scales["time_noise_scale"] in GRID["time_noise_scale"]
        assert f["outer_over_inner"] == pytest.approx(f["outer_rmse"] / f["inner_rmse"])
        assert f["outer_over_seen"] == pytest.approx(f["outer_rmse"] / f["seen_rmse"])
    # pooled: the chosen points' inner errors and the all-subject choice's errors on the held-out subjects
    assert min(f["inner_rmse"] for f in r["folds"]) <= r["inner_rmse_pooled"] <= max(f["inner_rmse"] for f in r["folds"])
    assert min(f["seen_rmse"] for f in r["folds"]) <= r["seen_rmse_pooled"] <= max(f["seen_rmse"] for f in r["folds"])
    assert set(r["spread"]) == {f"{m}.{k}" for m in ("LW", "SD") for k in GRID}
    # inner folds (2 subjects each) + outer training sets (the final choice's LOSO reuses them)
    assert r["n_training_sets_fitted"] == 3 + 3
    assert "nested loso" in N.to_markdown(r).lower()


def test_outer_score_is_the_jobs_score_of_the_chosen_values_on_the_held_out_subject(nested):
    """The outer score is what a LOSO job with the fold's chosen values measures on that subject."""
    from hydra.utils import instantiate

    from gaitexp.entry.api import compose

    cfg = compose(SYN)
    base = cfg.smoother  # the bundle's other settings (e.g. the walker's own noise) stay
    trials = SyntheticDataset(n_subjects=3, strides_per_mode=5, modes=["LW", "SD"], seed=0).load()
    for f in nested["folds"]:
        sm = instantiate(base, **{"mode_scales": {}, **f["settings"]})
        stages = Stages(instantiate(cfg.estimator), sm, VirtualConstraints(), NoPlant())
        r = evaluate_stages(stages, trials, LeaveOneSubjectOut(), EventSegmenter(), Dataset(modes=["LW", "SD"]))
        m = r.metrics
        row = m[(m["signal"] == "s_tilde") & (m["metric"] == "RMSE") & (m["subject"] == f["held_out"]) & (m["mode"] == "all")]
        assert row["value"].iloc[0] == pytest.approx(f["outer_rmse"], rel=1e-9)


def test_grid_parsing_and_wrong_smoother_are_one_line_errors():
    assert N.parse_grid(["a=1,2", "b=3"]) == {"a": [1.0, 2.0], "b": [3.0]}
    with pytest.raises(SystemExit, match="name=v1"):
        N.parse_grid(["a"])
    with pytest.raises(SystemExit, match="kalman_fused"):
        N.nested_cv(["dataset=synthetic", "smoother=kalman"], GRID, per_mode=False)


@pytest.mark.parametrize("walker", [{"history_cv_prior_strides": 2.0}, {"thigh_history_prior_strides": 2.0},
                                    {"history_cv_prior_strides": 4.0, "thigh_history_prior_strides": 1.0}])
def test_batch_equals_streaming_with_the_walkers_own_stride_noise(synthetic, walker):
    """history_cv_prior_strides > 0: the stride-time noise slope of each stride from the recent
    strides' cv (blended with the training cv); thigh_history_prior_strides > 0: sigma_thigh
    scaled by the recent strides' thigh-phase error; the same in batch and streaming."""
    trials, prof = synthetic
    est = PiecewiseSigmoidEstimator().fit(prof)
    sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(), **walker).fit(prof)
    off = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator()).fit(prof)
    for trial in trials[:2]:
        t, x, labels, resets = trial.time_s, trial.thigh_deg.astype(float), trial.mode, trial.heel_strike_idx
        s_hat = est.estimate(t, x, resets, labels).s_hat
        b = sm.smooth(t, s_hat, resets, labels)
        assert not np.allclose(b.s_tilde, off.smooth(t, s_hat, resets, labels).s_tilde)
        out = tracked_phase(est, sm, t, x, resets, labels)
        np.testing.assert_allclose(out[:, 0], b.s_tilde, atol=1e-9, rtol=0)
        np.testing.assert_allclose(out[:, 1], b.rate_per_s, atol=1e-9, rtol=0)


def test_blended_cv_weights_the_training_cv_as_prior_strides():
    from gaitexp.smoothers.kalman_fused import blended_cv

    assert blended_cv(0.05, [1.0], 4.0) == 0.05  # one stride: no spread yet
    recent = [0.9, 1.1, 1.0]
    cv_h = np.std(recent, ddof=1) / np.mean(recent)
    assert blended_cv(0.05, recent, 0.0) == pytest.approx(cv_h)
    assert blended_cv(0.05, recent, 2.0) == pytest.approx(np.sqrt((2 * cv_h**2 + 2 * 0.05**2) / 4))


def test_thigh_reliability_factor_from_a_finished_strides_error(synthetic):
    from gaitexp.smoothers.kalman_fused import ThighReliability

    _, prof = synthetic
    sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(), thigh_history_prior_strides=2.0).fit(prof)
    row = sm.noise_row("LW")
    tau = np.linspace(0.0, 0.99, 100)
    s_hat = tau / 1.0 + 0.05  # 5 % off everywhere
    sums = (100, float(s_hat @ s_hat), float(s_hat @ tau), float(tau @ tau))
    assert sm.stride_ratio(sums, 1.0, row) == pytest.approx(0.05**2 / sm.thigh_ref_[row])
    rel = ThighReliability(2.0, 8)
    assert rel.factor() == 1.0
    rel.push(4.0)
    assert rel.factor() == pytest.approx(np.sqrt((4.0 + 2.0) / 3.0))
    assert not ThighReliability(0.0, 8).on
