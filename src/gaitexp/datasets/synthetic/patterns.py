"""Mean joint patterns per locomotion mode, built from the distilled normative tables.

Everything is a function of the stride phase s in [0, 1] (0 = heel strike), sampled on a
fine closed grid (``GRID`` points, last == first) and looked up by linear interpolation.

Sources (see also ``distil.py`` / ``tables.py``)
* LW: Bovi et al. 2011 adult curves at natural speed and four imposed speeds; a continuous
  speed interpolates between them. Bovi's CSV does not carry the measured speeds of its
  classes; the nominal speeds below are assumptions, ordered by the measured thigh ROM
  (39.1, 41.9, 42.7, 44.9, 53.7 deg for xs, s, natural, m, l) and the double-support times.
* SA, SD: Bovi 2011 (cycle closed in ``distil.py``).
* RA, RD: no normative ramp curves are available. LW plus smooth phase-dependent offsets
  (periodic spline through the knots below), sized for a ~10 deg ramp after
  McIntosh AS et al. (2006) J Biomech 39:2491-2502 and Lay AN, Hass CJ, Gregor RJ (2006)
  J Biomech 39:1621-1628 (ascent: hip flexion at initial contact up ~1-1.6 deg per deg of
  incline with similar peak extension, knee ~15 deg more flexed at contact, ankle more
  dorsiflexed through stance; descent: reduced hip/thigh ROM mostly from less extension in
  late stance, larger knee flexion in loading and late stance, more plantarflexed contact).
  Magnitudes cross-checked against the hip-exo ramp strides of shared/data (thigh max/min
  43.8/-21.9 deg RA, 24.8/-4.8 deg RD, LW 27.0/-18.6 deg; README section 4).
* Stride times relative to LW: hip-exo medians (README section 4: LW 1.13, RA 1.15,
  RD 1.04, SA 1.15, SD 1.02 s). LW stride time vs speed: T = 1.10 s (1.2 m/s) * (v/1.2)^-0.45
  (cadence ~ v^0.45; Winter 1991: 1.14 s at 1.33 m/s; Grieve DW (1968) Physiotherapy 54:452).
* Toe-off: Bovi 2011 ipsilateral foot-off (adult): LWxs 66.2, LWs 63.3, LW 63.2, LWm 62.3,
  LWl 59.6, SA 69.9, SD 70.6 % of cycle; ramps 64 % (McIntosh 2006 reports stance
  fractions close to level walking).
"""
from __future__ import annotations

import functools

import numpy as np

from .tables import BOVI_ADULT

GRID = 1001
S_GRID = np.linspace(0.0, 1.0, GRID)
JOINTS = ("thigh", "knee", "ankle")
STEADY = ("LW", "RA", "RD", "SA", "SD")

#: assumed nominal speeds (m/s) of Bovi's LW classes, see module docstring
LW_SPEEDS = {"LWxs": 0.55, "LWs": 0.95, "LW": 1.20, "LWm": 1.40, "LWl": 1.75}
LW_TOE_OFF = {"LWxs": 0.662, "LWs": 0.633, "LW": 0.632, "LWm": 0.623, "LWl": 0.596}
TOE_OFF = {"RA": 0.64, "RD": 0.64, "SA": 0.699, "SD": 0.706}
STRIDE_RATIO = {"LW": 1.0, "RA": 1.15 / 1.13, "RD": 1.04 / 1.13, "SA": 1.15 / 1.13, "SD": 1.02 / 1.13}
#: transition strides (the stride landing on the new terrain): stride time relative to LW and
#: the blend window (phase where the old pattern starts / finishes turning into the new one).
#: Calibrated on the hip-exo transition strides of shared/data (README section 4: durations
#: LW-RA 1.15, RA-LW 1.19, LW-RD 1.12, RD-LW 1.07, LW-SA 1.11, SA-LW 1.31, LW-SD 1.16,
#: SD-LW 1.09 s vs LW 1.13 s; stance extension: LW-RA/LW-SA stay level-like, LW-RD and
#: especially LW-SD already shorten the level stance, SA-LW pushes off like LW).
TRANSITIONS = {
    "LW-RA": (1.15 / 1.13, 0.50, 0.92), "RA-LW": (1.19 / 1.13, 0.25, 0.85),
    "LW-RD": (1.12 / 1.13, 0.20, 0.90), "RD-LW": (1.07 / 1.13, 0.25, 0.85),
    "LW-SA": (1.11 / 1.13, 0.50, 0.92), "SA-LW": (1.31 / 1.13, 0.10, 0.70),
    "LW-SD": (1.16 / 1.13, 0.00, 0.70), "SD-LW": (1.09 / 1.13, 0.10, 0.75),
}
#: stride-time CV multiplier per mode (descents are less regular; hip-exo spread, paper Sec. VI)
CV_FACTOR = {"LW": 1.0, "RA": 1.1, "RD": 1.3, "SA": 1.2, "SD": 1.5}
#: heel-strike impact scale on the foot accelerometer (descents land harder)
IMPACT_FACTOR = {"LW": 1.0, "RA": 0.9, "RD": 1.2, "SA": 1.0, "SD": 1.1}
#: foot-sensor swing: peak upward acceleration (m/s^2) just after push-off; the lift height
#: follows from the swing duration (``sensors.swing_acc``), so the mid-swing trough is ~-0.95x
#: and the pre-contact hump ~+0.4x of it whatever the cadence (Xsens foot/shank sensor in
#: shared/data, LW: ~+6.5 near toe-off, ~-6 mid swing, ~+1..2 m/s^2 before contact)
FOOT_SWING_ACC = {"LW": 6.5, "RA": 7.0, "RD": 6.0, "SA": 4.0, "SD": 5.0}
#: net rise per stride (m; two 0.17 m steps on stairs)
FOOT_RISE = {"LW": 0.0, "RA": 0.0, "RD": 0.0, "SA": 0.34, "SD": -0.34}
T_LW_REF_S = 1.10
SPEED_EXP = -0.45
STAIR_TREAD_M = 0.28

#: ramp offsets at 10 deg incline: (phase, deg) knots of a periodic cubic spline
RAMP_DELTA = {
    "RA": {
        "thigh": [(0.0, 16.0), (0.1, 11.5), (0.2, 6.9), (0.3, 2.9), (0.4, -0.3), (0.5, -2.2),
                  (0.6, -3.2), (0.7, -1.3), (0.8, 4.2), (0.9, 11.8), (0.95, 15.5)],
        "knee": [(0.0, 14.0), (0.05, 10.0), (0.1, 4.0), (0.2, 1.0), (0.3, 2.0), (0.45, 3.0),
                 (0.6, 2.0), (0.7, 3.0), (0.8, 6.0), (0.9, 12.0), (0.95, 15.0)],
        "ankle": [(0.0, 6.0), (0.1, 8.0), (0.3, 8.0), (0.45, 7.0), (0.55, 3.0), (0.62, 0.0),
                  (0.75, 2.0), (0.9, 5.0)],
    },
    "RD": {
        "thigh": [(0.0, -3.5), (0.1, 1.8), (0.2, 6.0), (0.3, 7.7), (0.4, 10.3), (0.5, 12.3),
                  (0.6, 10.0), (0.7, 3.9), (0.8, -1.3), (0.9, -4.3)],
        "knee": [(0.0, 3.0), (0.1, 8.0), (0.2, 12.0), (0.3, 15.0), (0.4, 16.0), (0.5, 14.0),
                 (0.6, 8.0), (0.7, 5.0), (0.8, 3.0), (0.9, 2.0)],
        "ankle": [(0.0, -4.0), (0.05, -5.0), (0.15, 3.0), (0.3, 4.0), (0.45, 3.0), (0.6, 0.0),
                  (0.8, -1.0), (0.9, -3.0)],
    },
}


def fourier_eval(coef, s) -> np.ndarray:
    coef = np.asarray(coef, dtype=float)
    s = np.asarray(s, dtype=float)
    out = np.full(s.shape, coef[0])
    for j in range(1, (len(coef) - 1) // 2 + 1):
        w = 2 * np.pi * j * s
        out += coef[2 * j - 1] * np.cos(w) + coef[2 * j] * np.sin(w)
    return out


def smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def periodic_spline(knots, s) -> np.ndarray:
    from scipy.interpolate import CubicSpline

    xs = np.array([k[0] for k in knots] + [1.0])
    ys = np.array([k[1] for k in knots] + [knots[0][1]])
    return CubicSpline(xs, ys, bc_type="periodic")(np.mod(s, 1.0))


def _bovi(task: str, joint: str) -> tuple[np.ndarray, np.ndarray]:
    t = BOVI_ADULT[task][joint]
    return fourier_eval(t["mean"], S_GRID), np.maximum(fourier_eval(t["sd"], S_GRID), 0.5)


def _lw_weights(speed: float) -> list[tuple[str, float]]:
    names = sorted(LW_SPEEDS, key=LW_SPEEDS.get)
    v = np.array([LW_SPEEDS[n] for n in names])
    x = float(np.clip(speed, v[0], v[-1]))
    i = int(np.clip(np.searchsorted(v, x) - 1, 0, len(v) - 2))
    w = (x - v[i]) / (v[i + 1] - v[i])
    return [(names[i], 1 - w), (names[i + 1], w)]


def lw_toe_off(speed: float) -> float:
    return float(sum(w * LW_TOE_OFF[n] for n, w in _lw_weights(speed)))


def lw_stride_time(speed: float) -> float:
    return T_LW_REF_S * (max(speed, 0.3) / 1.2) ** SPEED_EXP


@functools.lru_cache(maxsize=32)
def mode_templates(speed: float = 1.2, incline_deg: float = 10.0) -> dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """Population mean and SD curves (on ``S_GRID``) of the five steady modes, LW at ``speed``.

    Cached: the returned arrays are shared, never modify them in place."""
    out: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
    lw = {}
    for j in JOINTS:
        m = np.zeros(GRID)
        sd = np.zeros(GRID)
        for name, w in _lw_weights(speed):
            mm, ss = _bovi(name, j)
            m += w * mm
            sd += w * ss
        lw[j] = (m, sd)
    out["LW"] = lw
    for ramp in ("RA", "RD"):
        out[ramp] = {}
        for j in JOINTS:
            m, sd = lw[j]
            delta = periodic_spline(RAMP_DELTA[ramp][j], S_GRID) * (incline_deg / 10.0)
            out[ramp][j] = (m + delta, sd * (1.0 + 0.02 * abs(incline_deg)))  # ramps vary more
    for st in ("SA", "SD"):
        out[st] = {j: _bovi(st, j) for j in JOINTS}
    return out


#: late-swing retraction (deg, swing maximum minus heel-strike value) at retraction_depth = 1.
#: Bovi 2011 mean curves (optoelectronic thigh, force-plate contacts) show LW 1.8, RD 3.2
#: (derived), SA 1.0, SD 15.0 deg; the IMU thigh angles of shared/data show per-stride medians
#: LW 6.6 (hip-exo) / 8.6 (Xsens), RA 0.6, RD 8.0, SA 1.3, SD 19.9 deg (the RD/SD heel strikes
#: there are probably 5-10 % late, which inflates them). The generator imitates IMU data, so
#: depth 1 uses values between the two: LW 6, RD 5, SD 16; RA/SA keep their small template value.
RETRACTION_DEG = {"LW": 6.0, "RA": None, "RD": 5.0, "SA": None, "SD": 16.0}


def set_retraction(thigh: np.ndarray, mode: str, depth: float, search_from: float = 0.55,
                   taper: float = 0.35) -> np.ndarray:
    """Impose the late-swing retraction: from the swing maximum the thigh falls monotonically
    (smoothstep) by ``depth * RETRACTION_DEG[mode]`` (or ``depth`` x the template's own drop for
    modes without a target) to heel strike; early stance is shifted by the change of the
    heel-strike value, tapering to zero over ``taper`` of the cycle, so the cycle stays closed
    and smooth. ``depth = 0``: the thigh stays at its maximum until heel strike (no retraction).
    """
    th = np.asarray(thigh, dtype=float).copy()
    target = RETRACTION_DEG.get(mode)
    i0 = int(search_from * (GRID - 1))
    i1 = int(0.95 * (GRID - 1)) if target is not None else GRID  # the swing peak precedes contact
    im = i0 + int(np.argmax(th[i0:i1]))
    mx = th[im]
    drop = depth * (target if target is not None else max(mx - th[-1], 0.0))
    u = (S_GRID[im:] - S_GRID[im]) / max(1.0 - S_GRID[im], 1e-9)
    th[im:] = mx - drop * smoothstep(u)
    e = th[-1] - thigh[0]
    th[:-1] += e * (1.0 - smoothstep(S_GRID[:-1] / taper))
    th[-1] = th[0]
    return th
