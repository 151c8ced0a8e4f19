"""benchmarks/thigh_restart_evidence.py: gross restarts found, and re-anchoring on ŝ credited only where ŝ knows better."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from thigh_restart_evidence import report, strides  # noqa: E402


def traces(s_hat_knows: bool, n_strides: int = 40, n: int = 200, seed: int = 0) -> pd.DataFrame:
    """Strides of n samples; every 4th restart is off by 0.15 and s̃ keeps that offset. ŝ is the
    true phase (``s_hat_knows``) or s̃ plus noise that says nothing about the offset."""
    rng = np.random.default_rng(seed)
    s_true = np.tile(np.arange(n) / n, n_strides)
    off = np.repeat(np.where(np.arange(n_strides) % 4 == 0, 0.15, 0.0), n)
    s_tilde = (s_true + off) % 1.0
    s_hat = s_true.copy() if s_hat_knows else (s_tilde + rng.normal(0.0, 0.05, s_true.size)) % 1.0
    hs = np.zeros(s_true.size, dtype=bool)
    hs[::n] = True
    stage = np.tile((np.arange(n) >= n // 2).astype(int), n_strides)  # stance the first half
    return pd.DataFrame({"trial": "t", "s_true": s_true, "s_hat": s_hat, "s_tilde": s_tilde,
                         "heel_strike_detected": hs, "stage": stage})


def test_gross_restarts_are_counted_and_a_knowing_s_hat_is_credited():
    res = report(strides(traces(True), 0.10, (0.2, 0.45)))
    assert res["n_strides"] == 39  # restart to restart
    assert res["gross_pct"] == pytest.approx(100.0 * 10 / 39)
    assert res["by_fifth"]["gross"]["s_tilde_rms_pct"][0] == pytest.approx(15.0, abs=1e-6)
    assert res["by_fifth"]["gross"]["s_hat_rms_pct"][0] == pytest.approx(0.0, abs=1e-9)
    d = res["disagreement"]
    assert d["corr_d_minus_e"] == pytest.approx(1.0, abs=1e-9)
    assert d["best_sse_change_pct"] == pytest.approx(-100.0, abs=1e-6) and d["best_rule"]["gain"] == 1.0


def test_an_uninformative_s_hat_gains_nothing():
    d = report(strides(traces(False), 0.10, (0.2, 0.45)))["disagreement"]
    assert abs(d["corr_d_minus_e"]) < 0.5
    assert d["best_sse_change_pct"] > -5.0
