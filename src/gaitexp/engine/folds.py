"""One fold: fit fresh stages on the training trials' profiles, then run them over the test trials.

The test trials are laid end to end in one sample block (:func:`concat_block`); the estimator
and the smoother run with fresh recursions at every trial start (:func:`run_stream`), the
controller maps the smoothed phase to joint angles and a closed-loop plant simulates the device.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..estimators.base import GLOBAL
from ..trials.cycles import label_codes
from ..trials.label_columns import categorical_by_appearance, code_dtype, constant_labels, label_column
from ..trials.profiles import FoldCycles, build_profiles
from .prepared import Prepared
from .stages import Stages


def run_fold(stages: Stages, train: list[Prepared], test: list[Prepared], protocol, cycles: FoldCycles | None = None,
             segmenter=None) -> tuple[dict[str, np.ndarray], dict]:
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
        b.update(plant.simulate(b if seen is labels else {**b, "mode": hidden}, controller, estimator, smoother,
                                segmenter=segmenter))
    return b, {"estimator": estimator, "smoother": smoother, "controller": controller, "profiles": summaries}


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
    lag = np.zeros(int(offs[-1]))
    since_max = np.full(int(offs[-1]), np.nan)
    for p, a, b in spans:
        keep = (p.detected_idx >= 0) & (p.detected_idx < b - a)
        d = p.detected_idx[keep]
        detected[d + a] = True
        if p.detected_lag_s is not None:
            lag[d + a] = p.detected_lag_s[keep]
        if p.detected_since_max_s is not None:
            since_max[d + a] = p.detected_since_max_s[keep]
    block = {
        "time_s": fill(lambda p: p.trial.time_s),
        "thigh_deg": fill(lambda p: p.trial.thigh_deg),
        "mode": mode_column(),
        "s_true": fill(lambda p: p.truth.s_true),
        "subject": per_trial(lambda p: p.trial.subject),
        "trial": per_trial(lambda p: p.trial.trial),
        "side": per_trial(lambda p: p.trial.side),
        "heel_strike_detected": detected,
        "reset_lag_s": lag,
        "reset_since_max_s": since_max,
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
    lag = block.get("reset_lag_s") if getattr(smoother, "reset_lag", False) else None
    since = block.get("reset_since_max_s")

    def lag_kw(sl):  # restart at the detection latency
        if lag is None:
            return {}
        return {"reset_lag_s": lag[sl], "reset_since_max_s": None if since is None else since[sl]}
    if smoother.segment_local and n:
        sm = smoother.smooth(time_s, s_hat, resets, sm_labels, **lag_kw(slice(None)))
        s_tilde, rate = sm.s_tilde, sm.rate_per_s
    else:
        s_tilde, rate = np.empty(n), np.empty(n)
        for sl, r in trials:
            sm = smoother.smooth(time_s[sl], s_hat[sl], r, trial_labels(sm_labels, sl), **lag_kw(sl))
            s_tilde[sl], rate[sl] = sm.s_tilde, sm.rate_per_s
    out = {"s_hat": s_hat, "s_tilde": s_tilde, "phase_rate_per_s": rate}
    if stage is not None:
        out["stage"] = stage
    return out
