"""Nested subject-wise CV of a *choice rule* for ``kalman_fused``'s per-mode fusion scales.

    python -m gaitexp.tuning.nested_rule_cv --out outputs/nested_rule_cv \\
        --grid thigh_noise_scale=1,2,4,8,1000 --grid time_noise_scale=0.5,1.5,4,1000 \\
        --rules per_mode,shrink:4000,pooled dataset=tidy dataset.root=../shared/data/real/hipexo +experiment=best

``nested_cv --per-mode`` picks each mode's scales by inner LOSO; for a transition mode with few
strides per subject that choice is noisy. Here the *rule* that turns inner LOSO errors into
per-mode scales (:mod:`gaitexp.tuning.scale_rules`: per mode, pooled, shrunk toward the pooled
error with L pseudo-samples, ...) is chosen inside the nesting too, so one more level deep:

* a rule's *inner score* in a subject set U: for each subject i of U, the rule applied to the
  LOSO errors within U \\ {i} (training sets of |U| - 2 subjects), its choice fitted on U \\ {i}
  and scored on i; pooled over i;
* strategy ``select``: the rule with the lowest inner score, applied to the LOSO errors within U;
* strategy ``guard``: per mode, whichever of ``select``'s rule, ``thigh_only`` and ``time_only``
  has the lowest inner score *of that mode* (the fused filter never trusted over one of its
  inputs where the inner folds say it loses);
* strategy ``rule:R``: rule R fixed beforehand.

For each outer fold (one subject o held out) a strategy runs in U = the other subjects; its
choice, fitted on U, scored on o, is the outer score. "Seen": the strategy run on all subjects,
scored on o with the same training set (the optimism of the choice). Every score is a look-up
in a table of per-point, per-mode squared errors for every (training set, held-out subject)
pair the nesting needs (sizes |S| - 1 to |S| - 3, each fitted once); the outer scores of the
strategies are then recomputed by filtering with the chosen settings (``check_max_rel_diff``).
The two inputs of the fusion (``--input`` job overrides, e.g. ``estimator=time_based
smoother=kalman_adaptive``) are scored by plain LOSO through the job's own engine, per mode.
"""
from __future__ import annotations

import argparse
import itertools
import json
import logging
import time
from pathlib import Path

import numpy as np

from . import scale_rules as R
from .nested_cv import FoldCache, composed_job, evaluate_choice, fused_fold_cache, parse_grid, squared_errors

log = logging.getLogger(__name__)

DEFAULT_RULES = ("per_mode", "shrink:1000", "shrink:4000", "shrink:16000", "shrink:64000", "pooled",
                 "min_samples:30000", "min_samples:60000")
ONE_INPUT_RULES = ("thigh_only", "time_only")


class ErrorTable:
    """Per (training subjects, held-out subject): sse[p, m] and n[p, m] of every grid point."""

    def __init__(self, cache: FoldCache | None, points: list[dict], modes: list[str]):
        self.cache, self.points, self.modes = cache, points, list(modes)
        self.pairs: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    def pair(self, train, held: str):
        key = (tuple(sorted(train)), held)
        if key not in self.pairs:
            if self.cache is None:
                raise KeyError(f"error table has no pair {key}")
            t = frozenset(train)
            _, sm = self.cache.fitted(t)
            stream = self.cache.stream(t, held)
            sse = np.zeros((len(self.points), len(self.modes)))
            n = np.zeros_like(sse)
            col = {m: j for j, m in enumerate(self.modes)}
            for i, p in enumerate(self.points):
                for m, (s, k) in squared_errors(sm.with_scales(**{"mode_scales": {}, **p}), stream).items():
                    if m in col:
                        sse[i, col[m]], n[i, col[m]] = s, k
            self.cache.streams.pop((t, held), None)  # a subject's stream is large; each pair is scored once
            self.pairs[key] = (sse, n)
        return self.pairs[key]

    def loso(self, subjects):
        """sse, n pooled over the LOSO folds within ``subjects``."""
        parts = [self.pair([s for s in subjects if s != h], h) for h in subjects]
        return sum(p[0] for p in parts), sum(p[1] for p in parts)

    def save(self, path: Path) -> None:
        keys = list(self.pairs)
        np.savez_compressed(path, sse=np.stack([self.pairs[k][0] for k in keys]), n=np.stack([self.pairs[k][1] for k in keys]),
                            keys=json.dumps([[list(k[0]), k[1]] for k in keys]), points=json.dumps(self.points),
                            modes=json.dumps(self.modes))  # fmt: skip

    def restricted(self, points: list[dict]) -> "ErrorTable":
        """The table of a sub-grid (the points in ``points`` order)."""
        idx = [self.points.index(p) for p in points]
        out = ErrorTable(self.cache, points, self.modes)
        out.pairs = {k: (s[idx], n[idx]) for k, (s, n) in self.pairs.items()}
        return out

    @classmethod
    def load(cls, path: Path, cache: FoldCache | None = None) -> "ErrorTable":
        z = np.load(path)
        out = cls(cache, json.loads(str(z["points"])), json.loads(str(z["modes"])))
        for k, s, n in zip(json.loads(str(z["keys"])), z["sse"], z["n"]):
            out.pairs[(tuple(k[0]), k[1])] = (s, n)
        return out


def looked_up(table: ErrorTable, choice: np.ndarray, train, held) -> np.ndarray:
    """[sse, n] per mode (rows) of a per-mode choice on one pair."""
    sse, n = table.pair(train, held)
    j = np.arange(len(table.modes))
    return np.stack([sse[choice, j], n[choice, j]], axis=1)


def rule_inner(table: ErrorTable, rule: str, subjects: list[str]) -> np.ndarray:
    """[sse, n] per mode of ``rule`` scored by LOSO within ``subjects``, the rule's choice made by
    LOSO within the remaining subjects of each fold."""
    acc = np.zeros((len(table.modes), 2))
    for i in subjects:
        rest = [s for s in subjects if s != i]
        c = R.choose(rule, *table.loso(rest), table.points)
        acc += looked_up(table, c, rest, i)
    return acc


def rmse_of(acc: np.ndarray, rows=None) -> float:
    a = acc if rows is None else acc[rows]
    return float(np.sqrt(a[:, 0].sum() / a[:, 1].sum())) if a[:, 1].sum() else float("nan")


def run_strategy(table: ErrorTable, strategy: str, subjects: list[str], rules: list[str]) -> tuple[np.ndarray, dict]:
    """Per-mode choice of ``strategy`` made within ``subjects`` (and what it picked)."""
    loso = table.loso(subjects)
    if strategy.startswith("rule:"):
        rule = strategy[5:]
        return R.choose(rule, *loso, table.points), {"rule": rule}
    inner = {r: rule_inner(table, r, subjects) for r in rules}
    picked = min(rules, key=lambda r: (rmse_of(inner[r]), rules.index(r)))
    if strategy == "select":
        return R.choose(picked, *loso, table.points), {"rule": picked, "rule_inner_rmse": {r: rmse_of(a) for r, a in inner.items()}}
    if strategy == "guard":
        cands = [picked, *ONE_INPUT_RULES]
        for r in ONE_INPUT_RULES:
            inner.setdefault(r, rule_inner(table, r, subjects))
        per_mode = []
        for j in range(len(table.modes)):
            ok = [r for r in cands if inner[r][j, 1] > 0]
            per_mode.append(min(ok, key=lambda r: (inner[r][j, 0] / inner[r][j, 1], cands.index(r))) if ok else picked)
        choices = {r: R.choose(r, *loso, table.points) for r in set(per_mode)}
        c = np.array([choices[r][j] for j, r in enumerate(per_mode)])
        return c, {"rule": picked, "per_mode_rule": dict(zip(table.modes, per_mode))}
    raise ValueError(f"unknown strategy {strategy!r}: expected select, guard or rule:R")


def by_mode(acc: np.ndarray, modes: list[str]) -> dict[str, float]:
    return {m: float(np.sqrt(acc[j, 0] / acc[j, 1])) for j, m in enumerate(modes) if acc[j, 1] > 0}


def nested_strategy(table: ErrorTable, cache: FoldCache | None, strategy: str, subjects: list[str], rules: list[str]) -> dict:
    final, final_info = run_strategy(table, strategy, subjects, rules)
    folds, outer_acc, seen_acc, inner_acc = [], 0, 0, 0
    max_diff = 0.0
    for o in subjects:
        rest = [s for s in subjects if s != o]
        c, info = run_strategy(table, strategy, rest, rules)
        outer = looked_up(table, c, rest, o)
        seen = looked_up(table, final, rest, o)
        sse, n = table.loso(rest)
        j = np.arange(len(table.modes))
        inner = np.stack([sse[c, j], n[c, j]], axis=1)
        if cache is not None:  # the outer score re-measured by filtering with the chosen settings
            direct = evaluate_choice(cache, R.settings_of(c, table.points, table.modes, table.pair(rest, o)[1]), frozenset(rest), o)
            d = np.sqrt(sum(v[0] for v in direct.values()) / sum(v[1] for v in direct.values()))
            max_diff = max(max_diff, abs(d / rmse_of(outer) - 1.0))
        outer_acc, seen_acc, inner_acc = outer_acc + outer, seen_acc + seen, inner_acc + inner
        folds.append({"held_out": o, **info, "settings": R.settings_of(c, table.points, table.modes),
                      "inner_rmse": rmse_of(inner), "outer_rmse": rmse_of(outer), "seen_rmse": rmse_of(seen),
                      "outer_over_inner": rmse_of(outer) / rmse_of(inner), "outer_over_seen": rmse_of(outer) / rmse_of(seen),
                      "outer_rmse_by_mode": by_mode(outer, table.modes)})  # fmt: skip
    return {"strategy": strategy, "folds": folds, "outer_rmse_pooled": rmse_of(outer_acc), "seen_rmse_pooled": rmse_of(seen_acc),
            "inner_rmse_pooled": rmse_of(inner_acc), "outer_rmse_by_mode": by_mode(outer_acc, table.modes),
            "chosen_on_all_subjects": {**final_info, **R.settings_of(final, table.points, table.modes)},
            "check_max_rel_diff": max_diff if cache is not None else None}  # fmt: skip


def input_loso_by_mode(overrides: list[str]) -> dict[str, float]:
    """Plain LOSO s̃ RMSE per mode (and ``all``) of a job, through the job's engine."""
    from hydra.utils import instantiate

    from ..engine.job import evaluate_stages
    from ..evaluation.protocols import LeaveOneSubjectOut

    cfg, dataset, stages = composed_job(overrides)
    m = evaluate_stages(stages, dataset.load(), LeaveOneSubjectOut(), instantiate(cfg.segmentation), dataset).metrics
    rows = m[(m["signal"] == "s_tilde") & (m["metric"] == "RMSE") & (m["subject"] == "all")]
    return {str(k): float(v) for k, v in zip(rows["mode"], rows["value"])}


def nested_rule_cv(overrides: list[str], grid: dict[str, list[float]], rules: list[str], strategies: list[str],
                   inputs: dict[str, list[str]] | None = None, table_path: Path | None = None) -> dict:
    t0 = time.perf_counter()
    for r in rules:
        R.rule_choice(r, np.zeros((1, 1)), np.ones((1, 1)), np.array([0]), [{"thigh_noise_scale": 1000.0, "time_noise_scale": 1000.0}])
    modes, subjects, cache = fused_fold_cache(overrides, "nested_rule_cv", 4, "outer, inner and rule LOSO")
    points = [dict(zip(grid, v)) for v in itertools.product(*grid.values())]
    if table_path is not None and Path(table_path).exists():
        saved = ErrorTable.load(Path(table_path), cache)
        if saved.modes != list(modes) or any(p not in saved.points for p in points):
            raise SystemExit(f"{table_path}: saved for another grid or modes; delete it to re-measure")
        table = saved.restricted(points)
    else:
        table = ErrorTable(cache, points, modes)
    for k in range(len(subjects) - 3, len(subjects)):  # every pair the nesting reads, fitted set by set
        for train in itertools.combinations(subjects, k):
            for h in subjects:
                if h not in train:
                    table.pair(train, h)
        cache.fits = {t: f for t, f in cache.fits.items() if len(t) == len(subjects) - 1}
        log.info("error table: training sets of %d subjects done (%.0f s)", k, time.perf_counter() - t0)
    if table_path is not None and not Path(table_path).exists():
        table.save(Path(table_path))
    t_table = time.perf_counter() - t0
    results = {s: nested_strategy(table, cache, s, subjects, list(rules)) for s in strategies}
    n_per_mode = table.loso(subjects)[1][0]
    out = {"overrides": list(overrides), "grid": grid, "rules": list(rules), "subjects": subjects, "modes": list(modes),
           "samples_per_mode": dict(zip(modes, map(float, n_per_mode))), "strategies": results,
           "n_pairs": len(table.pairs), "seconds_error_table": t_table}  # fmt: skip
    if inputs:
        out["inputs_loso_by_mode"] = {name: input_loso_by_mode(ov) for name, ov in inputs.items()}
    out["seconds"] = time.perf_counter() - t0
    return out


def to_markdown(r: dict) -> str:
    strategies = r["strategies"]
    inputs = r.get("inputs_loso_by_mode", {})
    lines = [f"Nested LOSO over {', '.join(r['subjects'])} of the choice rule for the per-mode fusion scales; grid "
             f"{json.dumps(r['grid'])}; rules {', '.join(r['rules'])}. s̃ RMSE, %.", "",
             "| strategy | outer score (pooled) | chosen seeing the held-out subject | outer / seen | inner score (pooled) | rule chosen on all subjects |",
             "|---|--:|--:|--:|--:|---|"]
    for name, s in strategies.items():
        lines.append(f"| {name} | {s['outer_rmse_pooled']:.3f} | {s['seen_rmse_pooled']:.3f} | "
                     f"{s['outer_rmse_pooled'] / s['seen_rmse_pooled']:.3f} | {s['inner_rmse_pooled']:.3f} | "
                     f"{s['chosen_on_all_subjects'].get('rule', '')} |")
    for name, s in strategies.items():
        if name.startswith("rule:"):
            continue
        lines += ["", f"Strategy `{name}` per outer fold (rule: the one the inner LOSO picked):", "",
                  "| held-out subject | rule | inner score | outer score | outer / inner | chosen seeing it | outer / seen |",
                  "|---|---|--:|--:|--:|--:|--:|"]
        lines += [f"| {f['held_out']} | {f['rule']} | {f['inner_rmse']:.3f} | {f['outer_rmse']:.3f} | {f['outer_over_inner']:.3f} | "
                  f"{f['seen_rmse']:.3f} | {f['outer_over_seen']:.3f} |" for f in s["folds"]]
        if "per_mode_rule" in s["chosen_on_all_subjects"]:
            lines += ["", f"`{name}` on all subjects, per mode: " + ", ".join(
                f"{m} {v}" for m, v in s["chosen_on_all_subjects"]["per_mode_rule"].items())]
    names = list(strategies)
    lines += ["", "Outer score per mode (pooled over the outer folds) against the fusion's inputs by plain LOSO "
              "(`*`: above the better input):", "",
              "| mode | " + " | ".join(names) + " | " + " | ".join(inputs) + " |",
              "|---|" + "--:|" * (len(names) + len(inputs))]
    for m in [*r["modes"], "all"]:
        better = min((v[m] for v in inputs.values() if m in v), default=float("inf"))
        cells = []
        for name in names:
            v = strategies[name]["outer_rmse_pooled"] if m == "all" else strategies[name]["outer_rmse_by_mode"].get(m)
            cells.append("" if v is None else f"{v:.2f}{'*' if round(v, 2) > round(better, 2) else ''}")
        lines.append(f"| {m} | " + " | ".join(cells) + " | " + " | ".join(f"{v[m]:.2f}" if m in v else "" for v in inputs.values()) + " |")
    lines += ["", "Samples per mode over all subjects: " + ", ".join(f"{m} {int(n)}" for m, n in r["samples_per_mode"].items()) + "."]
    for name, s in strategies.items():
        lines += ["", f"`{name}` chosen on all subjects: `" + json.dumps(s["chosen_on_all_subjects"]) + "`"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--grid", action="append", default=[], help="name=v1,v2,... (a kalman_fused scale setting)")
    ap.add_argument("--rules", default=",".join(DEFAULT_RULES), help="comma-separated candidate rules (scale_rules)")
    ap.add_argument("--strategies", default="select,guard,rule:per_mode")
    ap.add_argument("--input", action="append", default=[], help="name=override,override,... (an input scored by plain LOSO)")
    ap.add_argument("--table", type=Path, default=None, help="error table .npz: read if present, else measured and written")
    ap.add_argument("overrides", nargs="*", help="job overrides (dataset, +experiment=best, ...)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    grid = parse_grid(args.grid)
    if not grid:
        raise SystemExit("give at least one --grid name=v1,v2,...")
    inputs = {}
    for item in args.input:
        name, _, ov = item.partition("=")
        inputs[name] = [*[o for o in args.overrides if o.startswith("dataset")], *ov.split(",")]
    result = nested_rule_cv(args.overrides, grid, args.rules.split(","), args.strategies.split(","), inputs, args.table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "nested_rule_cv.json").write_text(json.dumps(result, indent=2))
    md = to_markdown(result)
    (args.out / "nested_rule_cv.md").write_text(md + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
