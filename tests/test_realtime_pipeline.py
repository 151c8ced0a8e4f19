"""`gaitexp-pipeline run realtime` end to end on a small tidy tree shaped like the shared one
(hipexo/: thigh only, several modes, two subjects; xsens/: foot IMU and knee, level walking)."""
from __future__ import annotations

import pandas as pd
import pytest

from gaitexp.datasets.testing import gait_frame
from gaitexp.pipelines import runner
from gaitexp.pipelines.spec import find_spec

CIRCUIT = ["LW"] * 3 + ["LW-RA"] + ["RA"] * 3 + ["RA-LW"] + ["LW"] * 2 + ["LW-SD"] + ["SD"] * 3 + ["SD-LW"] + ["LW"] * 3


def write_tree(root):
    """Two HipExo-like subjects (thigh only, one circuit per leg) and one Xsens-like walk (knee + foot acceleration)."""
    (root / "hipexo").mkdir(parents=True)
    (root / "xsens").mkdir()
    for i, subject in enumerate(("AB01", "AB02")):
        for j, side in enumerate("LR"):
            df = gait_frame(duration_s=19.5, stride_s=1.0 + 0.05 * i, mode=CIRCUIT, seed=10 * i + j, foot_acc=False)
            df.drop(columns=["knee_deg", "ankle_deg"]).to_parquet(root / "hipexo" / f"{subject}_CW_ZI_1_{side}.parquet")
    for j, side in enumerate("LR"):
        df = gait_frame(duration_s=20.0, rate_hz=100.0, stride_s=1.1, mode="LW", seed=50 + j)
        df.drop(columns=["ankle_deg"]).to_parquet(root / "xsens" / f"walk_4_{side}.parquet")


def md_rows(path) -> dict[str, list[str]]:
    """Markdown table body: first cell -> the other cells."""
    rows = {}
    for line in path.read_text().splitlines()[4:]:
        if line.startswith("| "):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows[cells[0]] = cells[1:]
    return rows


@pytest.mark.slow
def test_realtime_pipeline_on_a_small_tree(tmp_path):
    write_tree(tmp_path / "data")
    spec = find_spec("realtime")
    rep = runner.run_pipeline(spec, extra=["dataset=tidy", f"dataset.root={tmp_path / 'data'}"],
                              outputs=tmp_path / "out", workers=1, mlflow=False)
    assert rep.count("ran") == len(rep.jobs) == 18
    tables = rep.out_dir / "tables"
    pooled = md_rows(tables / "thigh_only_pooled.md")
    assert len(pooled) == 14
    recorded, streamed = pooled["recorded (`segmentation=events`), in-sample"], pooled["`segmentation=thigh`, streaming, LOSO"]
    assert recorded[3:] == ["-"] * 4  # no trigger report on the recorded heel strikes
    assert all(c not in ("-", "") for c in recorded[:3] + streamed)  # linear + circular s̃, ŝ circ, trigger
    hmm = pooled["where the phase wraps (`phase_hmm`), streaming, LOSO"]
    hmm_batch = pooled["`phase_hmm` (no heel strikes read), batch, LOSO"]
    assert hmm[1] == hmm[2] and all(c not in ("-", "") for c in hmm)  # s̃ = ŝ; the wraps' trigger report
    assert hmm[:3] == hmm_batch[:3] and hmm_batch[3:] == ["-"] * 4  # batch = streaming; no device heel strikes in batch
    per_mode = pd.read_csv(tables / "thigh_only_s_tilde_circ_per_mode.csv")
    assert {"LW", "RA", "SD", "LW-RA", "SD-LW", "all"} <= set(per_mode.columns)
    hs = md_rows(tables / "thigh_only_heel_strikes.md")
    assert {"LW", "RA", "SD", "all"} <= set(hs) and len(hs["all"]) == 1 + 5 * 4  # recorded + 5 detectors x 4
    assert all(c != "-" for c in hs["all"])
    foot = md_rows(tables / "foot_imu.md")
    assert set(foot) == {"recorded (`segmentation=events`)", "`segmentation=foot_acc`, batch", "`segmentation=foot_acc`, streaming",
                         "where the phase wraps (`phase_hmm`, thigh only, no trigger), streaming"}
    assert foot["`segmentation=foot_acc`, streaming"][-1] != "-"  # knee tracking on the simulated prosthesis
    assert "(7.50)" in (tables / "foot_imu_vs_paper.md").read_text()  # the paper's real-time s̃ RMSE beside
    figs = rep.out_dir / "figures"
    for mode in ("LW", "RA", "SD", "LW-RA", "SD-LW"):
        assert (figs / f"fig7_thigh_only_{mode}.png").stat().st_size > 10_000
    assert (figs / "fig7_foot_imu_LW.png").is_file()
