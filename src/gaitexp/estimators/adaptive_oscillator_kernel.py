"""Compiled sample loop of ``estimator=adaptive_oscillator`` (batch ``fit`` and ``estimate``).

One Numba pass over every continuous recording runs
:func:`gaitexp.estimators.adaptive_oscillator.oscillator_step`'s Euler step (same operations
in the same order, no fast-math), so phi_1 equals the Python / numpy step's bit for bit on
a libm-consistent machine (``tests/test_adaptive_oscillator_kernel.py``). ``cache=True``:
compiled once per machine, loaded from ``__pycache__`` afterwards.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def oscillator_pool(dt_s, theta_deg, rec_start, phases0, omega0, a0_0, amplitudes0, nu_phi, nu_omega, eta,
                    min_amplitude_sum, phi1_out, omega_out):
    """Run the pool over each recording ``rec_start[r]``.. from its initial state (row r).

    Sample i > start steps by ``dt_s[i]`` on ``theta_deg[i]`` (no learning where it is not
    finite); the error is divided by the amplitude sum, at least ``min_amplitude_sum``; fills
    phi_1 (rad) and omega (rad/s) after each sample."""
    n = theta_deg.shape[0]
    n_rec = rec_start.shape[0]
    n_h = phases0.shape[1]
    ph = np.empty(n_h)
    amps = np.empty(n_h)
    sin_ph = np.empty(n_h)
    cos_ph = np.empty(n_h)
    for r in range(n_rec):
        a = rec_start[r]
        e = rec_start[r + 1] if r + 1 < n_rec else n
        for i in range(n_h):
            ph[i] = phases0[r, i]
            amps[i] = amplitudes0[r, i]
        om = omega0[r]
        a0 = a0_0[r]
        if a < e:
            phi1_out[a] = ph[0]
            omega_out[a] = om
        for k in range(a + 1, e):
            x = theta_deg[k]
            dt = dt_s[k]
            ok = math.isfinite(x)
            est = a0
            asum = 0.0
            for i in range(n_h):
                sin_ph[i] = math.sin(ph[i])
                cos_ph[i] = math.cos(ph[i])
                est = est + amps[i] * sin_ph[i]
                asum = asum + amps[i]
            f = x - est if ok else 0.0
            g = f / (asum if asum > min_amplitude_sum or asum != asum else min_amplitude_sum)  # np.maximum
            new_om = om + dt * nu_omega * g * cos_ph[0]
            for i in range(n_h):
                ph[i] = ph[i] + dt * ((i + 1) * om + nu_phi * g * cos_ph[i])
                amps[i] = amps[i] + dt * eta * f * sin_ph[i]
            a0 = a0 + dt * eta * f
            om = new_om
            phi1_out[k] = ph[0]
            omega_out[k] = om
