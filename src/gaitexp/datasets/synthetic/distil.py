"""Developer tool: distil the normative mean/SD curves into ``tables.py`` (Fourier coefficients).

Not used at run time (the shared data folder is not shipped with gaitexp). Re-run with::

    python -m gaitexp.datasets.synthetic.distil ../shared/data/normative > \
        src/gaitexp/datasets/synthetic/tables.py

What is taken from where
------------------------
* Thigh, knee, ankle mean and SD, adult group (22-72 y), of Bovi et al. 2011 (Gait Posture
  33:6-13, supplementary mmc3; file ``bovi2011_mmc3_sagittal.csv``): level walking at natural
  speed (``LW``) and the four imposed speeds (``LWxs, LWs, LWm, LWl``), stair ascent (``SA``)
  and stair descent (``SD``).
* Ankle level: Bovi's ankle has a large constant offset (IOR-gait protocol). All Bovi ankle
  curves are shifted by one constant so that Bovi's adult LW ankle mean equals the mean of the
  LW ankle means of Camargo et al. 2021 (treadmill 1.2 m/s, 8.18 deg) and Winter 1991 (normal
  cadence, -0.48 deg), i.e. 3.85 deg (shift = +23.51 deg). Shapes are untouched.
* Closing the cycles: LW curves close to < 1.7 deg; the small mismatch between 100 % and 0 %
  is blended out over the last 15 % of the cycle.
  Bovi's SA curves do not close (the recorded stair "cycle" ends with the swing onto a level
  landing, README of shared/data): the SA thigh and knee after ~66-70 % are replaced by a
  designed stair-to-stair swing (knots below) that returns to Bovi's own 0 % values. Targets:
  thigh maximum ~55 deg near 95 % with a small retraction (real hip-exo SA strides in
  shared/data: maximum at 92 % of cycle, ~2 deg retraction), knee swing peak ~88 deg at
  ~85 % (Riener R, Rabuffetti M, Frigo C (2002) Gait Posture 15:32-44, stair ascent swing knee
  flexion ~85-95 deg; McFadyen BJ, Winter DA (1988) J Biomech 21:733-744). The SA ankle closes
  (< 1 deg) and is kept.
  Bovi's SD knee/ankle also end on a level-landing swing (knee 24.5 vs 11.4 deg, ankle
  -17 vs -45 deg at 100 vs 0 %): the last ~12-18 % are replaced by a swing that reaches the
  toe-first contact posture of Bovi's 0 % (knee extension, ankle plantarflexion).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

N_HARM_MEAN = 15
N_HARM_SD = 5
ANKLE_SHIFT_DEG = 23.51  # see module docstring
SPEED_TASKS = ("LWxs", "LWs", "LW", "LWm", "LWl")
JOINTS = ("thigh", "knee", "ankle")
_COLS = {"thigh": "thigh_flex", "knee": "knee_flex", "ankle": "ankle_dorsi"}

#: designed replacement knots (phase, value in Bovi units; ankle before the shift)
SA_SWING = {
    "thigh": (0.70, [(0.75, 6.0), (0.80, 20.0), (0.85, 34.0), (0.90, 46.0), (0.95, 55.0), (0.975, 55.6)]),
    "knee": (0.70, [(0.75, 45.0), (0.80, 70.0), (0.85, 87.0), (0.90, 86.0), (0.95, 76.0)]),
}
SD_SWING = {
    "knee": (0.87, [(0.91, 50.0), (0.95, 30.0)]),
    "ankle": (0.82, [(0.86, -19.0), (0.90, -27.0), (0.95, -38.0)]),
}


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def close_blend(m: np.ndarray, start: float = 0.85) -> np.ndarray:
    """Blend the 100 % value into the 0 % value over [start, 1]; returns 101 samples."""
    s = np.linspace(0, 1, len(m))
    return m + (m[0] - m[-1]) * _smoothstep((s - start) / (1 - start))


def replace_tail(m: np.ndarray, cut: float, knots) -> np.ndarray:
    """Keep ``m`` up to phase ``cut``; afterwards a PCHIP through ``knots`` ending at m[0]."""
    from scipy.interpolate import PchipInterpolator

    s = np.linspace(0, 1, len(m))
    keep = s <= cut + 1e-9
    xs = np.concatenate([s[keep], [k[0] for k in knots], [1.0]])
    ys = np.concatenate([m[keep], [k[1] for k in knots], [m[0]]])
    return PchipInterpolator(xs, ys)(s)


def fourier_fit(m: np.ndarray, n_harm: int) -> np.ndarray:
    """Least-squares Fourier coefficients [a0, a1, b1, a2, b2, ...] of a closed 101-sample curve."""
    y = np.asarray(m[:-1], dtype=float)
    s = np.arange(len(y)) / len(y)
    cols = [np.ones_like(s)]
    for j in range(1, n_harm + 1):
        cols += [np.cos(2 * np.pi * j * s), np.sin(2 * np.pi * j * s)]
    A = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return coef


def fourier_eval(coef, s) -> np.ndarray:
    coef = np.asarray(coef, dtype=float)
    s = np.asarray(s, dtype=float)
    out = np.full(s.shape, coef[0])
    for j in range(1, (len(coef) - 1) // 2 + 1):
        out += coef[2 * j - 1] * np.cos(2 * np.pi * j * s) + coef[2 * j] * np.sin(2 * np.pi * j * s)
    return out


def distil(normative_dir: str | Path) -> dict:
    import pandas as pd

    d = pd.read_csv(Path(normative_dir) / "bovi2011_mmc3_sagittal.csv", comment="#")
    tables: dict[str, dict[str, dict[str, list[float]]]] = {}
    resid: dict[str, float] = {}
    for task in SPEED_TASKS + ("SA", "SD"):
        tables[task] = {}
        for j in JOINTS:
            m = d[f"adult_{task}_{_COLS[j]}_mean"].to_numpy(float)
            sd = d[f"adult_{task}_{_COLS[j]}_sd"].to_numpy(float)
            if task == "SA" and j in SA_SWING:
                cut, knots = SA_SWING[j]
                m = replace_tail(m, cut, knots)
                sd = close_blend(sd, 0.7)
            elif task == "SD" and j in SD_SWING:
                cut, knots = SD_SWING[j]
                m = replace_tail(m, cut, knots)
                sd = close_blend(sd, 0.8)
            else:
                m = close_blend(m)
                sd = close_blend(sd)
            if j == "ankle":
                m = m + ANKLE_SHIFT_DEG
            cm = fourier_fit(m, N_HARM_MEAN)
            cs = fourier_fit(sd, N_HARM_SD)
            s = np.arange(100) / 100
            resid[f"{task}/{j}"] = float(np.sqrt(np.mean((fourier_eval(cm, s) - m[:-1]) ** 2)))
            tables[task][j] = {"mean": [round(float(v), 4) for v in cm], "sd": [round(float(v), 4) for v in cs]}
    return {"tables": tables, "resid": resid}


def render(result: dict) -> str:
    lines = [
        '"""Distilled normative gait curves (generated by ``distil.py``; do not edit by hand).',
        "",
        "Fourier coefficients [a0, a1, b1, a2, b2, ...] over the gait cycle (phase 0 = heel strike),",
        "mean and between-subject SD, degrees, for thigh (flexion +), knee (flexion +) and ankle",
        "(dorsiflexion +) of the adult group of Bovi et al. 2011, Gait Posture 33(1):6-13",
        "(supplementary mmc3 via github.com/JonathanCamargo/EpicToolbox @ 8eca2d5e). Ankle shifted",
        f"by +{ANKLE_SHIFT_DEG} deg to the Camargo 2021 / Winter 1991 level; SA swing and SD late swing",
        "redesigned to close the cycle (see distil.py for the knots and their sources).",
        "Fourier fit rms residual (deg): "
        + ", ".join(f"{k} {v:.2f}" for k, v in result["resid"].items() if v > 0.05),
        '"""',
        "",
        "# fmt: off",
        "BOVI_ADULT = {",
    ]
    for task, joints in result["tables"].items():
        lines.append(f"    {task!r}: {{")
        for j, cs in joints.items():
            lines.append(f"        {j!r}: {{")
            for k in ("mean", "sd"):
                lines.append(f"            {k!r}: {cs[k]!r},")
            lines.append("        },")
        lines.append("    },")
    lines += ["}", "# fmt: on", ""]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    sys.stdout.write(render(distil(sys.argv[1] if len(sys.argv) > 1 else "../shared/data/normative")))
