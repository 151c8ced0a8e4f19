"""Validation of generated data against normative curves and real recordings.

``stride_curves`` time-normalises every complete stride; ``validation_report`` writes per-mode
mean +- SD plots (generated vs Bovi 2011 / Camargo 2021 normative and, when present, the real
hip-exo / Xsens recordings of ``shared/data``) and a Markdown table of ROM, peak timing and
stride time. matplotlib is imported lazily (this module is imported by the schema registry).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

N_PTS = 101
CHANNELS = ("thigh_deg", "knee_deg", "ankle_deg")
PLOT_CHANNELS = CHANNELS + ("foot_acc_up_mps2",)
_BOVI = {"thigh_deg": "thigh_flex", "knee_deg": "knee_flex", "ankle_deg": "ankle_dorsi"}
_CAMARGO = {"knee_deg": "knee_flexion", "ankle_deg": "ankle_angle"}
NORMATIVE_TASK = {"LW": "LW", "SA": "SA", "SD": "SD", "LW_fast": "LW"}


def stride_curves(trials, channels=CHANNELS, n_pts: int = N_PTS) -> dict:
    """{mode: {"curves": {ch: (n, n_pts)}, "duration": (n,), "subject": (n,)}} over complete strides."""
    out: dict = {}
    grid = np.linspace(0, 1, n_pts)
    for tr in trials:
        t = tr.time_s
        hs = tr.heel_strike_idx
        modes = tr.mode
        cols = {ch: tr.column(ch) for ch in channels}
        for a, b in zip(hs[:-1], hs[1:]):
            m = str(modes[a])
            ph = (t[a : b + 1] - t[a]) / (t[b] - t[a])
            d = out.setdefault(m, {"curves": {ch: [] for ch in channels}, "duration": [], "subject": []})
            for ch, y in cols.items():
                d["curves"][ch].append(np.interp(grid, ph, y[a : b + 1]) if y is not None else np.full(n_pts, np.nan))
            d["duration"].append(t[b] - t[a])
            d["subject"].append(tr.subject)
    for d in out.values():
        d["curves"] = {ch: np.asarray(v) for ch, v in d["curves"].items()}
        d["duration"] = np.asarray(d["duration"])
        d["subject"] = np.asarray(d["subject"])
    return out


def stride_time_cv(curves: dict, mode: str) -> dict[str, float]:
    """Within-subject stride-time CV per subject for ``mode``."""
    d = curves[mode]
    return {s: float(np.std(d["duration"][d["subject"] == s]) / np.mean(d["duration"][d["subject"] == s]))
            for s in np.unique(d["subject"])}


def load_bovi(reference: str | Path) -> dict:
    """{task: {channel: (mean, sd)}} of Bovi 2011 adults; ankle shifted like the generator's tables."""
    from .distil import ANKLE_SHIFT_DEG

    path = Path(reference) / "normative" / "bovi2011_mmc3_sagittal.csv"
    d = pd.read_csv(path, comment="#")
    out = {}
    for task in ("LW", "LWxs", "LWs", "LWm", "LWl", "SA", "SD"):
        out[task] = {}
        for ch, col in _BOVI.items():
            m = d[f"adult_{task}_{col}_mean"].to_numpy(float)
            sd = d[f"adult_{task}_{col}_sd"].to_numpy(float)
            if ch == "ankle_deg":
                m = m + ANKLE_SHIFT_DEG
            out[task][ch] = (m, sd)
    return out


def load_camargo(reference: str | Path) -> dict:
    path = Path(reference) / "normative" / "camargo2021_treadmill_1p20mps.csv"
    d = pd.read_csv(path, comment="#")
    return {ch: (d[f"{c}_mean"].to_numpy(float), d[f"{c}_sd"].to_numpy(float)) for ch, c in _CAMARGO.items()}


def load_real_curves(reference: str | Path, max_files: int | None = None) -> dict:
    """Stride curves of the real recordings (``real/hipexo``, ``real/xsens``), keyed by source."""
    from ..tidy import TidyDataset

    out = {}
    for src in ("hipexo", "xsens"):
        root = Path(reference) / "real" / src
        if not root.is_dir():
            continue
        trials = TidyDataset(str(root), max_files=max_files).load()
        out[src] = stride_curves(trials, channels=("thigh_deg", "knee_deg", "foot_acc_up_mps2"))
    return out


def curve_stats(curves: np.ndarray) -> dict[str, float]:
    """ROM / max / min / argmax phase of the mean curve."""
    m = np.nanmean(curves, axis=0) if curves.ndim == 2 else curves
    if not np.isfinite(m).any():
        return {"max": np.nan, "min": np.nan, "rom": np.nan, "argmax": np.nan, "argmin": np.nan, "retraction": np.nan}
    g = np.linspace(0, 1, len(m))
    late = g >= 0.55
    return {"max": float(np.nanmax(m)), "min": float(np.nanmin(m)), "rom": float(np.nanmax(m) - np.nanmin(m)),
            "argmax": float(g[np.nanargmax(m)]), "argmin": float(g[np.nanargmin(m)]),
            # late-swing retraction of the mean curve: swing maximum minus the heel-strike value
            "retraction": float(np.nanmax(m[late]) - m[-1])}


def validation_report(trials, out_dir: str | Path, reference: str | Path | None = None) -> Path:
    """Write ``<out>/validation.md`` and ``<out>/<mode>.png``; returns the Markdown path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    gen = stride_curves(trials, channels=PLOT_CHANNELS)
    ref = Path(reference) if reference else None
    have_ref = ref is not None and (ref / "normative").is_dir()
    bovi = load_bovi(ref) if have_ref else {}
    camargo = load_camargo(ref) if have_ref else {}
    real = load_real_curves(ref) if ref is not None and (ref / "real").is_dir() else {}
    g = np.linspace(0, 1, N_PTS)
    rows = []
    order = [m for m in ("LW", "LW_slow", "LW_fast", "RA", "RD", "SA", "SD", "LW-RA", "RA-LW", "LW-RD", "RD-LW",
                         "LW-SA", "SA-LW", "LW-SD", "SD-LW") if m in gen]
    for mode in order:
        d = gen[mode]
        fig, axes = plt.subplots(1, 4, figsize=(17, 3.6))
        for ax, ch in zip(axes, PLOT_CHANNELS):
            c = d["curves"][ch]
            mu, sd = np.nanmean(c, 0), np.nanstd(c, 0)
            ax.fill_between(g * 100, mu - sd, mu + sd, color="C0", alpha=0.25)
            ax.plot(g * 100, mu, "C0", lw=2, label=f"synthetic (n={len(c)})")
            st = curve_stats(c)
            rows.append({"mode": mode, "channel": ch, "source": "synthetic", "n": len(c), **st,
                         "stride_s": float(np.median(d["duration"]))})
            task = NORMATIVE_TASK.get(mode)
            if task and task in bovi and ch in bovi[task]:
                bm, bs = bovi[task][ch]
                ax.plot(g * 100, bm, "k", lw=1.5, label="Bovi 2011 adult mean ±2SD")
                ax.plot(g * 100, bm - 2 * bs, "k:", lw=1)
                ax.plot(g * 100, bm + 2 * bs, "k:", lw=1)
                rows.append({"mode": mode, "channel": ch, "source": "bovi2011", "n": np.nan, **curve_stats(bm),
                             "stride_s": np.nan})
            if mode in ("LW", "LW_fast") and ch in camargo:
                cm, cs = camargo[ch]
                ax.plot(g * 100, cm, "C2", lw=1.2, label="Camargo 2021 1.2 m/s")
                rows.append({"mode": mode, "channel": ch, "source": "camargo2021", "n": np.nan, **curve_stats(cm),
                             "stride_s": np.nan})
            real_mode = "LW" if mode in ("LW_slow", "LW_fast") else mode
            for src, col in (("hipexo", "C3"), ("xsens", "C1")):
                rd = real.get(src, {}).get(real_mode)
                if rd is None or ch not in rd["curves"] or not np.isfinite(rd["curves"][ch]).any():
                    continue
                rc = rd["curves"][ch]
                rmu, rsd = np.nanmean(rc, 0), np.nanstd(rc, 0)
                ax.plot(g * 100, rmu, col, lw=1.2, label=f"{src} real (n={len(rc)})")
                ax.fill_between(g * 100, rmu - rsd, rmu + rsd, color=col, alpha=0.1)
                rows.append({"mode": mode, "channel": ch, "source": src, "n": len(rc), **curve_stats(rc),
                             "stride_s": float(np.median(rd["duration"]))})
            ax.set_title(f"{mode} {ch}")
            ax.set_xlabel("% gait cycle")
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out_dir / f"{mode}.png", dpi=90)
        plt.close(fig)
    table = pd.DataFrame(rows)
    if len(table):
        table.loc[table["channel"] != "thigh_deg", "retraction"] = np.nan  # thigh-only statistic
    cv_rows = []
    for mode in order:
        cvs = stride_time_cv(gen, mode)
        cv_rows.append({"mode": mode, "strides": len(gen[mode]["duration"]),
                        "stride_s_median": float(np.median(gen[mode]["duration"])),
                        "cv_pct_within_subject_median": 100 * float(np.median(list(cvs.values()))),
                        "cv_pct_min": 100 * float(min(cvs.values())), "cv_pct_max": 100 * float(max(cvs.values()))})
    md = ["# Synthetic data validation", "",
          "Mean-curve statistics per mode and channel (ROM, max, min in deg; argmax/argmin as phase; "
          "stride time median in s). Reference rows: Bovi 2011 adults (ankle shifted +23.5 deg), "
          "Camargo 2021 treadmill 1.2 m/s, real recordings of shared/data.", "",
          _md_table(table, ["mode", "channel", "source", "n", "rom", "max", "min", "argmax", "argmin", "retraction",
                          "stride_s"]),
          "", "## Stride time (generated)", "", _md_table(pd.DataFrame(cv_rows), list(cv_rows[0]) if cv_rows else [])]
    path = out_dir / "validation.md"
    path.write_text("\n".join(md) + "\n")
    table.to_csv(out_dir / "validation.csv", index=False)
    return path


def _md_table(df: pd.DataFrame, cols: list[str]) -> str:
    if df.empty:
        return "(none)"
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        cells = []
        for c in cols:
            v = r[c]
            if isinstance(v, float):
                cells.append("" if not np.isfinite(v) else (f"{v:.0f}" if c == "n" else f"{v:.1f}" if c in ("rom", "max", "min", "retraction") or c.startswith("cv_pct") else f"{v:.2f}"))
            else:
                cells.append(str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
