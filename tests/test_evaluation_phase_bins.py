"""Circular phase metrics and per-phase-bin error profiles (hand-computed)."""
import numpy as np
import pandas as pd
import pytest

from gaitexp.evaluation.metrics import compute_metrics, mlflow_metrics
from gaitexp.evaluation.phase_bins import phase_bin_errors, write_phase_bins
from gaitexp.evaluation.protocols import InSample, LeaveOneSubjectOut


def traces():
    s_true = np.array([0.01, 0.02, 0.51, 0.52, 0.98, 0.99])
    s_hat = np.array([0.99, 0.02, 0.55, 0.52, 0.98, 0.01])
    return pd.DataFrame({"s_true": s_true, "s_hat": s_hat, "s_tilde": s_true, "mode": ["LW"] * 3 + ["SD"] * 3,
                         "subject": ["AB01"] * 6})


def test_circular_rows_beside_plain_ones():
    m = compute_metrics(traces())
    pooled = m[(m["subject"] == "all") & (m["mode"] == "all") & (m["signal"] == "s_hat")].set_index("metric")["value"]
    d_plain = np.array([98, 0, 4, 0, 0, -98.0])
    d_circ = np.array([-2, 0, 4, 0, 0, 2.0])
    assert pooled["RMSE"] == pytest.approx(np.sqrt(np.mean(d_plain**2)))
    assert pooled["RMSE_circ"] == pytest.approx(np.sqrt(np.mean(d_circ**2)))
    assert pooled["ME_circ"] == pytest.approx(d_circ.mean())
    assert "s_hat.rmse_circ.all" in mlflow_metrics(m)


def test_phase_bins_hand_computed(tmp_path):
    from gaitexp.tracking.job_figures import phase_bin_figure

    b = write_phase_bins(traces(), tmp_path, n_bins=2)
    phase_bin_figure(b, tmp_path / "phase_bin_error.png")
    assert (tmp_path / "phase_bins.parquet").is_file() and (tmp_path / "phase_bin_error.png").is_file()
    lw = b[(b["mode"] == "LW") & (b["signal"] == "s_hat")].set_index("bin")
    # LW: bin 0 holds errors 98, 0; bin 1 holds 4
    assert lw.loc[0, "n"] == 2 and lw.loc[0, "RMSE"] == pytest.approx(np.sqrt(98**2 / 2))
    assert lw.loc[0, "RMSE_circ"] == pytest.approx(np.sqrt(4 / 2))
    assert lw.loc[1, "ME"] == pytest.approx(4.0)
    pooled = b[(b["mode"] == "all") & (b["signal"] == "s_hat")]
    assert pooled["n"].sum() == 6
    assert list(pooled["lo_pct"]) == [0.0, 50.0]


def test_bins_ignore_unscored_samples():
    tr = traces()
    tr.loc[0, "s_true"] = np.nan
    b = phase_bin_errors(tr, n_bins=4)
    assert b[(b["mode"] == "all") & (b["signal"] == "s_hat")]["n"].sum() == 5


def test_protocol_splits():
    assert InSample().splits(["b", "a", "b"]) == [("all", ["a", "b"], ["a", "b"])]
    folds = LeaveOneSubjectOut().splits(["AB01", "AB02", "AB03", "AB01"])
    assert [f[0] for f in folds] == ["AB01", "AB02", "AB03"]
    for name, train, test in folds:
        assert test == [name] and name not in train and len(train) == 2
    with pytest.raises(ValueError):
        LeaveOneSubjectOut().splits(["AB01"])
