"""Time-based estimator: hand-computed phases, stride history rules, batch == streaming."""
import numpy as np
import pytest

from gaitexp.estimators.time_based import StrideHistory, TimeBasedEstimator, stream_breaks
from gaitexp.trials.profiles import ModeProfile


def prof(mode, T):
    return ModeProfile(mode=mode, phase=np.linspace(0, 1, 11), curves={}, duration_s=np.array([T]))


def fitted(**kw):
    return TimeBasedEstimator(**kw).fit({"*": prof("*", 1.0), "LW": prof("LW", 1.0), "SD": prof("SD", 0.8)})


def test_hand_computed_phase_uses_prior_then_previous_strides():
    t = np.arange(0, 4.0, 0.1)
    # heel strikes at 0.0, 1.2, 2.2, 3.4 (strides 1.2, 1.0, 1.2)
    resets = np.array([0, 12, 22, 34])
    r = fitted(n_strides=2, normalise_by_mode=False).estimate(t, np.zeros_like(t), resets, np.full(len(t), "LW"))
    # the recording's first segment is never a complete stride (it may start mid-stride)
    assert r.s_hat[5] == pytest.approx(0.5)  # prior 1.0 s
    assert r.s_hat[11] == pytest.approx(min(1.1, 0.999))  # clipped below 1
    assert r.s_hat[17] == pytest.approx(0.5)  # still the prior
    assert r.s_hat[27] == pytest.approx(0.5 / 1.0)  # history [1.0]
    assert r.s_hat[36] == pytest.approx(0.2 / 1.1)  # history [1.0, 1.2]


def test_mode_normalised_history_scales_the_prior():
    h = StrideHistory({"LW": 1.0, "SD": 0.8, "*": 1.0}, n_strides=3, normalise_by_mode=True)
    assert h.push(1.1, "LW", 1.0)
    assert h.predict("SD") == pytest.approx(0.88)
    assert not h.push(2.5, "LW", 1.1)  # a missed heel strike (double stride) is skipped
    assert h.predict("LW") == pytest.approx(1.1)


def test_breaks_clear_the_history():
    t = np.concatenate([np.arange(0, 3.0, 0.1), np.arange(0, 3.0, 0.1)])
    assert np.flatnonzero(stream_breaks(t, 0.5)).tolist() == [0, 30]
    resets = np.array([0, 5, 20, 30, 35, 50])  # strides of 1.5 s in both trials, prior 1.0
    r = fitted(n_strides=3).estimate(t, np.zeros_like(t), resets, np.full(len(t), "LW"))
    assert r.s_hat[25] == pytest.approx(0.5 / 1.5)
    assert r.s_hat[40] == pytest.approx(0.5)  # second trial restarts from the prior


def test_batch_equals_streaming():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.004, 0.012, 3000))
    t[1500:] -= t[1500] - 0.001  # a second recording starting again near 0
    resets = np.sort(rng.choice(np.arange(1, 3000), 30, replace=False))
    labels = np.where(np.arange(3000) < 900, "LW", "SD").astype(object)
    est = fitted()
    b = est.estimate(t, np.zeros_like(t), resets, labels)
    on = est.online()
    hs = np.zeros(3000, bool)
    hs[resets] = True
    s = np.array([on.update(ti, 0.0, h, m)[0] for ti, h, m in zip(t, hs, labels)])
    np.testing.assert_allclose(s, b.s_hat, atol=1e-12)
    assert b.s_hat.min() >= 0 and b.s_hat.max() < 1


def test_piece_before_the_first_heel_strike_is_not_a_stride():
    t = np.arange(0, 4.0, 0.1)
    resets = np.array([0, 4, 16, 28])  # recording starts 0.4 s before the first heel strike; strides 1.2 s
    r = fitted(n_strides=3, normalise_by_mode=False).estimate(t, np.zeros_like(t), resets, np.full(len(t), "LW"))
    assert r.s_hat[10] == pytest.approx(0.6)  # first stride: prior 1.0 s, not the 0.4 s partial
    assert r.s_hat[22] == pytest.approx(0.6 / 1.2)
