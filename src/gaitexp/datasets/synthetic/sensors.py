"""Sensor models: IMU angle noise/bias drift/quantisation/spikes/dropouts and the foot accelerometer.

Defaults (set in the dataset) leave only white noise on: ~0.4 deg on IMU-derived segment
angles (typical sagittal-angle noise of MEMS IMU orientation filters, e.g. 0.3-0.5 deg rms at
rest for Xsens MTw-class sensors) and 0.2 m/s^2 on the accelerometer.
"""
from __future__ import annotations

import numpy as np

G = 9.81


def dropout_mask(n: int, rate_hz: float, sample_rate: float, mean_dur_s: float, rng) -> np.ndarray:
    """Boolean mask of samples lost in packet dropouts (Poisson onsets, exponential lengths)."""
    mask = np.zeros(n, dtype=bool)
    if rate_hz <= 0 or n < 3:
        return mask
    count = rng.poisson(rate_hz * n / sample_rate)
    starts = rng.integers(1, n - 1, size=count)
    lens = np.maximum(1, np.round(rng.exponential(mean_dur_s * sample_rate, size=count))).astype(int)
    for a, m in zip(starts, lens):
        mask[a : a + m] = True
    return mask


def apply_dropouts(x: np.ndarray, mask: np.ndarray, fill: str) -> np.ndarray:
    if not mask.any():
        return x
    x = x.copy()
    if fill == "nan":
        x[mask] = np.nan
        return x
    # hold the last received value (what a streaming receiver outputs)
    idx = np.where(mask, 0, np.arange(len(x)))
    np.maximum.accumulate(idx, out=idx)
    return x[idx]


def angle_sensor(x: np.ndarray, rate: float, rng, noise: float, bias_rw: float, quant: float,
                 spike_rate: float, spike_amp: float) -> np.ndarray:
    """IMU-angle channel: random-walk bias (deg/sqrt(s)), white noise, spikes, quantisation."""
    n = len(x)
    y = x.astype(float).copy()
    if bias_rw > 0:
        y += np.cumsum(rng.standard_normal(n)) * bias_rw / np.sqrt(rate)
    if noise > 0:
        y += noise * rng.standard_normal(n)
    if spike_rate > 0:
        k = rng.poisson(spike_rate * n / rate)
        pos = rng.integers(0, n, size=k)
        y[pos] += spike_amp * rng.choice([-1.0, 1.0], size=k) * rng.uniform(0.5, 1.5, size=k)
    if quant > 0:
        y = np.round(y / quant) * quant
    return y


def impact_pulse(tau: np.ndarray, delay: float) -> np.ndarray:
    """Unit heel-strike transient vs time since contact: Gaussian rise to the peak at ``delay``,
    then a damped 18 Hz ring (tau_d 15 ms). Shape after foot-IMU impact recordings (peak a few
    ms after contact, ~20-60 ms long; e.g. Mariani B et al. (2013) IEEE TBME 60:155-158 use the
    foot-acceleration peak as the contact marker)."""
    x = tau - delay
    rise = np.exp(-0.5 * (x / 0.005) ** 2)
    ring = np.exp(-np.maximum(x, 0) / 0.015) * np.cos(2 * np.pi * 18.0 * np.maximum(x, 0))
    out = np.where(x < 0, rise, ring)
    return np.where(tau >= 0, out, 0.0)


#: peak of the second derivative of the unit lift profile u^3 (1-u)^5 / max (at u ~ 0.07)
LIFT_PEAK_ACC = 37.4


def swing_acc(u: np.ndarray, lift: np.ndarray, rise: np.ndarray, dur: np.ndarray) -> np.ndarray:
    """Vertical foot acceleration (m/s^2) of a swing lasting ``dur`` s (u in [0, 1]) with height
    profile lift*h(u) + rise*g(u). h = C u^3 (1-u)^5 (peak 1 at u = 0.375): a quick lift after
    push-off and a slow lowering, so the sharp upward acceleration sits near toe-off and the late
    swing stays close to 1 g (as on the Xsens foot/shank recordings of shared/data: ~+6 m/s^2
    near toe-off, a ~-6 m/s^2 trough in mid swing, ~+1-3 m/s^2 before contact). Ascending
    (rise > 0) g = smootherstep (the foot is placed on the step at rest); descending
    g = (3u^2 - u^3) / 2, so the foot still moves down at contact (1.5 rise/dur, ~1-1.5 m/s)
    without a pre-contact braking hump: the landing impact does the braking."""
    inside = (u > 0) & (u < 1)
    uc = np.clip(u, 0, 1)
    a, b = 3, 5
    tp = a / (a + b)
    c = 1.0 / (tp**a * (1 - tp) ** b)
    v = 1 - uc
    f4 = c * (a * (a - 1) * uc ** (a - 2) * v**b - 2 * a * b * uc ** (a - 1) * v ** (b - 1)
              + b * (b - 1) * uc**a * v ** (b - 2))
    up = 60 * uc - 180 * uc**2 + 120 * uc**3
    down = 3 - 3 * uc  # g = (3u^2 - u^3) / 2
    f5 = np.where(rise > 0, up, down)
    return np.where(inside, (lift * f4 + rise * f5) / dur**2, 0.0)
