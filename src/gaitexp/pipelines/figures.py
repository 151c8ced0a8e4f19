"""Pipeline figures (PNG + PDF): cycle curves per method, the piecewise model, ablation
per phase bin, the closed-loop run and the beyond-paper comparison."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from ..evaluation.metrics import circular_error  # noqa: E402

TRUE_COLOR = "tab:blue"
METHOD_COLORS = {"piecewise_sigmoid": "tab:red", "atan2_int": "tab:orange", "atan2_dot": "tab:green"}
CYCLE = ["tab:red", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan"]
STAGE_COLORS = ("#dbe9f6", "#fde2c8", "#e2f0d9")
plt.rcParams.update({"font.size": 9, "axes.titlesize": 9.5, "legend.fontsize": 8})


def save(fig, out_dir: Path, name: str, dpi: int = 130) -> list[Path]:
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / f"{name}.png", out_dir / f"{name}.pdf"]
    fig.savefig(paths[0], dpi=dpi, bbox_inches="tight")
    fig.savefig(paths[1], bbox_inches="tight")
    plt.close(fig)
    return paths


def color_for(name: str, i: int) -> str:
    return METHOD_COLORS.get(name, CYCLE[i % len(CYCLE)])


def binned(phase: np.ndarray, y: np.ndarray, n_bins: int = 50) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and SD of ``y`` in ``n_bins`` bins of the true phase (0-1); bin centres in %."""
    ok = np.isfinite(phase) & np.isfinite(y)
    idx = np.minimum((phase[ok] * n_bins).astype(int), n_bins - 1)
    cnt = np.bincount(idx, minlength=n_bins).astype(float)
    s1 = np.bincount(idx, y[ok], minlength=n_bins)
    s2 = np.bincount(idx, y[ok] ** 2, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s1 / cnt
        sd = np.sqrt(np.maximum(s2 / cnt - mean**2, 0.0))
    centres = (np.arange(n_bins) + 0.5) / n_bins * 100
    return centres, mean, sd


def unwrapped_phase(traces: pd.DataFrame, col: str) -> np.ndarray:
    """Estimate expressed as truth + circular error (so 0.99 vs a true 0.01 plots at -0.01)."""
    st = traces["s_true"].to_numpy(float)
    return st + circular_error(traces[col].to_numpy(float), st)


def pick_subject(traces: pd.DataFrame, subject: str | None) -> str:
    subjects = sorted(traces.loc[np.isfinite(traces["s_true"]), "subject"].unique())
    if not subjects:
        raise ValueError("no scored samples in the traces")
    if subject in (None, "auto", "last"):
        return subjects[-1]
    if str(subject) not in subjects:
        raise ValueError(f"subject {subject!r} not in the traces (have {subjects})")
    return str(subject)


def curves_figure(methods: list[tuple[str, str, pd.DataFrame]], modes: list[str], subject: str | None,
                  out_dir: Path, name: str) -> list[Path]:
    """Rows = modes, columns = gait phase / knee / ankle; mean ± SD over the cycle per method.

    ``methods``: (estimator entry, label, traces). Truth in blue, as in the paper's Fig. 5.
    """
    first = methods[0][2]
    subj = pick_subject(first, subject)
    have = [m for m in modes if (first["mode"] == m).any()]
    if not have:
        raise ValueError(f"none of the modes {modes} is in the traces")
    joints = [j for j in ("knee", "ankle") if f"{j}_deg" in first and np.isfinite(first[f"{j}_deg"]).any()]
    ncol = 1 + len(joints)
    fig, axes = plt.subplots(len(have), ncol, figsize=(3.3 * ncol, 2.1 * len(have) + 0.6), squeeze=False, sharex=True)
    for r, mode in enumerate(have):
        for i, (est, label, tr) in enumerate(methods):
            sel = tr[(tr["subject"] == subj) & (tr["mode"] == mode)]
            st = sel["s_true"].to_numpy(float)
            c = color_for(est, i)
            if i == 0:  # truth
                x, mu, sd = binned(st, st * 100)
                _band(axes[r, 0], x, mu, sd, TRUE_COLOR, "actual", ls="-")
                for k, j in enumerate(joints):
                    x, mu, sd = binned(st, sel[f"{j}_deg"].to_numpy(float))
                    _band(axes[r, 1 + k], x, mu, sd, TRUE_COLOR, "actual", ls="-")
            x, mu, sd = binned(st, unwrapped_phase(sel, "s_tilde") * 100)
            _band(axes[r, 0], x, mu, sd, c, label)
            for k, j in enumerate(joints):
                x, mu, sd = binned(st, sel[f"{j}_desired_deg"].to_numpy(float))
                _band(axes[r, 1 + k], x, mu, sd, c, label)
        axes[r, 0].set_ylabel(f"{mode}\ngait phase s̃ (%)")
        for k, j in enumerate(joints):
            axes[r, 1 + k].set_ylabel(f"{j} angle (deg)")
    for c in range(ncol):
        axes[-1, c].set_xlabel("true gait phase (% of cycle)")
        axes[0, c].set_title(["gait phase", *[f"{j} angle (desired vs actual)" for j in joints]][c])
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.5 / fig.get_figheight()))
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.5 / fig.get_figheight()))
    fig.suptitle(f"subject {subj}: mean ± SD over cycles (actual in blue)", y=1.0 + 0.05 / fig.get_figheight())
    return save(fig, out_dir, name)


def _band(ax, x, mu, sd, color, label, ls="--"):
    ax.plot(x, mu, color=color, lw=1.4, ls=ls, label=label)
    ax.fill_between(x, mu - sd, mu + sd, color=color, alpha=0.18, lw=0)
    ax.grid(alpha=0.3)


def model_figure(traces: pd.DataFrame, models: dict, modes: list[str], out_dir: Path, name: str,
                 n_cycles: int = 3) -> list[Path]:
    """Per mode: thigh mean ± SD with the three stages shaded and the fitted piecewise model
    (left); ŝ and s̃ against the true phase over a few cycles (right)."""
    fitted = _fitted_models(models)
    have = [m for m in modes if m in fitted and (traces["mode"] == m).any()]
    if not have:
        raise ValueError(f"no fitted piecewise model for modes {modes} (have {sorted(fitted)})")
    fig, axes = plt.subplots(len(have), 2, figsize=(10, 2.5 * len(have) + 0.4), squeeze=False)
    for r, mode in enumerate(have):
        pm = fitted[mode]
        sel = traces[traces["mode"] == mode]
        st = sel["s_true"].to_numpy(float)
        ax = axes[r, 0]
        bounds = [(0.0, pm.s_stance_end, "stance"), (pm.s_stance_end, pm.s_swing_end, "swing")]
        if pm.retraction is not None:
            bounds.append((pm.s_swing_end, 1.0, "retraction"))
        for (a, b, lab), col in zip(bounds, STAGE_COLORS):
            ax.axvspan(a * 100, b * 100, color=col, lw=0)
            lab = lab if b - a > 0.12 else lab[:2] + "."
            ax.text((a + b) / 2 * 100, 0.97, lab, transform=ax.get_xaxis_transform(), ha="center", va="top", fontsize=8)
        x, mu, sd = binned(st, sel["thigh_deg"].to_numpy(float), 100)
        ax.fill_between(x, mu - sd, mu + sd, color="0.5", alpha=0.25, lw=0, label="measured ± SD")
        ax.plot(x, mu, color="0.25", lw=1.2, label="measured mean")
        s = np.linspace(0, 1, 301)
        ax.plot(s * 100, pm.thigh_curve(s), color="tab:red", lw=1.6, ls="--", label="fitted piecewise model")
        ax.set_ylabel(f"{mode}\nthigh angle (deg)")
        ax.set_xlim(0, 100)
        ax.grid(alpha=0.3)
        if r == 0:
            ax.legend(loc="lower left", fontsize=7)
            ax.set_title("thigh angle and the piecewise monotonic model")
        _example_cycles(axes[r, 1], traces, mode, n_cycles)
        if r == 0:
            axes[r, 1].set_title(f"ŝ and s̃ against the true phase ({n_cycles} cycles)")
            axes[r, 1].legend(loc="upper left", fontsize=7, ncol=3)
    axes[-1, 0].set_xlabel("true gait phase (% of cycle)")
    axes[-1, 1].set_xlabel("time (s)")
    fig.tight_layout()
    return save(fig, out_dir, name)


def _example_cycles(ax, traces: pd.DataFrame, mode: str, n_cycles: int) -> None:
    """ŝ, s̃ and s over the first ``n_cycles`` consecutive cycles of ``mode`` in the trial with the
    most samples of it (other samples masked, so no line bridges a gap)."""
    scored = traces[(traces["mode"] == mode) & np.isfinite(traces["s_true"])]
    if scored.empty:
        return
    subj, trial = scored.groupby(["subject", "trial"]).size().idxmax()
    one = traces[(traces["subject"] == subj) & (traces["trial"] == trial)]
    if "side" in one:
        one = one[one["side"] == one.loc[one["mode"] == mode, "side"].iloc[0]]
    keep = (one["mode"] == mode).to_numpy() & np.isfinite(one["s_true"].to_numpy(float))
    st = np.where(keep, one["s_true"].to_numpy(float), np.nan)
    starts = np.flatnonzero(keep & ~(np.r_[np.nan, st[:-1]] < st))
    a = starts[0]
    b = starts[n_cycles] if len(starts) > n_cycles else len(st)
    t = one["time_s"].to_numpy(float)[a:b]
    mask = lambda col: np.where(keep, one[col].to_numpy(float), np.nan)[a:b] * 100  # noqa: E731
    ax.plot(t, st[a:b] * 100, color="k", ls="-.", lw=1.2, label="true s")
    ax.plot(t, mask("s_hat"), color="tab:red", ls="--", lw=1.1, label="estimated ŝ")
    ax.plot(t, mask("s_tilde"), color="tab:purple", lw=1.3, label="smoothed s̃")
    ax.set_ylabel("gait phase (%)")
    ax.set_ylim(-5, 105)
    ax.grid(alpha=0.3)


def _fitted_models(models: dict | None) -> dict:
    """mode -> PiecewiseModel from a job's ``models`` ({fold: {"estimator": est, ...}})."""
    out = {}
    for fold in (models or {}).values():
        est = fold.get("estimator") if isinstance(fold, dict) else None
        for k, m in (getattr(est, "models_", None) or {}).items():
            if hasattr(m, "thigh_curve"):
                out.setdefault(k, m)
    return out


def ablation_figure(per_mode: pd.DataFrame, per_bin: dict[str, pd.DataFrame], out_dir: Path, name: str,
                    metric_label: str = "s̃ RMSE (% of cycle)", reference: pd.Series | None = None) -> list[Path]:
    """Left: RMSE per mode for each variant (bars, paper Table II as black ticks); right: RMSE
    per true-phase bin, pooled over modes (``per_bin``: rows of phase_bins for ``all``)."""
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(11, 3.8), width_ratios=[1.6, 1])
    labels = list(per_mode.columns)
    x = np.arange(len(per_mode.index))
    w = 0.8 / max(len(labels), 1)
    for i, lab in enumerate(labels):
        a0.bar(x + (i - (len(labels) - 1) / 2) * w, per_mode[lab].to_numpy(float), w, label=lab, color=CYCLE[i % 8])
    if reference is not None:
        a0.hlines(reference.reindex(per_mode.index).to_numpy(float), x - 0.42, x + 0.42, colors="k", lw=1.5,
                  label="paper Table II")
    a0.set_xticks(x, per_mode.index, rotation=45, ha="right")
    a0.set_ylabel(metric_label)
    a0.set_title("per locomotion mode")
    a0.grid(axis="y", alpha=0.3)
    a0.legend()
    for i, (lab, d) in enumerate(per_bin.items()):
        a1.plot((d["lo_pct"] + d["hi_pct"]) / 2, d["RMSE"], "o-", color=CYCLE[i % 8], label=lab, ms=3.5)
    a1.set_xlabel("true gait phase (% of cycle)")
    a1.set_ylabel(metric_label)
    a1.set_title("per phase bin (all modes)")
    a1.set_xlim(0, 100)
    a1.grid(alpha=0.3)
    a1.legend()
    fig.tight_layout()
    return save(fig, out_dir, name)


def realtime_figure(traces: pd.DataFrame, out_dir: Path, name: str, n_cycles: int = 6, subject=None,
                    mode: str | None = None) -> list[Path]:
    """Closed loop over ``n_cycles`` cycles of ``mode``: thigh; true vs smoothed phase; knee/ankle
    desired vs the plant's measured (prosthesis) angle and the recorded human angle."""
    subj = pick_subject(traces, subject)
    tr = traces[traces["subject"] == subj]
    scored = tr[np.isfinite(tr["s_true"]) & ((tr["mode"] == mode) if mode else True)]
    if scored.empty:
        scored = tr[np.isfinite(tr["s_true"])]
    trial = scored["trial"].value_counts().index[0]  # the trial with most scored samples of the mode
    tr = tr[tr["trial"] == trial]
    st = tr["s_true"].to_numpy(float)
    in_mode = np.isfinite(st) & ((tr["mode"] == mode).to_numpy() if mode else True)
    t = tr["time_s"].to_numpy(float)
    starts = np.flatnonzero(in_mode & ~(np.r_[np.nan, st[:-1]] < st))
    a = starts[0] if len(starts) else 0
    b = starts[min(n_cycles, len(starts) - 1)] if len(starts) > 1 else len(t)
    w = slice(a, b)
    joints = [j for j in ("knee", "ankle") if f"{j}_desired_deg" in tr and np.isfinite(tr[f"{j}_desired_deg"].to_numpy(float)[w]).any()]
    fig, axes = plt.subplots(2 + len(joints), 1, figsize=(10, 1.9 * (2 + len(joints)) + 0.3), sharex=True)
    axes[0].plot(t[w], tr["thigh_deg"].to_numpy(float)[w], color="0.2")
    axes[0].set_ylabel("thigh (deg)")
    axes[0].set_title(f"closed loop, subject {subj} / trial {trial}" + (f" ({mode})" if mode else ""))
    axes[1].plot(t[w], st[w] * 100, "k-.", label="true s")
    axes[1].plot(t[w], tr["s_tilde"].to_numpy(float)[w] * 100, color="tab:purple", label="smoothed s̃ (device)")
    axes[1].set_ylabel("gait phase (%)")
    axes[1].legend(loc="upper left", ncol=2)
    joint_panels(axes[2:], tr, t, w, joints, loc="upper left", ncol=3)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return save(fig, out_dir, name)


def realtime_mode_figure(traces: pd.DataFrame, out_dir: Path, name: str, mode: str, n_cycles: int = 4, subject=None,
                         title: str = "") -> list[Path]:
    """Paper Fig. 7 analogue for one mode: the first ``n_cycles`` consecutive strides of ``mode``
    (shaded) in the trial of the subject (default: the last one recorded in the mode) with the most
    of them, half a stride of context either side. Panels: thigh; true s, the device's s̃ (and the
    batch s̃ when the job streamed) with the recorded (black) and detected (red) heel strikes;
    knee / ankle desired vs simulated prosthesis vs recorded human, where the data have them."""
    st_all = traces["s_true"].to_numpy(float)
    in_mode_all = np.isfinite(st_all) & (traces["mode"] == mode).to_numpy()
    if not in_mode_all.any():
        raise ValueError(f"mode {mode!r} has no scored samples in the traces")
    subjects = [str(x) for x in traces.loc[in_mode_all, "subject"].unique()]
    subj = sorted(subjects)[-1] if subject in (None, "auto", "last") else str(subject)
    sel = in_mode_all & (traces["subject"] == subj).to_numpy()
    trial = traces.loc[sel, "trial"].value_counts().index[0]
    tr = traces[(traces["subject"] == subj).to_numpy() & (traces["trial"] == trial).to_numpy()]
    if "side" in tr and tr["side"].nunique() > 1:  # one leg
        tr = tr[(tr["side"] == tr.loc[(tr["mode"] == mode).to_numpy(), "side"].iloc[0]).to_numpy()]
    t = tr["time_s"].to_numpy(float)
    st = tr["s_true"].to_numpy(float)
    in_mode = np.isfinite(st) & (tr["mode"] == mode).to_numpy()
    starts = np.flatnonzero(in_mode & ~(np.r_[np.nan, st[:-1]] < st))  # first sample of each stride of the mode
    runs = [starts[0]]
    for k in starts[1:]:  # consecutive strides only (no gap of other samples between them)
        if len(runs) == n_cycles or not in_mode[runs[-1]:k].all():
            break
        runs.append(k)
    a = int(runs[0])
    last = int(runs[-1])
    b = last + int(np.argmin(in_mode[last:])) if not in_mode[last:].all() else len(t)  # end of the mode's run
    later = starts[starts > last]
    if len(later) and later[0] < b:  # the next stride of the mode starts first: the last shown one ends there
        b = int(later[0])
    stride = max((t[b - 1] - t[a]) / len(runs), 0.2)
    w = (t >= t[a] - 0.5 * stride) & (t <= t[b - 1] + 0.5 * stride)
    joints = [j for j in ("knee", "ankle") if f"{j}_desired_deg" in tr and np.isfinite(tr[f"{j}_desired_deg"].to_numpy(float)[w]).any()]
    fig, axes = plt.subplots(2 + len(joints), 1, figsize=(8, 1.8 * (2 + len(joints)) + 0.4), sharex=True, squeeze=False)
    axes = axes[:, 0]
    for ax in axes:
        ax.axvspan(t[a], t[b - 1], color="#f2f2f2", lw=0)
    axes[0].plot(t[w], tr["thigh_deg"].to_numpy(float)[w], color="0.2")
    axes[0].set_ylabel("thigh (deg)")
    axes[0].set_title(f"{title + ': ' if title else ''}{mode}, subject {subj} / trial {trial} ({len(runs)} stride{'s' if len(runs) > 1 else ''} shaded)")
    ax = axes[1]
    ax.plot(t[w], st[w] * 100, "k-.", lw=1.1, label="true s")
    ax.plot(t[w], tr["s_tilde"].to_numpy(float)[w] * 100, color="tab:purple", lw=1.3, label="s̃ (device)" if "s_tilde_batch" in tr else "s̃")
    if "s_tilde_batch" in tr:
        ax.plot(t[w], tr["s_tilde_batch"].to_numpy(float)[w] * 100, color="tab:orange", lw=0.9, ls="--", label="s̃ batch")
    rec_hs = np.flatnonzero(np.isfinite(st) & ~(np.r_[np.nan, st[:-1]] < st) & w)
    ax.plot(t[rec_hs], np.full(len(rec_hs), -8.0), "k^", ms=5, label="recorded heel strike")
    det_col = "heel_strike_rt" if "heel_strike_rt" in tr else "heel_strike_detected" if "heel_strike_detected" in tr else None
    if det_col is not None:
        det = np.flatnonzero(tr[det_col].to_numpy(bool) & w)
        ax.plot(t[det], np.full(len(det), 108.0), "rv", ms=5, label="detected heel strike")
    ax.set_ylabel("gait phase (%)")
    ax.set_ylim(-14, 114)
    ax.legend(loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, frameon=False)
    joint_panels(axes[2:], tr, t, w, joints, loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7, frameon=False)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return save(fig, out_dir, name, dpi=110)


def joint_panels(axes, tr: pd.DataFrame, t: np.ndarray, w: np.ndarray, joints, **legend) -> None:
    """One panel per joint: its desired angle and what the plant made of it, over ``t[w]``."""
    for ax, j in zip(axes, joints):
        ax.plot(t[w], tr[f"{j}_desired_deg"].to_numpy(float)[w], color="tab:red", ls="--", label=f"desired {j}")
        for col, style, lab in plant_columns(tr, j):
            ax.plot(t[w], tr[col].to_numpy(float)[w], label=lab, **style)
        ax.set_ylabel(f"{j} (deg)")
        ax.legend(**legend)


def plant_columns(traces: pd.DataFrame, joint: str) -> list[tuple[str, dict, str]]:
    """(column, style, label) of the measured ``joint`` angles: the plant's (``knee_sim_deg``, ...)
    and the recorded human's (``knee_deg``)."""
    cols = []
    for c in traces.columns:
        if c.startswith(f"{joint}_") and c.endswith("_deg") and c not in (f"{joint}_desired_deg", f"{joint}_deg"):
            if np.isfinite(traces[c].to_numpy(float)).any():
                lab = f"prosthesis {joint} (simulated)" if c == f"{joint}_sim_deg" else c
                cols.append((c, {"color": "tab:blue", "lw": 1.3}, lab))
    if f"{joint}_deg" in traces and np.isfinite(traces[f"{joint}_deg"].to_numpy(float)).any():
        cols.append((f"{joint}_deg", {"color": "0.55", "lw": 1.0}, f"human {joint} (recorded)"))
    return cols


def bars_figure(table: pd.DataFrame, out_dir: Path, name: str, ylabel: str, title: str,
                reference: pd.Series | None = None, reference_label: str = "paper") -> list[Path]:
    """Grouped bars: index = modes, columns = jobs; ``reference`` (e.g. the paper) as black ticks."""
    fig, ax = plt.subplots(figsize=(min(15.0, 4.5 + 0.8 * len(table.index)), 4.0))
    n = len(table.columns)
    w = 0.85 / max(n, 1)
    x = np.arange(len(table.index))
    for i, c in enumerate(table.columns):
        ax.bar(x + (i - (n - 1) / 2) * w, table[c].to_numpy(float), w, label=c, color=CYCLE[i % 8])
    if reference is not None:
        ref = reference.reindex(table.index).to_numpy(float)
        ax.hlines(ref, x - 0.45, x + 0.45, colors="k", lw=1.6, label=reference_label)
    ax.set_xticks(x, table.index, rotation=45, ha="right")
    ax.set_xlim(-0.6, len(x) - 0.4)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7.5, ncol=1, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    fig.tight_layout()
    return save(fig, out_dir, name)


def paired_bars_figure(ours: pd.DataFrame, paper: pd.DataFrame, out_dir: Path, name: str, ylabel: str, title: str,
                       colors: dict | None = None) -> list[Path]:
    """Grouped bars per mode (index): for each method (column) gaitexp solid, the paper's value
    beside it hatched in the same colour (NaN = no bar)."""
    fig, ax = plt.subplots(figsize=(min(15.0, 4.5 + 1.1 * len(ours.index)), 4.0))
    cols = list(ours.columns)
    n = 2 * len(cols)
    w = 0.85 / max(n, 1)
    x = np.arange(len(ours.index))
    for i, c in enumerate(cols):
        col = (colors or {}).get(c, CYCLE[i % len(CYCLE)])
        off = (2 * i - (n - 1) / 2) * w
        ax.bar(x + off, ours[c].to_numpy(float), w, color=col, label=f"{c} (gaitexp)")
        if c in paper:
            ax.bar(x + off + w, paper[c].reindex(ours.index).to_numpy(float), w, facecolor="white", edgecolor=col,
                   hatch="///", lw=0.8, label=f"{c} (paper)")
    ax.set_xticks(x, ours.index, rotation=0)
    ax.set_xlim(-0.6, len(x) - 0.4)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    fig.tight_layout()
    return save(fig, out_dir, name)
