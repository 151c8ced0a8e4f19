"""Trigger report: detected heel strikes against the recorded ones, per mode and subject.

Each detection is matched one-to-one to the nearest recorded heel strike within
``TOLERANCE_S`` (100 ms): all (recorded, detected) pairs closer than that are taken in order
of increasing distance, each recorded heel strike and each detection at most once (ties: the
earlier recorded one, then the earlier detection). Counted, per trial:

* a recorded heel strike is in scope when it opens or closes a scored stride (a finite true
  phase on its sample or on the one before); it is **matched** or **missed**, under the
  mode of the stride it opens (the one it closes when that one is not scored);
* a detection left unmatched on a scored sample is **false** (under that sample's mode);
  unmatched detections outside the scored strides (standing, unlabelled) are not counted;
* **latency** = detected - recorded (ms, signed: positive = late) of the matched pairs.

Rows of ``metrics.parquet`` (signal ``heel_strike``): ``n_recorded, n_detected, n_matched,
n_missed, n_false`` (n_detected = n_matched + n_false), ``matched_pct, missed_pct, false_pct``
(in % of the recorded heel strikes; only where some are recorded) and ``latency_median_ms,
latency_p90_ms`` (only where some are matched). Groups as :func:`compute_metrics`: pooled
``(all, all)``, per mode ``(mode, all)`` and ``(mode, subject)``, per subject ``(all, subject)``.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .metrics import ALL

SIGNAL = "heel_strike"
TOLERANCE_S = 0.1
COUNT_METRICS = ("n_recorded", "n_detected", "n_matched", "n_missed", "n_false")
RATE_METRICS = ("matched_pct", "missed_pct", "false_pct")
LATENCY_METRICS = ("latency_median_ms", "latency_p90_ms")
EVENT_COLUMNS = ["kind", "mode", "subject", "latency_ms"]
MATCHED, MISSED, FALSE = "matched", "missed", "false"


def match_heel_strikes(recorded_s, detected_s, tolerance_s: float = TOLERANCE_S) -> tuple[np.ndarray, np.ndarray]:
    """One-to-one nearest matching within ``tolerance_s``: (recorded index, detected index) of
    each matched pair, in recorded order. Both inputs are event times in seconds, sorted."""
    rec = np.asarray(recorded_s, dtype=float)
    det = np.asarray(detected_s, dtype=float)
    if not len(rec) or not len(det):
        return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
    tol = tolerance_s + 1e-9  # a pair exactly ``tolerance_s`` apart on a sample grid counts despite rounding
    lo = np.searchsorted(det, rec - tol, side="left")
    hi = np.searchsorted(det, rec + tol, side="right")
    n_pairs = hi - lo
    ri = np.repeat(np.arange(len(rec)), n_pairs)
    di = (np.arange(n_pairs.sum()) - np.repeat(np.cumsum(n_pairs) - n_pairs, n_pairs)) + np.repeat(lo, n_pairs)
    dist = np.abs(det[di] - rec[ri])
    keep = dist <= tol
    ri, di, dist = ri[keep], di[keep], dist[keep]
    order = np.lexsort((di, ri, dist))  # nearest first; ties: earlier recorded, then earlier detection
    used_r = np.zeros(len(rec), dtype=bool)
    used_d = np.zeros(len(det), dtype=bool)
    out_r, out_d = [], []
    for k in order:
        r, d = ri[k], di[k]
        if not used_r[r] and not used_d[d]:
            used_r[r] = used_d[d] = True
            out_r.append(r)
            out_d.append(d)
    out_r, out_d = np.asarray(out_r, dtype=np.int64), np.asarray(out_d, dtype=np.int64)
    by_rec = np.argsort(out_r, kind="stable")
    return out_r[by_rec], out_d[by_rec]


def trial_events(time_s, recorded_idx, detected_idx, scored, mode, subject, tolerance_s: float = TOLERANCE_S) -> pd.DataFrame:
    """The matched / missed / false events of one trial (``EVENT_COLUMNS``).

    ``recorded_idx`` / ``detected_idx``: heel-strike samples; ``scored``: per-sample bool (a
    finite true phase); ``mode``: per-sample labels (indexed at the events only)."""
    t = np.asarray(time_s, dtype=float)
    n = len(t)
    rec = np.unique(np.asarray(recorded_idx, dtype=np.int64))
    det = np.unique(np.asarray(detected_idx, dtype=np.int64))
    rec, det = rec[(rec >= 0) & (rec < n)], det[(det >= 0) & (det < n)]
    scored = np.asarray(scored, dtype=bool)
    mr, md = match_heel_strikes(t[rec], t[det], tolerance_s)
    opens = scored[rec]
    closes = np.zeros(len(rec), dtype=bool)
    closes[rec > 0] = scored[rec[rec > 0] - 1]
    in_scope = opens | closes
    rec_mode_idx = np.where(opens, rec, np.maximum(rec - 1, 0))
    matched_d = np.full(len(rec), -1, dtype=np.int64)
    matched_d[mr] = md
    det_used = np.zeros(len(det), dtype=bool)
    det_used[md] = True
    false_d = det[~det_used & scored[det]]

    def labels(idx):
        return np.asarray(mode[idx], dtype=object) if len(idx) else np.empty(0, dtype=object)

    hit = in_scope & (matched_d >= 0)
    miss = in_scope & (matched_d < 0)
    lat_ms = 1000.0 * (t[det[matched_d[hit]]] - t[rec[hit]])
    parts = [
        (MATCHED, labels(rec_mode_idx[hit]), lat_ms),
        (MISSED, labels(rec_mode_idx[miss]), np.full(int(miss.sum()), np.nan)),
        (FALSE, labels(false_d), np.full(len(false_d), np.nan)),
    ]
    return pd.DataFrame(
        {
            "kind": np.concatenate([np.full(len(m), k, dtype=object) for k, m, _ in parts]),
            "mode": np.concatenate([m for _, m, _ in parts]),
            "subject": subject,
            "latency_ms": np.concatenate([lat for _, _, lat in parts]),
        },
        columns=EVENT_COLUMNS,
    )


def group_stats(events: pd.DataFrame) -> dict[str, float]:
    """The report's metrics of one group of events (rates and latencies only where defined)."""
    kind = events["kind"].to_numpy()
    n_m, n_x, n_f = int((kind == MATCHED).sum()), int((kind == MISSED).sum()), int((kind == FALSE).sum())
    n_rec = n_m + n_x
    out = {"n_recorded": n_rec, "n_detected": n_m + n_f, "n_matched": n_m, "n_missed": n_x, "n_false": n_f}
    if n_rec:
        out.update(matched_pct=100.0 * n_m / n_rec, missed_pct=100.0 * n_x / n_rec, false_pct=100.0 * n_f / n_rec)
    if n_m:
        lat = events["latency_ms"].to_numpy(dtype=float)[kind == MATCHED]
        q50, q90 = np.quantile(lat, [0.5, 0.9])
        out.update(latency_median_ms=float(q50), latency_p90_ms=float(q90))
    return out


def trigger_report(events: pd.DataFrame, signal: str = SIGNAL) -> pd.DataFrame:
    """Long metric rows (``mode, subject, signal, metric, value``) of the events, grouped as
    :func:`compute_metrics` (modes and subjects in order of first appearance)."""
    rows = []
    if events.empty:
        return pd.DataFrame(rows, columns=["mode", "subject", "signal", "metric", "value"])
    modes = list(dict.fromkeys(str(m) for m in events["mode"]))
    subjects = list(dict.fromkeys(str(s) for s in events["subject"]))
    mode_s, subj_s = events["mode"].astype(str).to_numpy(), events["subject"].astype(str).to_numpy()
    groups = [(ALL, ALL, np.ones(len(events), dtype=bool))]
    for m in modes:
        in_m = mode_s == m
        groups.append((m, ALL, in_m))
        groups += [(m, s, in_m & (subj_s == s)) for s in subjects if (in_m & (subj_s == s)).any()]
    groups += [(ALL, s, subj_s == s) for s in subjects]
    for mode, subj, sel in groups:
        for metric, v in group_stats(events[sel]).items():
            rows.append((mode, subj, signal, metric, float(v)))
    return pd.DataFrame(rows, columns=["mode", "subject", "signal", "metric", "value"])


def pooled_summary(report: pd.DataFrame, tolerance_s: float = TOLERANCE_S, detections: str = "") -> dict:
    """The report pooled over subjects, for ``summary.json``: {mode: {metric: value}}."""
    pooled = report[report["subject"] == ALL]
    by_mode: dict[str, dict[str, float]] = {}
    for r in pooled.itertuples():
        by_mode.setdefault(str(r.mode), {})[str(r.metric)] = int(r.value) if r.metric in COUNT_METRICS else float(r.value)
    return {"signal": SIGNAL, "detections": detections, "tolerance_ms": 1000.0 * tolerance_s, "by_mode": by_mode}


def detection_source(segmenter, plant) -> tuple[str, str] | None:
    """(block column, description) of the heel strikes a job's reported phase reset on, or
    None when those are the recorded ones (``segmentation=events``, batch or streamed: its
    streaming twin replays them).

    A streaming plant (``plant.phase_source=stream``) reports what the device computed: its
    heel strikes are ``heel_strike_rt`` (the segmentation's streaming twin, its batch
    detections replayed, or where its phase wrapped: ``heel_strike_from=phase``, whatever the
    segmentation); otherwise the segmentation's ``heel_strike_detected``."""
    seg = getattr(segmenter, "name", "")
    streamed = getattr(plant, "phase_source", "batch") == "stream"
    if streamed and getattr(plant, "heel_strike_from", "") == "phase":
        return "heel_strike_rt", "streamed, where the phase wraps (plant.heel_strike_from=phase)"
    if seg == "events":
        return None
    if streamed:
        return "heel_strike_rt", f"streamed, segmentation={seg}"
    return "heel_strike_detected", f"batch, segmentation={seg}"


def fold_events(block: dict, recorded: list, column: str, subjects: list, tolerance_s: float = TOLERANCE_S) -> pd.DataFrame:
    """The events of every trial of a fold's block (``trial_starts``), detections from the
    bool ``column``; ``recorded`` / ``subjects``: each trial's recorded heel-strike samples and
    subject. A streamed column's first sample of each trial (the tracker's forced start, not
    a detection) is left out."""
    if column not in block:
        raise ValueError(f"trigger report: the job's traces have no {column!r} column to read the detected heel strikes from")
    offs = np.asarray(block["trial_starts"], dtype=np.int64)
    flags = np.asarray(block[column], dtype=bool)
    s_true = np.asarray(block["s_true"], dtype=float)
    parts = []
    for k, (a, b) in enumerate(zip(offs[:-1], offs[1:])):
        det = np.flatnonzero(flags[a:b])
        if column == "heel_strike_rt":
            det = det[det > 0]
        mode = block["mode"][a:b]
        parts.append(trial_events(block["time_s"][a:b], recorded[k], det, np.isfinite(s_true[a:b]), mode, str(subjects[k]), tolerance_s))
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=EVENT_COLUMNS)
