"""Walker calibration of the thigh angle (estimator.walker_calibration_strides): offset and gain
recovered from the walker's strides, batch == streaming with labels, NaN and breaks, the C export's per-mode ranges."""
import numpy as np
import pytest

from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.estimators.thigh_calibration import OnlineWalkerCalibration, calibrate_batch, training_ranges
from gaitexp.smoothers.kalman_fused import FusedKalmanSmoother
from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.trials.profiles import build_profiles

from .conftest import tracked_phase


@pytest.fixture(scope="module")
def synthetic():
    from gaitexp.datasets.synthetic import SyntheticDataset

    trials = SyntheticDataset(n_subjects=2, strides_per_mode=8, modes=["LW", "SA"], seed=7).load()
    prof = build_profiles([(t, cycles_from_heel_strikes(t)) for t in trials])
    return trials, prof


def test_offset_and_gain_of_a_walker_are_mapped_back_onto_the_training_range(synthetic):
    trials, prof = synthetic
    ranges = training_ranges(prof)
    trial = next(t for t in trials if (np.asarray(t.mode) == "LW").all())
    t, x, r = trial.time_s, trial.thigh_deg.astype(float), trial.heel_strike_idx
    moved = 7.0 + 1.3 * x  # another mounting (offset) and a larger swing (gain)
    cal = calibrate_batch(t, moved, r, lambda i: ranges["LW"], n_strides=8, prior_strides=0.0, max_gap_s=0.5)
    late = slice(int(r[3]), None)  # from the fourth stride on: three strides of evidence
    raw_err = np.nanmean(np.abs(moved[late] - x[late]))
    cal_err = np.nanmean(np.abs(cal[late] - x[late]))
    assert cal_err < 0.2 * raw_err
    before = slice(0, int(r[1]))  # until the first stride between two heel strikes has ended: the identity
    np.testing.assert_array_equal(cal[before], moved[before])


def test_estimator_batch_equals_streaming_with_labels_nan_and_breaks(synthetic):
    trials, prof = synthetic
    est = PiecewiseSigmoidEstimator(walker_calibration_strides=4, walker_calibration_prior_strides=1.0).fit(prof)
    assert not est.segment_local
    sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(walker_calibration_strides=4),
                             history_cv_prior_strides=4, thigh_history_prior_strides=8).fit(prof)
    for trial in trials[:3]:
        t, labels = trial.time_s.copy(), trial.mode
        x = 3.0 + 1.2 * trial.thigh_deg.astype(float)
        x[50:58] = np.nan
        t[len(t) // 2:] += 2.0  # a recording break empties the calibration in both paths
        resets = trial.heel_strike_idx
        b_est = est.estimate(t, x, resets, labels)
        assert np.any(est.calibrated(t, x, resets, labels) != x)
        b = sm.smooth(t, b_est.s_hat, resets, labels)
        out = tracked_phase(est, sm, t, x, resets, labels)
        np.testing.assert_allclose(out[:, 0], b.s_tilde, atol=1e-9, rtol=0)
        on = est.online(labels[0])
        hs = np.zeros(len(t), bool)
        hs[resets] = True
        s_on = np.array([on.update(float(t[i]), float(x[i]), bool(hs[i]), labels[i])[0] for i in range(len(t))])
        np.testing.assert_allclose(s_on, b_est.s_hat, atol=1e-9, rtol=0, equal_nan=True)


def test_online_calibration_equals_batch_on_a_stream_with_a_break():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.005, 0.012, 1500))
    t[700:] += 1.0
    x = 5.0 + 30.0 * np.sin(2 * np.pi * t / 1.1) + rng.normal(0, 0.5, len(t))
    x[200:205] = np.nan
    resets = np.union1d(np.flatnonzero(np.diff(t % 1.1) < 0) + 1, [700])
    ref = (-20.0, 25.0)
    b = calibrate_batch(t, x, resets, lambda i: ref, 8, 2.0, 0.5)
    on = OnlineWalkerCalibration(8, 2.0, 0.5)
    hs = np.zeros(len(t), bool)
    hs[resets] = True
    s = np.array([on.update(float(t[i]), float(x[i]), bool(hs[i]), ref) for i in range(len(t))])
    np.testing.assert_allclose(s, b, atol=0, rtol=0, equal_nan=True)


def test_invalid_calibration_settings_are_named():
    with pytest.raises(ValueError, match="walker_calibration_strides"):
        PiecewiseSigmoidEstimator(walker_calibration_strides=-1)


def test_c_export_resolves_the_training_range_of_every_mode_as_the_online_estimator():
    """The C tables give each mode index the ``ref`` OnlinePiecewiseSigmoid passes (its model key's
    range; unknown labels and model_by=global: the global one's); a file without ranges is named."""
    from gaitexp.export.c_spec import ExportError, _walker_calibration

    settings = {"walker_calibration_strides": 8, "walker_calibration_prior_strides": 4.0, "max_gap_s": 0.5}
    models = {"*": {}, "LW": {}, "SA": {}}
    doc = {"name": "piecewise_sigmoid", "settings": settings, "models": models,
           "thigh_range_deg": {"*": [-10.0, 30.0], "LW": [-20.0, 25.0]}}  # SA: no range (no thigh cycles)
    modes = ["*", "LW", "RD", "SA"]  # RD: a label without a model of its own
    cal = _walker_calibration(doc, modes, by_mode=True)
    assert cal["range_deg"] == [[-10.0, 30.0], [-20.0, 25.0], [-10.0, 30.0], [0.0, 0.0]]
    assert cal["has_range"] == [True, True, True, False]
    assert (cal["n_strides"], cal["prior_strides"], cal["min_samples"]) == (8, 4.0, 10)
    glob = _walker_calibration(doc, modes, by_mode=False)
    assert glob["range_deg"] == [[-10.0, 30.0]] * 4 and all(glob["has_range"])
    assert _walker_calibration({**doc, "settings": {**settings, "walker_calibration_strides": 0}}, modes, True) is None
    old = {k: v for k, v in doc.items() if k != "thigh_range_deg"}
    with pytest.raises(ExportError, match=r"^estimator piecewise_sigmoid: walker_calibration_strides > 0 but the fold-model "
                                          r"file has no thigh_range_deg"):
        _walker_calibration(old, modes, True)
