"""One job: dataset -> segmentation -> estimator -> smoother -> controller -> plant -> metrics.

``run_job(cfg)`` builds the stages from a composed config and calls ``evaluate_stages``;
``gaitexp.evaluate`` calls it on objects built in Python. Both are pure computation (no
files, no tracking): a ``JobResult`` with the per-sample traces, the long metrics table and a
summary of what was kept, rejected and repaired. ``gaitexp.tracking.job_runner`` writes the
outputs once and logs the MLflow run (the one path of every single run, sweep and pipeline).

Stage contracts: :mod:`gaitexp.contracts`. Estimators and smoothers see one trial at a time
(``run_stream``), so no recursion or history crosses a trial boundary.
"""
from __future__ import annotations

import copy
import logging
import random
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from hydra.utils import instantiate

from .cycles import CycleTable, cycles_from_heel_strikes, label_codes
from .estimators.base import GLOBAL
from .evaluation.metrics import compute_metrics
from .fold_traces import FoldColumns
from .label_columns import LABEL_COLUMNS, categorical_by_appearance, code_dtype, concat_labels, constant_labels, label_column
from . import prepared_cache
from .profiles import FoldCycles, build_profiles
from .trial import Trial, TrialError

log = logging.getLogger(__name__)

TRACE_COLUMNS = [
    "time_s", "subject", "trial", "mode", "s_true", "s_hat", "s_tilde", "thigh_deg",
    "knee_deg", "knee_desired_deg", "ankle_deg", "ankle_desired_deg",
]  # fmt: skip


@dataclass
class Prepared:
    """A trial with its ground-truth cycles and the detected heel strikes."""

    trial: Trial
    truth: CycleTable  # from the recorded heel strikes, scored modes only
    detected_idx: np.ndarray


@dataclass
class JobResult:
    traces: pd.DataFrame
    metrics: pd.DataFrame
    summary: dict = field(default_factory=dict)
    models: dict = field(default_factory=dict)  # fold -> fitted stages and profile summaries (for figures, export)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))


def restrict_truth(cycles: CycleTable, modes: list[str]) -> CycleTable:
    """Keep the true phase only inside valid cycles of the scored modes (a new table; its
    per-sample arrays are the given ones when every valid cycle is of a scored mode)."""
    table = dict(cycles.columns)
    verdict = table["verdict"]
    scored = {str(m) for m in modes}
    off_k = (verdict == "ok") & ~np.fromiter((str(m) in scored for m in table["mode"]), dtype=bool, count=len(verdict))
    if not off_k.any():
        return CycleTable(table=table, s_true=cycles.s_true, cycle_id=cycles.cycle_id)
    table["verdict"] = np.where(off_k, "mode_not_scored", verdict).astype(object)
    s_true = cycles.s_true.copy()
    cid = cycles.cycle_id.copy()
    # cycle_id k is the table row of cycle k
    drop = (cid >= 0) & off_k[np.maximum(cid, 0)] if len(off_k) else np.zeros(len(cid), dtype=bool)
    s_true[drop] = np.nan
    cid[drop] = -1
    return CycleTable(table=table, s_true=s_true, cycle_id=cid)


def prepare(trials: list[Trial], segmenter, modes: list[str]) -> tuple[list[Prepared], dict]:
    prepared, verdicts, seg_counts, skipped = [], {}, {}, []
    for trial in trials:
        truth = restrict_truth(cycles_from_heel_strikes(trial), modes)
        try:
            det_idx = np.asarray(segmenter.detect(trial), dtype=np.int64)
        except TrialError as exc:  # e.g. foot_acc on a trial without a foot accelerometer
            log.warning("segmentation skipped %s: %s", trial.path or trial.key, exc)
            skipped.append({"file": trial.path or trial.key, "problem": f"segmentation: {exc}"})
            continue
        for k, v in segmenter.report_.items():
            seg_counts[k] = seg_counts.get(k, 0) + v
        for v, c in truth.verdict_counts().items():
            verdicts[v] = verdicts.get(v, 0) + c
        if np.isfinite(truth.s_true).any():
            prepared.append(Prepared(trial, truth, det_idx))
    return prepared, {"true_cycles": verdicts, "segmentation": seg_counts, "segmentation_skipped": skipped}


def concat_block(items: list[Prepared], signals: tuple[str, ...] = ()) -> dict[str, np.ndarray]:
    """Concatenate trials into one sample table; ``trial_starts`` marks each trial's first
    sample (the boundaries ``run_stream`` never lets state cross); ``resets`` are the detected
    heel strikes (stream indices). ``signals``: extra trial columns an estimator reads.
    Each column is filled trial by trial into one preallocated array (no per-trial copies);
    ``subject``, ``trial`` and ``side`` are categoricals (as :func:`label_column` makes them)."""
    offs = np.cumsum([0] + [len(p.trial) for p in items])
    spans = list(zip(items, offs[:-1].tolist(), offs[1:].tolist()))

    def fill(get, dtype=float):
        out = np.empty(int(offs[-1]), dtype=dtype)
        for p, a, b in spans:
            out[a:b] = get(p)
        return out

    def per_trial(get) -> pd.Categorical:  # one label per trial: integer codes, not one object per sample
        cat = label_column(np.array([get(p) for p in items] + [None], dtype=object)[:-1])
        return pd.Categorical.from_codes(np.repeat(cat.codes, np.diff(offs)), dtype=cat.dtype)

    def mode_column():  # each trial's own label codes mapped into one name list: a categorical, no object per sample
        names: dict = {}
        remaps = []
        for p, _, _ in spans:
            c, labels = label_codes(p.trial.mode_column)
            remaps.append((c, np.fromiter((names.setdefault(x, len(names)) for x in labels), dtype=np.int64, count=len(labels))))
        codes = np.empty(int(offs[-1]), dtype=code_dtype(len(names)))
        for (p, a, b), (c, remap) in zip(spans, remaps):
            codes[a:b] = remap[c]
        if all(isinstance(x, str) for x in names):
            return categorical_by_appearance(codes, list(names))
        return np.array(list(names) + [None], dtype=object)[:-1][codes]  # other labels (ints, NaN) keep their raw values

    detected = np.zeros(int(offs[-1]), dtype=bool)
    for p, a, b in spans:
        d = p.detected_idx[(p.detected_idx >= 0) & (p.detected_idx < b - a)]
        detected[d + a] = True
    block = {
        "time_s": fill(lambda p: p.trial.time_s),
        "thigh_deg": fill(lambda p: p.trial.thigh_deg),
        "mode": mode_column(),
        "s_true": fill(lambda p: p.truth.s_true),
        "subject": per_trial(lambda p: p.trial.subject),
        "trial": per_trial(lambda p: p.trial.trial),
        "side": per_trial(lambda p: p.trial.side),
        "heel_strike_detected": detected,
        "resets": np.unique(np.concatenate([p.detected_idx + o for p, o in zip(items, offs[:-1])] + [offs[:-1]])),
        "trial_starts": offs,
    }
    for col in dict.fromkeys(("knee_deg", "ankle_deg", "foot_acc_up_mps2") + tuple(signals)):
        if col not in block:
            block[col] = fill(lambda p: v if (v := p.trial.column(col)) is not None else np.nan)
    return block


def trial_labels(labels, sl: slice) -> np.ndarray | None:
    """One trial's labels as the object array estimators and smoothers read (the block keeps codes)."""
    return None if labels is None else np.asarray(labels[sl], dtype=object)


def run_stream(estimator, smoother, block: dict, est_labels, sm_labels) -> dict[str, np.ndarray]:
    """Estimate and smooth with fresh recursions and histories at every trial start: a
    ``segment_local`` stage in one call over the whole block (every trial start is a reset,
    so nothing crosses a trial; the labels as the block holds them), any other trial by
    trial (each trial's labels as an object array)."""
    offs, resets, time_s = block["trial_starts"], block["resets"], block["time_s"]
    n = int(offs[-1])
    x_all = estimator.select_input(block)
    trials = []  # (samples, resets from 0) per trial, for a stage run trial by trial
    if not (estimator.segment_local and smoother.segment_local and n):
        cut = np.searchsorted(resets, offs)  # resets is sorted: trial k's are resets[cut[k]:cut[k + 1]]
        trials = [(slice(int(a), int(b)), resets[ra:rb] - a) for a, b, ra, rb in zip(offs[:-1], offs[1:], cut[:-1], cut[1:])]
    stage = None
    if estimator.segment_local and n:
        est = estimator.estimate(time_s, x_all, resets, est_labels)
        s_hat, stage = est.s_hat, est.stage
    else:
        s_hat = np.empty(n)
        for sl, r in trials:
            x = x_all[sl] if not isinstance(x_all, dict) else {k: v[sl] for k, v in x_all.items()}
            est = estimator.estimate(time_s[sl], x, r, trial_labels(est_labels, sl))
            s_hat[sl] = est.s_hat
            if est.stage is not None:
                if stage is None:
                    stage = np.zeros(n, dtype=np.asarray(est.stage).dtype)
                stage[sl] = est.stage
    if smoother.segment_local and n:
        sm = smoother.smooth(time_s, s_hat, resets, sm_labels)
        s_tilde, rate = sm.s_tilde, sm.rate_per_s
    else:
        s_tilde, rate = np.empty(n), np.empty(n)
        for sl, r in trials:
            sm = smoother.smooth(time_s[sl], s_hat[sl], r, trial_labels(sm_labels, sl))
            s_tilde[sl], rate[sl] = sm.s_tilde, sm.rate_per_s
    out = {"s_hat": s_hat, "s_tilde": s_tilde, "phase_rate_per_s": rate}
    if stage is not None:
        out["stage"] = stage
    return out


@dataclass
class Stages:
    """Unfitted stages of a job; ``fresh(name)`` gives a new, unfitted copy for each fold."""

    estimator: object
    smoother: object
    controller: object
    plant: object

    def fresh(self, name: str):
        return copy.deepcopy(getattr(self, name))


def run_fold(stages: Stages, train: list[Prepared], test: list[Prepared], protocol, cycles: FoldCycles | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """Fit fresh stages on ``train``'s profiles (from ``cycles`` when the job resampled them once), run them on ``test``."""
    profiles = build_profiles([(p.trial, p.truth) for p in train]) if cycles is None else cycles.profiles([p.trial for p in train])
    estimator = stages.fresh("estimator").fit(profiles)
    smoother = stages.fresh("smoother").fit(profiles)
    controller = stages.fresh("controller").fit(profiles)
    summaries = {key: p.summary() for key, p in profiles.items()}
    del profiles  # the per-cycle training curves are not needed past the fits: freed before the fold's block exists
    plant = stages.plant
    b = concat_block(test, tuple(estimator.signals))
    labels = b["mode"]
    b.update(run_stream(estimator, smoother, b, protocol.labels_for(estimator, labels), protocol.labels_for(smoother, labels)))
    seen = protocol.labels_for(controller, labels)
    for joint in ("knee", "ankle"):
        b[f"{joint}_desired_deg"] = controller.desired(f"{joint}_deg", b["s_tilde"], seen)
    if plant.closed_loop:
        # the simulated device sees only the labels the protocol lets the controller read
        hidden = seen
        if seen is None:
            hidden = constant_labels(GLOBAL, len(labels))
        b.update(plant.simulate(b if seen is labels else {**b, "mode": hidden}, controller, estimator, smoother))
    return b, {"estimator": estimator, "smoother": smoother, "controller": controller, "profiles": summaries}


def apply_model_by(cfg) -> None:
    """Top-level ``model_by`` (if set) overrides estimator/smoother/controller ``model_by``."""
    value = cfg.get("model_by") if hasattr(cfg, "get") else None
    if value is None:
        return
    for group in ("estimator", "smoother", "controller"):
        node = cfg.get(group)
        if node is not None and "model_by" in node:
            node.model_by = value


def run_job(cfg, on_traces=None) -> JobResult:
    """One job from a composed config (``gaitexp.compose``/Hydra): build the stages, evaluate.
    ``on_traces(traces)``: called once the traces table is complete, before it is scored
    (the job folder starts writing ``traces.parquet`` then); it must not change the table."""
    seed_everything(int(cfg.seed))
    apply_model_by(cfg)
    dataset = instantiate(cfg.dataset)
    trials = prepared_cache.load_trials(cfg, dataset)  # dataset.load(), shared across a sweep's jobs
    stages = Stages(instantiate(cfg.estimator), instantiate(cfg.smoother), instantiate(cfg.controller), instantiate(cfg.plant))
    return evaluate_stages(stages, trials, instantiate(cfg.evaluation), instantiate(cfg.segmentation), dataset, on_traces)


def valid_cycle_modes(prepared: list[Prepared]) -> list[str]:
    """The modes with at least one valid (``ok``) true cycle in ``prepared``, sorted."""
    found: set = set()
    for p in prepared:
        table = p.truth.columns
        ok = np.asarray(table["verdict"]) == "ok"
        found.update(str(m) for m in np.asarray(table["mode"], dtype=object)[ok])
    return sorted(found)


def prepare_training_set(protocol, dataset, segmenter, modes: list[str]) -> tuple[list[Prepared], list[str], dict]:
    """A transfer protocol's training trials, segmented like the job's, restricted to the scored
    modes they have (``protocol.shared_modes`` stops on or drops the others): (training
    trials, the modes scored, the summary's ``transfer`` entry)."""
    train_trials = protocol.training_trials(dataset)
    pool, report = prepare(train_trials, segmenter, modes)
    kept = protocol.shared_modes(modes, valid_cycle_modes(pool))
    if not kept:
        raise ValueError(f"evaluation=transfer: the training set {protocol.train_name} has none of the scored modes {modes}")
    if kept != modes:
        pool = [Prepared(p.trial, restrict_truth(p.truth, kept), p.detected_idx) for p in pool]
    summary = {**protocol.report_, "n_train_trials": len(train_trials), "n_train_trials_used": len(pool),
               "train_subjects": sorted({p.trial.subject for p in pool}), "train_true_cycles": report["true_cycles"]}  # fmt: skip
    return pool, kept, summary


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
    prepared, summary = prepared_cache.prepare(trials, segmenter, modes, prepare)
    if not prepared:
        raise ValueError("dataset: no trial has a valid cycle of the scored modes")
    if transfer is not None:
        summary["transfer"] = transfer
    folds = protocol.splits([p.trial.subject for p in prepared])
    tests = [[p for p in prepared if p.trial.subject in test_subj] for _, _, test_subj in folds]
    job_columns = FoldColumns(sum(len(p.trial) for test in tests for p in test), len(folds), LABEL_COLUMNS)
    models = {}
    cycles = FoldCycles([(p.trial, p.truth) for p in prepared], uses=len(folds)) if len(folds) > 1 else None  # resampled once
    for (fold, train_subj, _), test in zip(folds, tests):
        train = train_pool if train_pool is not None else [p for p in prepared if p.trial.subject in train_subj]
        b, fitted = run_fold(stages, train, test, protocol, cycles)
        b["fold"] = constant_labels(str(fold), len(b["time_s"]))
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
