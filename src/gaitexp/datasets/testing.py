"""Small synthetic-looking gait recordings for tests and fixtures (not a dataset entry).

``gait_frame`` makes one leg's tidy frame (the Trial columns) with sinusoid-like thigh,
knee and ankle angles, heel-strike flags and a foot vertical acceleration with an impact
peak at each heel strike and a smaller toe-off peak. ``gait_tables`` gives the same
motion as Camargo 2021 tables (ik, gcRight/gcLeft, conditions, imu) for fixture trees.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

G = 9.80665


def _phase(t: np.ndarray, stride_s: float, offset: float = 0.0) -> np.ndarray:
    return np.mod(t / stride_s + offset, 1.0)


#: median level-walking thigh angle (deg) of the shared HipExo strides, every 5 % of the cycle
_THIGH_LW = np.array([20, 18, 16, 13, 8, 2, -3, -9, -14, -18, -19, -17, -8, 4, 14, 21, 26, 27, 25, 20], float)


def _fourier(samples: np.ndarray, n_harm: int = 4):
    k = np.arange(len(samples))
    c = np.fft.rfft(samples) / len(samples)

    def f(s: np.ndarray) -> np.ndarray:
        out = np.full_like(np.asarray(s, dtype=float), c[0].real)
        for h in range(1, n_harm + 1):
            out += 2 * (c[h].real * np.cos(2 * np.pi * h * s) - c[h].imag * np.sin(2 * np.pi * h * s))
        return out

    del k
    return f


_thigh_fit = _fourier(_THIGH_LW)


def thigh_of_phase(s: np.ndarray) -> np.ndarray:
    """Thigh angle (deg) over the cycle: 4-harmonic fit of real level walking (max ~+27 at 85 %, min ~-19 at 50 %)."""
    return _thigh_fit(np.mod(s, 1.0))


def knee_of_phase(s: np.ndarray) -> np.ndarray:
    """Knee flexion (deg, + flexion): ~5 at heel strike, ~60 in swing at 72 %."""
    return 5.0 + 27.5 * (1 - np.cos(2 * np.pi * np.clip((s - 0.45) / 0.55, 0, 1))) + 8 * np.sin(np.pi * np.clip(s / 0.4, 0, 1))


def ankle_of_phase(s: np.ndarray) -> np.ndarray:
    """Ankle (deg, + dorsiflexion): plantarflexion ~-15 at toe-off (62 %)."""
    return 5.0 * np.sin(2 * np.pi * s) - 15.0 * np.exp(-(((s - 0.62) / 0.06) ** 2))


def foot_acc_of_time(t: np.ndarray, hs_times: np.ndarray, stride_s: float, rng: np.random.Generator) -> np.ndarray:
    """+9.8 at rest, an impact of +14 m/s^2 15 ms after each heel strike, +7 at toe-off."""
    a = np.full_like(t, G) + rng.normal(0, 0.3, len(t))
    for h in hs_times:
        a += 14.0 * np.exp(-(((t - h - 0.015) / 0.008) ** 2))
        a += 7.0 * np.exp(-(((t - h - 0.6 * stride_s) / 0.015) ** 2))
    return a


def gait_frame(
    duration_s: float = 8.0,
    rate_hz: float = 200.0,
    stride_s: float = 1.1,
    mode: str | list[str] = "LW",
    seed: int = 0,
    noise_deg: float = 0.05,
    t0: float = 0.0,
    foot_acc: bool = True,
) -> pd.DataFrame:
    """One leg's tidy frame; heel strikes at t = k * stride_s (k >= 1).

    ``mode`` may be a list: one label per stride (the last one repeats).
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * rate_hz))
    t = t0 + np.arange(n) / rate_hz
    s = _phase(t - t0, stride_s)
    hs_times = np.arange(1, int(duration_s / stride_s) + 1) * stride_s + t0
    hs = np.zeros(n, dtype=bool)
    for h in hs_times:
        k = int(round((h - t0) * rate_hz))
        if k < n:
            hs[k] = True
    modes = [mode] if isinstance(mode, str) else list(mode)
    stride_no = np.floor((t - t0) / stride_s).astype(int)
    lab = np.array([modes[min(max(k - 1, 0), len(modes) - 1)] for k in stride_no], dtype=object)
    df = pd.DataFrame(
        {
            "time_s": t,
            "thigh_deg": thigh_of_phase(s) + rng.normal(0, noise_deg, n),
            "knee_deg": knee_of_phase(s) + rng.normal(0, noise_deg, n),
            "ankle_deg": ankle_of_phase(s) + rng.normal(0, noise_deg, n),
            "heel_strike": hs,
            "mode": lab.astype(str),
        }
    )
    if foot_acc:
        df["foot_acc_up_mps2"] = foot_acc_of_time(t, hs_times, stride_s, rng)
    return df
