"""Adaptive Kalman smoother: rate seeding from the stride history, fusion, monotone, batch == streaming."""
import numpy as np
import pytest

from gaitexp.trials.profiles import ModeProfile
from gaitexp.smoothers.kalman import KalmanSmoother
from gaitexp.smoothers.kalman_adaptive import AdaptiveKalmanSmoother, huber_var, merge_phase_measurements


def fitted(cls=AdaptiveKalmanSmoother, T=1.0, **kw):
    p = ModeProfile(mode="*", phase=np.linspace(0, 1, 11), curves={}, duration_s=np.array([T]))
    return cls(**kw).fit({"*": p, "LW": p})


def ramp(T=1.25, n=6, rate_hz=100.0):
    t = np.arange(0, n * T, 1 / rate_hz)
    s = (t / T) % 1.0
    return t, s, np.flatnonzero(np.diff(s) < 0) + 1


def test_merge_and_huber_hand_computed():
    y, r = merge_phase_measurements(0.2, 0.01, 0.4, 0.03)
    assert r == pytest.approx(1 / (100 + 1 / 0.03))
    assert y == pytest.approx((0.2 * 100 + 0.4 / 0.03) * r)
    assert huber_var(1.0, 0.1, 2.0, 0.1) == 1.0
    assert huber_var(1.0, -0.6, 2.0, 0.1) == pytest.approx(3.0)


def test_rate_is_seeded_from_previous_strides():
    t, s, resets = ramp(T=1.25)  # slower than the 1.0 s training prior
    sm = fitted(T=1.0, sigma_d1=10.0)  # thigh measurement ignored: pure stride-time prior
    out = sm.smooth(t, s, resets)
    # first stride: prior rate 1/1.0; later strides: rate 1/1.25 from the history
    assert out.rate_per_s[resets[0] - 1] == pytest.approx(1.0, abs=0.05)
    assert out.rate_per_s[resets[2] + 1] == pytest.approx(0.8, abs=1e-3)
    late = slice(resets[2], resets[3])
    assert np.max(np.abs(out.s_tilde[late] - s[late])) < 0.01


def test_early_stance_beats_paper_kalman_on_slow_walker():
    t, s, resets = ramp(T=1.25)
    noisy = np.clip(s + np.random.default_rng(0).normal(0, 0.03, len(s)), 0, 1)
    early = np.zeros(len(s), bool)
    for a in resets[1:]:
        early[a : a + 20] = True
    e_new = fitted().smooth(t, noisy, resets).s_tilde[early] - s[early]
    e_old = fitted(KalmanSmoother).smooth(t, noisy, resets).s_tilde[early] - s[early]
    assert np.sqrt(np.mean(e_new**2)) < np.sqrt(np.mean(e_old**2))


def test_monotone_within_cycle():
    t, s, resets = ramp()
    noisy = np.clip(s + np.random.default_rng(2).normal(0, 0.1, len(s)), 0, 1)
    out = fitted(sigma_t=1.0).smooth(t, noisy, resets).s_tilde
    d = np.diff(out)
    d[resets - 1] = 0.0
    assert d.min() >= 0.0 and out.max() < 1.0


def test_batch_equals_streaming_with_nan_gaps_and_breaks():
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.004, 0.012, 1500))
    t[800:] += 2.0  # a gap: the history restarts
    s_hat = np.clip((t % 1.1) / 1.1 + rng.normal(0, 0.05, len(t)), 0, 1)
    s_hat[100:104] = np.nan
    resets = np.flatnonzero(np.diff(t % 1.1) < 0) + 1
    resets = np.union1d(resets, [800])
    sm = fitted(T=1.0, sigma_d2=2.0)
    b = sm.smooth(t, s_hat, resets)
    on = sm.online()
    hs = np.zeros(len(t), bool)
    hs[resets] = True
    st = np.array([on.update(ti, si, h) for ti, si, h in zip(t, s_hat, hs)])
    np.testing.assert_allclose(st[:, 0], b.s_tilde, atol=1e-9)
    np.testing.assert_allclose(st[:, 1], b.rate_per_s, atol=1e-9)
    assert np.all(np.isfinite(b.s_tilde))


def test_profile_noise_model_and_streaming_twin():
    grid = np.linspace(0, 1, 101)
    rng = np.random.default_rng(7)
    curves = 20 * np.cos(2 * np.pi * grid)[None, :] + rng.normal(0, 1.0, (8, 101))
    p = ModeProfile(mode="*", phase=grid, curves={"thigh_deg": curves}, duration_s=np.full(8, 1.0))
    sm = AdaptiveKalmanSmoother(noise_model="profile", sigma_d1=0.02, sigma_d1_max=0.5,
                                sigma_t_per_phase=0.05).fit({"*": p, "LW": p})
    row = sm.noise_table_[sm.noise_row("LW")]
    # flat slope at the thigh extrema (s = 0, 0.5) -> large sigma; steep at s = 0.25 -> small
    assert row[50] > 5 * row[25] and row[25] < 0.05 and row.max() <= 0.5 and row.min() >= 0.02
    t, s, resets = ramp(T=1.1)
    s_hat = np.clip(s + rng.normal(0, 0.03, len(s)), 0, 1)
    labels = np.full(len(t), "LW", dtype=object)
    b = sm.smooth(t, s_hat, resets, labels)
    on = sm.online("LW")
    hs = np.zeros(len(t), bool)
    hs[resets] = True
    st = np.array([on.update(ti, si, h, "LW")[0] for ti, si, h in zip(t, s_hat, hs)])
    np.testing.assert_allclose(st, b.s_tilde, atol=1e-9)
