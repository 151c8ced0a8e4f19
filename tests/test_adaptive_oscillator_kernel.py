"""estimator=adaptive_oscillator: the compiled pool equals the Python / numpy oscillator_step loops it replaced."""
import math

import numpy as np
import pytest

from gaitexp.trials.cycle_blocks import cycle_blocks
from gaitexp.estimators.adaptive_oscillator import TWO_PI, AdaptiveOscillatorEstimator, fourier_init, oscillator_step
from gaitexp.trials.recording import stream_breaks
from gaitexp.estimators.time_based import starts_with_breaks

from .test_estimators_adaptive_oscillator import GRID, fitted, profile


def reference_offset(est, prof):
    """The per-sample Python fit loop (before the kernel)."""
    phi, s, T = prof.mean("thigh_deg"), prof.phase, prof.mean_duration_s
    a0, amps, ph0 = fourier_init(phi, s, est.n_harmonics)
    dt = 1.0 / est.fit_rate_hz
    t = np.arange(0.0, est.fit_cycles * T, dt)
    theta = np.interp((t / T) % 1.0, s, phi)
    state = ([p + 0.0 for p in ph0], TWO_PI / T, a0, list(amps))
    hs_phase, k_prev = [], 0
    for k, th in enumerate(theta):
        if k > 0:
            state = oscillator_step(th, dt, *state, est.nu_phi, est.nu_omega, est.eta, True)
        cyc = int(t[k] // T)
        if cyc != k_prev:
            k_prev = cyc
            if cyc >= est.fit_cycles // 2:
                hs_phase.append(state[0][0] - (t[k] - cyc * T) * state[1])
    offset = float(np.angle(np.mean(np.exp(1j * np.asarray(hs_phase)))))
    return float((offset + math.pi) % TWO_PI - math.pi)


def reference_phi1(est, t, theta, reset_idx, labels):
    """The numpy loop over cycle blocks (one step per time column, before the kernel)."""
    n = len(t)
    starts = starts_with_breaks(t, reset_idx, est.max_gap_s)
    models = [est.models_[k] for k in est.segment_models(labels, starts)]
    seg = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, n)))
    phi1 = np.empty(n)
    for block in cycle_blocks(n, np.flatnonzero(stream_breaks(t, est.max_gap_s))):
        tb, xb = block.gather(t), block.gather(theta)
        first = [models[seg[i]] for i in block.index[:, 0]]
        ph = [np.array([m.phases0[i] for m in first]) for i in range(est.n_harmonics)]
        om = np.array([m.omega0 for m in first])
        a0 = np.array([m.a0 for m in first])
        amps = [np.array([m.amplitudes[i] for m in first]) for i in range(est.n_harmonics)]
        out = np.empty(tb.shape)
        out[:, 0] = ph[0]
        for k in range(1, tb.shape[1]):
            live = block.mask[:, k]
            dt = np.where(live, tb[:, k] - tb[:, k - 1], 0.0)
            ok = live & np.isfinite(xb[:, k])
            ph, om, a0, amps = oscillator_step(np.where(ok, xb[:, k], 0.0), dt, ph, om, a0, amps,
                                               est.nu_phi, est.nu_omega, est.eta, ok)
            out[:, k] = ph[0]
        block.scatter(phi1, out)
    return phi1


@pytest.mark.parametrize("n_harmonics", [1, 3])
def test_fit_offset_equals_the_python_loop(n_harmonics):
    est = fitted(n_harmonics=n_harmonics)
    for mode, T in (("*", 1.0), ("SD", 0.9)):
        assert est.models_[mode].offset == reference_offset(est, profile(T, mode))


def test_estimate_equals_the_numpy_block_loop():
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.004, 0.012, 3000))
    t[1000:] -= t[1000] - 0.003  # time goes back: a new recording
    t[2000:] += 1.0  # a gap: another one
    s = (t % 1.05) / 1.05
    phi = np.interp(s, GRID, profile().mean()) + rng.normal(0, 0.5, len(t))
    phi[[0, 40, 41, 1000, 1500, 2999]] = np.nan
    resets = np.flatnonzero(np.diff(s) < 0) + 1
    labels = np.where(np.arange(len(t)) % 700 < 350, "LW", "SD").astype(object)
    est = fitted()
    r = est.estimate(t, phi, resets, labels)
    assert np.array_equal(r.extra["phi1_rad"], reference_phi1(est, t, phi, resets, labels))
