"""reset_anchor=thigh_max restarts with the mode label of the stride that holds the thigh maximum
(MaxLabel streamed, max_labels in batch): both agree, and the tracker equals the batch path."""
import math

import numpy as np
import pytest

from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.trials.profiles import build_profiles
from gaitexp.segmentation import ThighSegmenter
from gaitexp.smoothers.base import MaxLabel, max_labels
from gaitexp.smoothers.kalman import KalmanSmoother
from gaitexp.smoothers.kalman_adaptive import AdaptiveKalmanSmoother
from gaitexp.smoothers.kalman_fused import FusedKalmanSmoother
from gaitexp.streaming import PhaseTracker

MODES = ["LW", "SA", "RD"]


@pytest.fixture(scope="module")
def fitted():
    from gaitexp.datasets.synthetic import SyntheticDataset

    trials = SyntheticDataset(n_subjects=1, strides_per_mode=5, modes=MODES, seed=3).load()
    prof = build_profiles([(t, cycles_from_heel_strikes(t)) for t in trials])
    return prof, PiecewiseSigmoidEstimator().fit(prof)


def test_max_label_streamed_equals_batch_rule():
    rng = np.random.default_rng(0)
    n = 400
    t = np.cumsum(rng.uniform(0.004, 0.006, n))
    labels = np.array([MODES[k] for k in np.cumsum(rng.random(n) < 0.03) % 3], dtype=object)
    starts = np.unique(np.r_[0, rng.choice(np.arange(1, n), 25, replace=False)])
    since = np.full(n, np.nan)
    since[starts] = rng.uniform(0.0, 0.4, len(starts))
    since[starts[::5]] = np.nan  # no thigh maximum: the label at the restart
    ml, streamed = MaxLabel(labels[0]), []
    for i in range(n):
        ml.step(float(t[i]), labels[i])
        if i in set(starts.tolist()):
            streamed.append(ml.at(float(t[i]), float(since[i])))
            ml.restarted()
    batch = max_labels(t, starts, since, labels)
    assert streamed == batch
    assert any(b != labels[a] for a, b in zip(starts, batch))  # the rule changed some labels
    assert max_labels(t, starts, since, None) == [None] * len(starts)


def test_restart_label_is_the_one_at_the_thigh_maximum():
    t = np.arange(10) * 0.1
    labels = np.array(["LW"] * 5 + ["SA"] * 5, dtype=object)  # the new stride's label from sample 5 (0.5 s)
    since = np.full(10, np.nan)
    since[7] = 0.3  # maximum at 0.4 s (LW), reported at 0.7 s (SA)
    since[9] = 0.1  # maximum at 0.8 s: SA
    assert max_labels(t, np.array([0, 7]), since, labels) == ["LW", "LW"]
    assert max_labels(t, np.array([0, 6, 7]), since, labels) == ["LW", "SA", "SA"]  # change before the last restart
    assert max_labels(t, np.array([0, 9]), since, labels) == ["LW", "SA"]
    since[7] = 0.2  # maximum at the change sample itself: its label
    assert max_labels(t, np.array([0, 7]), since, labels) == ["LW", "SA"]


def test_tracker_equals_batch_with_labels_changing_at_the_heel_strikes(fitted):
    """Labels switch at the recorded heel strikes, between the thigh maximum and the trigger."""
    from gaitexp.datasets.testing import gait_frame
    from gaitexp.trials.trial import Trial

    prof, est = fitted
    tr = Trial(data=gait_frame(duration_s=8, rate_hz=100.0, stride_s=1.05), subject="S", trial="t")
    stride = np.searchsorted(tr.heel_strike_idx, np.arange(len(tr.time_s)), side="right")
    labels = np.array([MODES[k % 3] for k in stride], dtype=object)
    lagged = dict(wrap=True, reset_lag=True, reset_anchor="thigh_max")
    seg = ThighSegmenter()
    idx = seg.detect(tr)
    lag, since = np.zeros(len(tr.time_s)), np.full(len(tr.time_s), np.nan)
    lag[idx], since[idx] = seg.lag_s_, seg.since_max_s_
    resets = np.unique(np.r_[0, idx])
    assert any(b != labels[a] for a, b in zip(resets, max_labels(tr.time_s, resets, since, labels)))
    b_est = est.estimate(tr.time_s, tr.thigh_deg, resets, labels)
    for sm in (KalmanSmoother(**lagged), AdaptiveKalmanSmoother(**lagged),
               FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(), sigma_time0=0.06, **lagged)):
        sm.fit(prof)
        b_sm = sm.smooth(tr.time_s, b_est.s_hat, resets, labels, reset_lag_s=lag, reset_since_max_s=since)
        tracker = PhaseTracker(est, sm, trigger=seg.online(tr.rate_hz))
        out = np.array([tracker.update(float(tr.time_s[i]), float(tr.thigh_deg[i]), mode=labels[i])
                        for i in range(len(tr.time_s))])
        assert np.array_equal(np.flatnonzero(out[1:, 4]) + 1, idx[idx > 0])
        assert np.allclose(out[:, 1], b_sm.s_tilde, atol=1e-9, rtol=0), type(sm).__name__
        assert not math.isnan(out[-1, 1])
