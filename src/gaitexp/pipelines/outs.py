"""Output writers: the ``outs`` kinds a pipeline may list, each ``(out, records, out_dir) -> paths``.

Kinds (parameters beside ``kind``/``name``):

``table2``    one job vs paper Table II (``job``: label, default the first job)
``table3``    every job (``jobs``: labels) vs paper Table III, one row per mode x estimator
              (``figure: true``: s̃ RMSE bars per mode, the paper's beside)
``compare``   jobs side by side on one ``signal`` (``metrics``, ``paper_ref``, ``modes``: table2|table3,
              ``figure``: grouped RMSE bars)
``curves``    phase / knee / ankle mean ± SD over the cycle per job (``subject``, ``modes``)
``model``     thigh with the stages shaded + fitted model, ŝ/s̃ vs truth (``job``, ``modes``)
``ablation``  jobs per mode and per true-phase bin (``jobs``, ``n_bins``), table + figure
``realtime``  closed-loop traces figure + metrics table (``job``, ``n_cycles``)
``realtime_modes``  the closed-loop figure (paper Fig. 7 analogue) once per mode (``job``, ``modes``, ``n_cycles``)
``heel_strikes``  the trigger report per mode, jobs side by side: matched / false %, latency median / p90
              (``jobs``, ``modes``, ``short``: label -> column prefix)
``summary``   one row per job set x one column per sweep value: a pooled metric (``signal``,
              ``metric``, ``mode``, ``labels``: row label -> text)
``claims``    the paper's claims, one row each, with a verdict per evaluation (``evaluations``:
              evaluation -> {role: job label, not_run: {role: reason}}, ``late_swing_from_pct``)
"""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from .paper import TABLE2_MODES, TABLE3_MODES, paper_value
from .results import JobRecord
from .spec import PipelineError, PipelineSpec
from .tables import SIGNALS_MD, CompareTable, Group, compare, table2, table3, value


def _figures():
    """``pipelines.figures``, imported when a figure is drawn: it imports pyplot (~0.6 s), which
    planning (:func:`validate_outs`, in the command's own process) does not need."""
    from . import figures

    return figures


MODE_SETS = {"table2": TABLE2_MODES, "table3": TABLE3_MODES, "steady": TABLE2_MODES[:5],
             "table3_scored": ("LW_slow", "LW_fast", "LW", "RA", "RD", "SA", "SD")}


def _select(records: list[JobRecord], labels) -> list[JobRecord]:
    if not labels:
        return records
    labels = [labels] if isinstance(labels, str) else list(labels)
    by = {r.label: r for r in records}
    unknown = [lab for lab in labels if lab not in by]
    if unknown:
        raise PipelineError(f"outs: unknown job label(s) {unknown}; jobs are {list(by)}")
    return [by[lab] for lab in labels]


def _one(records, label) -> JobRecord:
    return _select(records, [label])[0] if label else records[0]


def _modes(out: dict, default) -> list[str]:
    m = out.get("modes", default)
    return list(MODE_SETS.get(m, m)) if isinstance(m, str) else list(m)


def _traces(rec: JobRecord) -> pd.DataFrame:
    tr = rec.frame("traces")
    if tr is None:
        raise PipelineError(f"job {rec.label!r} kept no traces (add 'traces' to the pipeline's keep)")
    return tr


def w_table2(out, records, out_dir, missing=()):
    return table2(_one(records, out.get("job"))).write(out_dir / "tables", out.get("name", "table2"))


def w_table3(out, records, out_dir, missing=()):
    recs = _select(records, out.get("jobs"))
    name = out.get("name", "table3")
    paths = table3(recs, missing=missing).write(out_dir / "tables", name)
    if out.get("figure", False):  # per-mode s̃ RMSE bars per estimator, the paper's Table III beside
        from .paper import PAPER_METHODS

        modes = [m for m in _modes(out, "table3_scored") if any(value(r, m, "s_tilde", "RMSE") is not None
                                                                or paper_value("table3", m, "s_tilde", "RMSE", method=r.estimator) is not None for r in recs)]
        shown = {r.label: PAPER_METHODS.get(r.estimator or r.label, r.label) for r in recs}
        ours = pd.DataFrame({shown[r.label]: [value(r, m, "s_tilde", "RMSE") for m in modes] for r in recs}, index=modes, dtype=float)
        paper = pd.DataFrame({shown[r.label]: [paper_value("table3", m, "s_tilde", "RMSE", method=r.estimator) for m in modes]
                              for r in recs}, index=modes, dtype=float)
        colors = {shown[r.label]: _figures().color_for(r.estimator or "", i) for i, r in enumerate(recs)}
        paths += _figures().paired_bars_figure(ours, paper, out_dir / "figures", name, "s̃ RMSE (% of cycle)",
                                               "Table III: s̃ RMSE per mode, gaitexp (solid) vs the paper (hatched)", colors)
    return paths



def write_table(tdir: Path, name: str, lines: list[str], frame: pd.DataFrame, notes=(), missing=()) -> list[Path]:
    """A table's Markdown (``lines``, then each note and each job that did not run) and its CSV."""
    for note in notes:
        lines += ["", str(note)]
    for label, msg in missing:
        lines.append(f"\nNot run: job {label!r} ({msg[:160]}).")
    (tdir / f"{name}.md").write_text("\n".join(lines) + "\n")
    frame.to_csv(tdir / f"{name}.csv", index=False)
    return [tdir / f"{name}.md", tdir / f"{name}.csv"]

def w_compare(out, records, out_dir, missing=()):
    recs = _select(records, out.get("jobs"))
    signal = out.get("signal", "s_tilde")
    modes = _modes(out, "table2")
    name = out.get("name", "compare")
    t = compare(recs, out.get("title", f"gaitexp jobs compared on {SIGNALS_MD[signal]}"), signal,
                tuple(out.get("metrics", ("ME", "RMSE", "r"))), bool(out.get("paper_ref", True)), modes)
    for label, msg in missing:
        t.notes.append(f"Not run: job {label!r} ({msg[:160]}).")
    paths = t.write(out_dir / "tables", name)
    if out.get("figure", True):
        rows = [m for m in modes if any(value(r, m, signal, "RMSE") is not None for r in recs)]
        bars = pd.DataFrame({r.label: [value(r, m, signal, "RMSE") for m in rows] for r in recs}, index=rows, dtype=float)
        ref = None
        if out.get("paper_ref", True):
            ref = pd.Series({m: paper_value("table2", m, signal, "RMSE") for m in rows}, dtype=float)
        paths += _figures().bars_figure(bars, out_dir / "figures", name, f"{SIGNALS_MD[signal]} RMSE", t.title, ref,
                                        "paper Table II (its method)")
    return paths


def w_curves(out, records, out_dir, missing=()):
    recs = _select(records, out.get("jobs"))
    methods = [(r.estimator or r.label, r.label, _traces(r)) for r in recs]
    return _figures().curves_figure(methods, _modes(out, "steady"), out.get("subject"), out_dir / "figures", out.get("name", "curves"))


def w_model(out, records, out_dir, missing=()):
    rec = _one(records, out.get("job"))
    models = rec.models()
    if models is None:
        raise PipelineError(f"job {rec.label!r} kept no fitted models (add 'models' to keep)")
    return _figures().model_figure(_traces(rec), models, _modes(out, "steady"), out_dir / "figures", out.get("name", "model"),
                                   int(out.get("n_cycles", 3)))


def _phase_bins(rec: JobRecord, signal: str) -> pd.DataFrame:
    bins = rec.frame("phase_bins")
    if bins is None:
        raise PipelineError(f"job {rec.label!r} has no phase_bins.parquet (add 'phase_bins' to keep)")
    return bins[(bins["signal"] == signal) & (bins["mode"] == "all")].sort_values("bin")


def w_ablation(out, records, out_dir, missing=()):
    """Jobs per mode (vs the paper's Table II) and per true-phase bin (``phase_bins.parquet``)."""
    recs = _select(records, out.get("jobs"))
    name = out.get("name", "ablation")
    modes = _modes(out, "table2")
    t = compare(recs, out.get("title", "Ablation per mode, s̃"), "s_tilde", ("ME", "RMSE", "r"), True, modes)
    paths = t.write(out_dir / "tables", f"{name}_per_mode")
    bins = {r.label: _phase_bins(r, "s_tilde") for r in recs}
    metrics = tuple(m for m in ("ME", "RMSE", "RMSE_circ") if m in next(iter(bins.values())))
    groups = [Group(f"{lab} s̃ (%)", lab.replace("_", r"\_"), metrics, "s_tilde") for lab in bins]
    first = next(iter(bins.values()))
    rows = [(f"{lo:.0f}-{hi:.0f} %",) for lo, hi in zip(first["lo_pct"], first["hi_pct"])]
    tb = CompareTable(out.get("title_bins", "Ablation per true-phase bin (all modes), s̃ error"), ["phase bin"], rows, groups)
    for gi, df in enumerate(bins.values()):
        for row, (_, r) in zip(rows, df.iterrows()):
            for met in metrics:
                tb.set(row, gi, met, r[met], None)
    tb.notes.append("Phase error in % of the cycle, pooled over modes, per bin of the true phase "
                    "(the jobs' phase_bins.parquet); RMSE_circ wraps the error into ±50 %.")
    paths += tb.write(out_dir / "tables", f"{name}_per_bin")
    by_mode = pd.concat([r.frame("phase_bins").assign(job=r.label) for r in recs])
    by_mode.to_csv(out_dir / "tables" / f"{name}_per_bin_by_mode.csv", index=False)
    rows_m = [m for m in modes if any(value(r, m, "s_tilde", "RMSE") is not None for r in recs)]
    per_mode = pd.DataFrame({r.label: [value(r, m, "s_tilde", "RMSE") for m in rows_m] for r in recs}, index=rows_m, dtype=float)
    ref = pd.Series({m: paper_value("table2", m, "s_tilde", "RMSE") for m in rows_m}, dtype=float)
    paths += _figures().ablation_figure(per_mode, bins, out_dir / "figures", name, reference=ref)
    return paths + [out_dir / "tables" / f"{name}_per_bin_by_mode.csv"]


REALTIME_SIGNALS = ("s_hat", "s_tilde", "knee", "ankle", "knee_sim_vs_desired", "ankle_sim_vs_desired",
                    "knee_sim_vs_ref", "ankle_sim_vs_ref")


def w_realtime(out, records, out_dir, missing=()):
    """Closed-loop figure + one table: every scored signal of one mode vs the paper's real-time numbers."""
    rec = _one(records, out.get("job"))
    name = out.get("name", "realtime")
    modes = [m for m in out.get("modes", ["LW_slow", "LW"]) if rec.value(m, "s_tilde", "RMSE") is not None]
    if not modes:
        raise PipelineError(f"realtime: job {rec.label!r} scored none of the modes {out.get('modes', ['LW_slow', 'LW'])}")
    mode = modes[0]
    metrics = tuple(m for m in ("ME", "RMSE", "r", "RMSE_circ") if rec.value(mode, "s_tilde", m) is not None)
    signals = [s for s in REALTIME_SIGNALS if rec.value(mode, s, "RMSE") is not None]
    t = CompareTable(f"Closed loop ({rec.label}), mode {mode}, vs the paper's real-time experiment (LW_slow)",
                     ["signal"], [(s,) for s in signals], [Group(f"{mode}", mode.replace("_", r"\_"), metrics, "")])
    for s in signals:
        for m in metrics:
            t.set((s,), 0, m, rec.value(mode, s, m), paper_value("realtime", "LW_slow", s, m))
    t.notes.append("Paper (Sec. III-C, text): s̃ RMSE 7.50 %, r 0.99 on the prosthesis, subject 8, treadmill 0.8 m/s. "
                   "*_sim_vs_desired: simulated prosthesis angle vs the virtual-constraint command; "
                   "*_sim_vs_ref: vs the recorded human joint angle. RMSE_circ: phase error wrapped into ±50 %.")
    paths = t.write(out_dir / "tables", name)
    return paths + _figures().realtime_figure(_traces(rec), out_dir / "figures", name, int(out.get("n_cycles", 6)),
                                              out.get("subject"), mode=mode)


def w_realtime_modes(out, records, out_dir, missing=()):
    """The closed-loop figure of one job once per mode it scored: ``figures/<name>_<mode>``."""
    rec = _one(records, out.get("job"))
    name = out.get("name", "realtime_modes")
    modes = [m for m in _modes(out, "table2") if rec.value(m, "s_tilde", "RMSE") is not None]
    if not modes:
        raise PipelineError(f"realtime_modes: job {rec.label!r} scored none of the modes {_modes(out, 'table2')}")
    traces = _traces(rec)
    paths = []
    for m in modes:
        paths += _figures().realtime_mode_figure(traces, out_dir / "figures", f"{name}_{m}", m, int(out.get("n_cycles", 4)),
                                                 out.get("subject"), title=out.get("title", rec.label))
    return paths


HEEL_STRIKE_COLUMNS = (("matched_pct", "matched %", 1), ("false_pct", "false %", 1),
                       ("latency_median_ms", "median ms", 0), ("latency_p90_ms", "p90 ms", 0))


def w_heel_strikes(out, records, out_dir, missing=()):
    """The trigger report (``heel_strike`` rows, ``evaluation/heel_strikes.py``) side by side: one row
    per mode (``modes``, default the 13 of Table II, then ``all``), the recorded heel strikes of the
    first job, then per job (``jobs``; ``short``: label -> column prefix) matched %, false % and the
    latency median / p90. Modes no job has a report for are left out."""
    recs = _select(records, out.get("jobs"))
    modes = _modes(out, "table2")
    modes = [m for m in modes + (["all"] if "all" not in modes else [])
             if any(r.value(m, "heel_strike", "n_recorded") is not None for r in recs)]
    if not modes:
        raise PipelineError(f"heel_strikes: none of the jobs {[r.label for r in recs]} has a trigger report "
                            "(a job with segmentation=events resets on the recorded heel strikes)")
    short = dict(out.get("short") or {})
    heads = [(r, k, f"{short.get(r.label, r.label)} {h}", d) for r in recs for k, h, d in HEEL_STRIKE_COLUMNS]
    rows = [{"mode": m, "recorded": recs[0].value(m, "heel_strike", "n_recorded"),
             **{h: r.value(m, "heel_strike", k) for r, k, h, _ in heads}} for m in modes]
    frame = pd.DataFrame(rows, columns=["mode", "recorded", *[h for _, _, h, _ in heads]])
    name = out.get("name", "heel_strikes")
    tdir = out_dir / "tables"
    tdir.mkdir(parents=True, exist_ok=True)
    fmt = lambda x, d: "-" if x is None or pd.isna(x) else f"{x:.{d}f}".replace("-", "−")  # noqa: E731
    title = out.get("title", "Detected heel strikes against the recorded ones")
    lines = [f"**{title}** (one-to-one, nearest within 100 ms; false % of the recorded heel strikes; "
             "latency = detected − recorded, + late)", "",
             "| " + " | ".join(["mode", "recorded", *[h for _, _, h, _ in heads]]) + " |", "|---|" + "--:|" * (1 + len(heads))]
    for row in rows:
        lines.append("| " + " | ".join([row["mode"], fmt(row["recorded"], 0), *[fmt(row[h], d) for _, _, h, d in heads]]) + " |")
    return write_table(tdir, name, lines, frame, out.get("notes", ()), missing)


def w_claims(out, records, out_dir, missing=()):
    """The paper's claims (``claims.py``) on the paper's numbers and on each evaluation's jobs."""
    from .claims import JobSource, claims_table

    by = {r.label: r for r in records}
    not_run = dict(missing)
    sources, used = {}, []
    for ev, roles in (out.get("evaluations") or {}).items():
        roles = dict(roles)
        reasons = dict(roles.pop("not_run", None) or {})
        recs = {}
        for role, label in roles.items():
            if label in by:
                recs[role] = by[label]
                used.append(by[label])
            elif label in not_run:
                reasons[role] = f"job {label!r} not run ({not_run[label][:160]})"
            else:
                raise PipelineError(f"claims: unknown job label {label!r} (role {role!r}, {ev}); jobs are {list(by)}")
        sources[ev] = JobSource(ev, recs, reasons)
    if not sources:
        raise PipelineError("claims: give 'evaluations' (evaluation -> {role: job label})")
    dataset = _dataset_text(used[0]) if used else "no jobs"
    notes = ["Verdicts follow each row's rule; the paper's own numbers run through the same rule in the "
             "third column (Tables II and III, Sec. III-C). Jobs: "
             + "; ".join(f"{ev}: " + ", ".join(f"{role} = {lab}" for role, lab in roles.items() if role != "not_run")
                         for ev, roles in out["evaluations"].items()) + "."]
    t = claims_table(out.get("title", f"The paper's claims checked on {dataset}"), sources,
                     float(out.get("late_swing_from_pct", 85.0)), notes)
    return t.write(out_dir / "tables", out.get("name", "claims"))


def _dataset_text(rec: JobRecord) -> str:
    ds = rec.config.get("dataset", {}) if isinstance(rec.config, dict) else {}
    name = rec.choice("dataset") or "dataset"
    return f"{name} ({ds['root']})" if isinstance(ds, dict) and ds.get("root") else f"{name} (default)"


def w_summary(out, records, out_dir, missing=()):
    """One row per job set, one column per value of the sweep axis (e.g. ``evaluation``): the
    pooled ``metric`` of ``signal`` on ``mode`` (default s̃ RMSE, ``all``)."""
    signal, metric, mode = out.get("signal", "s_tilde"), out.get("metric", "RMSE"), out.get("mode", "all")
    rows: dict[str, dict[str, float | None]] = {}
    for r in records:
        row, _, col = r.label.rpartition(",") if "," in r.label else (r.label, "", "value")
        rows.setdefault(row, {})[col] = value(r, mode, signal, metric)
    cols = list(dict.fromkeys(c for v in rows.values() for c in v))
    labels = dict(out.get("labels") or {})
    head = out.get("row_title", "configuration")
    frame = pd.DataFrame([{head: labels.get(k, k), **v} for k, v in rows.items()], columns=[head, *cols])
    name = out.get("name", "summary")
    tdir = out_dir / "tables"
    tdir.mkdir(parents=True, exist_ok=True)
    fmt = lambda x: "-" if x is None or pd.isna(x) else f"{x:.2f}"  # noqa: E731
    lines = [f"**{out.get('title', name)}** ({SIGNALS_MD.get(signal, signal)} {metric}, mode {mode})", "",
             "| " + " | ".join([head, *cols]) + " |", "|" + "---|" * (len(cols) + 1)]
    lines += ["| " + " | ".join([row[head], *[fmt(row[c]) for c in cols]]) + " |" for _, row in frame.iterrows()]
    return write_table(tdir, name, lines, frame, (), missing)


def w_columns(out, records, out_dir, missing=()):
    """One row per job, one column per ``columns`` entry ``{signal, metric, mode, head, digits}``
    (missing keys default to the out's ``signal``/``metric``/``mode``; a plain string entry is a
    mode). ``jobs``: labels (default all), ``labels``: job label -> row text, ``sort``: sort rows
    by the first column (ascending), ``caption``: text after the title (default: the signal and
    metric; empty = none), ``notes``: lines below the table."""
    recs = _select(records, out.get("jobs"))
    base = {"signal": out.get("signal", "s_tilde"), "metric": out.get("metric", "RMSE"), "mode": out.get("mode", "all")}
    cols = []
    for c in out.get("columns") or [base["mode"]]:
        c = {**base, "mode": c} if isinstance(c, str) else {**base, **dict(c)}
        c.setdefault("head", f"{c['mode']}" if (c["signal"], c["metric"]) == (base["signal"], base["metric"])
                     else f"{SIGNALS_MD.get(c['signal'], c['signal'])} {c['metric']} {c['mode']}")
        cols.append(c)
    head = out.get("row_title", "job")
    labels = dict(out.get("labels") or {})
    rows = [{head: labels.get(r.label, r.label), **{c["head"]: value(r, c["mode"], c["signal"], c["metric"]) for c in cols}}
            for r in recs]
    frame = pd.DataFrame(rows, columns=[head, *[c["head"] for c in cols]])
    if out.get("sort", False):
        frame = frame.sort_values(cols[0]["head"], kind="stable", na_position="last")
    name = out.get("name", "columns")
    tdir = out_dir / "tables"
    tdir.mkdir(parents=True, exist_ok=True)

    def fmt(x, digits):
        return "-" if x is None or pd.isna(x) else f"{x:.{digits}f}".replace("-", "−")

    caption = out.get("caption", f"{SIGNALS_MD.get(base['signal'], base['signal'])} {base['metric']}, unless a column says otherwise")
    title = f"{out.get('title', name)} ({caption})" if caption else out.get("title", name)
    lines = [f"**{title}**", "", "| " + " | ".join([head, *[c["head"] for c in cols]]) + " |",
             "|---|" + "--:|" * len(cols)]
    for _, row in frame.iterrows():
        lines.append("| " + " | ".join([str(row[head]), *[fmt(row[c["head"]], int(c.get("digits", 2))) for c in cols]]) + " |")
    return write_table(tdir, name, lines, frame, out.get("notes", ()), missing)


w_curves.needs = ("traces",)
w_model.needs = ("traces", "models")
w_ablation.needs = ("phase_bins",)
w_realtime.needs = ("traces",)
w_realtime_modes.needs = ("traces",)

WRITERS = {
    "table2": w_table2,
    "table3": w_table3,
    "compare": w_compare,
    "curves": w_curves,
    "model": w_model,
    "ablation": w_ablation,
    "realtime": w_realtime,
    "realtime_modes": w_realtime_modes,
    "heel_strikes": w_heel_strikes,
    "claims": w_claims,
    "summary": w_summary,
    "columns": w_columns,
}


def validate_outs(spec: PipelineSpec) -> None:
    for o in spec.outs:
        if o["kind"] not in WRITERS:
            raise PipelineError(f"pipeline {spec.name}: unknown out kind {o['kind']!r} (known: {', '.join(WRITERS)})")


def write_outs(spec: PipelineSpec, records: list[JobRecord], out_dir: Path, missing=()) -> list[Path]:
    paths: list[Path] = []
    for o in spec.outs:
        paths += WRITERS[o["kind"]](o, records, out_dir, missing=missing)
    index = out_dir / "README.md"
    lines = [f"# pipeline {spec.name}", "", spec.description, "", "| job | overrides |", "|---|---|"]
    jobs = pd.read_csv(out_dir / "jobs.csv") if (out_dir / "jobs.csv").is_file() else pd.DataFrame()
    for r in jobs.itertuples():
        lines.append(f"| {r.label} ({r.status}) | `{r.overrides}` |")
    lines += ["", "Artefacts:", ""] + [f"- [{p.relative_to(out_dir)}]({p.relative_to(out_dir)})" for p in paths] + [""]
    for p in paths:
        if p.suffix == ".md":
            lines += [p.read_text(), ""]
    index.write_text("\n".join(lines))
    return paths + [index]
