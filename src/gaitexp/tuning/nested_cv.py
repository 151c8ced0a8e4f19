"""Nested subject-wise tuning of a job's smoother scales: inner LOSO chooses, outer LOSO scores.

    python -m gaitexp.tuning.nested_cv --out outputs/nested_cv \\
        --grid thigh_noise_scale=1,2,4 --grid time_noise_scale=0.5,1.5,4 --grid gate=1,1e9 --per-mode \\
        dataset=tidy dataset.root=../shared/data/real/hipexo +experiment=best 'dataset.modes=[LW,RA,...]'

For every outer fold (one subject held out) the grid is scored by leave-one-subject-out
*inside* the outer training subjects only: each grid point's s̃ RMSE pooled over the inner
held-out samples. ``--per-mode`` chooses ``thigh_noise_scale`` / ``time_noise_scale`` per mode
(a mode's strides are filtered with its own noise row, so the choice of one mode does not
change another's error; ``gate`` and any other setting stay one value, the one whose per-mode
choice pools lowest). The chosen values are then fitted on all outer training subjects and
scored on the held-out subject: the outer score, which no choice has seen. The report gives,
per fold, the chosen values, the inner score of the choice and the outer score; the spread of
the chosen values over folds; and the values chosen the same way by LOSO over *all* subjects
(what a configuration bundle should carry).

The base configuration's own ``mode_scales`` (e.g. those of ``+experiment=best``) are
replaced by the grid's values, so a bundle can be re-tuned from itself.
Only ``smoother=kalman_fused`` scale settings are tuned (:meth:`FusedKalmanSmoother.with_scales`:
a grid point reuses the fold's fitted tables, so a training set is fitted once). Each
training set is fitted once and its estimator's ŝ on a test subject computed once.
Writes ``nested_cv.json`` and ``nested_cv.md`` into ``--out``.
"""
from __future__ import annotations

import argparse
import itertools
import json
import logging
import time
from pathlib import Path

import numpy as np

from ..engine.folds import concat_block, trial_labels
from ..engine.job import seed_everything
from ..engine.prepared import prepare
from ..engine.stages import Stages, apply_model_by
from ..trials.profiles import FoldCycles

log = logging.getLogger(__name__)

PER_MODE_KEYS = ("thigh_noise_scale", "time_noise_scale")


def parse_grid(items: list[str]) -> dict[str, list[float]]:
    """``["a=1,2", "b=3"]`` -> ``{"a": [1.0, 2.0], "b": [3.0]}``."""
    grid = {}
    for item in items:
        key, _, values = item.partition("=")
        if not values:
            raise SystemExit(f"--grid {item!r}: expected name=v1,v2,...")
        grid[key.strip()] = [float(v) for v in values.split(",") if v.strip()]
    return grid


class FoldCache:
    """Fitted stages per training-subject set and the estimator's ŝ per (training set, test subject)."""

    def __init__(self, stages, prepared):
        self.stages = stages
        self.prepared = prepared
        self.by_subject = {}
        for p in prepared:
            self.by_subject.setdefault(p.trial.subject, []).append(p)
        self.cycles = FoldCycles([(p.trial, p.truth) for p in prepared], uses=10**9)
        self.fits: dict = {}
        self.streams: dict = {}
        self.n_fits = 0

    def fitted(self, train: frozenset):
        if train not in self.fits:
            trials = [p.trial for s in sorted(train) for p in self.by_subject[s]]
            profiles = self.cycles.profiles(trials)
            est = self.stages.fresh("estimator").fit(profiles)
            sm = self.stages.fresh("smoother").fit(profiles)
            self.fits[train] = (est, sm)
            self.n_fits += 1
        return self.fits[train]

    def stream(self, train: frozenset, subject: str) -> dict:
        """The test subject's block with the fold's ŝ (estimated once)."""
        key = (train, subject)
        if key not in self.streams:
            est, _ = self.fitted(train)
            b = concat_block(self.by_subject[subject], tuple(est.signals))
            offs, resets = b["trial_starts"], b["resets"]
            x_all = est.select_input(b)
            labels = b["mode"]
            s_hat = np.empty(int(offs[-1]))
            cut = np.searchsorted(resets, offs)
            trials = []
            for a, e, ra, rb in zip(offs[:-1], offs[1:], cut[:-1], cut[1:]):
                sl = slice(int(a), int(e))
                r = resets[ra:rb] - a
                x = x_all[sl] if not isinstance(x_all, dict) else {k: v[sl] for k, v in x_all.items()}
                s_hat[sl] = est.estimate(b["time_s"][sl], x, r, trial_labels(labels, sl)).s_hat
                trials.append((sl, r, trial_labels(labels, sl)))
            mode = np.asarray(labels, dtype=object)
            self.streams[key] = {"time_s": b["time_s"], "s_hat": s_hat, "s_true": b["s_true"], "trials": trials, "mode": mode}
        return self.streams[key]


def squared_errors(smoother, stream) -> dict[str, tuple[float, int]]:
    """mode -> (sum of squared s̃ errors in %², samples) of ``smoother`` on a test stream."""
    s_tilde = np.empty(len(stream["time_s"]))
    for sl, r, lab in stream["trials"]:
        s_tilde[sl] = smoother.smooth(stream["time_s"][sl], stream["s_hat"][sl], r, lab).s_tilde
    ok = np.isfinite(stream["s_true"]) & np.isfinite(s_tilde)
    d = 100.0 * (s_tilde[ok] - stream["s_true"][ok])
    modes = stream["mode"][ok]
    out = {}
    for m in dict.fromkeys(modes.tolist()):
        sel = modes == m
        out[str(m)] = (float(np.dot(d[sel], d[sel])), int(sel.sum()))
    return out


def add(acc: dict, sse: dict) -> None:
    for m, (s, n) in sse.items():
        a = acc.setdefault(m, [0.0, 0])
        a[0] += s
        a[1] += n


def rmse(acc: dict, modes=None) -> float:
    keys = acc if modes is None else [m for m in modes if m in acc]
    s = sum(acc[m][0] for m in keys)
    n = sum(acc[m][1] for m in keys)
    return float(np.sqrt(s / n)) if n else float("nan")


class GridScorer:
    """Scores of every grid point by LOSO inside a set of subjects (cached per training set)."""

    def __init__(self, cache: FoldCache, grid: dict[str, list[float]]):
        self.cache = cache
        self.names = list(grid)
        self.points = [dict(zip(self.names, v)) for v in itertools.product(*grid.values())]

    def loso_sse(self, subjects: list[str]) -> list[dict]:
        """Per grid point: mode -> [SSE, n] pooled over LOSO folds within ``subjects``."""
        acc = [dict() for _ in self.points]
        for held in subjects:
            train = frozenset(s for s in subjects if s != held)
            _, sm = self.cache.fitted(train)
            stream = self.cache.stream(train, held)
            for i, point in enumerate(self.points):
                add(acc[i], squared_errors(sm.with_scales(**{"mode_scales": {}, **point}), stream))
        return acc

    def choose(self, acc: list[dict], per_mode: bool) -> tuple[dict, dict]:
        """(settings for ``with_scales``, the pooled [SSE, n] per mode of that choice)."""
        if not per_mode:
            i = int(np.nanargmin([rmse(a) for a in acc]))
            return dict(self.points[i]), {m: list(v) for m, v in acc[i].items()}
        glob = [k for k in self.names if k not in PER_MODE_KEYS]
        best = None
        for gvals in sorted({tuple(p[k] for k in glob) for p in self.points}):
            idx = [i for i, p in enumerate(self.points) if tuple(p[k] for k in glob) == gvals]
            modes = sorted({m for i in idx for m in acc[i]})
            choice, pooled = {}, {}
            for m in modes:
                cands = [(acc[i][m][0] / acc[i][m][1], i) for i in idx if m in acc[i] and acc[i][m][1]]
                _, i = min(cands)
                choice[m] = {k: self.points[i][k] for k in self.names if k in PER_MODE_KEYS}
                pooled[m] = list(acc[i][m])
            score = rmse(pooled)
            if best is None or score < best[0]:
                settings = dict(zip(glob, gvals))
                settings["mode_scales"] = choice
                best = (score, settings, pooled)
        return best[1], best[2]


def evaluate_choice(cache: FoldCache, settings: dict, train: frozenset, held: str) -> dict:
    _, sm = cache.fitted(train)
    return squared_errors(sm.with_scales(**{"mode_scales": {}, **settings}), cache.stream(train, held))


def spread(per_fold: list[dict]) -> dict:
    """Per tuned value (flattened ``mode_scales.<mode>.<key>``): min, max, median over folds."""
    flat: dict[str, list[float]] = {}
    for settings in per_fold:
        for k, v in settings.items():
            if k == "mode_scales":
                for m, d in v.items():
                    for kk, x in d.items():
                        flat.setdefault(f"{m}.{kk}", []).append(float(x))
            else:
                flat.setdefault(k, []).append(float(v))
    return {k: {"min": min(v), "median": float(np.median(v)), "max": max(v), "n_distinct": len(set(v))} for k, v in flat.items()}


def composed_job(overrides: list[str], fused_for: str | None = None):
    """A job's config (tracking off), dataset and stages, seeded as the job would be.
    ``fused_for``: the tool's name, which needs ``smoother=kalman_fused``."""
    from hydra.utils import instantiate

    from ..entry.api import compose

    cfg = compose([*overrides, "tracking=none"])
    if fused_for and cfg.smoother.get("_target_", "").rsplit(".", 1)[-1] != "FusedKalmanSmoother":
        raise SystemExit(f"{fused_for} tunes smoother=kalman_fused scales (e.g. +experiment=best)")
    seed_everything(int(cfg.seed))
    apply_model_by(cfg)
    dataset = instantiate(cfg.dataset)
    stages = Stages(instantiate(cfg.estimator), instantiate(cfg.smoother), instantiate(cfg.controller), instantiate(cfg.plant))
    return cfg, dataset, stages


def fused_fold_cache(overrides: list[str], tool: str, min_subjects: int, levels: str):
    """The scored modes, the subjects and a :class:`FoldCache` of a ``kalman_fused`` job's data,
    with at least ``min_subjects`` subjects (``levels``: the LOSO levels that need them)."""
    from hydra.utils import instantiate

    from ..evaluation.protocols import LeaveOneSubjectOut

    cfg, dataset, stages = composed_job(overrides, fused_for=tool)
    trials = dataset.load()
    modes = LeaveOneSubjectOut().scored_modes(dataset, trials)
    prepared, _ = prepare(trials, instantiate(cfg.segmentation), modes)
    subjects = sorted({p.trial.subject for p in prepared})
    if len(subjects) < min_subjects:
        raise SystemExit(f"{tool} needs >= {min_subjects} subjects ({levels}), the data have {subjects}")
    return modes, subjects, FoldCache(stages, prepared)


def nested_cv(overrides: list[str], grid: dict[str, list[float]], per_mode: bool) -> dict:
    t0 = time.perf_counter()
    modes, subjects, cache = fused_fold_cache(overrides, "nested_cv", 3, "outer and inner LOSO")
    scorer = GridScorer(cache, grid)
    folds = []
    outer_acc: dict = {}
    inner_all: dict = {}  # the chosen points' inner [SSE, n] summed over the outer folds
    for held in subjects:
        inner_subjects = [s for s in subjects if s != held]
        settings, inner_pooled = scorer.choose(scorer.loso_sse(inner_subjects), per_mode)
        outer = evaluate_choice(cache, settings, frozenset(inner_subjects), held)
        add(outer_acc, outer)
        add(inner_all, inner_pooled)
        inner_score, outer_score = rmse(inner_pooled), rmse(outer)
        folds.append({
            "held_out": held, "settings": settings, "inner_rmse": inner_score, "outer_rmse": outer_score,
            "outer_over_inner": outer_score / inner_score,
            "inner_rmse_by_mode": {m: float(np.sqrt(s / n)) for m, (s, n) in inner_pooled.items()},
            "outer_rmse_by_mode": {m: float(np.sqrt(s / n)) for m, (s, n) in outer.items()},
        })  # fmt: skip
        log.info("outer fold %s: inner %.3f, outer %.3f", held, inner_score, outer_score)
    final, final_pooled = scorer.choose(scorer.loso_sse(subjects), per_mode)
    # optimism of tuning without the held-out subject's difficulty: per held-out subject, its
    # outer score (values chosen without it) against its score with the values chosen on all
    # subjects (chosen seeing it), the same training subjects and test samples in both
    seen_acc: dict = {}
    for f in folds:
        held = f["held_out"]
        seen = evaluate_choice(cache, final, frozenset(s for s in subjects if s != held), held)
        add(seen_acc, seen)
        f["seen_rmse"] = rmse(seen)
        f["outer_over_seen"] = f["outer_rmse"] / f["seen_rmse"]
    return {
        "overrides": list(overrides), "grid": grid, "per_mode": per_mode, "subjects": subjects, "modes": modes,
        "folds": folds, "outer_rmse_pooled": rmse(outer_acc),
        "outer_rmse_by_mode": {m: float(np.sqrt(s / n)) for m, (s, n) in outer_acc.items()},
        "inner_rmse_mean": float(np.mean([f["inner_rmse"] for f in folds])),
        "outer_rmse_mean": float(np.mean([f["outer_rmse"] for f in folds])),
        "spread": spread([f["settings"] for f in folds]),
        "inner_rmse_pooled": rmse(inner_all), "seen_rmse_pooled": rmse(seen_acc),
        "chosen_on_all_subjects": final, "loso_rmse_of_final_choice": rmse(final_pooled),
        "n_training_sets_fitted": cache.n_fits, "seconds": time.perf_counter() - t0,
    }  # fmt: skip


def to_markdown(r: dict) -> str:
    lines = [
        f"Nested LOSO over {', '.join(r['subjects'])}; grid {json.dumps(r['grid'])}; "
        f"{'per-mode' if r['per_mode'] else 'one'} choice of the scales. s̃ RMSE, %.",
        "",
        "| outer held-out subject | inner score (LOSO in the other subjects) | outer score | outer / inner |",
        "|---|--:|--:|--:|",
    ]
    for f in r["folds"]:
        lines.append(f"| {f['held_out']} | {f['inner_rmse']:.3f} | {f['outer_rmse']:.3f} | {f['outer_over_inner']:.3f} |")
    lines.append(f"| mean over folds | {r['inner_rmse_mean']:.3f} | {r['outer_rmse_mean']:.3f} | "
                 f"{r['outer_rmse_mean'] / r['inner_rmse_mean']:.3f} |")
    lines += ["", f"Pooled over the folds: inner {r['inner_rmse_pooled']:.3f} %, outer {r['outer_rmse_pooled']:.3f} % "
              f"(outer / inner {r['outer_rmse_pooled'] / r['inner_rmse_pooled']:.3f}).", "",
              "Optimism of the tuning per held-out subject: its outer score (values chosen without it) against its "
              "score with the values chosen on all subjects (chosen seeing it); same training subjects, same samples.", "",
              "| held-out subject | chosen seeing it | outer score | outer / seen |", "|---|--:|--:|--:|"]
    lines += [f"| {f['held_out']} | {f['seen_rmse']:.3f} | {f['outer_rmse']:.3f} | {f['outer_over_seen']:.3f} |"
              for f in r["folds"]]
    lines.append(f"| pooled | {r['seen_rmse_pooled']:.3f} | {r['outer_rmse_pooled']:.3f} | "
                 f"{r['outer_rmse_pooled'] / r['seen_rmse_pooled']:.3f} |")
    lines += ["", f"Outer score pooled over all held-out samples: {r['outer_rmse_pooled']:.3f} %; per mode:", "",
              "| mode | outer score (pooled over the outer folds) |", "|---|--:|"]
    lines += [f"| {m} | {r['outer_rmse_by_mode'][m]:.2f} |" for m in r["modes"] if m in r["outer_rmse_by_mode"]]
    lines += ["",
              "Chosen values over the outer folds (min / median / max, distinct values):", "",
              "| setting | min | median | max | distinct |", "|---|--:|--:|--:|--:|"]  # fmt: skip
    for k, v in r["spread"].items():
        lines.append(f"| {k} | {v['min']:g} | {v['median']:g} | {v['max']:g} | {v['n_distinct']} |")
    lines += ["", f"Chosen by LOSO over all subjects (LOSO score {r['loso_rmse_of_final_choice']:.3f} %, optimistic: "
              "chosen on these folds): `" + json.dumps(r["chosen_on_all_subjects"]) + "`"]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--grid", action="append", default=[], help="name=v1,v2,... (a kalman_fused scale setting)")
    ap.add_argument("--per-mode", action="store_true", help="choose thigh_noise_scale/time_noise_scale per mode")
    ap.add_argument("overrides", nargs="*", help="job overrides (dataset, +experiment=best, ...)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    grid = parse_grid(args.grid)
    if not grid:
        raise SystemExit("give at least one --grid name=v1,v2,...")
    result = nested_cv(args.overrides, grid, args.per_mode)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "nested_cv.json").write_text(json.dumps(result, indent=2))
    md = to_markdown(result)
    (args.out / "nested_cv.md").write_text(md + "\n")
    print(md)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
