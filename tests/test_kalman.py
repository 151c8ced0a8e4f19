"""The paper's Kalman smoother: one hand-computed step, reset at heel strike, batch == streaming."""
import numpy as np
import pytest

from gaitexp.trials.profiles import ModeProfile
from gaitexp.smoothers.kalman import KalmanSmoother
from gaitexp.smoothers.kalman_filter import NO_RATE_VAR, kf_predict, kf_update


def test_predict_update_hand_computed():
    # x = [0.1, 1.0], P = diag(0.01, 0.04), dt = 0.01, q = 0.25 (sigma_b = 0.5)
    x0, x1, p00, p01, p11 = kf_predict(0.1, 1.0, 0.01, 0.0, 0.04, 0.01, 0.25)
    assert (x0, x1) == pytest.approx((0.11, 1.0))
    assert p00 == pytest.approx(0.01 + 0.01**2 * 0.04)
    assert p01 == pytest.approx(0.01 * 0.04)
    assert p11 == pytest.approx(0.04 + 0.25 * 0.01)
    # update with y = [0.12, 1.1], R = diag(0.05^2, 2^2): K = P (P + R)^-1 (2x2, by hand via numpy)
    P = np.array([[p00, p01], [p01, p11]])
    R = np.diag([0.05**2, 2.0**2])
    K = P @ np.linalg.inv(P + R)
    x = np.array([x0, x1]) + K @ (np.array([0.12, 1.1]) - np.array([x0, x1]))
    Pn = (np.eye(2) - K) @ P
    u = kf_update(x0, x1, p00, p01, p11, 0.12, 1.1, 0.05**2, 2.0**2)
    assert u[:2] == pytest.approx(tuple(x), abs=1e-12)
    assert u[2:] == pytest.approx((Pn[0, 0], Pn[0, 1], Pn[1, 1]), abs=1e-12)


def _smoother(duration_s=1.0, **kw):
    prof = ModeProfile(mode="*", phase=np.linspace(0, 1, 11), curves={}, duration_s=np.array([duration_s]))
    return KalmanSmoother(**kw).fit({"*": prof, "LW": prof})


def test_exact_ramp_is_tracked_and_resets_at_heel_strike():
    rate_hz, T = 100.0, 1.0
    t = np.arange(0, 3 * T, 1 / rate_hz)
    s_true = (t / T) % 1.0
    resets = np.flatnonzero(np.diff(s_true) < 0) + 1
    out = _smoother(T).smooth(t, s_true, resets)
    assert np.max(np.abs(out.s_tilde - s_true)) < 1e-6  # a perfect ramp at the prior rate stays exact
    assert np.all(out.s_tilde[resets] < 0.02)
    assert np.allclose(out.rate_per_s, 1.0 / T, atol=1e-6)


def test_batch_equals_streaming_with_nan_and_irregular_time():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.004, 0.012, 900))
    s_hat = np.clip((t % 1.1) / 1.1 + rng.normal(0, 0.02, len(t)), 0, 1)
    s_hat[100:104] = np.nan
    resets = np.flatnonzero(np.diff(t % 1.1) < 0) + 1
    sm = _smoother(1.1)
    batch = sm.smooth(t, s_hat, resets)
    online = sm.online()
    hs = np.zeros(len(t), bool)
    hs[resets] = True
    stream = np.array([online.update(ti, si, h) for ti, si, h in zip(t, s_hat, hs)])
    np.testing.assert_allclose(stream[:, 0], batch.s_tilde, atol=1e-9)
    np.testing.assert_allclose(stream[:, 1], batch.rate_per_s, atol=1e-9)
    assert np.all(np.isfinite(batch.s_tilde))
    assert NO_RATE_VAR > 1e6


def test_streaming_repeated_timestamp_stays_finite():
    online = _smoother(1.0).online()
    out = [online.update(t, s) for t, s in [(0.0, 0.0), (0.01, 0.01), (0.01, 0.012), (0.02, 0.02)]]
    assert np.all(np.isfinite(np.array(out)))
