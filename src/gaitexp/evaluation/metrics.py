"""ME, RMSE and Pearson r per mode and subject, in the long format of ``metrics.parquet``.

Phase errors are in % of the cycle (as the paper's tables), joint-angle errors in degrees.
Phase signals also get ``ME_circ`` / ``RMSE_circ``: the same statistics of the circular
error (wrapped into [-50, 50) %, so 0.99 against a truth of 0.01 counts 2 %, not 98 %).
Only samples with a finite truth and a finite estimate are scored; a group with too few
samples gets no row rather than a NaN.

Closed loop (``plant=prosthesis``): ``{joint}_sim_vs_desired`` scores the simulated joint
against the controller's desired angle, ``{joint}_sim_vs_ref`` against the recorded
able-bodied angle, and ``{joint}_current_a`` gets ``peak`` (max |i|) and ``RMS`` rows.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

PHASE_SIGNALS = ("s_hat", "s_tilde")
JOINT_SIGNALS = {"knee": ("knee_desired_deg", "knee_deg"), "ankle": ("ankle_desired_deg", "ankle_deg")}
METRICS = ("ME", "RMSE", "r")
CLOSED_LOOP_SIGNALS = {
    f"{j}_sim_vs_{tag}": (f"{j}_sim_deg", ref)
    for j in ("knee", "ankle")
    for tag, ref in (("desired", f"{j}_desired_deg"), ("ref", f"{j}_deg"))
}
CURRENT_SIGNALS = ("knee_current_a", "ankle_current_a")
CURRENT_METRICS = ("peak", "RMS")
CIRCULAR_METRICS = ("ME_circ", "RMSE_circ")
ALL = "all"
MIN_SAMPLES = 3


def error_stats(est: np.ndarray, ref: np.ndarray) -> dict[str, float] | None:
    ok = np.isfinite(est) & np.isfinite(ref)
    if ok.sum() < MIN_SAMPLES:
        return None
    e, r = est[ok], ref[ok]
    d = e - r
    sd_e, sd_r = e.std(), r.std()
    corr = float(np.corrcoef(e, r)[0, 1]) if sd_e > 0 and sd_r > 0 else 0.0
    return {"ME": float(d.mean()), "RMSE": float(np.sqrt(np.mean(d * d))), "r": corr}


def circular_error(est: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Phase error wrapped into [-0.5, 0.5): 0.99 against 0.01 is -0.02, not 0.98."""
    return (est - ref + 0.5) % 1.0 - 0.5


def circular_stats(est: np.ndarray, ref: np.ndarray) -> dict[str, float] | None:
    """ME_circ / RMSE_circ (in the units of one cycle) of phases in 0..1."""
    ok = np.isfinite(est) & np.isfinite(ref)
    if ok.sum() < MIN_SAMPLES:
        return None
    d = circular_error(est[ok], ref[ok])
    return {"ME_circ": float(d.mean()), "RMSE_circ": float(np.sqrt(np.mean(d * d)))}


def signal_pairs(traces: pd.DataFrame) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """signal -> (estimate, reference, scale) for every signal the traces can score."""
    pairs = {}
    s_true = traces["s_true"].to_numpy(dtype=float)
    for sig in PHASE_SIGNALS:
        if sig in traces:
            pairs[sig] = (traces[sig].to_numpy(dtype=float), s_true, 100.0)
    for sig, (des, act) in JOINT_SIGNALS.items():
        if des in traces and act in traces:
            scored = np.isfinite(s_true)
            d = np.where(scored, traces[des].to_numpy(dtype=float), np.nan)
            pairs[sig] = (d, traces[act].to_numpy(dtype=float), 1.0)
    for sig, (sim, ref) in CLOSED_LOOP_SIGNALS.items():
        if sim in traces and ref in traces:
            d = np.where(np.isfinite(s_true), traces[sim].to_numpy(dtype=float), np.nan)
            pairs[sig] = (d, traces[ref].to_numpy(dtype=float), 1.0)
    return pairs


def compute_metrics(traces: pd.DataFrame, pairs=None) -> pd.DataFrame:
    """Long table ``mode, subject, signal, metric, value`` incl. pooled ``all`` rows."""
    pairs = pairs if pairs is not None else signal_pairs(traces)
    modes = traces["mode"].to_numpy(dtype=object)
    subjects = traces["subject"].to_numpy(dtype=object)
    groups: list[tuple[str, str, np.ndarray]] = [(ALL, ALL, np.ones(len(traces), dtype=bool))]
    for m in pd.unique(modes):
        sel_m = modes == m
        groups.append((m, ALL, sel_m))
        for s in pd.unique(subjects[sel_m]):
            groups.append((m, s, sel_m & (subjects == s)))
    for s in pd.unique(subjects):
        groups.append((ALL, s, subjects == s))
    rows = []
    for sig, (est, ref, scale) in pairs.items():
        for mode, subj, sel in groups:
            st = error_stats(est[sel] * scale, ref[sel] * scale)
            if st is None:
                continue
            for metric in METRICS:
                rows.append((str(mode), str(subj), sig, metric, st[metric]))
            if sig in PHASE_SIGNALS:
                circ = circular_stats(est[sel], ref[sel])
                for metric in CIRCULAR_METRICS:
                    rows.append((str(mode), str(subj), sig, metric, circ[metric] * scale))
    scored = np.isfinite(traces["s_true"].to_numpy(dtype=float))
    for sig in (c for c in CURRENT_SIGNALS if c in traces):
        cur = np.abs(traces[sig].to_numpy(dtype=float))
        for mode, subj, sel in groups:
            v = cur[sel & scored & np.isfinite(cur)]
            if len(v) >= MIN_SAMPLES:
                rows.append((str(mode), str(subj), sig, "peak", float(v.max())))
                rows.append((str(mode), str(subj), sig, "RMS", float(np.sqrt(np.mean(v * v)))))
    return pd.DataFrame(rows, columns=["mode", "subject", "signal", "metric", "value"])


def mlflow_metrics(metrics: pd.DataFrame) -> dict[str, float]:
    """Pooled-over-subjects rows as stable MLflow keys ``{signal}.{metric}.{mode}`` (metric lower case)."""
    pooled = metrics[metrics["subject"] == ALL]
    return {f"{r.signal}.{r.metric.lower()}.{r.mode}": float(r.value) for r in pooled.itertuples()}
