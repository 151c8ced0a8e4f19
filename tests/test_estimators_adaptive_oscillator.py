"""Adaptive oscillator: Fourier initialisation, locking onto a cosine, heel-strike offset, batch == streaming."""
import math

import numpy as np
import pytest

from gaitexp.estimators.adaptive_oscillator import AdaptiveOscillatorEstimator, fourier_init, oscillator_step
from gaitexp.trials.profiles import ModeProfile

GRID = np.linspace(0, 1, 201)


def profile(T=1.0, mode="*"):
    phi = 5.0 + 20.0 * np.cos(2 * np.pi * GRID) + 4.0 * np.sin(4 * np.pi * GRID)
    return ModeProfile(mode=mode, phase=GRID, curves={"thigh_deg": phi[None, :]}, duration_s=np.array([T]))


def fitted(**kw):
    kw.setdefault("fit_cycles", 10)
    return AdaptiveOscillatorEstimator(**kw).fit({"*": profile(), "LW": profile(1.0, "LW"), "SD": profile(0.9, "SD")})


def test_fourier_init_hand_computed():
    a0, amps, ph = fourier_init(profile().mean(), GRID, 2)
    assert a0 == pytest.approx(5.0, abs=1e-9)
    # 20 cos = 20 sin(. + pi/2); 4 sin(2 .) = 4 sin(2 . + 0)
    assert amps == pytest.approx((20.0, 4.0), abs=1e-6)
    assert ph == pytest.approx((math.pi / 2, 0.0), abs=1e-6)


def test_step_hand_computed():
    ph, om, a0, amps = oscillator_step(1.0, 0.01, [0.0], 2 * math.pi, 0.0, [2.0], 10.0, 5.0, 3.0, True)
    # F = 1 - (0 + 2 sin 0) = 1, g = F / 2 = 0.5
    assert ph[0] == pytest.approx(0.01 * (2 * math.pi + 10.0 * 0.5))
    assert om == pytest.approx(2 * math.pi + 0.01 * 5.0 * 0.5)
    assert a0 == pytest.approx(0.03) and amps[0] == pytest.approx(2.0)


def test_locks_onto_the_profile_with_heel_strike_at_zero():
    T = 1.1  # slower than the 1.0 s training stride: the frequency must adapt
    t = np.arange(0, 30 * T, 0.005)
    s = (t / T) % 1.0
    phi = np.interp(s, GRID, profile().mean())
    resets = np.flatnonzero(np.diff(s) < 0) + 1
    r = fitted().estimate(t, phi, resets, np.full(len(t), "LW", dtype=object))
    late = t > 20 * T
    circ = (r.s_hat[late] - s[late] + 0.5) % 1.0 - 0.5
    assert np.sqrt(np.mean(circ**2)) < 0.03
    assert np.all(r.s_hat[resets[resets > np.argmax(late)]] < 0.05)


@pytest.mark.parametrize("unwrap", [True, False])
def test_batch_equals_streaming(unwrap):
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.004, 0.012, 2000))
    t[1000:] -= t[1000] - 0.003
    s = (t % 1.05) / 1.05
    phi = np.interp(s, GRID, profile().mean()) + rng.normal(0, 0.5, len(t))
    phi[[40, 41, 1000, 1500]] = np.nan
    resets = np.flatnonzero(np.diff(s) < 0) + 1
    labels = np.where(np.arange(len(t)) % 600 < 300, "LW", "SD").astype(object)
    est = fitted(unwrap=unwrap)
    b = est.estimate(t, phi, resets, labels)
    on = est.online()
    hs = np.zeros(len(t), bool)
    hs[resets] = True
    st = np.array([on.update(ti, x, h, m)[0] for ti, x, h, m in zip(t, phi, hs, labels)])
    np.testing.assert_allclose(st, b.s_hat, atol=1e-9)
