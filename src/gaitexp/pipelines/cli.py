"""`gaitexp-pipeline`: run the declarative pipelines of ``pipelines/`` and build reports.

::

    gaitexp-pipeline list
    gaitexp-pipeline run paper_table3 [dataset=tidy dataset.root=../shared/data/real ...]
    gaitexp-pipeline run all [overrides]                             # every pipeline
    gaitexp-pipeline report --experiment NAME [--tracking-uri URI]   # from MLflow
    gaitexp-pipeline report --results DIR                            # from job folders
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path


def _cmd_list(args) -> int:
    from .spec import available, load_spec

    specs = available(args.pipelines_dir)
    if not specs:
        print(f"no pipelines in {args.pipelines_dir or 'pipelines/'}")
        return 1
    width = max(len(n) for n in specs)
    for name, path in specs.items():
        spec = load_spec(path)
        n = spec.n_jobs()
        desc = " ".join(spec.description.split())
        desc = desc if len(desc) <= 100 else desc[:97] + "..."
        print(f"{name:<{width}}  {n:>2} job(s)  {desc}")
    return 0


def _cmd_run(args) -> int:
    import time

    from .runner import fmt_s, raise_failed, run_pipelines_jobs, write_all_outs
    from .spec import available, find_spec, load_spec

    if args.name == "all":
        specs = [load_spec(p) for p in available(args.pipelines_dir).values()]
    else:
        specs = [find_spec(args.name, args.pipelines_dir)]
    t0, suited = time.perf_counter(), []
    for spec in specs:
        unsuited = spec.unsuited_dataset(args.overrides)
        if unsuited is None:
            suited.append(spec)
            continue
        why = f"pipeline {spec.name} is for dataset={'|'.join(spec.datasets)}, not dataset={unsuited}"
        if args.name != "all":
            print(f"gaitexp-pipeline: error: {why} (add e.g. dataset=tidy dataset.root=../shared/data/real)", file=sys.stderr)
            return 2
        print(f"{why}: skipped", file=sys.stderr)
    if not suited:
        return 0
    ran = run_pipelines_jobs(  # the jobs of every pipeline: one multirun
        suited, extra=args.overrides, outputs=Path(args.outputs), workers=args.jobs,
        skip_missing=args.skip_missing, force=args.force, mlflow=not args.no_mlflow,
    )  # fmt: skip
    ok = [r for r in ran if not r.failed]
    reports = write_all_outs(ok, args.jobs)  # tables and figures of every pipeline, side by side
    for rep in reports:
        if args.publish:
            from .runner import publish

            published = publish(rep, Path(args.publish), args.overrides)
            print(f"pipeline {rep.name}: {len(published)} table file(s) published to {Path(args.publish) / rep.name}", file=sys.stderr)
        miss = f", {len(rep.missing)} missing" if rep.missing else ""
        took = "" if len(ran) > 1 else f" in {fmt_s(rep.seconds)}"  # several: one multirun for all, timed below
        kept = "unchanged (its outs were written from these runs by this code): " if rep.unchanged else ""
        print(
            f"pipeline {rep.name}: {len(rep.jobs)} job(s) ({rep.count('ran')} ran, {rep.count('reused')} reused "
            f"from earlier runs{miss}){took}; {kept}{len(rep.artefacts)} artefact(s) in {rep.out_dir}",
            file=sys.stderr,
        )
    for rep in ran:
        raise_failed(rep)  # after the others' tables: exit 1 naming the failed jobs
    if len(reports) > 1:
        ran_n = sum(r.count("ran") for r in reports)
        reused = sum(r.count("reused") for r in reports)
        print(f"{len(reports)} pipelines, {ran_n} job(s) computed, {reused} reused, in {fmt_s(time.perf_counter() - t0)}; outputs in", file=sys.stderr)
        print(Path(args.outputs).resolve())
    elif reports:
        print(reports[0].out_dir.resolve())
    return 0


def _safe(label: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label).strip("_")[:60] or "job"


def _cmd_report(args) -> int:
    from . import tables as T
    from .results import records_from_folder, records_from_mlflow

    if bool(args.experiment) == bool(args.results):
        print("report: give exactly one of --experiment NAME or --results DIR", file=sys.stderr)
        return 2
    if args.experiment:
        records = records_from_mlflow(args.experiment, args.tracking_uri)
        source = args.experiment
    else:
        records = records_from_folder(Path(args.results))
        source = Path(args.results).resolve().name
    out_dir = Path(args.out or Path("outputs/reports") / _safe(source))
    tdir = out_dir / "tables"
    paths = []
    paths += T.compare(records, f"{source}: jobs compared on s̃", "s_tilde").write(tdir, "compare_s_tilde")
    estimators = {r.estimator for r in records}
    if len(records) > 1 and len(estimators) > 1:
        paths += T.table3(records).write(tdir, "table3")
    for r in records[: args.max_tables]:
        paths += T.table2(r).write(tdir, f"table2_{_safe(r.label)}")
    md = out_dir / "report.md"
    md.write_text("\n\n".join([f"# gaitexp report: {source}", f"{len(records)} job(s)."] + [p.read_text() for p in paths if p.suffix == ".md"]))
    print(f"report {source}: {len(records)} job(s), {len(paths) + 1} file(s) in", file=sys.stderr)
    print(out_dir.resolve())
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gaitexp-pipeline", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pipelines-dir", default=None, help="folder of pipeline YAML files (default: the project's pipelines/)")
    sub = p.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="list the pipelines")
    r = sub.add_parser("run", help="run a pipeline (jobs with a FINISHED run in the store are reused)")
    r.add_argument("name", help="pipeline name (see `list`), a path to a pipeline YAML, or 'all'")
    r.add_argument("overrides", nargs="*", help="Hydra overrides appended to every job, e.g. dataset=tidy")
    r.add_argument("--outputs", default="outputs/pipelines", help="root of pipeline outputs (job folders, tables, figures)")
    r.add_argument("-j", "--jobs", type=int, default=None, help="parallel joblib workers (default: CPUs; 1 = in this process)")
    r.add_argument("--force", action="store_true", help="recompute every job even if the store has it (tracking.resume=false)")
    r.add_argument("--skip-missing", action="store_true", help="run the jobs that compose, mark the others missing")
    r.add_argument("--publish", default=None, metavar="DIR",
                   help="also copy the tables (Markdown + CSV) to DIR/<pipeline>/ for results pages (e.g. docs/results/tables)")
    r.add_argument("--no-mlflow", action="store_true", help="tracking=none: no MLflow runs (so nothing is reused either)")
    rp = sub.add_parser("report", help="tables from an MLflow experiment or a folder of job outputs")
    rp.add_argument("--experiment", help="MLflow experiment name")
    rp.add_argument("--tracking-uri", default=None, help="MLflow tracking URI (default sqlite:///outputs/mlflow.db)")
    rp.add_argument("--results", help="folder with job outputs (metrics.parquet per job, any depth)")
    rp.add_argument("--out", default=None, help="output folder (default outputs/reports/<source>)")
    rp.add_argument("--max-tables", type=int, default=8, help="Table II-style tables for at most this many jobs")
    return p


def main(argv: list[str] | None = None) -> int:
    from .spec import PipelineError

    args = build_parser().parse_args(argv)
    try:
        return {"list": _cmd_list, "run": _cmd_run, "report": _cmd_report}[args.cmd](args)
    except (PipelineError, FileNotFoundError, LookupError) as exc:
        print(f"gaitexp-pipeline: error: {exc}", file=sys.stderr)
        return 1


def cli() -> None:
    """The ``gaitexp-pipeline`` command: :func:`main` (the collector's pace set by
    :func:`gaitexp.entry.command_exit.start_command`), then the process's exit is made short
    (:func:`gaitexp.entry.command_exit.end_command`)."""
    from ..entry.command_exit import end_command, start_command

    start_command()  # the cycle collector's pace for a process that runs jobs
    try:
        code = main()
    finally:
        end_command()  # idle workers let go (~2 s), no cycle collection over every object (~1 s)
    sys.exit(code)


if __name__ == "__main__":
    cli()
