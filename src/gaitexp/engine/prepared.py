"""Prepared trials: each trial's true cycles (in the scored modes) beside its detected heel strikes.

The segmenter runs here, once per trial and job (or once per sweep, through
:mod:`gaitexp.engine.prepared_cache`); a trial it cannot segment is skipped with its reason.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from ..trials.cycles import CycleTable, cycles_from_heel_strikes
from ..trials.trial import Trial, TrialError

log = logging.getLogger(__name__)


@dataclass
class Prepared:
    """A trial with its ground-truth cycles and the detected heel strikes."""

    trial: Trial
    truth: CycleTable  # from the recorded heel strikes, scored modes only
    detected_idx: np.ndarray
    detected_lag_s: np.ndarray | None = None  # the segmenter's latency estimate of each detected heel strike
    detected_since_max_s: np.ndarray | None = None  # time since the thigh maximum of each (thigh triggers)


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
            det_lag = np.asarray(getattr(segmenter, "lag_s_", np.zeros(0)), dtype=float)
            det_since = getattr(segmenter, "since_max_s_", None)
        except TrialError as exc:  # e.g. foot_acc on a trial without a foot accelerometer
            log.warning("segmentation skipped %s: %s", trial.path or trial.key, exc)
            skipped.append({"file": trial.path or trial.key, "problem": f"segmentation: {exc}"})
            continue
        for k, v in segmenter.report_.items():
            seg_counts[k] = seg_counts.get(k, 0) + v
        for v, c in truth.verdict_counts().items():
            verdicts[v] = verdicts.get(v, 0) + c
        if np.isfinite(truth.s_true).any():
            same = (lambda a: a is not None and len(a) == len(det_idx))
            prepared.append(Prepared(trial, truth, det_idx, det_lag if same(det_lag) else None,
                                     np.asarray(det_since, dtype=float) if same(det_since) else None))
    return prepared, {"true_cycles": verdicts, "segmentation": seg_counts, "segmentation_skipped": skipped}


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
        pool = [replace(p, truth=restrict_truth(p.truth, kept)) for p in pool]
    summary = {**protocol.report_, "n_train_trials": len(train_trials), "n_train_trials_used": len(pool),
               "train_subjects": sorted({p.trial.subject for p in pool}), "train_true_cycles": report["true_cycles"]}  # fmt: skip
    return pool, kept, summary
