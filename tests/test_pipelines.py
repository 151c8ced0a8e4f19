"""gaitexp-pipeline: format, job cache, tables beside the paper, report command."""
from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from gaitexp import pipeline_cli
from gaitexp.pipelines import runner
from gaitexp.pipelines.cache import job_key
from gaitexp.pipelines.paper import HERE, paper_table, paper_value
from gaitexp.pipelines.spec import PipelineError, available, load_spec, pipelines_dir

TINY = "dataset=synthetic dataset.n_subjects=2 dataset.strides_per_mode=5 tracking=none figures.enabled=false"

SMALL = f"""
description: tiny Table III
overrides: [{", ".join(TINY.split())}, "dataset.modes=[LW_slow,RA]"]
sweep:
  estimator: [piecewise_sigmoid, atan2_int]
deps:
  - ${{dataset.root}}/${{dataset.pattern}}
outs:
  - {{kind: table3, name: table3}}
  - {{kind: table2, name: table2, job: piecewise_sigmoid}}
  - {{kind: compare, name: compare, figure: false}}
"""

FIGS = f"""
overrides: [{", ".join(TINY.split())}, "dataset.modes=[LW]", estimator=piecewise_sigmoid]
jobs:
  - {{label: with_retraction, overrides: [estimator.retraction=true]}}
  - {{label: without_retraction, overrides: [estimator.retraction=false]}}
keep: [traces, models]
outs:
  - {{kind: ablation, name: ablation, modes: [LW]}}
  - {{kind: model, name: model, job: with_retraction, modes: [LW]}}
  - {{kind: curves, name: curves, modes: [LW]}}
"""


@pytest.fixture()
def small(tmp_path):
    d = tmp_path / "pipelines"
    d.mkdir()
    (d / "small.yaml").write_text(SMALL)
    return load_spec(d / "small.yaml"), tmp_path / "out"


def test_paper_tables_transcribed():
    t2, t3 = paper_table("table2"), paper_table("table3")
    assert len(t2) == 13 * 4 * 3 and len(t3) == 6 * 3 * 3 * 3
    assert paper_value("table2", "LW", "s_tilde", "RMSE") == pytest.approx(1.25)
    assert paper_value("table2", "SD-LW", "knee", "RMSE") == pytest.approx(8.69)
    assert paper_value("table3", "SD", "s_tilde", "RMSE", method="piecewise_sigmoid") == pytest.approx(17.73)
    assert paper_value("table3", "LW_slow", "knee", "r", method="atan2_dot") == pytest.approx(0.25)
    for name in ("table2", "table3"):
        assert (HERE / f"{name}.csv").read_text().startswith("# Chen X")  # citation header


def test_spec_expand_sweep_times_jobs(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("overrides: [a=1]\njobs: [{label: j1, overrides: [b=2]}, {label: j2}]\nsweep: {estimator: [e1, e2]}\n")
    jobs = load_spec(p).expand(["dataset=tidy"])
    assert [j.label for j in jobs] == ["j1,e1", "j1,e2", "j2,e1", "j2,e2"]
    assert jobs[0].overrides == ("a=1", "b=2", "estimator=e1", "dataset=tidy")
    assert jobs[3].choices == {"estimator": "e2"}


def test_spec_rejects_unknown_keys_and_kinds(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("sweeps: {estimator: [a]}\n")
    with pytest.raises(PipelineError, match="unknown key"):
        load_spec(p)
    p.write_text("outs: [{kind: nope}]\n")
    with pytest.raises(PipelineError, match="unknown out kind 'nope'"):
        runner.run_pipeline(load_spec(p), outputs=tmp_path / "o")


def test_list_shows_every_pipeline(capsys):
    assert pipeline_cli.main(["list"]) == 0
    out = capsys.readouterr().out
    names = set(available())
    assert {"paper_table2", "paper_table3", "paper_fig_curves", "paper_fig_model", "ablation_retraction", "realtime", "beyond_paper"} <= names
    for name in names:
        assert name in out


@pytest.mark.slow
def test_repo_pipelines_compose_or_name_the_missing_entry():
    """Typos in a pipeline fail here; an entry that has not landed yet must be named."""
    for name, path in available().items():
        spec = load_spec(path)
        composed, missing = runner.compose_jobs(spec, spec.expand(), skip_missing=True)
        for label, msg in missing:
            assert "Could not find" in msg, f"{name}/{label}: {msg}"
        assert len(composed) + len(missing) == len(spec.expand())


def test_end_to_end_tables_and_cache_reuse(small, monkeypatch, capsys):
    spec, out = small
    rep = runner.run_pipeline(spec, outputs=out, workers=1, mlflow=False)
    assert rep.count("ran") == 2 and rep.out_dir == out / "small"
    md = (out / "small" / "tables" / "table3.md").read_text()
    # rows of the tiny run, with the paper's numbers beside gaitexp's
    assert "| LW_slow | Ours: φ |" in md and "| RA | φ & ∫φ |" in md
    assert "(4.44)" in md and "(4.42)" in md  # paper LW_slow s~ RMSE (ours) / RA RMSE (phi & int phi)
    tex = (out / "small" / "tables" / "table3.tex").read_text()
    assert r"\begin{tabular}" in tex and r"LW\_slow" in tex and r"\toprule" in tex
    long = pd.read_csv(out / "small" / "tables" / "table3.csv")
    assert set(long.columns) >= {"Mode", "Method", "signal", "metric", "gaitexp", "paper", "diff"}
    sel = long[(long["Mode"].isin(["LW_slow", "RA"])) & (long["signal"] == "s_tilde")]
    assert len(sel) == 2 * 2 * 3 and sel["gaitexp"].map(math.isfinite).all()
    ours = sel[(sel["Mode"] == "LW_slow") & (sel["Method"] == "Ours: φ") & (sel["metric"] == "RMSE")]
    assert ours["paper"].iloc[0] == pytest.approx(4.44)
    assert 0 < ours["gaitexp"].iloc[0] < 50
    t2 = pd.read_csv(out / "small" / "tables" / "table2.csv")
    assert t2["Mode"].tolist()[:13 * 12 : 12] == list(paper_table("table2")["mode"].unique())

    # second run: unchanged config and inputs -> every job reused, no job computed
    def boom(*a, **k):
        raise AssertionError("a cached job was recomputed")

    monkeypatch.setattr(runner, "execute_job", boom)
    rep2 = runner.run_pipeline(spec, outputs=out, workers=1, mlflow=False)
    assert rep2.count("reused") == 2 and rep2.count("ran") == 0
    assert rep2.outs_reused  # same jobs, spec and writers: the tables are not re-rendered
    assert pd.read_csv(out / "small" / "tables" / "table3.csv").equals(long)
    # a changed parameter is a different job
    monkeypatch.undo()
    rep3 = runner.run_pipeline(spec, extra=["dataset.noise_deg=0.6"], outputs=out, workers=1, mlflow=False)
    assert rep3.count("ran") == 2 and not rep3.outs_reused
    assert not pd.read_csv(out / "small" / "tables" / "table3.csv").equals(long)


def test_figure_outs_write_png_and_pdf(tmp_path):
    (tmp_path / "figs.yaml").write_text(FIGS)
    rep = runner.run_pipeline(load_spec(tmp_path / "figs.yaml"), outputs=tmp_path / "o", workers=1, mlflow=False)
    figs = rep.out_dir / "figures"
    for name in ("ablation", "model", "curves"):
        assert (figs / f"{name}.png").stat().st_size > 10_000 and (figs / f"{name}.pdf").is_file()
    bins = pd.read_csv(rep.out_dir / "tables" / "ablation_per_bin.csv")
    assert len(bins) == 20 * 2 * 3  # bins x jobs x (ME, RMSE, RMSE_circ)
    assert bins["gaitexp"].map(math.isfinite).all()
    per_mode = (rep.out_dir / "tables" / "ablation_per_mode.md").read_text()
    assert "(1.25)" in per_mode  # the paper's LW s~ RMSE beside both variants
    # kept traces + fitted models are found again: nothing recomputed
    rep2 = runner.run_pipeline(load_spec(tmp_path / "figs.yaml"), outputs=tmp_path / "o", workers=1, mlflow=False)
    assert rep2.count("reused") == 2 and rep2.count("ran") == 0


def test_cli_run_prints_folder_last_and_reuses(small, capsys):
    spec, out = small
    args = ["--pipelines-dir", str(spec.path.parent), "run", "small", "--outputs", str(out), "-j", "1", "--no-mlflow"]
    assert pipeline_cli.main(args) == 0
    first = capsys.readouterr()
    assert first.out.strip().splitlines()[-1] == str((out / "small").resolve())
    assert "2 ran, 0 reused" in first.err and "[2/2]" in first.err
    assert pipeline_cli.main(args) == 0
    second = capsys.readouterr()
    assert "0 ran, 2 reused" in second.err


def test_input_files_are_part_of_the_key(tmp_path):
    from hydra import compose, initialize_config_dir

    from gaitexp.app import conf_dir
    from gaitexp.schemas import register_all

    register_all()
    data = tmp_path / "data"
    data.mkdir()
    f = data / "AB01_LW_L.csv"
    f.write_text("time_s,thigh_deg\n0,1\n")
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["dataset=tidy", f"dataset.root={data}"])
        cfg_syn = compose("config", overrides=["dataset=synthetic"])
    deps = ["${dataset.root}/${dataset.pattern}"]
    k1, facts = job_key(cfg, deps)
    assert facts["n_input_files"] == 1
    assert job_key(cfg, deps)[0] == k1
    f.write_text("time_s,thigh_deg\n0,1\n0.01,2\n")
    assert job_key(cfg, deps)[0] != k1
    # tracking / name do not change results, hence not the key
    k2 = job_key(cfg, deps)[0]
    cfg.name = "other"
    cfg.tracking.enabled = False
    assert job_key(cfg, deps)[0] == k2
    # the synthetic dataset has no root: the dep does not apply
    assert job_key(cfg_syn, deps)[1]["n_input_files"] == 0


def test_missing_entry_fails_clearly_or_is_marked(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text(
        f"overrides: [{', '.join(TINY.split())}, 'dataset.modes=[RA]']\n"
        "sweep: {estimator: [piecewise_sigmoid, no_such_estimator]}\nouts: [{kind: table3}]\n"
    )
    spec = load_spec(p)
    with pytest.raises(PipelineError, match=r"no_such_estimator.*(\n.*)*--skip-missing"):
        runner.run_pipeline(spec, outputs=tmp_path / "o", workers=1, mlflow=False)
    rep = runner.run_pipeline(spec, outputs=tmp_path / "o", workers=1, mlflow=False, skip_missing=True)
    assert rep.count("ran") == 1 and rep.missing[0][0] == "no_such_estimator"
    md = (tmp_path / "o" / "m" / "tables" / "table3.md").read_text()
    assert "Not run: job 'no_such_estimator'" in md
    assert "missing" in (tmp_path / "o" / "m" / "jobs.csv").read_text()


def test_report_from_results_folder(small, capsys):
    spec, out = small
    runner.run_pipeline(spec, outputs=out, workers=1, mlflow=False)
    assert pipeline_cli.main(["report", "--results", str(out / ".cache"), "--out", str(out / "rep")]) == 0
    assert capsys.readouterr().out.strip().endswith("rep")
    t3 = pd.read_csv(out / "rep" / "tables" / "table3.csv")
    assert {"Ours: φ", "φ & ∫φ"} <= set(t3["Method"])
    assert (out / "rep" / "report.md").read_text().count("###") >= 3


@pytest.mark.slow
def test_report_from_mlflow(small, tmp_path, capsys):
    spec, out = small
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    extra = ["tracking=mlflow", f"tracking.uri={uri}", f"tracking.root={tmp_path}"]
    runner.run_pipeline(spec, extra=extra, outputs=out, workers=1, mlflow=True)
    args = ["report", "--experiment", "small", "--tracking-uri", uri, "--out", str(tmp_path / "rep")]
    assert pipeline_cli.main(args) == 0
    t3 = pd.read_csv(tmp_path / "rep" / "tables" / "table3.csv")
    ours = t3[(t3["Mode"] == "LW_slow") & (t3["Method"] == "Ours: φ") & (t3["signal"] == "s_tilde") & (t3["metric"] == "RMSE")]
    cached = pd.read_csv(out / "small" / "tables" / "table3.csv")
    ref = cached[(cached["Mode"] == "LW_slow") & (cached["Method"] == "Ours: φ") & (cached["signal"] == "s_tilde") & (cached["metric"] == "RMSE")]
    assert ours["gaitexp"].iloc[0] == pytest.approx(ref["gaitexp"].iloc[0])


def test_table3_keeps_two_jobs_of_one_estimator_apart():
    from gaitexp.pipelines.results import JobRecord
    from gaitexp.pipelines.tables import table3

    def rec(label, rmse):
        m = pd.DataFrame({"mode": ["RA"], "subject": ["all"], "signal": ["s_tilde"], "metric": ["RMSE"], "value": [rmse]})
        return JobRecord(label, m, choices={"estimator": "piecewise_sigmoid"})

    t = table3([rec("synthetic", 3.0), rec("real", 5.0)])
    long = t.long()
    ra = long[(long["Mode"] == "RA") & (long["signal"] == "s_tilde") & (long["metric"] == "RMSE")]
    assert sorted(ra["gaitexp"]) == [3.0, 5.0]
    assert set(ra["Method"]) == {"Ours: φ [synthetic]", "Ours: φ [real]"}
    assert (ra["paper"] == 2.85).all()
