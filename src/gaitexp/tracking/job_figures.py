"""Job figures (PNG): phase estimate vs truth over a few cycles, phase error per phase bin.

Drawn on ``matplotlib.figure.Figure`` objects (no ``pyplot``: its import costs ~0.7 s and
it is imported only when a figure is drawn)."""
from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pandas as pd

# one colour per estimator entry, the same in every job's figures (matplotlib's tab10 order)
ESTIMATOR_COLOURS = {
    "piecewise_sigmoid": "tab:purple", "atan2_int": "tab:orange", "atan2_dot": "tab:green",
    "adaptive_oscillator": "tab:brown", "time_based": "tab:pink", "piecewise_online": "tab:cyan",
}  # fmt: skip


def job_style() -> tuple[str, str]:
    """(configuration name, s̃ colour) of the running job: its MLflow run name and its estimator's colour."""
    from .run_names import current_job_name, hydra_choices

    est = hydra_choices().get("estimator", "")
    return current_job_name(), ESTIMATOR_COLOURS.get(est, "tab:purple")


_KEPT = threading.local()  # this thread's job figures by layout: (figure, axes)


def new_figure(nrows: int, ncols: int = 1, figsize=(9, 5.5), **kw):
    """(figure, axes) like ``pyplot.subplots``, without pyplot (saved with ``fig.savefig``).

    A job draws the same few layouts in every job, so a figure of this layout drawn before
    in this thread is handed out again, blank (:func:`blank_axes`): making the axes and their
    tick artists is ~1/3 of drawing a job figure. The PNG is the same as a new figure's
    (``tests/test_job_figures.py``). Only for the job figures, which draw lines, titles,
    axis labels, legends, grids and limits."""
    from matplotlib.figure import Figure

    kept = _KEPT.__dict__.setdefault("figures", {})
    key = repr((nrows, ncols, tuple(figsize), sorted(kw.items())))
    if key in kept:
        fig, axes = kept[key]
        for ax in fig.axes:
            blank_axes(ax)
        return fig, axes
    fig = Figure(figsize=figsize)
    kept[key] = fig, fig.subplots(nrows, ncols, **kw)
    return kept[key]


def blank_axes(ax) -> None:
    """Remove what a job figure drew on ``ax``: artists, legend, titles, axis labels, grid; limits back to autoscale."""
    for artist in [*ax.lines, *ax.collections, *ax.patches, *ax.texts, *ax.images]:
        artist.remove()
    if ax.get_legend() is not None:
        ax.get_legend().remove()
    for loc in ("center", "left", "right"):
        ax.set_title("", loc=loc)
    ax.set_xlabel("")
    ax.set_ylabel("")
    ax.grid(False)
    ax.relim()
    ax.set_autoscale_on(True)


def save_job_figure(fig, path: Path, dpi: int, left_in=0.75, right_in=0.2, bottom_in=0.5, top_in=0.3,
                    hspace_in=0.25, wspace_in=0.15) -> Path:  # fmt: skip
    """Save a job figure as PNG with fixed margins (inches) and fast compression.

    A job draws its figures once per run, so their cost is per job: ``tight_layout`` draws the
    whole figure once more to measure its text (~1/3 of the time), zlib's default level 6
    another ~1/4 for ~10 % smaller files. Fixed margins fit the short tick labels and one- or
    two-line titles of these figures; level 1 compression is used."""
    w, h = fig.get_size_inches()
    nrows, ncols = fig.axes[0].get_subplotspec().get_gridspec().get_geometry()
    panel_h = (h - bottom_in - top_in - hspace_in * (nrows - 1)) / nrows
    panel_w = (w - left_in - right_in - wspace_in * (ncols - 1)) / ncols
    fig.subplots_adjust(left=left_in / w, right=1 - right_in / w, bottom=bottom_in / h, top=1 - top_in / h,
                        hspace=hspace_in / panel_h, wspace=wspace_in / panel_w)  # fmt: skip
    fig.savefig(path, dpi=dpi, pil_kwargs={"compress_level": 1})
    return path


def first_scored_row(traces: pd.DataFrame) -> pd.Series:
    """The first row with a true phase (else row 0), without copying the scored part of the table."""
    ok = np.isfinite(traces["s_true"].to_numpy(dtype=float))  # 1 B per sample (no index of every scored sample)
    return traces.iloc[int(ok.argmax())]  # argmax of all-False is 0


def phase_vs_truth(traces: pd.DataFrame, path: Path, n_cycles: int = 6, dpi: int = 110) -> Path:
    """Thigh angle, s_true, s_hat and s_tilde over the first ``n_cycles`` scored cycles of one trial."""
    first = first_scored_row(traces)
    tr = traces[(traces["trial"] == first["trial"]) & (traces["subject"] == first["subject"])]
    if "side" in traces:
        tr = tr[tr["side"] == first.get("side", tr["side"].iloc[0])]
    t = tr["time_s"].to_numpy()
    st = tr["s_true"].to_numpy()
    starts = np.flatnonzero(np.isfinite(st) & (np.r_[np.inf, np.diff(st)] < 0) | (np.isfinite(st) & ~np.isfinite(np.r_[np.nan, st[:-1]])))
    t0 = t[starts[0]] if len(starts) else t[0]
    t1 = t[starts[min(n_cycles, len(starts) - 1)]] if len(starts) > 1 else t[-1]
    win = (t >= t0) & (t <= t1)
    fig, (ax0, ax1) = new_figure(2, 1, figsize=(9, 5.5), sharex=True, height_ratios=[1, 1.4])
    ax0.plot(t[win], tr["thigh_deg"].to_numpy()[win], color="0.2", lw=1.2)
    ax0.set_ylabel("thigh angle (deg)")
    name, colour = job_style()
    ax0.set_title((f"{name}\n" if name else "") + f"{first['subject']} / {first['trial']}: phase estimate vs truth", fontsize=10)
    ax1.plot(t[win], st[win], "k-", lw=1.5, label="true s")
    ax1.plot(t[win], tr["s_hat"].to_numpy()[win], color="0.5", lw=0.9, alpha=0.8, label="estimated ŝ")
    ax1.plot(t[win], tr["s_tilde"].to_numpy()[win], color=colour, lw=1.3, label="smoothed s̃")
    ax1.set_ylabel("gait phase (0-1)")
    ax1.set_xlabel("time (s)")
    ax1.set_ylim(-0.05, 1.05)
    ax1.legend(loc="upper left", ncol=3, fontsize=8)
    return save_job_figure(fig, path, dpi, top_in=0.55 if name else 0.35)


def realtime_tracking(traces: pd.DataFrame, path: Path, n_cycles: int = 6, dpi: int = 110) -> Path:
    """Closed-loop figure like the paper's real-time experiment: thigh, s vs s~, desired vs actual joints.

    Actual = the simulated prosthesis joint (``*_sim_deg``); the recorded able-bodied angle
    is drawn thin for reference. One trial, the first ``n_cycles`` scored cycles.
    """
    first = first_scored_row(traces)
    tr = traces[(traces["trial"] == first["trial"]) & (traces["subject"] == first["subject"])]
    if "side" in traces:
        tr = tr[tr["side"] == first["side"]]
    t = tr["time_s"].to_numpy()
    st = tr["s_true"].to_numpy()
    new = np.isfinite(st) & ~(np.r_[np.nan, st[:-1]] <= st)
    starts = np.flatnonzero(new)
    t0 = t[starts[0]] if len(starts) else t[0]
    t1 = t[starts[min(n_cycles, len(starts) - 1)]] if len(starts) > 1 else t[-1]
    win = (t >= t0) & (t <= t1)
    joints = [j for j in ("knee", "ankle") if f"{j}_sim_deg" in tr and np.isfinite(tr[f"{j}_sim_deg"]).any()]
    fig, axes = new_figure(2 + len(joints), 1, figsize=(9, 2.2 * (2 + len(joints))), sharex=True)
    axes[0].plot(t[win], tr["thigh_deg"].to_numpy()[win], color="0.2", lw=1.2)
    axes[0].set_ylabel("thigh (deg)")
    name, colour = job_style()
    axes[0].set_title((f"{name}\n" if name else "") + f"{first['subject']} / {first['trial']}: closed loop (simulated prosthesis)",
                      fontsize=10)  # fmt: skip
    axes[1].plot(t[win], st[win], "k-", lw=1.4, label="true s")
    axes[1].plot(t[win], tr["s_tilde"].to_numpy()[win], color=colour, lw=1.2, label="smoothed s̃")
    axes[1].set_ylabel("gait phase")
    axes[1].set_ylim(-0.05, 1.05)
    axes[1].legend(loc="upper left", ncol=2, fontsize=8)
    for ax, j in zip(axes[2:], joints):
        ax.plot(t[win], tr[f"{j}_desired_deg"].to_numpy()[win], "k--", lw=1.2, label="desired")
        ax.plot(t[win], tr[f"{j}_sim_deg"].to_numpy()[win], color="tab:blue", lw=1.3, label="prosthesis (sim)")
        if f"{j}_deg" in tr and np.isfinite(tr[f"{j}_deg"]).any():
            ax.plot(t[win], tr[f"{j}_deg"].to_numpy()[win], color="tab:green", lw=0.8, alpha=0.8, label="able-bodied")
        ax.set_ylabel(f"{j} (deg)")
        ax.legend(loc="upper left", ncol=3, fontsize=8)
    axes[-1].set_xlabel("time (s)")
    return save_job_figure(fig, path, dpi, top_in=0.55 if name else 0.35)


def phase_bin_figure(bins: pd.DataFrame, path: Path, dpi: int = 110, metric: str = "RMSE") -> Path:
    """One panel per phase signal: ``metric`` vs % cycle, one line per mode (pooled in black)."""
    from matplotlib import colormaps

    from ..evaluation.metrics import ALL, PHASE_SIGNALS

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
