"""plant=prosthesis through the real `gaitexp` CLI: closed-loop columns, metrics, figure, realtime experiment."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from .conftest import run_cli

SMALL = ["dataset.n_subjects=1", "dataset.strides_per_mode=6", "dataset.modes=[LW,SA]", "tracking=none", "figures.n_cycles=3"]


def _run(tmp_path: Path, name: str, extra: list[str]) -> tuple[pd.DataFrame, pd.DataFrame, Path]:
    out = tmp_path / name
    run_cli([*SMALL, *extra, f"hydra.run.dir={out}"], cwd=tmp_path)
    return pd.read_parquet(out / "traces.parquet"), pd.read_parquet(out / "metrics.parquet"), out


@pytest.mark.slow
def test_closed_loop_job_and_realtime_experiment(tmp_path: Path):
    traces, metrics, out = _run(tmp_path, "batch", ["controller=virtual_constraint_pd", "plant=prosthesis"])
    for col in ("knee_deg", "ankle_deg", "knee_sim_deg", "ankle_sim_deg", "knee_current_a", "ankle_current_a"):
        assert col in traces, col
    scored = np.isfinite(traces["s_true"])
    assert traces.loc[scored, "knee_sim_deg"].notna().all()
    assert (out / "realtime_tracking.png").is_file()
    pooled = metrics[(metrics["subject"] == "all") & (metrics["mode"] == "LW")].set_index(["signal", "metric"])["value"]
    assert {"knee_sim_vs_desired", "knee_sim_vs_ref", "ankle_sim_vs_desired", "knee_current_a"} <= set(metrics["signal"])
    assert 0.0 < pooled[("knee_sim_vs_desired", "RMSE")] < 10.0
    assert pooled[("knee_current_a", "peak")] <= 15.0 + 1e-9

    rt, rt_metrics, rt_out = _run(tmp_path, "rt", ["+experiment=realtime", "controller.control_period_s=0.001"])
    assert {"s_tilde_batch", "s_hat_batch", "heel_strike_rt", "knee_sim_deg"} <= set(rt.columns)
    assert rt["heel_strike_rt"].sum() > 0.8 * rt["heel_strike_detected"].sum()
    v = rt.loc[np.isfinite(rt["s_true"]), "s_tilde"]
    assert v.notna().all() and v.between(0, 1).all()
    assert (rt_out / "realtime_tracking.png").is_file()
    cfg = (rt_out / "config.yaml").read_text()
    assert "phase_source: stream" in cfg and "control_period_s: 0.001" in cfg
    assert_streamed_equals_batch(rt)


def assert_streamed_equals_batch(rt: pd.DataFrame) -> None:
    """The device's trigger reports the batch segmentation's heel strikes and its phase is the batch phase."""
    first = np.r_[True, rt["trial"].to_numpy()[1:] != rt["trial"].to_numpy()[:-1]]  # the tracker's forced start
    assert np.array_equal(rt["heel_strike_rt"].to_numpy()[~first], rt["heel_strike_detected"].to_numpy()[~first])
    assert np.allclose(rt["s_tilde"], rt["s_tilde_batch"], atol=1e-9, rtol=0, equal_nan=True)
    assert np.allclose(rt["s_hat"], rt["s_hat_batch"], atol=1e-9, rtol=0, equal_nan=True)


@pytest.mark.slow
def test_realtime_thigh_only_device_streams_the_batch_phase(tmp_path: Path):
    rt, _, _ = _run(tmp_path, "rt_thigh", ["+experiment=realtime", "segmentation=thigh", "figures.enabled=false"])
    assert rt["heel_strike_rt"].sum() > 0.8 * np.isfinite(rt["s_true"]).sum() / 250
    assert_streamed_equals_batch(rt)


def test_closed_loop_without_a_pd_controller_is_a_one_line_error(tmp_path: Path):
    from gaitexp import api

    with pytest.raises(ValueError, match=r"plant=prosthesis needs a PD impedance controller \(controller=virtual_constraint_pd\)"):
        api.run([*SMALL, "plant=prosthesis"], output_dir=tmp_path)  # controller=virtual_constraint (no PD): before any estimation
