"""Per-phase-bin error profiles: phase error vs % of the gait cycle (``phase_bins.parquet`` + figure).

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


def phase_bin_figure(bins: pd.DataFrame, path: Path, dpi: int = 110, metric: str = "RMSE") -> Path:
    """One panel per phase signal: ``metric`` vs % cycle, one line per mode (pooled in black)."""
    from matplotlib import colormaps

    from ..tracking.job_figures import new_figure, save_job_figure

    sigs = [s for s in PHASE_SIGNALS if s in set(bins["signal"])] or ["s_hat"]
    fig, axes = new_figure(1, len(sigs), figsize=(5.2 * len(sigs), 3.8), sharey=True, squeeze=False)
    signal = bins["signal"].to_numpy()
    modes = bins["mode"].to_numpy()
    mid = 0.5 * (bins["lo_pct"].to_numpy(dtype=float) + bins["hi_pct"].to_numpy(dtype=float))
    value = bins[metric].to_numpy(dtype=float)
    for ax, sig in zip(axes[0], sigs):
        rows = np.flatnonzero(signal == sig)
        colours = iter(colormaps["tab20"](np.linspace(0, 1, 20)))
        for mode in sorted(set(modes[rows])):  # the modes in groupby's order, one line each (NumPy masks, no per-mode frames)
            r = rows[modes[rows] == mode]
            if mode == ALL:
                ax.plot(mid[r], value[r], "k-", lw=2.2, label="all", zorder=5)
            else:
                ax.plot(mid[r], value[r], lw=1.0, alpha=0.85, label=mode, color=next(colours))
        ax.set_title(f"{sig}: {metric} per phase bin")
        ax.set_xlabel("true phase (% cycle)")
        ax.set_xlim(0, 100)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(f"phase {metric} (% cycle)")
    axes[0][-1].legend(fontsize=7, ncol=2, loc="upper right")
    return save_job_figure(fig, path, dpi, left_in=0.7, right_in=0.25, wspace_in=0.35)


def write_phase_bins(traces: pd.DataFrame, out: Path, n_bins: int = 20, figure: bool = True, dpi: int = 110) -> pd.DataFrame:
    """Write ``phase_bins.parquet`` (and ``phase_bin_error.png``) into the job folder."""
    bins = phase_bin_errors(traces, n_bins=n_bins)
    bins.to_parquet(Path(out) / "phase_bins.parquet", index=False)
    if figure and len(bins):
        phase_bin_figure(bins, Path(out) / "phase_bin_error.png", dpi=dpi)
    return bins
