"""An unchanged pipeline keeps its outs (nothing composed, computed or written); any change rebuilds them."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from gaitexp.pipelines import cli as pipeline_cli
from gaitexp.pipelines import runner, unchanged
from gaitexp.pipelines.spec import load_spec

TINY = "dataset.n_subjects=2 dataset.strides_per_mode=5 figures.enabled=false"
SPEC = """
description: tiny Table III
overrides: [{overrides}, "dataset.modes=[LW_slow,RA]"]
sweep:
  estimator: [piecewise_sigmoid, atan2_int]
outs:
  - {{kind: table3, name: table3, figure: true}}
  - {{kind: compare, name: compare, figure: false}}
"""


def write_spec(folder: Path, overrides: str = f"dataset=synthetic {TINY}") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "small.yaml"
    path.write_text(SPEC.format(overrides=", ".join(overrides.split())))
    return path


def store(tmp_path: Path) -> list[str]:
    return [f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}"]


def files(out_dir: Path) -> dict[str, tuple[bytes, int]]:
    """Every table and figure (and the index) of a pipeline folder: bytes and mtime."""
    paths = [*out_dir.glob("tables/*"), *out_dir.glob("figures/*"), out_dir / "README.md"]
    return {str(p.relative_to(out_dir)): (p.read_bytes(), p.stat().st_mtime_ns) for p in paths}


def tables(out_dir: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out_dir.glob("tables/*"))}


@pytest.fixture()
def no_compose(monkeypatch):
    """Fail if a job is composed or computed (an unchanged pipeline needs neither)."""
    import gaitexp.engine.job
    import gaitexp.entry.api

    def boom(*a, **k):
        raise AssertionError("an unchanged pipeline composed or computed a job")

    def on():
        monkeypatch.setattr(gaitexp.entry.api, "compose", boom)
        monkeypatch.setattr(gaitexp.engine.job, "run_job", boom)

    return on


def test_unchanged_rerun_keeps_the_outs_and_matches_a_fresh_build(tmp_path, no_compose, monkeypatch):
    spec = load_spec(write_spec(tmp_path / "pipelines"))
    out = tmp_path / "out"
    first = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert first.count("ran") == 2 and not first.unchanged
    written = files(first.out_dir)
    assert "figures/table3.png" in written and "tables/table3.md" in written
    note = json.loads((first.out_dir / "pipeline.json").read_text())["built_from"]
    assert [j["run_id"] for j in note["jobs"]] == [j.record["run_id"] for j in first.jobs]

    no_compose()
    again = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert again.unchanged and again.count("reused") == 2 and again.count("ran") == 0
    assert [j.record["run_id"] for j in again.jobs] == [j.record["run_id"] for j in first.jobs]
    assert files(first.out_dir) == written  # not one byte or mtime changed
    assert sorted(map(str, again.artefacts)) == sorted(str(first.out_dir / f) for f in written)
    monkeypatch.undo()

    # the kept tables are the ones a build from scratch writes: new store, every job computed again
    fresh = runner.run_pipeline(spec, extra=[f"tracking.uri=sqlite:///{tmp_path / 'fresh.db'}"],
                                outputs=tmp_path / "fresh", workers=1)  # fmt: skip
    assert fresh.count("ran") == 2
    assert tables(fresh.out_dir) == tables(first.out_dir)


def test_a_deleted_or_edited_output_is_rebuilt_from_the_same_runs(tmp_path, no_compose):
    spec = load_spec(write_spec(tmp_path / "pipelines"))
    out = tmp_path / "out"
    first = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    before = tables(first.out_dir)
    no_compose()  # the jobs are the noted ones, FINISHED: reused from their runs without a compose
    (first.out_dir / "tables" / "compare.csv").unlink()
    rebuilt = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert not rebuilt.unchanged and rebuilt.count("reused") == 2 and rebuilt.count("ran") == 0
    assert tables(rebuilt.out_dir) == before  # byte-identical, rebuilt from the reused runs
    (first.out_dir / "tables" / "table3.md").write_text("edited by hand\n")
    rebuilt = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert not rebuilt.unchanged and tables(rebuilt.out_dir) == before
    assert runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1).unchanged


def test_a_changed_job_spec_or_code_rebuilds_the_outs(tmp_path, monkeypatch, no_compose):
    path = write_spec(tmp_path / "pipelines")
    spec = load_spec(path)
    out = tmp_path / "out"
    first = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    before = tables(first.out_dir)
    # a changed parameter: other jobs, other tables
    changed = runner.run_pipeline(spec, extra=[*store(tmp_path), "dataset.noise_deg=0.6"], outputs=out, workers=1)
    assert not changed.unchanged and changed.count("ran") == 2 and tables(out / "small") != before
    # back to the first jobs: still FINISHED in the store, but the outs are the other jobs' -> rebuilt
    back = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert not back.unchanged and back.count("reused") == 2 and tables(out / "small") == before
    assert runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1).unchanged
    # an edited pipeline file (even one that composes the same jobs) rebuilds its outs
    path.write_text(path.read_text().replace("tiny Table III", "tiny Table III, renamed"))
    no_compose()  # its jobs are the noted ones
    edited = runner.run_pipeline(load_spec(path), extra=store(tmp_path), outputs=out, workers=1)
    assert not edited.unchanged and edited.count("reused") == 2
    assert "renamed" in (out / "small" / "README.md").read_text()
    assert runner.run_pipeline(load_spec(path), extra=store(tmp_path), outputs=out, workers=1).unchanged
    monkeypatch.undo()
    # other code (how outs are written, how jobs compose): rebuilt
    monkeypatch.setattr(unchanged, "source_version", lambda: "other code")
    assert not runner.run_pipeline(load_spec(path), extra=store(tmp_path), outputs=out, workers=1).unchanged
    monkeypatch.undo()
    # --force recomputes and rebuilds; MLflow off: nothing is known to be FINISHED
    forced = runner.run_pipeline(load_spec(path), extra=store(tmp_path), outputs=out, workers=1, force=True)
    assert not forced.unchanged and forced.count("ran") == 2


def test_the_store_is_looked_up_again_when_it_changed(tmp_path, no_compose, monkeypatch):
    from mlflow.tracking import MlflowClient

    spec = load_spec(write_spec(tmp_path / "pipelines"))
    out = tmp_path / "out"
    first = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    uri = store(tmp_path)[0].split("=", 1)[1]
    client = MlflowClient(tracking_uri=uri)
    client.create_experiment("another_sweep")  # the store is written by someone else: looked up, still current
    no_compose()
    assert runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1).unchanged
    note = json.loads((out / "small" / "pipeline.json").read_text())["built_from"]
    assert note["stores"][uri] == unchanged.store_state(uri)  # the next re-run skips the look-ups
    monkeypatch.undo()
    # a job's run deleted from the store: that job is computed again and the outs rebuilt
    client.delete_run(first.jobs[0].record["run_id"])
    rerun = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert not rerun.unchanged and rerun.count("ran") == 1 and rerun.count("reused") == 1


def test_a_changed_input_file_is_a_new_job_and_rebuilds(tmp_path):
    from gaitexp.datasets.cli import write_tidy
    from gaitexp.datasets.synthetic import SyntheticDataset

    data = tmp_path / "data"
    write_tidy(SyntheticDataset(n_subjects=2, strides_per_mode=5, modes=["LW_slow", "RA"]).load(), data)
    spec = load_spec(write_spec(tmp_path / "pipelines", f"dataset=tidy dataset.root={data} figures.enabled=false"))
    out = tmp_path / "out"
    first = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert first.count("ran") == 2
    assert runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1).unchanged
    extra_file = data / "copy.parquet"
    extra_file.write_bytes(next(data.glob("*.parquet")).read_bytes())  # one more trial file of the dataset
    grown = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert not grown.unchanged and grown.count("ran") == 2
    extra_file.unlink()
    # the files as at first: the first runs are reused, the outs rebuilt from them
    back = runner.run_pipeline(spec, extra=store(tmp_path), outputs=out, workers=1)
    assert not back.unchanged and back.count("reused") == 2


def test_cli_says_unchanged_and_run_all_keeps_each_unchanged_pipeline(tmp_path, capsys):
    d = tmp_path / "pipelines"
    write_spec(d)
    (d / "other.yaml").write_text(f"overrides: [dataset=synthetic, {', '.join(TINY.split())}, 'dataset.modes=[RA]']\n"
                                  "sweep: {estimator: [atan2_dot]}\nouts: [{kind: compare, figure: false}]\n")  # fmt: skip
    out = tmp_path / "out"
    args = ["--pipelines-dir", str(d), "run", "all", *store(tmp_path), "--outputs", str(out), "-j", "1"]
    assert pipeline_cli.main(args) == 0
    assert "3 job(s) computed" in capsys.readouterr().err
    assert pipeline_cli.main(args) == 0
    err = capsys.readouterr().err
    assert err.count("unchanged (its outs were written from these runs by this code)") == 2
    assert "0 job(s) computed, 3 reused" in err
    (out / "other" / "tables" / "compare.md").unlink()  # one pipeline's out gone: only that one is rebuilt
    assert pipeline_cli.main(args) == 0
    err = capsys.readouterr().err
    assert err.count("unchanged (") == 1 and "pipeline small: 2 job(s) (0 ran, 2 reused from earlier runs); unchanged" in err
    assert (out / "other" / "tables" / "compare.md").is_file()
