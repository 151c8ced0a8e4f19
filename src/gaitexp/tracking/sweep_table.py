"""A sweep's results table: one row per child run, best first (the parent run's description and artifacts).

Rows come from MLflow runs (the children of the parent, plus the earlier runs that a resumed
sweep skipped). Columns: name, pooled s̃ RMSE, s̃ RMSE per steady mode, status. Written as
Markdown (the parent's ``mlflow.note.content``, rendered on its run page), CSV and a
comparison figure (per-mode s̃ RMSE per child).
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


def comparison_figure(rows: list[ChildRow], path: Path, dpi: int = 110) -> Path | None:
    """Grouped bars: s̃ RMSE per steady mode (and pooled) for every scored child, best first."""
    scored = [r for r in rows if math.isfinite(r.pooled)]
    if not scored:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    cols = ["all", *modes_of(scored)]
    n = len(scored)
    width = 0.8 / n
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(cols) + 0.25 * n), 4.2))
    cmap = plt.get_cmap("tab10" if n <= 10 else "tab20")
    x = np.arange(len(cols))
    for i, r in enumerate(scored):
        vals = [r.pooled, *[r.per_mode.get(m, math.nan) for m in cols[1:]]]
        ax.bar(x - 0.4 + width * (i + 0.5), vals, width, label=r.name, color=cmap(i % cmap.N))
    ax.set_xticks(x, ["pooled", *cols[1:]])
    ax.set_ylabel("s̃ RMSE (% of cycle)")
    ax.set_title("Sweep: smoothed-phase RMSE per mode (best first)")
    ax.legend(fontsize=8, ncol=1 if n <= 6 else 2, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
