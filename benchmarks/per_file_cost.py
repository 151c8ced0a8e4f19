"""The per-file constant of one job: the same samples in many short files against few long ones.

Usage::

    python benchmarks/per_file_cost.py [--copies 8] [--repeats 3] [--src after=src] [--src before=/path/to/checkout/src]
        [--out per_file.json] [--publish docs/results/tables]

Two tidy datasets with the same samples: ``separate``, N copies of the shared recordings
(``../shared/data/real``) as ``cost_per_sample.py`` builds them (N x 264 files of ~5,800
samples); ``joined``, each recording's N copies end to end in one file (264 files, N times
longer; copy k's time stamps follow copy k - 1's by one sample step). Every source's
``gaitexp dataset=tidy ... tracking=none`` job runs on both, interleaved, ``--repeats`` times,
each a prepared-data cache miss; the run of median wall time is kept. The per-file constant
is ``(separate - joined) / (files separate - files joined)``: what loading, repairing,
segmenting, stream set-up and outputs cost per trial file beyond its samples. (A joined
file has one bridging cycle per copy boundary, so its true-cycle counts differ slightly.)
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from cost_per_sample import DATA, build_copies, median_run, run_job  # noqa: E402
from published_table import publish_table  # noqa: E402


def build_joined(copies: Path, dest: Path, n_copies: int) -> int:
    """``dest/<relpath>``: copies 0..n-1 of every recording of ``copies`` end to end; returns the file count."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted((copies / "c0").rglob("*.parquet"))
    for f in files:
        rel = f.relative_to(copies / "c0")
        out = dest / rel
        if out.is_file():
            continue
        first = pq.read_table(copies / "c0" / rel)
        parts, offset = [], 0.0
        for k in range(n_copies):
            table = first if k == 0 else pq.read_table(copies / f"c{k}" / rel)
            t = table.column("time_s").to_numpy()
            table = table.set_column(table.schema.get_field_index("time_s"), "time_s", pa.array(t - t[0] + offset))
            if "subject" in table.column_names:  # one subject per joined file: copy 0's
                table = table.set_column(table.schema.get_field_index("subject"), "subject", first.column("subject"))
            offset += float(t[-1] - t[0]) + float(t[1] - t[0])
            parts.append(table)
        out.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.concat_tables(parts, promote_options="permissive").replace_schema_metadata(first.schema.metadata), out)
    return len(files)


def publish(results: dict, dest: Path, argv: str, table: str = "per_file_cost") -> Path:
    lines = ["| source | separate files: wall / CPU / peak | joined files: wall / CPU / peak | per-file constant: wall / CPU |",
             "|---|---|---|---|"]  # fmt: skip
    for name, r in results.items():
        s, j = r["separate"], r["joined"]
        lines.append(
            f"| {name} | {r['files_separate']} files: {s['wall_s']:.1f} s / {s['cpu_s']:.1f} s / {s['peak_rss_bytes'] / 1e9:.2f} GB "
            f"| {r['files_joined']} files: {j['wall_s']:.1f} s / {j['cpu_s']:.1f} s / {j['peak_rss_bytes'] / 1e9:.2f} GB "
            f"| {r['wall_ms_per_file']:.2f} ms / {r['cpu_ms_per_file']:.2f} ms |"
        )
    return publish_table(dest, "cost_per_sample", table, lines, Path(__file__).name, argv)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--src", action="append", default=[], help="name=package source folder (default after=src)")
    ap.add_argument("--workdir", type=Path, default=None, help="keep the datasets and job folders here (default: a temporary folder, removed when the run finishes)")
    ap.add_argument("--out", type=Path, default=None, help="write the results as JSON")
    ap.add_argument("--publish", type=Path, default=None, metavar="DIR", help="write DIR/cost_per_sample/TABLE.md")
    ap.add_argument("--table", default="per_file_cost", help="file name (no suffix) of the --publish table")
    ap.add_argument("--from-json", type=Path, default=None, metavar="FILE", help="publish a saved --out file")
    args = ap.parse_args()
    if args.from_json:
        saved = json.loads(args.from_json.read_text())
        print(publish(saved["results"], args.publish, saved["argv"], args.table))
        return
    if not DATA.is_dir():
        raise SystemExit(f"no shared recordings at {DATA}")
    srcs = dict(s.split("=", 1) for s in (args.src or [f"after={HERE.parent / 'src'}"]))
    work = args.workdir or Path(tempfile.mkdtemp(prefix="gaitexp_per_file_"))
    n_sep = build_copies(work / "separate", args.copies, 0) * args.copies
    n_joined = build_joined(work / "separate", work / "joined", args.copies)
    print(f"same samples in {n_sep} files ({work / 'separate'}) and in {n_joined} files ({work / 'joined'})")
    for name, src in srcs.items():  # compile / load the Numba kernels once per source
        run_job(src, ["tracking=none", "dataset.n_subjects=1", "figures.enabled=false", f"hydra.run.dir={work / f'warm_{name}'}"], work)
    runs: dict[tuple[str, str], list[dict]] = {}
    for rep in range(args.repeats):
        for layout in ("separate", "joined"):
            for name, src in srcs.items():
                cache = work / f"cache_{name}_{layout}"
                shutil.rmtree(cache, ignore_errors=True)
                r = run_job(src, ["dataset=tidy", f"dataset.root={work / layout}", "tracking=none",
                                  f"hydra.run.dir={work / f'run_{name}_{layout}'}", f"cache.dir={cache}"], work)  # fmt: skip
                runs.setdefault((name, layout), []).append(r)
                print(f"[{name}] {layout} run {rep + 1}: wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s "
                      f"(system {r['system_s']:.1f} s), peak {r['peak_rss_bytes'] / 1e9:.2f} GB", flush=True)  # fmt: skip
    results = {}
    for name in srcs:
        s, j = median_run(runs[(name, "separate")]), median_run(runs[(name, "joined")])
        extra = n_sep - n_joined
        results[name] = {"separate": s, "joined": j, "files_separate": n_sep, "files_joined": n_joined,
                         "wall_ms_per_file": (s["wall_s"] - j["wall_s"]) / extra * 1e3,
                         "cpu_ms_per_file": (s["cpu_s"] - j["cpu_s"]) / extra * 1e3}  # fmt: skip
        print(f"[{name}] per-file constant: wall {results[name]['wall_ms_per_file']:.2f} ms, CPU {results[name]['cpu_ms_per_file']:.2f} ms "
              f"(separate {s['wall_s']:.1f} s, joined {j['wall_s']:.1f} s, medians of {s['repeats']})")  # fmt: skip
    argv = " ".join(sys.argv[1:])
    if args.out:
        args.out.write_text(json.dumps({"results": results, "argv": argv}, indent=2))
    if args.publish:
        print(publish(results, args.publish, argv, args.table))
    if args.workdir is None:  # a few GB of copies and job folders; a run that fails keeps them
        shutil.rmtree(work)


if __name__ == "__main__":
    main()
