"""atan2_int / atan2_dot equal the authors' phase-portrait procedure to rounding.

The reference functions below restate, independently, the equations of the authors' code
(github.com/cxxacxx/MPV_modified, Utils/Algo.py): parameters from the first 100 samples of
a mean thigh profile as in ``calc_phase_based_on_q_int_q`` / ``calc_phase_based_on_q_dq``
(mean-centred left-rectangle integral, step 0.01; negated backward difference; centre and
scale by max/min), phase anchored at the angle of the cycle's first sample as in
``calc_phase_variable``, kept continuous by the nearest 100 % branch, clipped to [0, 100].
At 100 Hz with a 1 s mean stride, the authors' per-sample steps are gaitexp's seconds.
"""
import math

import numpy as np
import pytest

from gaitexp.estimators.atan2 import Atan2Estimator
from gaitexp.trials.profiles import PHASE_GRID, ModeProfile

RATE_HZ, T_S, N_CYCLES = 100.0, 1.0, 4


def thigh_profile(s):
    """Asymmetric thigh-like cycle whose mean (12 deg) is far from 0, so the raw integral drifts."""
    return 12 + 22 * np.cos(2 * np.pi * s + 0.3) + 6 * np.sin(4 * np.pi * s) + 2 * np.cos(6 * np.pi * s)


def authors_params(x_deg, y):
    """Centre of the angle and partner ranges and the ratio of their widths."""
    x_mid, y_mid = 0.5 * (x_deg.max() + x_deg.min()), 0.5 * (y.max() + y.min())
    return x_mid, y_mid, (x_deg.max() - x_deg.min()) / (y.max() - y.min())


def authors_stream(stream_deg, hs, partner_at, x_mid, y_mid, ratio):
    """Phase (%) of a stream: 0 at each heel strike, then the angle relative to the heel-strike
    angle, the branch nearest to the previous sample, clipped into [0, 100]."""
    phase = np.zeros(len(stream_deg))
    anchor = 0.0
    y = 0.0
    for i in range(len(stream_deg)):
        y = partner_at(i, y)
        ang = math.atan2((y - y_mid) * ratio, stream_deg[i] - x_mid)
        if i in hs:
            anchor, phase[i] = ang, 0.0
            continue
        val = 100 * (ang - anchor) / (2 * math.pi)
        cands = np.array([val - 100, val, val + 100])
        phase[i] = cands[np.argmin(np.abs(cands - phase[i - 1]))]
    return np.clip(phase, 0, 100)


def authors_q_int_q(profile_deg, stream_deg, hs):
    dt = 1e-2
    c = np.mean(profile_deg[:100])
    integral = np.zeros(100)
    integral[1:] = np.cumsum((profile_deg[:99] - c) * dt)
    params = authors_params(profile_deg[:100], integral)

    def partner_at(i, y):
        return 0.0 if i in hs else y + (stream_deg[i - 1] - c) * dt

    return authors_stream(stream_deg, hs, partner_at, *params)


def authors_q_dq(profile_deg, stream_deg, hs):
    dq = np.zeros(100)  # negated, so that the portrait turns counter-clockwise
    dq[1:] = -(profile_deg[1:100] - profile_deg[:99])
    params = authors_params(profile_deg[:100], dq)

    def partner_at(i, y):
        return 0.0 if i == 0 else -(stream_deg[i] - stream_deg[i - 1])

    return authors_stream(stream_deg, hs, partner_at, *params)


@pytest.fixture(scope="module")
def setup():
    prof = thigh_profile(PHASE_GRID)
    mp = ModeProfile(mode="LW", phase=PHASE_GRID, curves={"thigh_deg": prof[None, :]},
                     duration_s=np.array([T_S]))
    n_per = int(RATE_HZ * T_S)
    t = np.arange(N_CYCLES * n_per) / RATE_HZ
    rng = np.random.default_rng(1)
    # a stream that is not the profile: noise and a thigh level 3 deg above it
    stream = thigh_profile((t / T_S) % 1.0) + 3.0 + rng.normal(0, 0.4, len(t))
    hs = np.arange(0, len(t), n_per)
    return {"*": mp, "LW": mp}, prof, t, stream, hs


def gaitexp_phase(profiles, t, stream, hs, **kw):
    est = Atan2Estimator(max_phase=1.0, cutoff_hz=math.inf, **kw).fit(profiles)
    labels = np.full(len(t), "LW", dtype=object)
    return est.estimate(t, stream, hs, labels).s_hat, est


def test_atan2_int_is_the_authors_q_int_q(setup):
    profiles, prof, t, stream, hs = setup
    ref = authors_q_int_q(prof, stream, set(hs.tolist())) / 100
    s_hat, _ = gaitexp_phase(profiles, t, stream, hs, partner="integral")
    np.testing.assert_allclose(s_hat, ref, atol=1e-9, rtol=0)
    assert np.ptp(ref) > 0.9  # the reference covers the cycle: the comparison is not trivial


def test_atan2_dot_is_the_authors_q_dq(setup):
    profiles, prof, t, stream, hs = setup
    ref = authors_q_dq(prof, stream, set(hs.tolist())) / 100
    s_hat, est = gaitexp_phase(profiles, t, stream, hs, partner="derivative")
    np.testing.assert_allclose(s_hat, ref, atol=1e-9, rtol=0)
    assert est.models_["LW"].direction == -1.0  # gaitexp keeps the sign, stores the turning
    assert np.ptp(ref) > 0.9


def test_streaming_twin_equals_the_authors_procedure(setup):
    profiles, prof, t, stream, hs = setup
    ref = authors_q_int_q(prof, stream, set(hs.tolist())) / 100
    _, est = gaitexp_phase(profiles, t, stream, hs, partner="integral")
    on = est.online(mode="LW")
    is_hs = np.isin(np.arange(len(t)), hs)
    st = np.array([on.update(ti, x, h)[0] for ti, x, h in zip(t, stream, is_hs)])
    np.testing.assert_allclose(st, ref, atol=1e-9, rtol=0)


def test_raw_integral_is_not_the_authors_procedure(setup):
    profiles, prof, t, stream, hs = setup
    ref = authors_q_int_q(prof, stream, set(hs.tolist())) / 100
    raw, _ = gaitexp_phase(profiles, t, stream, hs, partner="integral", integral_center="none")
    assert np.max(np.abs(raw - ref)) > 0.05


def test_anchor_profile_starts_each_cycle_at_the_mean_profile_angle(setup):
    profiles, prof, t, stream, hs = setup
    s_hs, _ = gaitexp_phase(profiles, t, stream, hs, partner="derivative")
    s_prof, est = gaitexp_phase(profiles, t, stream, hs, partner="derivative", anchor="profile")
    assert (s_hs[hs] == 0).all()
    m, i = est.models_["LW"], hs[1:]
    d = (stream[i] - stream[i - 1]) * RATE_HZ
    theta = np.arctan2(m.scale * (d + m.partner_offset), stream[i] + m.phi_offset_deg)
    u = m.direction * ((theta - m.theta0 + np.pi) % (2 * np.pi) - np.pi)
    np.testing.assert_allclose(s_prof[i], np.clip(u / (2 * np.pi), 0, 1), atol=1e-12)
    assert np.max(s_prof[i]) > 0.01
