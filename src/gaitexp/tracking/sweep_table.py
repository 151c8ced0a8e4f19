"""A sweep's results table: one row per child run, best first (the parent run's description and artifacts).

Rows come from MLflow runs (the children of the parent, plus the earlier runs that a resumed
sweep skipped). Columns: name, pooled s̃ RMSE, s̃ RMSE per steady mode, status. Written as
Markdown (the parent's ``mlflow.note.content``, rendered on its run page), CSV and a
comparison figure (per-mode s̃ RMSE of the best ten children).
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

from .run_names import make_unique

POOLED_KEY = "s_tilde.rmse.all"
PREFIX = "s_tilde.rmse."
RESULTS_CSV = "sweep_results.csv"
RESULTS_MD = "sweep_results.md"
COMPARISON_PNG = "sweep_comparison.png"
COMPARED_RUNS = 10  # runs in the comparison figure (the best; the table has every run)


@dataclass
class ChildRow:
    name: str
    run_id: str
    status: str
    pooled: float
    per_mode: dict[str, float] = field(default_factory=dict)
    experiment_id: str = ""  # the child's own experiment (links); empty: the parent's


def rows_from_runs(runs, skipped_ids: set[str] = frozenset()) -> list[ChildRow]:
    """MLflow ``Run`` objects -> rows, best (lowest pooled s̃ RMSE) first, failed/unscored last."""
    rows = []
    for r in runs:
        m = r.data.metrics
        per = {k[len(PREFIX):]: float(v) for k, v in m.items() if k.startswith(PREFIX) and k != POOLED_KEY
               and "-" not in k[len(PREFIX):]}  # fmt: skip
        status = r.info.status
        if r.info.run_id in skipped_ids:
            status = f"{status} (earlier run, skipped)"
        name = r.info.run_name or r.info.run_id[:8]
        rows.append(ChildRow(name, r.info.run_id, status, float(m.get(POOLED_KEY, math.nan)), per,
                             str(getattr(r.info, "experiment_id", "") or "")))
    rows.sort(key=lambda row: (not math.isfinite(row.pooled), row.pooled if math.isfinite(row.pooled) else 0.0, row.name))
    for row, unique in zip(rows, make_unique([row.name for row in rows])):
        row.name = unique
    return rows


def modes_of(rows: list[ChildRow]) -> list[str]:
    return sorted({m for r in rows for m in r.per_mode})


def _num(v: float) -> str:
    return f"{v:.2f}" if math.isfinite(v) else "–"


def run_link(exp_id: str, run_id: str) -> str:
    return f"#/experiments/{exp_id}/runs/{run_id}?workflowType=machine_learning"  # the "Model training" view


def markdown(rows: list[ChildRow], exp_id: str, title: str, complete: bool, notes: list[str] = ()) -> str:
    """The parent's description: headline (best child linked) + the table."""
    modes = modes_of(rows)
    done = sum(r.status == "FINISHED" or r.status.startswith("FINISHED") for r in rows)
    lines = [f"**{title}** — {len(rows)} run(s), {done} finished" + ("" if complete else " (sweep in progress)"), ""]
    best = next((r for r in rows if math.isfinite(r.pooled)), None)
    if best is not None:
        lines += [f"Best: [{best.name}]({run_link(best.experiment_id or exp_id, best.run_id)}) — s̃ RMSE {best.pooled:.2f} % of the cycle", ""]
    lines += list(notes) + ([""] if notes else [])
    head = ["#", "run", "s̃ RMSE all (%)", *[f"{m} (%)" for m in modes], "status"]
    lines.append("| " + " | ".join(head) + " |")
    lines.append("|" + "|".join(["---:", ":---", "---:", *["---:"] * len(modes), ":---"]) + "|")
    for i, r in enumerate(rows, 1):
        name = f"[{r.name}]({run_link(r.experiment_id or exp_id, r.run_id)})"
        cells = [str(i), name, _num(r.pooled), *[_num(r.per_mode.get(m, math.nan)) for m in modes], r.status]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "s̃ = smoothed phase, RMSE in % of the gait cycle, pooled over subjects; lower is better."]
    return "\n".join(lines) + "\n"


def to_csv(rows: list[ChildRow]) -> str:
    modes = modes_of(rows)
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["rank", "run_name", "run_id", "status", "s_tilde_rmse_all_pct", *[f"s_tilde_rmse_{m}_pct" for m in modes]])
    for i, r in enumerate(rows, 1):
        w.writerow([i, r.name, r.run_id, r.status, r.pooled, *[r.per_mode.get(m, math.nan) for m in modes]])
    return buf.getvalue()


def compared_rows(rows: list[ChildRow], limit: int = COMPARED_RUNS) -> tuple[list[ChildRow], int]:
    """(the scored rows the comparison figure draws: the best ``limit``, best first; how many are scored)."""
    scored = [r for r in rows if math.isfinite(r.pooled)]
    return scored[:limit], len(scored)


def comparison_figure(rows: list[ChildRow], path: Path, dpi: int = 110, limit: int = COMPARED_RUNS) -> Path | None:
    """Grouped bars: s̃ RMSE per steady mode (and pooled) for the best ``limit`` scored children.

    The results table lists every child; the figure keeps the best ten so that its bars and
    legend stay legible and its cost bounded (53 children drawn in full took ~1.8 s, most of
    it the 53-entry legend). Drawn on a ``matplotlib.figure.Figure`` (no pyplot import in the
    sweep's process), PNG at zlib level 1 like the job figures."""
    drawn, n_scored = compared_rows(rows, limit)
    if not drawn:
        return None
    import numpy as np
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    cols = ["all", *modes_of(drawn)]
    n = len(drawn)
    width = 0.8 / n
    fig = Figure(figsize=(max(6.0, 1.2 * len(cols) + 0.25 * n), 4.2))
    ax = fig.subplots()
    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    x = np.arange(len(cols))
    for i, r in enumerate(drawn):
        vals = [r.pooled, *[r.per_mode.get(m, math.nan) for m in cols[1:]]]
        ax.bar(x - 0.4 + width * (i + 0.5), vals, width, label=r.name, color=cmap(i % cmap.N))
    ax.set_xticks(x, ["pooled", *cols[1:]])
    ax.set_ylabel("s̃ RMSE (% of cycle)")
    which = "best first" if n == n_scored else f"best {n} of {n_scored} scored runs"
    ax.set_title(f"Sweep: smoothed-phase RMSE per mode ({which})")
    ax.legend(fontsize=8, ncol=1 if n <= 6 else 2, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(axis="y", alpha=0.3)
    fig.savefig(path, dpi=dpi, bbox_inches="tight", pil_kwargs={"compress_level": 1})  # the image grows to hold a wide legend
    return path
