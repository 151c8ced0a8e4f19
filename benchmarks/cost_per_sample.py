"""End-to-end cost per sample of one job: wall time, CPU time and peak memory against dataset size.

Usage::

    python benchmarks/cost_per_sample.py [--copies 1,2,4,8] [--files 0] [--repeats 1] [--src after=src]
        [--src before=/path/to/other/checkout/src] [--src-env NAME:KEY=VALUE] [--job evaluation=loso] [--out results.json]
        [--plot docs/img/cost_per_sample.png] [--publish docs/results/tables --table cost_per_sample]

Builds, in a temporary folder, a tidy dataset of N copies of the shared recordings
(``../shared/data/real``; copy k renames every subject to ``<subject>c<k>``, so the copies
are distinct subjects) and runs ``gaitexp dataset=tidy dataset.root=... dataset.pattern=...
tracking=none [--job overrides]`` once per N as a subprocess, for each ``--src`` (a package source folder put
first on ``PYTHONPATH``, e.g. a ``git worktree`` of an older commit, so "before" and
"after" are measured in the same run on the same machine; ``--src-env`` sets an environment
variable for one source's jobs, e.g. ``NUMPY_MADVISE_HUGEPAGE=1``). Per job: wall time, CPU time
(user + system) and peak RSS of that process (``os.wait4``). The marginal cost is the slope
of a least-squares line against the number of samples (µs/sample, bytes/sample); the
intercept is the fixed cost (imports, Hydra). ``--files K`` uses the first K recordings
per copy (0 = all 264) to keep a run small. Before the measured jobs, two small warm-up jobs
per source (the synthetic default, and a tidy job of four of the copies' files, which calls
the loader's repair kernels) compile/load the Numba kernels (their wall times are printed:
the one-off first-call cost on a fresh machine). The prepared-data cache is pointed at an emptied folder per job, so
every measured job loads, repairs and segments from the files (a cache miss, incl. writing
the entry). ``--repeats R`` runs every (source, N) R times, interleaved, and keeps the run of
median wall time (this machine's speed drifts). The last line is a one-line summary.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from published_table import publish_table  # noqa: E402

DATA = HERE.parent.parent / "shared" / "data" / "real"


def build_copies(dest: Path, n_copies: int, n_files: int) -> int:
    """Write ``c<k>/<relpath>`` for k < n_copies with renamed subjects; returns files per copy."""
    import pyarrow.parquet as pq

    files = sorted(DATA.rglob("*.parquet"))
    files = files[:n_files] if n_files else files
    for k in range(n_copies):
        for f in files:
            out = dest / f"c{k}" / f.relative_to(DATA)
            if out.is_file():
                continue
            out.parent.mkdir(parents=True, exist_ok=True)
            table = pq.read_table(f)
            md = dict(table.schema.metadata or {})
            cur = json.loads(md.get(b"curation", b"{}"))
            cur["subject"] = f"{cur.get('subject', f.stem.split('_')[0])}c{k}"
            md[b"curation"] = json.dumps(cur).encode()
            pq.write_table(table.replace_schema_metadata(md), out)
    return len(files)


def run_job(src: str, args: list[str], cwd: Path, env_extra: dict | None = None) -> dict:
    """One gaitexp job as a subprocess; wall, CPU and peak RSS of that process."""
    env = {**os.environ, "PYTHONPATH": str(Path(src).resolve()), "HYDRA_FULL_ERROR": "1", **(env_extra or {})}
    cmd = [sys.executable, "-c", "from gaitexp.entry.app import main; main()", *args]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    _, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"job failed ({' '.join(args)}):\n{err[-2000:]}")
    return {"wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime, "system_s": ru.ru_stime,
            "peak_rss_bytes": ru.ru_maxrss * 1024, "minor_faults": ru.ru_minflt}  # fmt: skip


def first_touch_probe(megabytes: int = 256, huge_pages: bool = False) -> dict:
    """Seconds to write ``megabytes`` of fresh memory in a new process, and to write them again.

    A job's marginal cost includes touching its memory for the first time. On bare metal that
    is a small part; on some VMs a page the host has reclaimed costs far more to touch, and a
    transparent huge page (NumPy's default for arrays >= 4 MB, ``NUMPY_MADVISE_HUGEPAGE``)
    more again, so this probe is printed with every run, with and without huge pages."""
    code = ("import time, numpy as np; a = np.empty({n}); t = time.perf_counter(); a[:] = 1.0; "
            "t1 = time.perf_counter(); a[:] = 2.0; print(t1 - t, time.perf_counter() - t1)").format(n=megabytes * 131072)
    env = {**os.environ, "NUMPY_MADVISE_HUGEPAGE": "1" if huge_pages else "0"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    first, again = map(float, out.split())
    return {"megabytes": megabytes, "huge_pages": huge_pages, "first_touch_s": first, "rewrite_s": again}


def first_touch_probes() -> list[dict]:
    """:func:`first_touch_probe` with small and with huge pages, printed."""
    probes = [first_touch_probe(huge_pages=h) for h in (False, True)]
    for p in probes:
        print(f"first touch of {p['megabytes']} MB in a fresh process, {'huge' if p['huge_pages'] else 'small'} pages: "
              f"{p['first_touch_s']:.2f} s (rewrite {p['rewrite_s']:.2f} s)")
    return probes


def samples_of(run_dir: Path) -> int:
    import pyarrow.parquet as pq

    return pq.ParquetFile(run_dir / "traces.parquet").metadata.num_rows


def supports_cache_switch(src: str) -> bool:
    return any((Path(src) / "gaitexp" / f).is_file() for f in ("engine/prepared_cache.py", "prepared_cache.py"))


def fit(x, y) -> tuple[float, float]:
    """(slope, intercept) of a least-squares line; NaN for both with one dataset size (a line needs two)."""
    if len(x) < 2:
        return float("nan"), float("nan")
    slope, intercept = np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)
    return float(slope), float(intercept)


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    keys = (("wall_s", "wall time (s)", 1.0), ("cpu_s", "CPU time (s)", 1.0), ("peak_rss_bytes", "peak memory (GB)", 1e-9))
    for ax, (key, label, scale) in zip(axes, keys):
        for name, rows in results.items():
            x = np.array([r["samples"] for r in rows]) / 1e6
            y = np.array([r[key] for r in rows]) * scale
            slope, icpt = fit(x, y)
            line = ax.plot(x, y, "o", label=name)[0]
            xx = np.linspace(0, x.max(), 20)
            unit = "µs/sample" if key != "peak_rss_bytes" else "B/sample"
            per = slope if key != "peak_rss_bytes" else slope * 1e3
            ax.plot(xx, icpt + slope * xx, "-", color=line.get_color(), lw=1, label=f"{name}: {per:.2f} {unit}")
        ax.set_xlabel("samples (millions)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("gaitexp job cost vs dataset size (tidy copies of the shared recordings, tracking=none)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def median_run(runs: list[dict]) -> dict:
    """The run of median wall time (of an even number, the slower middle one), with the repeat count."""
    return {**sorted(runs, key=lambda r: r["wall_s"])[len(runs) // 2], "repeats": len(runs)}


def publish(results: dict, summary: dict, dest: Path, argv: str, table: str = "cost_per_sample", runs: dict | None = None) -> Path:
    """The per-N table and the per-sample table as Markdown, for docs/results/cost_per_sample.md
    (with ``runs``: every run's wall time too, in the order they ran; with one N, the
    per-sample table gives the end-to-end cost only: a line needs two sizes)."""
    names = list(results)
    lines = ["| samples | " + " | ".join(f"{n}: wall / CPU / peak" for n in names) + " |", "|---|" + "---|" * len(names)]
    for i, row in enumerate(results[names[0]]):
        cells = [f"{r['wall_s']:.1f} s / {r['cpu_s']:.1f} s / {r['peak_rss_bytes'] / 1e9:.2f} GB" for r in (results[n][i] for n in names)]
        lines.append(f"| {row['samples']:,} (N={row['copies']}) | " + " | ".join(cells) + " |")
    s = [summary[n] for n in names]
    one_size = len(results[names[0]]) < 2
    lines += ["", "| per sample | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    if not one_size:
        lines += ["| marginal CPU time | " + " | ".join(f"{x['cpu_us_per_sample']:.1f} µs" for x in s) + " |",
                  "| marginal wall time | " + " | ".join(f"{x['wall_us_per_sample']:.1f} µs" for x in s) + " |",
                  "| marginal peak memory | " + " | ".join(f"{x['bytes_per_sample']:.0f} B" for x in s) + " |"]
    lines.append(f"| end to end at {results[names[0]][-1]['samples'] / 1e6:.1f} M samples (wall, memory) | "
                 + " | ".join(f"{x['end_to_end_wall_us_per_sample']:.1f} µs, {x['end_to_end_bytes_per_sample']:.0f} B" for x in s) + " |")
    if not one_size:
        lines.append("| fixed cost (CPU, memory) | " + " | ".join(f"{x['fixed_cpu_s']:.1f} s, {x['fixed_bytes'] / 1e6:.0f} MB" for x in s) + " |")
    if runs:
        lines += ["", "| samples | " + " | ".join(f"{n}: wall of each run, in order" for n in names) + " |", "|---|" + "---|" * len(names)]
        for i, row in enumerate(results[names[0]]):
            cells = [", ".join(f"{r['wall_s']:.1f} s" for r in runs[n][i]) for n in names]
            lines.append(f"| {row['samples']:,} (N={row['copies']}) | " + " | ".join(cells) + " |")
    return publish_table(dest, "cost_per_sample", table, lines, Path(__file__).name, argv)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--copies", default="1,2,4,8")
    ap.add_argument("--files", type=int, default=0, help="recordings per copy (0 = all)")
    ap.add_argument("--repeats", type=int, default=1, help="runs per source and N (interleaved); the median-wall run is kept")
    ap.add_argument("--src", action="append", default=[], help="name=package source folder (default after=src)")
    ap.add_argument("--src-env", action="append", default=[], metavar="NAME:KEY=VALUE",
                    help="an environment variable for the jobs of source NAME (e.g. after-huge:NUMPY_MADVISE_HUGEPAGE=1)")
    ap.add_argument("--job", action="append", default=[], metavar="OVERRIDE",
                    help="a gaitexp override added to every measured job (e.g. evaluation=loso)")
    ap.add_argument("--table", default="cost_per_sample", help="file name (no suffix) of the --publish table")
    ap.add_argument("--out", type=Path, default=None, help="write the results as JSON")
    ap.add_argument("--plot", type=Path, default=None, help="write the cost-vs-samples figure (PNG)")
    ap.add_argument("--workdir", type=Path, default=None, help="keep the copies and job folders here (default: a temporary folder, removed when the run finishes)")
    ap.add_argument("--publish", type=Path, default=None, metavar="DIR",
                    help="write the tables as Markdown to DIR/cost_per_sample/ (with a provenance note)")
    ap.add_argument("--from-json", type=Path, default=None, metavar="FILE",
                    help="no measuring: re-render the tables (--publish, --plot) from a saved --out FILE")
    args = ap.parse_args()
    if args.from_json:
        saved = json.loads(args.from_json.read_text())
        if args.plot:
            plot(saved["results"], args.plot)
        if args.publish:
            publish(saved["results"], saved["summary"], args.publish, saved.get("argv") or f"--from-json {args.from_json.name}",
                    args.table, saved.get("runs"))
        return
    copies = [int(c) for c in args.copies.split(",")]
    srcs = dict(s.split("=", 1) for s in (args.src or [f"after={HERE.parent / 'src'}"]))
    src_env: dict[str, dict] = {name: {} for name in srcs}
    for spec in args.src_env:
        name, kv = spec.split(":", 1)
        if name not in srcs:
            raise SystemExit(f"--src-env {spec}: no --src named {name}")
        src_env[name].update([kv.split("=", 1)])
    if not DATA.is_dir():
        raise SystemExit(f"no shared recordings at {DATA}")
    work = args.workdir or Path(tempfile.mkdtemp(prefix="gaitexp_cost_"))
    n_files = build_copies(work / "data", max(copies), args.files)
    print(f"data: {max(copies)} copies x {n_files} recordings in {work / 'data'}")
    for name, src in srcs.items():  # the synthetic default and a tidy job of a few files: every kernel the jobs call
        for warm_args in (["dataset.n_subjects=1"], ["dataset=tidy", f"dataset.root={work / 'data'}", "dataset.max_files=4"]):
            no_cache = ["cache.prepared=false"] if supports_cache_switch(src) else []
            warm = run_job(src, ["tracking=none", "figures.enabled=false", *warm_args, *no_cache,
                                 f"hydra.run.dir={work / f'warm_{name}'}"], work, src_env[name])
            print(f"[{name}] warm-up job {' '.join(warm_args[:1])} (first call: compile or load compiled kernels): {warm['wall_s']:.1f} s")
    probes = first_touch_probes()
    runs: dict[tuple[str, int], list[dict]] = {}
    for rep in range(args.repeats):
        for n in copies:  # interleave sources per N (and repeats) so machine speed drifts hit both alike
            for name, src in srcs.items():
                run_dir, cache_dir = work / f"run_{name}_{n}", work / f"cache_{name}_{n}"
                shutil.rmtree(cache_dir, ignore_errors=True)  # every measured job is a prepared-cache miss
                extra = [f"cache.dir={cache_dir}"] if supports_cache_switch(src) else []
                pattern = f"c[0-{n - 1}]/**/*" if n <= 10 else "**/*"
                r = run_job(src, ["dataset=tidy", f"dataset.root={work / 'data'}", f"dataset.pattern='{pattern}'",
                                  "tracking=none", f"hydra.run.dir={run_dir}", *extra, *args.job], work, src_env[name])
                r.update(copies=n, samples=samples_of(run_dir))
                runs.setdefault((name, n), []).append(r)
                print(f"[{name}] N={n} run {rep + 1}: {r['samples']:,} samples, wall {r['wall_s']:.1f} s, CPU {r['cpu_s']:.1f} s "
                      f"(system {r['system_s']:.1f} s), "
                      f"peak {r['peak_rss_bytes'] / 1e9:.2f} GB, {r['minor_faults']:,} page faults, load {os.getloadavg()[0]:.1f}",
                      flush=True)  # fmt: skip
    probes += first_touch_probes()
    results: dict[str, list[dict]] = {}
    for (name, n), rs in runs.items():  # per source and N: the run of median wall time
        results.setdefault(name, []).append(median_run(rs))
    all_runs = {name: [runs[(name, n)] for n in copies] for name in srcs}  # every run, in the order it ran
    summary = {}
    for name, rows in results.items():
        x = [r["samples"] for r in rows]
        sw, iw = fit(x, [r["wall_s"] for r in rows])
        sc, ic = fit(x, [r["cpu_s"] for r in rows])
        sm, im = fit(x, [r["peak_rss_bytes"] for r in rows])
        big = rows[-1]
        summary[name] = {"wall_us_per_sample": sw * 1e6, "cpu_us_per_sample": sc * 1e6, "bytes_per_sample": sm,
                         "fixed_wall_s": iw, "fixed_cpu_s": ic, "fixed_bytes": im,
                         "end_to_end_wall_us_per_sample": big["wall_s"] / big["samples"] * 1e6,
                         "end_to_end_bytes_per_sample": big["peak_rss_bytes"] / big["samples"]}
        s = summary[name]
        print(f"[{name}] marginal: wall {s['wall_us_per_sample']:.2f} µs/sample, CPU {s['cpu_us_per_sample']:.2f} µs/sample, "
              f"memory {s['bytes_per_sample']:.0f} B/sample; fixed: wall {iw:.1f} s, CPU {ic:.1f} s, {im / 1e6:.0f} MB; "
              f"end to end at {big['samples']:,} samples: {s['end_to_end_wall_us_per_sample']:.2f} µs/sample, "
              f"{s['end_to_end_bytes_per_sample']:.0f} B/sample")
    if args.out:
        args.out.write_text(json.dumps({"results": results, "runs": all_runs, "summary": summary, "files_per_copy": n_files,
                                        "first_touch_probes": probes, "argv": " ".join(sys.argv[1:])}, indent=2))  # fmt: skip
    if args.plot:
        plot(results, args.plot)
    if args.publish:
        publish(results, summary, args.publish, " ".join(sys.argv[1:]), args.table, all_runs)
    line = "; ".join(f"{k} {v['cpu_us_per_sample']:.2f} µs CPU + {v['bytes_per_sample']:.0f} B per sample" for k, v in summary.items())
    print(f"SUMMARY marginal cost per sample: {line}")
    if args.workdir is None:  # a few GB of copies and job folders; a run that fails keeps them
        shutil.rmtree(work)


if __name__ == "__main__":
    main()
