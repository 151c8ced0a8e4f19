"""Per-phase-bin error profiles: phase error vs % of the gait cycle (``phase_bins.parquet``).

Samples are binned by the *true* phase (``n_bins`` equal bins over 0..100 %); per mode
(and pooled ``all``) and per phase signal the table holds n, ME, RMSE and their circular
twins (error wrapped into [-50, 50) %), in % of the cycle.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..trials.label_columns import run_starts
from .grouped_sums import phase_bin_sums
from .metrics import ALL, PHASE_SIGNALS

COLUMNS = ["mode", "signal", "bin", "lo_pct", "hi_pct", "n", "ME", "RMSE", "ME_circ", "RMSE_circ"]


def sorted_label_codes(labels: pd.Series) -> tuple[np.ndarray, list[str]]:
    """``pd.factorize(labels.astype(str), sort=True)``; a categorical of str labels is coded from
    its categories (no str per sample)."""
    if isinstance(labels.dtype, pd.CategoricalDtype) and all(isinstance(c, str) for c in labels.cat.categories):
        codes = labels.cat.codes.to_numpy()
        if len(codes) and codes.min() >= 0:
            cats = np.asarray(labels.cat.categories, dtype=object)
            used = np.unique(codes[run_starts(codes)])
            order = np.argsort(cats[used].astype(str), kind="stable")
            remap = np.full(len(cats), -1, dtype=codes.dtype)  # sorted codes as small as the categorical's own
            remap[used[order]] = np.arange(len(used))
            return remap[codes], [str(c) for c in cats[used[order]]]
    codes, names = pd.factorize(labels.astype(str), sort=True)
    return codes, list(names)


def phase_bin_errors(traces: pd.DataFrame, n_bins: int = 20, signals=PHASE_SIGNALS) -> pd.DataFrame:
    """Long table ``mode, signal, bin, lo_pct, hi_pct, n, ME, RMSE, ME_circ, RMSE_circ``.

    Rows: per signal, the pooled ``all`` then each mode (sorted), each bin that holds samples.
    """
    s_true = traces["s_true"].to_numpy(dtype=float)
    mode_codes, mode_names = sorted_label_codes(traces["mode"])
    labels = [ALL, *mode_names]  # cell i: labels[i // n_bins], bin i % n_bins
    edges = np.linspace(0.0, 100.0, n_bins + 1)
    parts = []
    for sig in signals:
        if sig not in traces:
            continue
        est = traces[sig].to_numpy(dtype=float)
        size = n_bins * (len(mode_names) + 1)
        n, sums = phase_bin_sums(np.ascontiguousarray(est), np.ascontiguousarray(s_true), mode_codes, n_bins, size)
        with np.errstate(invalid="ignore", divide="ignore"):
            me, ms, me_c, ms_c = (x / n for x in sums)
        keep = np.flatnonzero(n)
        parts.append(pd.DataFrame({
            "mode": np.asarray(labels, dtype=object)[keep // n_bins], "signal": sig,
            "bin": keep % n_bins, "lo_pct": edges[keep % n_bins], "hi_pct": edges[keep % n_bins + 1],
            "n": n[keep], "ME": me[keep], "RMSE": np.sqrt(ms[keep]), "ME_circ": me_c[keep], "RMSE_circ": np.sqrt(ms_c[keep]),
        }))  # fmt: skip
    if not parts:
        return pd.DataFrame(columns=COLUMNS)
    return pd.concat(parts, ignore_index=True)[COLUMNS]


def write_phase_bins(traces: pd.DataFrame, out: Path, n_bins: int = 20) -> pd.DataFrame:
    """Write ``phase_bins.parquet`` into the job folder (its figure: ``tracking.job_figures.phase_bin_figure``)."""
    bins = phase_bin_errors(traces, n_bins=n_bins)
    bins.to_parquet(Path(out) / "phase_bins.parquet", index=False)
    return bins
