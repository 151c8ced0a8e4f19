"""The published numbers of Chen et al. 2022 (Tables II and III), stored in ``paper_tables/``."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent / "paper_tables"
CITATION = (
    "Chen X, Chen C, Wang Y, Yang B, Ma T, Leng Y, Fu C (2022). A Piecewise Monotonic Gait Phase "
    "Estimation Model for Controlling a Powered Transfemoral Prosthesis in Various Locomotion Modes. "
    "IEEE Robotics and Automation Letters."
)
#: estimator entry -> the paper's method name (Table III)
PAPER_METHODS = {"piecewise_sigmoid": "Ours: φ", "atan2_int": "φ & ∫φ", "atan2_dot": "φ & φ̇"}
PAPER_METHODS_TEX = {
    "piecewise_sigmoid": r"Ours: $\phi$",
    "atan2_int": r"$\phi$ \& $\int\phi$",
    "atan2_dot": r"$\phi$ \& $\dot\phi$",
}
TABLE2_MODES = ("LW", "RA", "RD", "SA", "SD", "LW-RA", "RA-LW", "LW-RD", "RD-LW", "LW-SA", "SA-LW", "LW-SD", "SD-LW")
TABLE3_MODES = ("LW_slow", "LW_fast", "RA", "RD", "SA", "SD")


@lru_cache(maxsize=None)
def paper_table(name: str) -> pd.DataFrame:
    """``table2`` (mode, signal, metric, value) or ``table3`` (+ method), values as floats."""
    path = HERE / f"{name}.csv"
    if not path.is_file():
        raise FileNotFoundError(f"no paper table {name!r} in {HERE}")
    df = pd.read_csv(path, comment="#")
    df["value"] = df["value"].astype(float)
    return df


@lru_cache(maxsize=None)
def _lookup(table: str) -> dict:
    df = paper_table(table)
    method = df["method"] if "method" in df else [None] * len(df)
    return {(m, me, s, k): float(v) for m, me, s, k, v in zip(df["mode"], method, df["signal"], df["metric"], df["value"])}


def paper_value(table: str, mode: str, signal: str, metric: str, method: str | None = None) -> float | None:
    """The published value, or None (mode/method/signal not in that table)."""
    lut = _lookup(table)
    if table == "table2":
        method = None
    return lut.get((mode, method, signal, metric))
