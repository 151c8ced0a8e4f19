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


# --- Camargo 2021 fixture trees ----------------------------------------------------------

IK_COLUMNS = (
    "Header", "pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty", "pelvis_tz",
    "hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "knee_angle_r", "ankle_angle_r", "subtalar_angle_r",
    "hip_flexion_l", "hip_adduction_l", "hip_rotation_l", "knee_angle_l", "ankle_angle_l", "subtalar_angle_l",
)


def camargo_tables(
    duration_s: float = 6.0,
    stride_s: float = 1.1,
    labels: list[tuple[float, str]] | None = None,
    label_rate_hz: float = 500.0,
    treadmill_speed: float | None = None,
    seed: int = 0,
) -> dict[str, dict[str, pd.DataFrame]]:
    """The tables of one Camargo trial: {sensor: {variable: DataFrame}} (200 Hz ik/gc/imu).

    Right heel strikes at k * stride_s (k >= 1), left ones half a stride later.
    ``labels``: (start time, Camargo label) steps for the conditions table.
    OpenSim signs: pelvis_tilt + posterior (about -8 deg, anterior), knee_angle negative in
    flexion, ankle + dorsiflexion; gc ramps NaN before the first heel strike.
    """
    rng = np.random.default_rng(seed)
    rate = 200.0
    t = np.arange(int(round(duration_s * rate))) / rate
    tilt = -8.0 + 2.0 * np.sin(4 * np.pi * t / stride_s)
    ik = {c: np.zeros(len(t)) for c in IK_COLUMNS}
    ik["Header"] = t
    ik["pelvis_tilt"] = tilt
    ik["pelvis_ty"] = 0.95 + 0.02 * np.cos(4 * np.pi * t / stride_s)
    gc = {}
    imu = {"Header": t}
    for side, off in (("r", 0.0), ("l", 0.5)):
        s = np.mod(t / stride_s - off, 1.0)
        thigh = thigh_of_phase(s)
        ik[f"hip_flexion_{side}"] = thigh - tilt + rng.normal(0, 0.05, len(t))
        ik[f"knee_angle_{side}"] = -knee_of_phase(s) + rng.normal(0, 0.05, len(t))
        ik[f"ankle_angle_{side}"] = ankle_of_phase(s) + rng.normal(0, 0.05, len(t))
        first = (1.0 + off) * stride_s
        hs_ramp = np.where(t >= first - 1e-9, 100.0 * s, np.nan)
        to_ramp = np.where(t >= first - 1e-9, 100.0 * np.mod(s - 0.62, 1.0), np.nan)
        gc[side] = pd.DataFrame({"Header": t, "HeelStrike": hs_ramp, "ToeOff": to_ramp})
        if side == "r":
            hs_times = np.arange(1, int(duration_s / stride_s) + 1) * stride_s
            up_g = foot_acc_of_time(t, hs_times, stride_s, rng) / G
            imu.update(
                {
                    "foot_Accel_X": 0.05 + rng.normal(0, 0.01, len(t)),
                    "foot_Accel_Y": -up_g,  # sensor Y points down
                    "foot_Accel_Z": 0.02 + rng.normal(0, 0.01, len(t)),
                    "foot_Gyro_X": np.zeros(len(t)),
                    "foot_Gyro_Y": np.zeros(len(t)),
                    "foot_Gyro_Z": np.zeros(len(t)),
                }
            )
    for k in list(ik):
        if k != "Header" and not k.startswith(("pelvis", "hip_flexion", "knee", "ankle")):
            ik[k] = rng.normal(0, 0.5, len(t))
    tl = np.arange(int(round(duration_s * label_rate_hz))) / label_rate_hz
    cond: dict[str, pd.DataFrame] = {}
    if treadmill_speed is not None:
        cond["speed"] = pd.DataFrame({"Header": tl, "Speed": np.full(len(tl), treadmill_speed)})
    else:
        steps = labels or [(0.0, "walk")]
        lab = np.empty(len(tl), dtype=object)
        for start, name in steps:
            lab[tl >= start] = name
        cond["labels"] = pd.DataFrame({"Header": tl, "Label": lab.astype(str)})
    return {
        "ik": {"data": pd.DataFrame(ik)},
        "gcRight": {"data": gc["r"]},
        "gcLeft": {"data": gc["l"]},
        "imu": {"data": pd.DataFrame(imu)},
        "conditions": cond,
    }


def write_camargo_trial(
    root, subject: str, date: str, mode: str, trial: str, tables: dict, skip: tuple[str, ...] = (),
    version: str = "v7",
) -> None:
    """Write one trial's tables as ``<root>/<subject>/<date>/<mode>/<sensor>/<trial>.mat``.

    ``version``: MAT-file format, ``v7`` (fast) or ``v7.3`` (HDF5); mat-io reads both.
    """
    from pathlib import Path

    from matio import save_to_mat

    for sensor, variables in tables.items():
        if sensor in skip:
            continue
        d = Path(root) / subject / date / mode / sensor
        d.mkdir(parents=True, exist_ok=True)
        save_to_mat(str(d / f"{trial}.mat"), variables, version=version)


def write_subject_info(root, rows: list[dict]) -> None:
    from pathlib import Path

    from matio import save_to_mat

    save_to_mat(str(Path(root) / "SubjectInfo.mat"), {"data": pd.DataFrame(rows)})
