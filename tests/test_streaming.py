"""Streaming path: PhaseTracker == batch path to ~1e-9, O(1) state, any finite stream stays sane."""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitexp.control.pd import VirtualConstraintPD
from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.trials.profiles import build_profiles
from gaitexp.smoothers.kalman import KalmanSmoother
from gaitexp.smoothers.none import NoSmoother
from gaitexp.segmentation import FootAccSegmenter
from gaitexp.streaming import PhaseTracker


def foot_trigger(**kw):
    return FootAccSegmenter(**kw).online()


@pytest.fixture(scope="module")
def fitted():
    from gaitexp.datasets.synthetic import SyntheticDataset

    trials = SyntheticDataset(n_subjects=1, strides_per_mode=5, modes=["LW", "SA", "RD"], seed=3).load()
    prof = build_profiles([(t, cycles_from_heel_strikes(t)) for t in trials])
    est = PiecewiseSigmoidEstimator().fit(prof)
    ctl = VirtualConstraintPD().fit(prof)
    return trials, prof, est, ctl


@pytest.mark.parametrize("smoother_cls", [KalmanSmoother, NoSmoother])
def test_streaming_equals_batch(fitted, smoother_cls):
    trials, prof, est, ctl = fitted
    sm = smoother_cls().fit(prof)
    for trial in trials[:3]:
        t, x, labels = trial.time_s, trial.thigh_deg, trial.mode
        resets = trial.heel_strike_idx
        b_est = est.estimate(t, x, resets, labels)
        b_sm = sm.smooth(t, b_est.s_hat, resets, labels)
        b_knee = ctl.desired("knee_deg", b_sm.s_tilde, labels)
        tracker = PhaseTracker(est, sm, ctl)
        hs = np.zeros(len(t), dtype=bool)
        hs[resets] = True
        out = np.empty((len(t), 5))
        for i in range(len(t)):
            ph = tracker.update(float(t[i]), float(x[i]), heel_strike=bool(hs[i]), mode=labels[i])
            tracker.step(float(t[i]), 0.0, 0.0)
            out[i] = (ph.s_hat, ph.s_tilde, ph.rate_per_s, ph.stage, tracker.ctl.desired_deg[0])
        assert np.allclose(out[:, 0], b_est.s_hat, atol=1e-9, rtol=0)
        assert np.allclose(out[:, 1], b_sm.s_tilde, atol=1e-9, rtol=0)
        assert np.allclose(out[:, 2], b_sm.rate_per_s, atol=1e-9, rtol=0)
        assert np.array_equal(out[:, 3], b_est.stage)
        assert np.allclose(out[:, 4], b_knee, atol=1e-9, rtol=0)


def test_controller_step_is_the_pd_law_on_the_streamed_phase(fitted):
    _, prof, est, ctl = fitted
    tracker = PhaseTracker(est, KalmanSmoother().fit(prof), ctl, mode="LW")
    ph = tracker.update(0.0, 10.0)
    i_k, _ = tracker.step(0.0, 12.0, 0.0)
    g = ctl.gains["knee"]
    a_d = float(ctl.desired("knee_deg", [ph.s_tilde], ["LW"])[0])
    a_d_dot = float(ctl.desired_rate("knee_deg", [ph.s_tilde], [ph.rate_per_s], ["LW"])[0])
    exp = np.clip(g.kp_a_per_deg * (a_d - 12.0) + g.kd_a_s_per_deg * a_d_dot, -g.current_limit_a, g.current_limit_a)
    assert i_k == pytest.approx(exp, abs=1e-9)


def test_state_does_not_grow(fitted):
    """O(1) memory: the trackers hold the same attributes with scalar values after any stream."""
    _, prof, est, ctl = fitted
    tracker = PhaseTracker(est, KalmanSmoother().fit(prof), ctl, trigger=foot_trigger())

    def sizes():
        objs = (tracker.est, tracker.sm, tracker.ctl, tracker.trigger)
        return [sorted((k, type(v).__name__, len(v) if isinstance(v, (list, tuple, dict)) else 0)
                       for k, v in getattr(o, "__dict__", {}).items()) for o in objs]

    rng = np.random.default_rng(0)
    for i in range(200):
        tracker.update(i * 0.01, float(rng.normal(0, 20)), foot_acc_up_mps2=float(rng.normal(10, 5)))
        tracker.step(i * 0.01, 1.0, 1.0)
    before = sizes()
    for i in range(200, 5000):
        tracker.update(i * 0.01, float(rng.normal(0, 20)), foot_acc_up_mps2=float(rng.normal(10, 5)))
        tracker.step(i * 0.01, 1.0, 1.0)
    assert sizes() == before


def test_non_increasing_timestamps_are_ignored(fitted):
    _, prof, est, ctl = fitted
    tracker = PhaseTracker(est, KalmanSmoother().fit(prof), ctl, mode="LW")
    a = tracker.update(0.00, 10.0)
    b = tracker.update(0.01, 9.0)
    assert tracker.update(0.01, 30.0) is b and tracker.update(0.005, 30.0) is b
    assert tracker.n_ignored == 2 and a is not b


def test_foot_acc_trigger_fires_on_gated_rising_crossings():
    trig = foot_trigger(threshold_mps2=15.0, refractory_s=0.4, gate="thigh_level", gate_frac=0.5)
    t = np.arange(0.0, 5.0, 0.01)
    thigh = 20.0 * np.cos(2 * np.pi * t)  # flexed (max) at t = 0, 1, 2, ...
    acc = np.full_like(t, 9.8)
    for k in range(1, 5):
        acc[(t >= k + 0.02) & (t < k + 0.05)] = 30.0  # heel strike: thigh flexed -> accepted
        acc[(t >= k + 0.5) & (t < k + 0.53)] = 30.0  # toe-off-like impact: thigh extended -> rejected
    fired = [float(t[i]) for i in range(len(t)) if trig.update(float(t[i]), float(thigh[i]), float(acc[i]))]
    assert fired == pytest.approx([1.02, 2.02, 3.02, 4.02])
    assert not trig.update(4.3, 20.0, 40.0)  # refractory
    assert not trig.update(4.31, 20.0, math.nan)
    # a slow late-swing hump above the threshold (2 m/s^2 per 10 ms = 200 m/s^3) is not an impact
    slow = foot_trigger(threshold_mps2=15.0, min_jerk_mps3=300.0, gate="thigh_level")
    hump = [slow.update(k * 0.01, 20.0 - 40.0 * (k % 2), 9.8) for k in range(10)]  # thigh range seen
    hump += [slow.update(0.1 + k * 0.01, 19.0, 9.8 + 2.0 * k) for k in range(12)]
    assert not any(hump)
    assert foot_trigger(threshold_mps2=15.0, gate="thigh_level").update(0.0, 1.0, 20.0) is False  # no thigh range yet


def test_tracker_with_a_trigger_equals_batch_on_its_detections(fitted):
    """segmentation twin as the trigger: the tracker's heel strikes are detect()'s and its phases
    the batch path's (wrap + restart at the trigger's latency / the thigh maximum included)."""
    from gaitexp.datasets.testing import gait_frame
    from gaitexp.segmentation import ThighSegmenter
    from gaitexp.smoothers.kalman_adaptive import AdaptiveKalmanSmoother
    from gaitexp.smoothers.kalman_fused import FusedKalmanSmoother
    from gaitexp.trials.trial import Trial

    _, prof, est, _ = fitted
    tr = Trial(data=gait_frame(duration_s=8, rate_hz=100.0, stride_s=1.05), subject="S", trial="t")
    lagged = dict(wrap=True, reset_lag=True, reset_anchor="thigh_max")
    fused = dict(thigh_estimator=PiecewiseSigmoidEstimator(), sigma_time0=0.06, **lagged)
    # the mid-stride anchor (a thigh-trigger restart's second timing correction), also with a table row per segment
    smoothers = [KalmanSmoother(**lagged), AdaptiveKalmanSmoother(**lagged), FusedKalmanSmoother(**fused),
                 FusedKalmanSmoother(mid_stride_anchor="thigh_min", **fused),
                 FusedKalmanSmoother(mid_stride_anchor="thigh_min", mid_stride_anchor_gain=0.7,
                                     thigh_history_prior_strides=4.0, **fused)]
    for seg in (FootAccSegmenter(latency_s=0.02), ThighSegmenter(), ThighSegmenter(min_stride_phase=0.6, delay_s=0.0)):
        phases = []
        idx = seg.detect(tr)
        lag, since = np.zeros(len(tr.time_s)), np.full(len(tr.time_s), np.nan)
        lag[idx] = seg.lag_s_
        if getattr(seg, "since_max_s_", None) is not None:
            since[idx] = seg.since_max_s_
        resets = np.unique(np.r_[0, idx])
        b_est = est.estimate(tr.time_s, tr.thigh_deg, resets)
        for sm in smoothers:
            sm.fit(prof)
            b_sm = sm.smooth(tr.time_s, b_est.s_hat, resets, reset_lag_s=lag, reset_since_max_s=since)
            tracker = PhaseTracker(est, sm, trigger=seg.online(tr.rate_hz), mode="*")
            acc = tr.column("foot_acc_up_mps2")
            out = np.array([tracker.update(float(tr.time_s[i]), float(tr.thigh_deg[i]), foot_acc_up_mps2=float(acc[i]))
                            for i in range(len(tr.time_s))])
            assert np.array_equal(np.flatnonzero(out[1:, 4]) + 1, idx[idx > 0])
            assert np.allclose(out[:, 1], b_sm.s_tilde, atol=1e-9, rtol=0), type(sm).__name__
            assert np.allclose(out[:, 2], b_sm.rate_per_s, atol=1e-9, rtol=0)
            assert np.all((out[:, 1] >= 0.0) & (out[:, 1] < 1.0))
            phases.append(out[:, 1])
        moved = np.max(np.abs(phases[3] - phases[2]))  # the anchor acts on thigh-maximum restarts only
        assert (moved > 1e-3) if isinstance(seg, ThighSegmenter) else (moved == 0.0), (type(seg).__name__, moved)


SAMPLE = st.tuples(
    st.floats(allow_nan=False, allow_infinity=False, width=64),  # thigh angle, any finite value
    st.floats(min_value=1e-4, max_value=0.2),  # time step
    st.booleans(),  # heel-strike flag
    st.floats(min_value=-100.0, max_value=100.0),  # foot acceleration (trigger input)
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    stream=st.lists(SAMPLE, min_size=1, max_size=300),
    use_trigger=st.booleans(),
    mode=st.sampled_from(["LW", "SA", "RD", "XX", None]),
)
def test_any_finite_stream_keeps_phase_in_range_and_finite(fitted, stream, use_trigger, mode):
    _, prof, est, ctl = fitted
    tracker = PhaseTracker(est, KalmanSmoother().fit(prof), ctl, trigger=foot_trigger() if use_trigger else None)
    t = 0.0
    for x, dt, hs, acc in stream:
        t += dt
        ph = tracker.update(t, x, heel_strike=None if use_trigger else hs, mode=mode, foot_acc_up_mps2=acc)
        assert 0.0 <= ph.s_hat <= 1.0 and 0.0 <= ph.s_tilde <= 1.0
        assert math.isfinite(ph.rate_per_s) and ph.stage in (0, 1, 2)
        i_k, i_a = tracker.step(t, 0.0, 0.0)
        assert math.isfinite(i_k) and math.isfinite(i_a)
