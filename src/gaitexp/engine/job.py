"""One job: dataset -> segmentation -> estimator -> smoother -> controller -> plant -> metrics.

``run_job(cfg)`` builds the stages from a composed config and calls ``evaluate_stages``;
``gaitexp.evaluate`` calls it on objects built in Python. Both are pure computation (no
files, no tracking): a ``JobResult`` with the per-sample traces, the long metrics table and a
summary of what was kept, rejected and repaired. ``gaitexp.tracking.job_runner`` writes the
outputs once and logs the MLflow run (the one path of every single run, sweep and pipeline).

The steps, in order, one module each: the trials (:mod:`.prepared_cache`: loaded and repaired
by the dataset), the stages (:mod:`.stages`), the prepared trials (:mod:`.prepared`: true
cycles and detected heel strikes), every fold (:mod:`.folds`: fit, estimate, smooth,
control, simulate), the job's traces (:mod:`.fold_traces`), the metrics
(:mod:`gaitexp.evaluation.metrics`). Stage contracts: :mod:`gaitexp.engine.contracts`.
Estimators and smoothers see one trial at a time, so no recursion or history crosses a trial
boundary.
"""
from __future__ import annotations

import random
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from hydra.utils import instantiate

from ..evaluation import heel_strikes
from ..evaluation.metrics import compute_metrics
from ..trials.label_columns import LABEL_COLUMNS, concat_labels, constant_labels
from ..trials.profiles import FoldCycles
from ..trials.trial import Trial
from . import prepared_cache
from .fold_traces import FoldColumns
from .folds import run_fold
from .prepared import prepare_training_set
from .stages import Stages, build_stages

TRACE_COLUMNS = [
    "time_s", "subject", "trial", "mode", "s_true", "s_hat", "s_tilde", "thigh_deg",
    "knee_deg", "knee_desired_deg", "ankle_deg", "ankle_desired_deg",
]  # fmt: skip


@dataclass
class JobResult:
    traces: pd.DataFrame
    metrics: pd.DataFrame
    summary: dict = field(default_factory=dict)
    models: dict = field(default_factory=dict)  # fold -> fitted stages and profile summaries (for figures, export)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))


def run_job(cfg, on_traces=None) -> JobResult:
    """One job from a composed config (``gaitexp.compose``/Hydra): build the stages, evaluate.
    ``on_traces(traces)``: called once the traces table is complete, before it is scored
    (the job folder starts writing ``traces.parquet`` then); it must not change the table."""
    seed_everything(int(cfg.seed))
    dataset = instantiate(cfg.dataset)
    trials = prepared_cache.load_trials(cfg, dataset)  # dataset.load(), shared across a sweep's jobs
    stages = build_stages(cfg)
    return evaluate_stages(stages, trials, instantiate(cfg.evaluation), instantiate(cfg.segmentation), dataset, on_traces)


def evaluate_stages(stages: Stages, trials: list[Trial], protocol, segmenter, dataset, on_traces=None) -> JobResult:
    """Segment, split into folds, fit and run every fold, score: the job's computation
    (``on_traces``: see :func:`run_job`)."""
    stages.plant.check_controller(stages.controller)
    modes = protocol.scored_modes(dataset, trials)
    if not modes:
        raise ValueError(f"dataset: none of the requested modes {dataset.modes} is present in the data")
    train_pool, transfer = None, None
    if hasattr(protocol, "training_trials"):  # evaluation=transfer: the training set is another dataset
        train_pool, modes, transfer = prepare_training_set(protocol, dataset, segmenter, modes)
    prepared, summary = prepared_cache.prepare(trials, segmenter, modes)
    if not prepared:
        raise ValueError("dataset: no trial has a valid cycle of the scored modes")
    if transfer is not None:
        summary["transfer"] = transfer
    folds = protocol.splits([p.trial.subject for p in prepared])
    tests = [[p for p in prepared if p.trial.subject in test_subj] for _, _, test_subj in folds]
    job_columns = FoldColumns(sum(len(p.trial) for test in tests for p in test), len(folds), LABEL_COLUMNS)
    models = {}
    source = heel_strikes.detection_source(segmenter, stages.plant)  # None: the phase reset on the recorded heel strikes
    events = []
    cycles = FoldCycles([(p.trial, p.truth) for p in prepared], uses=len(folds)) if len(folds) > 1 else None  # resampled once
    for (fold, train_subj, _), test in zip(folds, tests):
        train = train_pool if train_pool is not None else [p for p in prepared if p.trial.subject in train_subj]
        b, fitted = run_fold(stages, train, test, protocol, cycles, segmenter)
        b["fold"] = constant_labels(str(fold), len(b["time_s"]))
        if source is not None:
            events.append(heel_strikes.fold_events(b, [p.trial.heel_strike_idx for p in test], source[0], [p.trial.subject for p in test]))
        job_columns.add(b)  # copied into the job's columns; the fold's block is freed here
        del b
        models[fold] = fitted
    columns = job_columns.columns(concat_labels)
    traces = pd.DataFrame(columns, copy=False)
    ordered = [c for c in TRACE_COLUMNS if c in traces] + [c for c in traces if c not in TRACE_COLUMNS]
    traces = traces[ordered]
    if on_traces is not None:
        on_traces(traces)
    metrics = compute_metrics(traces)
    extra = protocol.extra_metrics(traces)
    if len(extra):
        metrics = pd.concat([metrics, extra], ignore_index=True)
    if source is not None:  # trigger report: detected vs recorded heel strikes (evaluation/heel_strikes.py)
        report = heel_strikes.trigger_report(pd.concat(events, ignore_index=True))
        metrics = pd.concat([metrics, report], ignore_index=True)
        summary["heel_strikes"] = heel_strikes.pooled_summary(report, detections=source[1])
    summary.update(
        {
            "n_trials": len(trials),
            "n_trials_scored": len(prepared),
            "skipped_files": dataset.skipped_,
            "repairs": dataset.repairs_,
            "modes": modes,
            "n_folds": len(folds),
            "n_scored_samples": int(np.isfinite(traces["s_true"]).sum()),
        }
    )
    return JobResult(traces=traces, metrics=metrics, summary=summary, models=models)
