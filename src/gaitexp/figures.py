"""Job figures (PNG): phase estimate vs truth over a few cycles."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def phase_vs_truth(traces: pd.DataFrame, path: Path, n_cycles: int = 6, dpi: int = 110) -> Path:
    """Thigh angle, s_true, s_hat and s_tilde over the first ``n_cycles`` scored cycles of one trial."""
    scored = traces[np.isfinite(traces["s_true"])]
    first = scored.iloc[0] if len(scored) else traces.iloc[0]
    tr = traces[(traces["trial"] == first["trial"]) & (traces["subject"] == first["subject"])]
    if "side" in traces:
        tr = tr[tr["side"] == first.get("side", tr["side"].iloc[0])]
    t = tr["time_s"].to_numpy()
    st = tr["s_true"].to_numpy()
    starts = np.flatnonzero(np.isfinite(st) & (np.r_[np.inf, np.diff(st)] < 0) | (np.isfinite(st) & ~np.isfinite(np.r_[np.nan, st[:-1]])))
    t0 = t[starts[0]] if len(starts) else t[0]
    t1 = t[starts[min(n_cycles, len(starts) - 1)]] if len(starts) > 1 else t[-1]
    win = (t >= t0) & (t <= t1)
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True, height_ratios=[1, 1.4])
    ax0.plot(t[win], tr["thigh_deg"].to_numpy()[win], color="0.2", lw=1.2)
    ax0.set_ylabel("thigh angle (deg)")
    ax0.set_title(f"{first['subject']} / {first['trial']}: phase estimate vs truth")
    ax1.plot(t[win], st[win], "k-", lw=1.5, label="true s")
    ax1.plot(t[win], tr["s_hat"].to_numpy()[win], color="tab:red", lw=0.9, alpha=0.8, label="estimated ŝ")
    ax1.plot(t[win], tr["s_tilde"].to_numpy()[win], color="tab:purple", lw=1.3, label="smoothed s̃")
    ax1.set_ylabel("gait phase (0-1)")
    ax1.set_xlabel("time (s)")
    ax1.set_ylim(-0.05, 1.05)
    ax1.legend(loc="upper left", ncol=3, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
