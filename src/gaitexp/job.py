"""One job: dataset -> segmentation -> estimator -> smoother -> controller -> plant -> metrics.

``run_job(cfg)`` is pure computation (no files, no tracking): it returns a ``JobResult``
with the per-sample traces, the long metrics table and a summary of what was kept,
rejected and repaired. ``gaitexp.app`` writes the outputs and logs the MLflow run.
"""
from __future__ import annotations

import logging
import random
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from hydra.utils import instantiate

from .cycles import CycleTable, cycles_from_heel_strikes
from .estimators.base import GLOBAL
from .evaluation.metrics import compute_metrics
from .profiles import build_profiles
from .trial import PAPER_MODES, Trial, TrialError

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
    detected: CycleTable


@dataclass
class JobResult:
    traces: pd.DataFrame
    metrics: pd.DataFrame
    summary: dict = field(default_factory=dict)
    models: dict = field(default_factory=dict)  # fold -> fitted stages (for figures)


def seed_everything(seed: int) -> None:
    random.seed(seed)
    np.random.seed(seed % (2**32))


def scored_modes(dataset, trials: list[Trial]) -> list[str]:
    present = sorted({m for t in trials for m in pd.unique(t.data["mode"])})
    wanted = dataset.modes if getattr(dataset, "modes", None) else [m for m in present if m in PAPER_MODES or "_" in m]
    return [m for m in wanted if m in present]


def restrict_truth(cycles: CycleTable, modes: list[str]) -> CycleTable:
    """Keep the true phase only inside valid cycles of the scored modes."""
    table = cycles.table.copy()
    off = (table["verdict"] == "ok") & ~table["mode"].isin(modes)
    table.loc[off, "verdict"] = "mode_not_scored"
    s_true = cycles.s_true.copy()
    cid = cycles.cycle_id.copy()
    for row in table[off].itertuples():
        s_true[row.start : row.end] = np.nan
        cid[row.start : row.end] = -1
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
        for k, v in getattr(segmenter, "report_", {}).items():
            seg_counts[k] = seg_counts.get(k, 0) + v
        detected = cycles_from_heel_strikes(trial, det_idx)
        for v, c in truth.table["verdict"].value_counts().items():
            verdicts[v] = verdicts.get(v, 0) + int(c)
        if np.isfinite(truth.s_true).any():
            prepared.append(Prepared(trial, truth, det_idx, detected))
    return prepared, {"true_cycles": verdicts, "segmentation": seg_counts, "segmentation_skipped": skipped}


def concat_block(items: list[Prepared]) -> dict[str, np.ndarray]:
    """Concatenate trials into one sample stream; every trial start is a reset."""
    offs = np.cumsum([0] + [len(p.trial) for p in items])
    resets = np.concatenate([p.detected_idx + o for p, o in zip(items, offs[:-1])] + [offs[:-1]])
    cat = lambda f: np.concatenate([f(p) for p in items])  # noqa: E731
    block = {
        "time_s": cat(lambda p: p.trial.time_s),
        "thigh_deg": cat(lambda p: p.trial.thigh_deg),
        "mode": cat(lambda p: p.trial.mode),
        "s_true": cat(lambda p: p.truth.s_true),
        "subject": cat(lambda p: np.full(len(p.trial), p.trial.subject, dtype=object)),
        "trial": cat(lambda p: np.full(len(p.trial), p.trial.trial, dtype=object)),
        "side": cat(lambda p: np.full(len(p.trial), p.trial.side, dtype=object)),
        "heel_strike_detected": cat(lambda p: np.isin(np.arange(len(p.trial)), p.detected_idx)),
        "resets": np.unique(resets),
    }
    for col in ("knee_deg", "ankle_deg", "foot_acc_up_mps2"):
        block[col] = cat(lambda p: p.trial.column(col) if p.trial.column(col) is not None else np.full(len(p.trial), np.nan))
    return block


def component_labels(protocol, component, labels):
    """The mode labels a component may read (protocols with ``labels_for`` can hide them)."""
    hook = getattr(protocol, "labels_for", None)
    return labels if hook is None else hook(component, labels)


def run_fold(cfg, train: list[Prepared], test: list[Prepared], protocol=None) -> tuple[dict[str, np.ndarray], dict]:
    profiles = build_profiles([(p.trial, p.truth) for p in train])
    estimator = instantiate(cfg.estimator).fit(profiles)
    smoother = instantiate(cfg.smoother).fit(profiles)
    controller = instantiate(cfg.controller).fit(profiles)
    plant = instantiate(cfg.plant)
    b = concat_block(test)
    labels = b["mode"]
    est = estimator.estimate(b["time_s"], b["thigh_deg"], b["resets"], component_labels(protocol, estimator, labels))
    sm = smoother.smooth(b["time_s"], est.s_hat, b["resets"], component_labels(protocol, smoother, labels))
    b["s_hat"], b["s_tilde"], b["phase_rate_per_s"] = est.s_hat, sm.s_tilde, sm.rate_per_s
    if est.stage is not None:
        b["stage"] = est.stage
    for joint in ("knee", "ankle"):
        b[f"{joint}_desired_deg"] = controller.desired(f"{joint}_deg", sm.s_tilde, component_labels(protocol, controller, labels))
    if getattr(plant, "closed_loop", False):
        # the simulated device sees only the labels the protocol lets the controller read
        seen = component_labels(protocol, controller, labels)
        hidden = np.full(len(labels), GLOBAL, dtype=object) if seen is None else seen
        b.update(plant.simulate(b if seen is labels else {**b, "mode": hidden}, controller, cfg))
    return b, {"estimator": estimator, "smoother": smoother, "controller": controller, "profiles": profiles}


def apply_model_by(cfg) -> None:
    """Top-level ``model_by`` (if set) overrides estimator/smoother/controller ``model_by``."""
    value = cfg.get("model_by") if hasattr(cfg, "get") else None
    if value is None:
        return
    for group in ("estimator", "smoother", "controller"):
        node = cfg.get(group)
        if node is not None and "model_by" in node:
            node.model_by = value


def run_job(cfg) -> JobResult:
    seed_everything(int(cfg.seed))
    apply_model_by(cfg)
    dataset = instantiate(cfg.dataset)
    trials = dataset.load()
    segmenter = instantiate(cfg.segmentation)
    protocol = instantiate(cfg.evaluation)
    modes = protocol.scored_modes(dataset, trials) if hasattr(protocol, "scored_modes") else scored_modes(dataset, trials)
    if not modes:
        raise ValueError(f"dataset: none of the requested modes {dataset.modes} is present in the data")
    prepared, summary = prepare(trials, segmenter, modes)
    if not prepared:
        raise ValueError("dataset: no trial has a valid cycle of the scored modes")
    folds = protocol.splits([p.trial.subject for p in prepared])
    blocks, models = [], {}
    for fold, train_subj, test_subj in folds:
        train = [p for p in prepared if p.trial.subject in train_subj]
        test = [p for p in prepared if p.trial.subject in test_subj]
        b, fitted = run_fold(cfg, train, test, protocol)
        b["fold"] = np.full(len(b["time_s"]), fold, dtype=object)
        blocks.append(b)
        models[fold] = fitted
    cols = [k for k in blocks[0] if k != "resets"]
    traces = pd.DataFrame({c: np.concatenate([b[c] for b in blocks]) for c in cols})
    for c in ("subject", "trial", "mode", "side", "fold"):
        traces[c] = traces[c].astype(str)
    ordered = [c for c in TRACE_COLUMNS if c in traces] + [c for c in traces if c not in TRACE_COLUMNS]
    traces = traces[ordered]
    metrics = compute_metrics(traces)
    if hasattr(protocol, "extra_metrics"):
        metrics = pd.concat([metrics, protocol.extra_metrics(traces)], ignore_index=True)
    summary.update(
        {
            "n_trials": len(trials),
            "n_trials_scored": len(prepared),
            "skipped_files": getattr(dataset, "skipped_", []),
            "repairs": getattr(dataset, "repairs_", {}),
            "modes": modes,
            "n_folds": len(folds),
            "n_scored_samples": int(np.isfinite(traces["s_true"]).sum()),
        }
    )
    return JobResult(traces=traces, metrics=metrics, summary=summary, models=models)
