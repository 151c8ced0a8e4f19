"""The parent run's results table: best first, per-mode columns, skipped/failed rows, unique names."""
import math
from types import SimpleNamespace as NS

from gaitexp.tracking.sweep_table import COMPARED_RUNS, compared_rows, comparison_figure, markdown, rows_from_runs, to_csv


def run(rid, name, status="FINISHED", **metrics):
    m = {k.replace("__", "."): v for k, v in metrics.items()}
    return NS(info=NS(run_id=rid, run_name=name, status=status), data=NS(metrics=m))


RUNS = [
    run("a1", "atan2_int", **{"s_tilde__rmse__all": 4.8, "s_tilde__rmse__LW": 3.1, "s_tilde__rmse__LW-RA": 9.0}),
    run("p1", "piecewise_sigmoid", **{"s_tilde__rmse__all": 2.7, "s_tilde__rmse__LW": 2.8}),
    run("f1", "atan2_dot", status="FAILED"),
    run("a2", "atan2_int", **{"s_tilde__rmse__all": 5.0}),
]


def test_rows_best_first_failed_last_names_unique():
    rows = rows_from_runs(RUNS, skipped_ids={"p1"})
    assert [r.run_id for r in rows] == ["p1", "a1", "a2", "f1"]
    assert [r.name for r in rows] == ["piecewise_sigmoid", "atan2_int", "atan2_int #2", "atan2_dot"]
    assert rows[0].status == "FINISHED (earlier run, skipped)"
    assert rows[1].per_mode == {"LW": 3.1}  # transitions stay in the run's own metrics
    assert math.isnan(rows[3].pooled)


def test_markdown_links_the_best_and_lists_every_child(tmp_path):
    rows = rows_from_runs(RUNS)
    md = markdown(rows, "7", "sweep: estimator", complete=False)
    assert "Best: [piecewise_sigmoid](#/experiments/7/runs/p1?workflowType=machine_learning)" in md
    assert "(sweep in progress)" in md
    table = [line for line in md.splitlines() if line.startswith("| ") and "[" in line]
    assert len(table) == 4 and "| 2.70 | 2.80 |" in table[0] and "| – | – | FAILED |" in table[3]
    csv_lines = to_csv(rows).strip().splitlines()
    assert csv_lines[0].startswith("rank,run_name,run_id,status,s_tilde_rmse_all_pct,s_tilde_rmse_LW_pct")
    assert len(csv_lines) == 5
    assert comparison_figure(rows, tmp_path / "c.png").stat().st_size > 1000


def test_comparison_figure_draws_the_best_ten_of_a_large_sweep(tmp_path):
    runs = [run(f"r{i}", f"seed={i}", **{"s_tilde__rmse__all": 5.0 - 0.1 * i, "s_tilde__rmse__LW": 4.0}) for i in range(15)]
    rows = rows_from_runs([*runs, run("f", "broken", status="FAILED")])
    drawn, n_scored = compared_rows(rows)
    assert COMPARED_RUNS == 10 and n_scored == 15
    assert [r.run_id for r in drawn] == [f"r{i}" for i in range(14, 4, -1)]  # the ten lowest RMSE, best first
    assert compared_rows(rows[:3]) == (rows[:3], 3)
    assert comparison_figure(rows, tmp_path / "c.png").stat().st_size > 1000
    assert comparison_figure(rows[-1:], tmp_path / "none.png") is None  # nothing scored: no figure
