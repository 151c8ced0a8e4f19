"""benchmarks/thigh_error_budget.py: scored samples split into irregular strides, gross restarts and the rest."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from thigh_error_budget import CLASSES, budget, budget_per_mode, gross_at_rest_pct, sample_classes, trial_classes  # noqa: E402

RATE_HZ = 100.0


def one_trial(stride_s=(1.0, 1.0, 2.0, 1.0, 1.0), restart_off=(0.0, 0.0, 0.0, 0.3, 0.0)):
    """A trial of recorded strides; the tracker restarts at each recorded heel strike, off by ``restart_off``
    (fraction of the cycle) and then runs at the true rate. Returns time, s_true, s_tilde, detected."""
    edges = np.r_[0.0, np.cumsum(stride_s)]
    t = np.arange(0.0, edges[-1], 1.0 / RATE_HZ)
    k = np.searchsorted(edges, t, side="right") - 1
    s_true = (t - edges[k]) / np.asarray(stride_s)[k]
    s_tilde = (s_true + np.asarray(restart_off)[k]) % 1.0
    detected = np.zeros(len(t), bool)
    detected[np.searchsorted(t, edges[:-1])] = True
    s_true[-1] = np.nan  # an unscored sample
    return t, s_true, s_tilde, detected


def test_classes_of_one_trial():
    t, s, st, det = one_trial()
    cls = trial_classes(t, s, st, det)
    names = {c: i for i, c in enumerate(CLASSES)}
    assert cls[-1] == -1  # not scored
    assert (cls[(t >= 2.0) & (t < 4.0)] == names["irregular stride"]).all()  # the 2 s stride (median 1 s)
    assert (cls[(t >= 4.0) & (t < 5.0)] == names["gross restart"]).all()  # restarted 30 % off
    assert (cls[t < 2.0] == names["rest"]).all()
    # a 10 % restart error is under the 15 % gate: rest
    t, s, st, det = one_trial(restart_off=(0.0, 0.0, 0.0, 0.1, 0.0))
    assert (trial_classes(t, s, st, det)[(t >= 4.0) & (t < 5.0)] == names["rest"]).all()


def test_budget_shares_and_gross_at_rest():
    t, s, st, det = one_trial(restart_off=(0.02, 0.02, 0.0, 0.3, 0.02))
    traces = pd.DataFrame({"time_s": t, "trial": "T1", "mode": "LW", "s_true": s, "s_tilde": st,
                           "heel_strike_detected": det})
    samples = sample_classes(traces)
    tab = budget(samples)
    assert tab["samples_pct"][list(CLASSES)].sum() == pytest.approx(100.0)
    assert tab["sq_error_share"][list(CLASSES)].sum() == pytest.approx(1.0)
    assert tab.loc["gross restart", "rmse_circ_pct"] == pytest.approx(30.0, abs=1e-6)
    rest = samples["class"] == "rest"
    assert tab.loc["rest", "rmse_circ_pct"] == pytest.approx(np.sqrt((samples.err_pct[rest] ** 2).mean()))
    # the gross interval at the rest's error: the pooled RMSE falls from the all-sample value to ~2 %
    assert tab.loc["all", "rmse_circ_pct"] > 10.0
    assert gross_at_rest_pct(samples) == pytest.approx(np.sqrt((samples.err_pct[~(samples["class"] == "gross restart")] ** 2).sum()
                                                               / len(samples) + (samples["class"] == "gross restart").mean()
                                                               * (samples.err_pct[rest] ** 2).mean()))
    assert gross_at_rest_pct(samples) < 3.0


def test_missing_column_is_one_line_error():
    with pytest.raises(SystemExit, match="heel_strike_detected"):
        sample_classes(pd.DataFrame({"time_s": [0.0], "trial": ["a"], "mode": ["LW"], "s_true": [0.0], "s_tilde": [0.0]}))


def test_per_mode_shares_sum_to_the_class_shares():
    parts = []
    for trial, mode, off in (("T1", "LW", (0.02, 0.02, 0.0, 0.3, 0.02)), ("T2", "SD", (0.05, 0.05, 0.05, 0.05, 0.05))):
        t, s, st, det = one_trial(restart_off=off)
        parts.append(pd.DataFrame({"time_s": t, "trial": trial, "mode": mode, "s_true": s, "s_tilde": st,
                                   "heel_strike_detected": det}))
    samples = sample_classes(pd.concat(parts, ignore_index=True))
    per = budget_per_mode(samples)
    tab = budget(samples)
    for c in CLASSES:
        assert per[c].sum() == pytest.approx(tab.loc[c, "sq_error_share"])
    assert per.loc["SD", "gross restart"] == 0.0 and per.loc["LW", "gross restart"] > 0.5
    assert per.index[0] == "LW"  # sorted by the mode's RMSE (the 30 % restart)
