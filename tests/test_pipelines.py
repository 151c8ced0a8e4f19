"""gaitexp-pipeline: format, jobs run by the engine (reused from the store), tables beside the paper, report command."""
from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pandas as pd
import pytest

from gaitexp.pipelines import cli as pipeline_cli
from gaitexp.pipelines import runner
from gaitexp.pipelines.paper import HERE, paper_table, paper_value
from gaitexp.pipelines.spec import PipelineError, available, load_spec, pipelines_dir

TINY = "dataset=synthetic dataset.n_subjects=2 dataset.strides_per_mode=5 figures.enabled=false"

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


def store(tmp_path) -> list[str]:
    """Overrides putting a test's MLflow runs in its own SQLite store."""
    return [f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}"]


def test_paper_tables_transcribed():
    t2, t3 = paper_table("table2"), paper_table("table3")
    assert len(t2) == 13 * 4 * 3 and len(t3) == 6 * 3 * 3 * 3
    assert paper_value("table2", "LW", "s_tilde", "RMSE") == pytest.approx(1.25)
    assert paper_value("table2", "SD-LW", "knee", "RMSE") == pytest.approx(8.69)
    assert paper_value("table3", "SD", "s_tilde", "RMSE", method="piecewise_sigmoid") == pytest.approx(17.73)
    assert paper_value("table3", "LW_slow", "knee", "r", method="atan2_dot") == pytest.approx(0.25)
    for name in ("table2", "table3"):
        assert (HERE / f"{name}.csv").read_text().startswith("# Chen X")  # citation header


def test_spec_job_sets_are_hydra_sweeps(tmp_path):
    p = tmp_path / "x.yaml"
    p.write_text("overrides: [a=1]\njobs: [{label: j1, overrides: [b=2]}, {label: j2}]\nsweep: {estimator: [e1, e2]}\n")
    spec = load_spec(p)
    sets = spec.job_sets(["dataset=tidy"])
    assert [js.overrides for js in sets] == [
        ("a=1", "b=2", "estimator=e1,e2", "dataset=tidy"), ("a=1", "estimator=e1,e2", "dataset=tidy"),
    ]  # fmt: skip
    jobs = [(js, ov) for js in sets for ov in runner.set_jobs(js)]  # Hydra's basic sweeper expands them
    assert [js.job_label(ov) for js, ov in jobs] == ["j1,e1", "j1,e2", "j2,e1", "j2,e2"] and spec.n_jobs() == 4
    assert jobs[0][1] == ["a=1", "b=2", "estimator=e1", "dataset=tidy"]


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
        # a pipeline meant for given dataset entries (e.g. tidy: its jobs pick folders of the real tree) is composed on the first
        for js in spec.job_sets([f"dataset={spec.datasets[0]}"] if spec.datasets else []):
            for msg in runner.uncomposable(runner.set_jobs(js)).values():
                assert "Could not find" in msg, f"{name}/{js.label}: {msg}"


def test_end_to_end_tables_and_reuse_from_the_store(small, tmp_path, monkeypatch, capsys):
    spec, out = small
    rep = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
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

    # second run: same jobs, same code -> every job reused from its FINISHED run, none computed
    import gaitexp.engine.job

    def boom(*a, **k):
        raise AssertionError("a finished job was recomputed")

    monkeypatch.setattr(gaitexp.engine.job, "run_job", boom)
    rep2 = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert rep2.count("reused") == 2 and rep2.count("ran") == 0
    assert [j.record["run_id"] for j in rep2.jobs] == [j.record["run_id"] for j in rep.jobs]  # the first run's runs
    assert pd.read_csv(out / "small" / "tables" / "table3.csv").equals(long)
    # a changed parameter is a different job
    monkeypatch.undo()
    rep3 = runner.run_pipeline(spec, extra=[*store(tmp_path), "dataset.noise_deg=0.6"], outputs=out, workers=1)
    assert rep3.count("ran") == 2
    assert not pd.read_csv(out / "small" / "tables" / "table3.csv").equals(long)


@pytest.mark.slow
def test_cli_sweep_after_a_pipeline_skips_its_jobs(tmp_path):
    """`gaitexp-pipeline run paper_table3` then the equivalent `gaitexp -m`: nothing recomputed."""
    import json

    from gaitexp.entry.app import run_cli
    from gaitexp.tracking.audit import audit_store

    tiny = ["dataset.n_subjects=2", "dataset.strides_per_mode=4", "figures.enabled=false", *store(tmp_path)]
    spec = load_spec(pipelines_dir() / "paper_table3.yaml")
    rep = runner.run_pipeline(spec, extra=tiny, outputs=tmp_path / "pl", workers=1)
    assert rep.count("ran") == 3
    sweep = [*spec.overrides, "estimator=piecewise_sigmoid,atan2_int,atan2_dot", *tiny, f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    summary = run_cli(["-m", *sweep])
    assert summary.skipped == 3 and summary.finished == 0
    assert json.loads((tmp_path / "sweep" / "sweep_summary.json").read_text())["skipped"] == 3
    # a pipeline run after the sweep recomputes none of them either
    rep2 = runner.run_pipeline(spec, extra=tiny, outputs=tmp_path / "pl", workers=1)
    assert rep2.count("reused") == 3 and rep2.count("ran") == 0
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    finished = sum(audit_store(uri, name).by_status.get("FINISHED", 0) for name in ("paper_table3", "gaitexp"))
    assert finished == 3  # each configuration's FINISHED run once


def test_figure_outs_write_png_and_pdf(tmp_path):
    (tmp_path / "figs.yaml").write_text(FIGS)
    rep = runner.run_pipeline(load_spec(tmp_path / "figs.yaml"), extra=store(tmp_path), outputs=tmp_path / "o", workers=1)
    figs = rep.out_dir / "figures"
    for name in ("ablation", "model", "curves"):
        assert (figs / f"{name}.png").stat().st_size > 10_000 and (figs / f"{name}.pdf").is_file()
    bins = pd.read_csv(rep.out_dir / "tables" / "ablation_per_bin.csv")
    assert len(bins) == 20 * 2 * 3  # bins x jobs x (ME, RMSE, RMSE_circ)
    assert bins["gaitexp"].map(math.isfinite).all()
    per_mode = (rep.out_dir / "tables" / "ablation_per_mode.md").read_text()
    assert "(1.25)" in per_mode  # the paper's LW s~ RMSE beside both variants
    # traces + fitted models are found again from the finished runs: nothing recomputed
    rep2 = runner.run_pipeline(load_spec(tmp_path / "figs.yaml"), extra=store(tmp_path), outputs=tmp_path / "o", workers=1)
    assert rep2.count("reused") == 2 and rep2.count("ran") == 0
    assert [j.record["run_id"] for j in rep2.jobs] == [j.record["run_id"] for j in rep.jobs]  # the first run's runs
    assert (figs / "model.png").stat().st_size > 10_000


def test_cli_run_prints_folder_last_and_reuses(small, tmp_path, capsys):
    spec, out = small
    args = ["--pipelines-dir", str(spec.path.parent), "run", "small", *store(tmp_path), "--outputs", str(out), "-j", "1"]
    assert pipeline_cli.main(args) == 0
    first = capsys.readouterr()
    assert first.out.strip().splitlines()[-1] == str((out / "small").resolve())
    assert "2 ran, 0 reused" in first.err
    assert pipeline_cli.main(args) == 0
    assert "0 ran, 2 reused" in capsys.readouterr().err
    assert pipeline_cli.main([*args, "--no-mlflow"]) == 0  # no store: nothing to reuse
    assert "2 ran, 0 reused" in capsys.readouterr().err


def test_input_files_are_part_of_the_job_identity(tmp_path):
    from gaitexp.entry.api import compose
    from gaitexp.tracking.config_hash import config_hash, input_fingerprints

    data = tmp_path / "data"
    data.mkdir()
    f = data / "AB01_LW_L.csv"
    f.write_text("time_s,thigh_deg\n0,1\n")
    cfg = compose(["dataset=tidy", f"dataset.root={data}"])
    key = lambda c: config_hash(c, inputs=input_fingerprints(c))  # noqa: E731
    k1 = key(cfg)
    assert len(input_fingerprints(cfg)) == 1 and key(cfg) == k1
    f.write_text("time_s,thigh_deg\n0,1\n0.01,2\n")
    k2 = key(cfg)
    assert k2 != k1
    # where results go (tracking, name, hydra) and figure settings do not change results
    cfg.name = "other"
    cfg.tracking.uri = "http://127.0.0.1:1"
    cfg.figures.dpi = 50
    assert key(cfg) == k2
    assert input_fingerprints(compose(["dataset=synthetic"])) == []  # generated data: no files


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
    assert rep.count("ran") == 1 and rep.missing[0].label == "no_such_estimator"
    md = (tmp_path / "o" / "m" / "tables" / "table3.md").read_text()
    assert "Not run: job 'no_such_estimator'" in md
    assert "missing" in (tmp_path / "o" / "m" / "jobs.csv").read_text()


def test_report_from_results_folder(small, capsys):
    spec, out = small
    runner.run_pipeline(spec, outputs=out, workers=1, mlflow=False)
    assert pipeline_cli.main(["report", "--results", str(out / "small" / "jobs"), "--out", str(out / "rep")]) == 0
    assert capsys.readouterr().out.strip().endswith("rep")
    t3 = pd.read_csv(out / "rep" / "tables" / "table3.csv")
    assert {"Ours: φ", "φ & ∫φ"} <= set(t3["Method"])
    assert (out / "rep" / "report.md").read_text().count("###") >= 3


@pytest.mark.slow
def test_report_from_mlflow(small, tmp_path, capsys):
    spec, out = small
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    runner.run_pipeline(spec, extra=[f"tracking.uri={uri}"], outputs=out, workers=1)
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


def test_pipeline_for_real_subjects_is_skipped_by_run_all_on_the_synthetic_default(tmp_path, capsys):
    d = tmp_path / "pipelines"
    d.mkdir()
    (d / "real_only.yaml").write_text(
        f"datasets: [tidy]\noverrides: [{', '.join(TINY.split())}, 'dataset.modes=[LW]']\nouts: [{{kind: compare, figure: false}}]\n"
    )
    args = ["--pipelines-dir", str(d), "run"]
    tail = [*store(tmp_path), "--outputs", str(tmp_path / "out"), "-j", "1"]
    assert pipeline_cli.main([*args, "all", *tail]) == 0
    assert "pipeline real_only is for dataset=tidy, not dataset=synthetic: skipped" in capsys.readouterr().err
    assert not (tmp_path / "out" / "real_only").exists()
    assert pipeline_cli.main([*args, "real_only", *tail]) == 2  # asked for by name: a clear error
    assert "add e.g. dataset=tidy" in capsys.readouterr().err
    assert load_spec(d / "real_only.yaml").unsuited_dataset(["dataset=tidy"]) is None


def test_run_all_is_one_multirun_and_a_shared_job_runs_once(tmp_path, capsys):
    """Several pipelines: one multirun for all their jobs; a job two pipelines share is computed
    once; each job's run lands in its pipeline's experiment, the parent lists them all."""
    import json

    import mlflow

    d = tmp_path / "pipelines"
    d.mkdir()
    common = f"overrides: [{', '.join(TINY.split())}, 'dataset.modes=[LW_slow,RA]']\nouts: [{{kind: compare, figure: false}}]\n"
    (d / "first.yaml").write_text(common + "sweep:\n  estimator: [piecewise_sigmoid, atan2_int]\n")
    (d / "second.yaml").write_text(common + "sweep:\n  estimator: [piecewise_sigmoid, atan2_dot]\n")
    out = tmp_path / "out"
    args = ["--pipelines-dir", str(d), "run", "all", *store(tmp_path), "--outputs", str(out), "-j", "1"]
    assert pipeline_cli.main(args) == 0
    assert "2 pipelines, 3 job(s) computed, 1 reused" in capsys.readouterr().err
    first, second = (pd.read_csv(out / n / "jobs.csv") for n in ("first", "second"))
    assert list(first["status"]) == ["ran", "ran"] and list(second["status"]) == ["reused", "ran"]
    assert first["run_id"][0] == second["run_id"][0]  # the shared job: one run
    assert (out / "first" / "tables").is_dir() and (out / "second" / "tables").is_dir()
    summary = json.loads((out / "jobs" / "sweep_summary.json").read_text())  # the one multirun
    assert summary["finished"] == 3 and summary["lost"] == 0
    client = mlflow.tracking.MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    exp = {e.name: e.experiment_id for e in client.search_experiments()}
    runs = client.search_runs(list(exp.values()), "attributes.status = 'FINISHED'")
    parents = [r for r in runs if r.data.tags.get("gaitexp.kind") == "sweep"]
    assert len(parents) == 1 and parents[0].info.experiment_id == exp["pipelines"]
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id]
    assert sorted(client.get_experiment(r.info.experiment_id).name for r in children) == ["first", "first", "second"]
    # runs are named by what varies within their own experiment, as with `run NAME`
    assert sorted(r.info.run_name for r in children) == ["atan2_dot", "atan2_int", "piecewise_sigmoid"]
    note = parents[0].data.tags["mlflow.note.content"]  # the parent's table links each child in its experiment
    assert all(f"#/experiments/{r.info.experiment_id}/runs/{r.info.run_id}" in note for r in children)


def test_a_launcher_override_is_passed_through_not_replaced_by_joblib(tmp_path):
    ov = runner.engine_overrides(tmp_path / "jobs", tmp_path / "jobs.yaml", 2, 5, False, True,
                                 ["hydra/launcher=ray_local", "name=x"])
    assert "hydra/launcher=ray_local" in ov and "hydra/launcher=joblib" not in ov
    ov = runner.engine_overrides(tmp_path / "jobs", tmp_path / "jobs.yaml", 2, 5, False, True, ["name=x"])
    assert "hydra/launcher=joblib" in ov and "hydra.launcher.n_jobs=2" in ov


def test_a_fresh_store_is_created_ahead_and_only_a_missing_one(tmp_path):
    db = tmp_path / "new" / "mlflow.db"
    thread = runner.start_fresh_store([f"tracking.uri=sqlite:///{db}"])
    assert thread is not None  # no file yet: nothing to look up, the store is made in a thread
    thread.join()
    assert db.is_file() and (tmp_path / "new" / "mlflow.db.ready").is_file()
    assert runner.start_fresh_store([f"tracking.uri=sqlite:///{db}"]) is None  # it exists: look up as usual
    assert runner.start_fresh_store([f"tracking.uri=sqlite:///{tmp_path / 'x.db'}", "tracking=none"]) is None
    assert runner.start_fresh_store(["estimator=no_such_entry"]) is None  # the pass reports it


def test_pipeline_jobs_draw_job_figures_only_when_asked(tmp_path):
    """A pipeline's jobs get figures.enabled=false unless the command line or the spec sets figures.*."""
    import io

    d = tmp_path / "pipelines"
    d.mkdir()
    (d / "plain.yaml").write_text("overrides: [dataset.n_subjects=2]\nsweep:\n  estimator: [piecewise_sigmoid, atan2_int]\n"
                                  "outs:\n  - {kind: table3, name: table3}\n")  # fmt: skip
    (d / "drawn.yaml").write_text("overrides: [dataset.n_subjects=2, figures.dpi=80]\nouts:\n  - {kind: table3, name: table3}\n")
    plain, drawn = load_spec(d / "plain.yaml"), load_spec(d / "drawn.yaml")

    def job_overrides(spec, extra):  # each job's overrides, lower case (Hydra's sweeper writes False)
        plan = runner._plan(spec, extra, tmp_path / "out", io.StringIO())
        return [[o.lower() for o in ov] for _, jobs in plan.planned for ov in jobs]

    jobs = job_overrides(plain, [])
    assert len(jobs) == 2 and all(runner.JOB_FIGURES_OFF in ov for ov in jobs)
    assert not any(runner.JOB_FIGURES_OFF in ov for ov in job_overrides(plain, ["figures.enabled=true"]))
    assert not any(runner.JOB_FIGURES_OFF in ov for ov in job_overrides(drawn, []))
