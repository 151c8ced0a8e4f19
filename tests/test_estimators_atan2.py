"""atan2 phase-portrait estimators: hand-computed parameters on a cosine, accuracy, batch == streaming."""
import math

import numpy as np
import pytest

from gaitexp.estimators.atan2 import Atan2Estimator, filtered_derivative, linear_recursion
from gaitexp.trials.profiles import ModeProfile

GRID = np.linspace(0, 1, 1001)
A, T = 20.0, 1.0


def cos_profile(mode="*", offset=0.0, amp=A):
    phi = amp * np.cos(2 * np.pi * GRID) + offset
    return ModeProfile(mode=mode, phase=GRID, curves={"thigh_deg": phi[None, :]}, duration_s=np.array([T]))


def fitted(partner, **kw):
    return Atan2Estimator(partner=partner, **kw).fit({"*": cos_profile(), "LW": cos_profile("LW"),
                                                     "SD": cos_profile("SD", offset=5.0, amp=15.0)})


def test_integral_parameters_of_a_cosine():
    m = fitted("integral").models_["LW"]
    # int Phi = A T / (2 pi) sin(2 pi s): z = 2A / (2 A T / 2 pi) = 2 pi / T, gamma = 0; the left
    # rectangles exceed the exact integral by A dt / 2 at both extremes (where cos = 0): Gamma = -A dt / 2
    dt = T * (GRID[1] - GRID[0])
    assert m.scale == pytest.approx(2 * np.pi / T, rel=1e-4)
    assert m.phi_offset_deg == pytest.approx(0.0, abs=1e-9)
    assert m.partner_offset == pytest.approx(-A * dt / 2, abs=1e-6)
    assert m.theta0 == pytest.approx(math.atan2(m.scale * m.partner_offset, A), abs=1e-12)
    assert m.direction == 1.0


def test_derivative_parameters_of_a_cosine_turn_clockwise():
    m = fitted("derivative").models_["LW"]
    # dPhi = -2 pi A / T sin: k = 2A / (4 pi A / T) = T / (2 pi), Lambda = 0, theta = -2 pi s
    assert m.scale == pytest.approx(T / (2 * np.pi), rel=1e-3)
    assert m.partner_offset == pytest.approx(0.0, abs=0.05)
    assert m.direction == -1.0


def cos_stream(n_cycles=5, rate_hz=200.0):
    t = np.arange(0, n_cycles * T, 1 / rate_hz)
    s = (t / T) % 1.0
    resets = np.flatnonzero(np.diff(s) < 0) + 1
    return t, s, A * np.cos(2 * np.pi * s), resets


@pytest.mark.parametrize("partner,tol", [("integral", 0.002), ("derivative", 0.02)])
def test_cosine_phase_is_recovered(partner, tol):
    t, s, phi, resets = cos_stream()
    r = fitted(partner, cutoff_hz=40.0).estimate(t, phi, resets, np.full(len(t), "LW", dtype=object))
    scored = t >= T  # after the derivative filter and the first reset settle
    err = r.s_hat[scored] - s[scored]
    assert np.sqrt(np.mean(err**2)) < tol
    assert r.s_hat.min() >= 0 and r.s_hat.max() < 1


def test_linear_recursion_matches_loop():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 1, 1000), rng.normal(size=1000)
    a[[0, 300]] = 0.0
    v, ref = 0.0, []
    for ai, bi in zip(a, b):
        v = ai * v + bi
        ref.append(v)
    np.testing.assert_allclose(linear_recursion(a, b, chunk=64), ref, atol=1e-12)


def test_filtered_derivative_hand_computed_step():
    t = np.array([0.0, 0.01, 0.02])
    phi = np.array([0.0, 1.0, 3.0])
    d = filtered_derivative(t, phi, cutoff_hz=10.0, max_gap_s=0.5)
    tau = 1 / (2 * math.pi * 10.0)
    al = 0.01 / (tau + 0.01)
    assert d[0] == 0.0
    assert d[1] == pytest.approx(al * 100.0)
    assert d[2] == pytest.approx((1 - al) * al * 100.0 + al * 200.0)


@pytest.mark.parametrize("partner", ["integral", "derivative"])
@pytest.mark.parametrize("unwrap,center,anchor", [
    (True, "none", "heel_strike"), (False, "none", "heel_strike"), (True, "mean", "heel_strike"),
    (True, "mean", "profile"), (False, "mean", "profile")])
def test_batch_equals_streaming(partner, unwrap, center, anchor):
    rng = np.random.default_rng(5)
    t = np.cumsum(rng.uniform(0.004, 0.012, 2400))
    t[1200:] -= t[1200] - 0.002  # second recording
    s = (t % 1.05) / 1.05
    phi = A * np.cos(2 * np.pi * s) + 3 + rng.normal(0, 0.5, len(t))
    phi[[50, 51, 700, 1200, 1201]] = np.nan
    resets = np.flatnonzero(np.diff(s) < 0) + 1
    labels = np.where(np.arange(len(t)) % 700 < 350, "LW", "SD").astype(object)
    est = fitted(partner, unwrap=unwrap, integral_center=center, anchor=anchor)
    b = est.estimate(t, phi, resets, labels)
    on = est.online()
    hs = np.zeros(len(t), bool)
    hs[resets] = True
    st = np.array([on.update(ti, x, h, m)[0] for ti, x, h, m in zip(t, phi, hs, labels)])
    np.testing.assert_allclose(st, b.s_hat, atol=1e-9)
    assert np.isnan(b.s_hat[[50, 700]]).all() and np.isfinite(b.s_hat[60])
