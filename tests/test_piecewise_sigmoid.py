"""Piecewise-sigmoid estimator: fitted stages, hysteresis switching, batch == streaming, ablation."""
import numpy as np
import pytest

from gaitexp.estimators.piecewise_sigmoid import RETRACTION, STANCE, SWING, PiecewiseSigmoidEstimator
from gaitexp.trials.profiles import ModeProfile

GRID = np.linspace(0, 1, 101)


def thigh_with_retraction(s):
    """Bovi-like LW thigh (deg): falls to -15 at 55 %, rises to +28 at 86 %, retracts to +22 at 100 %."""
    s = np.asarray(s, float)
    return np.where(s < 0.55, 22 - 37 * np.sin(np.pi / 2 * s / 0.55) ** 2,
                    np.where(s < 0.86, -15 + 43 * np.sin(np.pi / 2 * (s - 0.55) / 0.31) ** 2,
                             28 - 6 * np.sin(np.pi / 2 * (s - 0.86) / 0.14) ** 2))


def profile(fn=thigh_with_retraction, mode="*", duration_s=1.1):
    return ModeProfile(mode=mode, phase=GRID, curves={"thigh_deg": fn(GRID)[None, :]}, duration_s=np.array([duration_s]))


def stream(n_cycles=6, rate_hz=200.0, T=1.1, noise_deg=0.0, seed=0, fn=thigh_with_retraction):
    t = np.arange(0, n_cycles * T, 1 / rate_hz)
    s = (t / T) % 1.0
    phi = fn(s) + np.random.default_rng(seed).normal(0, noise_deg, len(t))
    resets = np.flatnonzero(np.diff(s) < 0) + 1
    return t, s, phi, resets


def fitted(**kw):
    p = profile()
    return PiecewiseSigmoidEstimator(**kw).fit({"*": p, "LW": p})


def test_stage_boundaries_at_thigh_extrema():
    m = fitted().models_["LW"]
    assert m.s_stance_end == pytest.approx(0.55, abs=0.011)
    assert m.s_swing_end == pytest.approx(0.86, abs=0.011)
    assert m.has_retraction
    # the fitted model reproduces the profile closely
    assert np.max(np.abs(m.thigh_curve(GRID) - thigh_with_retraction(GRID))) < 2.0


def test_noiseless_estimate_is_accurate():
    t, s, phi, resets = stream()
    r = fitted().estimate(t, phi, resets)
    err = r.s_hat - s
    assert np.sqrt(np.mean(err**2)) < 0.03
    assert np.all(np.isfinite(r.s_hat)) and r.s_hat.min() >= 0 and r.s_hat.max() <= 1


def test_hysteresis_prevents_noise_switching():
    t, s, phi, resets = stream(noise_deg=0.5, seed=1)
    noisy_ok = fitted(hysteresis_deg=2.0).estimate(t, phi, resets)
    noisy_bad = fitted(hysteresis_deg=0.0).estimate(t, phi, resets)
    def first_switch(stage, code):
        out = []
        for a, b in zip(resets[:-1], resets[1:]):
            idx = np.flatnonzero(stage[a:b] == code)
            out.append(s[a + idx[0]] if len(idx) else np.nan)
        return np.array(out)
    sw_ok = first_switch(noisy_ok.stage, SWING)
    re_ok = first_switch(noisy_ok.stage, RETRACTION)
    assert np.all((sw_ok > 0.55) & (sw_ok < 0.62)), sw_ok
    assert np.all((re_ok > 0.86) & (re_ok < 0.95)), re_ok
    # without hysteresis the noise in stance switches to swing too early in some cycle
    sw_bad = first_switch(noisy_bad.stage, SWING)
    assert np.nanmin(sw_bad) < 0.5
    # stages only move forward within a cycle
    for a, b in zip(resets[:-1], resets[1:]):
        assert np.all(np.diff(noisy_ok.stage[a:b].astype(int)) >= 0)


def test_batch_equals_streaming_with_two_mode_models():
    p_lw = profile()
    p_ra = profile(lambda x: 1.3 * thigh_with_retraction(x) + 5, mode="RA", duration_s=1.2)
    est = PiecewiseSigmoidEstimator().fit({"*": p_lw, "LW": p_lw, "RA": p_ra})
    t, s, phi, resets = stream(n_cycles=8, noise_deg=0.4, seed=2)
    labels = np.where(t > 4.0, "RA", "LW").astype(object)
    phi = np.where(labels == "RA", 1.3 * phi + 5, phi)
    phi[50:53] = np.nan
    batch = est.estimate(t, phi, resets, labels)
    online = est.online(mode=labels[0])
    hs = np.zeros(len(t), bool)
    hs[resets] = True
    out = [online.update(ti, xi, h, mode=lab) for ti, xi, h, lab in zip(t, phi, hs, labels)]
    s_stream = np.array([o[0] for o in out])
    np.testing.assert_allclose(s_stream, batch.s_hat, atol=1e-9, equal_nan=True)
    np.testing.assert_array_equal(np.array([o[1] for o in out]), batch.stage)


def test_retraction_ablation_saturates_late_swing():
    t, s, phi, resets = stream(noise_deg=0.2)
    with_re = fitted(retraction=True).estimate(t, phi, resets).s_hat
    without = fitted(retraction=False).estimate(t, phi, resets).s_hat
    late = (s > 0.88)
    rmse = lambda e: np.sqrt(np.mean(e**2))  # noqa: E731
    assert rmse(with_re[late] - s[late]) < 0.5 * rmse(without[late] - s[late])
    assert not fitted(retraction=False).models_["LW"].has_retraction
