"""Subject-wise choice of real-time tracker settings: a LOSO job per grid point, each held-out
subject's value chosen on the other subjects only.

    python benchmarks/realtime_setting_choice.py --out outputs/realtime_setting_choice \\
        --grid segmentation.stance_bump_swing_deg=0,18,20,22 --grid segmentation.stance_bump_phase=0.4,0.5 \\
        --grid segmentation.delay_max_s=0,0.27,0.3,0.33 -- \\
        dataset=tidy dataset.root=../shared/data/real "dataset.pattern='hipexo/*'" +experiment=realtime \\
        segmentation=thigh evaluation=loso "dataset.modes=[LW,RA,RD,SA,SD,LW-RA,RA-LW,LW-RD,RD-LW,LW-SA,SA-LW,LW-SD,SD-LW]"

Every grid point (the product of the ``--grid`` lists) runs once as a job with the base
overrides (after ``--``; ``evaluation=loso``), in ``--out/<point>/`` (a folder that already
holds ``metrics.parquet`` is read, not re-run). Its score per subject is the circular s̃ RMSE
of that subject's held-out samples. For each subject the grid point with the lowest pooled
error over the *other* subjects (their held-out samples, pooled by sample count) is chosen and
scored on that subject; pooled over the subjects this is the error a walker not used in the
choice gets. The LOSO models of the other subjects were trained with the held-out subject among
their training subjects, so the choice is subject-wise but not fully nested (the settings tuned
are not fitted, so this matters little). Writes ``choice.md`` and ``choice.json`` into ``--out``.
"""
from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np
import pandas as pd


def grid_points(grid: list[str]) -> list[list[str]]:
    """``key=v1,v2`` lists -> the product as override lists."""
    axes = []
    for g in grid:
        key, _, values = g.partition("=")
        if not values:
            raise SystemExit(f"--grid {g!r}: expected key=value1,value2,...")
        axes.append([f"{key}={v}" for v in values.split(",")])
    return [list(p) for p in itertools.product(*axes)]


def point_name(point: list[str]) -> str:
    """``segmentation.delay_max_s=0.3`` -> ``delay_max_s=0.3``, the settings joined by ``__``."""
    parts = []
    for o in point:
        key, _, value = o.partition("=")
        parts.append(f"{key.split('.')[-1]}={value}")
    return "__".join(parts) or "base"


def subject_scores(job_dir: Path) -> tuple[pd.Series, pd.Series]:
    """(circular s̃ RMSE %, scored samples) per held-out subject of one LOSO job folder."""
    m = pd.read_parquet(job_dir / "metrics.parquet")
    q = m[(m.signal == "s_tilde") & (m.metric == "RMSE_circ") & (m["mode"] == "all") & (m.subject != "all")]
    rmse = q.set_index("subject")["value"].astype(float)
    t = pd.read_parquet(job_dir / "traces.parquet", columns=["subject", "s_true"])
    n = t[np.isfinite(t["s_true"])].groupby("subject", observed=True).size().astype(float)
    return rmse, n.reindex(rmse.index)


def pooled(rmse: pd.Series, n: pd.Series, subjects) -> float:
    w = n[list(subjects)].to_numpy()
    return float(np.sqrt((w * rmse[list(subjects)].to_numpy() ** 2).sum() / w.sum()))


def choose(scores: dict[str, pd.Series], n: pd.Series) -> dict:
    """Per subject the grid point chosen on the others, its error there; the pooled result."""
    subjects = list(n.index)
    folds = {}
    for s in subjects:
        rest = [x for x in subjects if x != s]
        best = min(scores, key=lambda k: pooled(scores[k], n, rest))
        folds[s] = {"chosen": best, "rmse_circ_pct": float(scores[best][s])}
    held = pd.Series({s: f["rmse_circ_pct"] for s, f in folds.items()})
    all_best = min(scores, key=lambda k: pooled(scores[k], n, subjects))
    return {"folds": folds, "subject_wise_choice_pct": pooled(held, n, subjects),
            "best_on_all_subjects": all_best, "best_on_all_subjects_pct": pooled(scores[all_best], n, subjects)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--grid", action="append", default=[], help="key=v1,v2,... (repeat: the product)")
    ap.add_argument("overrides", nargs="*", help="the base job's overrides (evaluation=loso)")
    a = ap.parse_args()
    from gaitexp.entry import api

    a.out.mkdir(parents=True, exist_ok=True)
    scores, n = {}, None
    for point in grid_points(a.grid):
        name = point_name(point)
        job = a.out / name
        if not (job / "metrics.parquet").exists():
            api.run([*a.overrides, *point, "tracking=none", "figures.enabled=false"], output_dir=job)
        scores[name], n = subject_scores(job)
        print(f"{name}: " + " ".join(f"{s} {v:.2f}" for s, v in scores[name].items()) +
              f" | pooled {pooled(scores[name], n, n.index):.2f} %", flush=True)
    res = choose(scores, n)
    lines = ["| held-out subject | chosen on the others | s̃ RMSE % (circular) |", "|---|---|--:|"]
    lines += [f"| {s} | `{f['chosen']}` | {f['rmse_circ_pct']:.2f} |" for s, f in res["folds"].items()]
    lines.append(f"| pooled | | {res['subject_wise_choice_pct']:.2f} |")
    text = ("\n".join(lines) + f"\n\nBest on all subjects: `{res['best_on_all_subjects']}` "
            f"({res['best_on_all_subjects_pct']:.2f} %).\n")
    (a.out / "choice.md").write_text(text)
    (a.out / "choice.json").write_text(json.dumps(res, indent=1))
    print(text)


if __name__ == "__main__":
    main()
