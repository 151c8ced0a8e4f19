"""Biased sigmoid (paper Eq. model/estimate) and its fit, against hand-computed values."""
import math

import numpy as np
import pytest

from gaitexp.estimators.sigmoid import INVERSE_EPS, Sigmoid, fit_sigmoid


def test_forward_and_inverse_hand_values():
    sg = Sigmoid(h=10.0, k=5.0, s0=0.5, b=-5.0)
    # f(0.5) = 10 / (1 + 1) - 5 = 0
    assert sg(0.5) == pytest.approx(0.0)
    # f(0.7) = 10 / (1 + e^-1) - 5 = 2.3105857863
    assert sg(0.7) == pytest.approx(2.3105857863, abs=1e-9)
    # inverse (Eq. estimate): s = s0 - ln(h / (phi - b) - 1) / k
    assert sg.inverse(2.3105857863) == pytest.approx(0.7, abs=1e-9)
    assert sg.inverse_scalar(0.0) == pytest.approx(0.5)


def test_inverse_clips_into_open_range_no_nan():
    sg = Sigmoid(h=10.0, k=-5.0, s0=0.3, b=2.0)
    phi = np.array([-1e9, 1.99, 2.0, 7.0, 12.0, 12.5, 1e9])
    s = sg.inverse(phi)
    assert np.all(np.isfinite(s))
    lo = sg.b + INVERSE_EPS * sg.h
    hi = sg.b + sg.h - INVERSE_EPS * sg.h
    assert s[0] == pytest.approx(sg.inverse(lo)) and s[-1] == pytest.approx(sg.inverse(hi))
    for p, v in zip(phi, s):
        assert sg.inverse_scalar(p) == pytest.approx(v, abs=1e-12)


@pytest.mark.parametrize("rising", [True, False])
def test_fit_recovers_parameters(rising):
    true = Sigmoid(h=30.0, k=12.0 if rising else -12.0, s0=0.55, b=-10.0)
    s = np.linspace(0.3, 0.8, 51)
    fitted = fit_sigmoid(s, true(s), rising=rising)
    assert np.max(np.abs(fitted(s) - true(s))) < 1e-3
    assert math.copysign(1, fitted.k) == (1 if rising else -1)


def test_a_repeated_fit_is_reused_and_equal_to_a_fresh_one():
    from gaitexp.estimators import sigmoid as S

    s = np.linspace(0.0, 0.6, 61)
    phi = Sigmoid(h=40.0, k=-12.0, s0=0.3, b=-15.0)(s) + 0.1 * np.sin(40 * s)
    before = dict(S.FIT_COUNTS)
    first = S.fit_sigmoid(s, phi, rising=False)
    again = S.fit_sigmoid(s.copy(), list(phi), rising=False)  # same values, other objects
    assert again is first
    assert S.FIT_COUNTS["reused"] - before["reused"] >= 1
    assert first == S._least_squares_sigmoid(s, phi, rising=False)  # what a fresh fit gives
    rising = S.fit_sigmoid(s, -phi, rising=True)  # other samples or direction: fitted anew
    assert rising.k > 0 and rising != first
    other = S.fit_sigmoid(s, phi + 1.0, rising=False)
    assert abs(other.b - first.b - 1.0) < 1e-6
