"""The Python API: docs/python_api.md and the README's Python block run as written; gaitexp.run
equals the CLI job."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "python_api.md"
README = ROOT / "README.md"
REAL = ROOT.parent / "shared" / "data" / "real"


@pytest.mark.slow
@pytest.mark.real_data
def test_walkthrough_runs_as_written(monkeypatch):
    if not REAL.is_dir():
        pytest.skip(f"{REAL} absent: the walkthrough uses the shared real recordings")
    monkeypatch.chdir(ROOT)
    ns: dict = {"__name__": "walkthrough"}
    for code in re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S):
        exec(compile(code, str(DOC), "exec"), ns)  # noqa: S102 - the page is the test
    table = ns["table"]
    assert list(table.columns) == ["piecewise_sigmoid + kalman", "time_based + kalman_adaptive"]
    assert {"LW", "RA", "RD", "SA", "SD"} <= set(table.index) and table.notna().all().all()
    assert (ROOT / "outputs" / "python_api_walkthrough.png").stat().st_size > 5_000
    assert ns["paper"].summary["n_folds"] == len({t.subject for t in ns["trials"]})


@pytest.mark.slow
@pytest.mark.real_data
def test_readme_python_block_runs_as_written(tmp_path, monkeypatch):
    """The README's ``## Python API`` block, in a fresh folder (its store and job folder there),
    the recordings' relative path pointed at the shared data."""
    if not REAL.is_dir():
        pytest.skip(f"{REAL} absent: the README's block reads the shared real recordings")
    section = README.read_text().split("## Python API", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1 and '"../shared/data/real"' in blocks[0]
    monkeypatch.chdir(tmp_path)
    ns: dict = {"__name__": "readme"}
    exec(compile(blocks[0].replace('"../shared/data/real"', repr(str(REAL))), str(README), "exec"), ns)  # noqa: S102
    assert ns["r"].metrics.query("signal == 's_tilde' and metric == 'RMSE' and mode == 'all'").shape[0] >= 1
    assert (tmp_path / "outputs" / "mlflow.db").is_file()  # the CLI job's MLflow run, in the default store
    assert ns["cfg"].smoother is not None
    m = ns["res"].metrics
    assert {"LW", "SD"} <= set(m["mode"]) and ns["res"].summary["n_folds"] == len({t.subject for t in ns["trials"]})


@pytest.mark.slow
def test_run_equals_the_cli_job(tmp_path):
    """`gaitexp.run(['estimator=atan2_dot'])` and `gaitexp estimator=atan2_dot`: same metrics."""
    import gaitexp

    tiny = ["estimator=atan2_dot", "dataset.n_subjects=2", "dataset.strides_per_mode=4", "figures.enabled=false",
            f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}"]  # fmt: skip
    r = gaitexp.run([*tiny, f"hydra.run.dir={tmp_path / 'api'}"])
    cli = subprocess.run([sys.executable, "-m", "gaitexp.entry.app", *tiny, f"hydra.run.dir={tmp_path / 'cli'}"],
                         capture_output=True, text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})  # fmt: skip
    assert cli.returncode == 0, cli.stderr[-2000:]
    from_cli = pd.read_parquet(tmp_path / "cli" / "metrics.parquet")
    pd.testing.assert_frame_equal(r.metrics.reset_index(drop=True), from_cli, check_exact=True)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "api" / "metrics.parquet"), from_cli, check_exact=True)
    assert set(r.models) == {"all"} and {"estimator", "smoother", "controller", "profiles"} <= set(r.models["all"])
    assert len(r.traces) > 0 and r.summary["n_folds"] == 1
