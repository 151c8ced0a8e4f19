"""Adaptation speed: per-stride phase error around each mode change, from job traces.

Usage::

    python benchmarks/adaptation_speed.py online=RUN_DIR global=RUN_DIR oracle=RUN_DIR \
        [--signal s_hat s_tilde] [--out docs/img/adaptation_speed.png]

``RUN_DIR`` is a job's output folder (its ``traces.parquet``), e.g. of
``gaitexp dataset=tidy dataset.root=../shared/data/real evaluation=continuous ...``.

Strides are the scored cycles of each recording (runs of increasing ``s_true``), in order.
A *change* is a stride whose label differs from the previous stride's; the strides after it
are counted k = 0 (the change stride, e.g. ``LW-SA``), 1, 2, ... while the terrain stays the
same (the run ends at the next change). The *terrain* of the run is the label of stride 1
(e.g. SA after LW-SA, LW after SA-LW). For every terrain and estimator the per-stride RMSE
(% of the stride) is averaged over runs at each k; the **steady level** is that estimator's
mean error on strides of the terrain at k >= ``--steady-k`` (default 3; for terrains whose
runs are shorter, at the largest k reached by at least 20 runs). *Strides to steady* is the
first k whose mean error is within ``--tol`` (default 10 %) of the steady level.
Writes the figure and a Markdown table next to it.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve()
K_MAX = 6


def stride_errors(traces: pd.DataFrame, signal: str) -> pd.DataFrame:
    """One row per scored stride: recording, order, label, RMSE (%)."""
    tr = traces[["subject", "trial", "side", "mode", "s_true", signal]].copy() if "side" in traces else traces[["subject", "trial", "mode", "s_true", signal]].copy()
    key = tr["subject"].astype(str) + "/" + tr["trial"].astype(str) + ("/" + tr["side"].astype(str) if "side" in tr else "")
    s = tr["s_true"].to_numpy(dtype=float)
    fin = np.isfinite(s)
    new = fin & ~(np.roll(fin, 1) & (s >= np.roll(s, 1)))  # a stride starts where s_true restarts
    new[0] = fin[0]
    sid = np.cumsum(new)
    df = pd.DataFrame({"rec": key, "sid": sid, "mode": tr["mode"].astype(str), "e2": (tr[signal] - tr["s_true"]) ** 2})[fin]
    g = df.groupby("sid", sort=True).agg(rec=("rec", "first"), mode=("mode", "first"), mse=("e2", "mean"), n=("e2", "size"))
    g = g[g["n"] > 10]
    g["rmse"] = 100 * np.sqrt(g["mse"])
    return g.reset_index()


def landing(label: str) -> str | None:
    """Terrain a stride lands on: the label itself for steady strides, ``LW-SA`` -> SA."""
    part = label.split("-")[-1]
    return part if part in ("LW", "RA", "RD", "SA", "SD") else None


def runs_after_changes(st: pd.DataFrame) -> pd.DataFrame:
    """Label each stride with (terrain, k): k strides after the last mode change of its recording."""
    ks, ters = [], []
    for _, g in st.groupby("rec", sort=False):
        prev, k, terrain = None, None, None
        for m in g["mode"]:
            if prev is None:
                k, terrain = None, None
            elif m == prev or (k == 0 and m == terrain and m != prev and "-" in prev):
                k = None if k is None else k + 1  # same terrain (incl. LW-SA -> SA)
            else:
                k, terrain = 0, landing(m)  # a change
            ks.append(k)
            ters.append(terrain)
            prev = m
    res = st.copy()
    res["k"] = pd.array(ks, dtype="Int64")
    res["terrain"] = ters
    return res.dropna(subset=["k", "terrain"])


def to_markdown(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join("" if pd.isna(v) else str(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


def summarise(per: dict[str, pd.DataFrame], steady_k: int, tol: float) -> pd.DataFrame:
    rows = []
    for name, df in per.items():
        for terrain, g in df.groupby("terrain"):
            curve = g[g["k"] <= K_MAX].groupby("k")["rmse"].agg(["mean", "size"])
            counts = g.groupby("k").size()
            k_ok = [k for k in counts.index if counts[k] >= 20]
            k_level = steady_k if max(k_ok, default=0) >= steady_k else max(k_ok, default=0)
            level = float(g[g["k"] >= k_level]["rmse"].mean())
            within = [int(k) for k, v in curve["mean"].items() if v <= (1 + tol) * level]
            rows.append({
                "estimator": name, "terrain": terrain, "n_runs": int(counts.get(0, 0)),
                **{f"k={int(k)}": round(float(v), 2) for k, v in curve["mean"].items()},
                "steady_level": round(level, 2), "steady_from_k": k_level,
                "strides_to_steady": within[0] if within else np.nan,
            })
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+", help="name=RUN_DIR")
    ap.add_argument("--signal", nargs="+", default=["s_hat", "s_tilde"])
    ap.add_argument("--steady-k", type=int, default=3)
    ap.add_argument("--tol", type=float, default=0.10)
    ap.add_argument("--out", type=Path, default=HERE.parents[1] / "docs" / "img" / "adaptation_speed.png")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = dict(r.split("=", 1) for r in args.runs)
    traces = {n: pd.read_parquet(Path(d) / "traces.parquet") for n, d in runs.items()}
    terrains = ["LW", "RA", "RD", "SA", "SD"]
    fig, axes = plt.subplots(len(args.signal), len(terrains), figsize=(3.2 * len(terrains), 3.0 * len(args.signal)), squeeze=False, sharey="row")
    tables = []
    for r, sig in enumerate(args.signal):
        per = {n: runs_after_changes(stride_errors(tr, sig)) for n, tr in traces.items()}
        tab = summarise(per, args.steady_k, args.tol)
        tab.insert(0, "signal", sig)
        tables.append(tab)
        for c, ter in enumerate(terrains):
            ax = axes[r, c]
            for n, df in per.items():
                g = df[(df["terrain"] == ter) & (df["k"] <= K_MAX)].groupby("k")["rmse"].mean()
                ax.plot(g.index, g.values, "o-", label=n, ms=3)
            ax.set_title(f"into {ter} ({sig})", fontsize=9)
            ax.set_xlabel("strides since the mode change (0 = change stride)", fontsize=7)
            if c == 0:
                ax.set_ylabel(f"per-stride {sig} RMSE (%)")
            ax.grid(alpha=0.3)
            ax.xaxis.set_major_locator(plt.MaxNLocator(integer=True))
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    table = pd.concat(tables, ignore_index=True)
    md = args.out.with_suffix(".md")
    md.write_text(to_markdown(table) + "\n")
    print(table.to_string(index=False))
    print(f"wrote {args.out} and {md}")


if __name__ == "__main__":
    main()
