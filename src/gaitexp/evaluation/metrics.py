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

from ..trials.label_columns import run_starts

PHASE_SIGNALS = ("s_hat", "s_tilde")
JOINT_SIGNALS = {"knee": ("knee_desired_deg", "knee_deg"), "ankle": ("ankle_desired_deg", "ankle_deg")}
METRICS = ("ME", "RMSE", "r")
CLOSED_LOOP_SIGNALS = {
    f"{j}_sim_vs_{tag}": (f"{j}_sim_deg", ref)
    for j in ("knee", "ankle")
    for tag, ref in (("desired", f"{j}_desired_deg"), ("ref", f"{j}_deg"))
}
CURRENT_SIGNALS = ("knee_current_a", "ankle_current_a")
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


def iter_signal_pairs(traces: pd.DataFrame, masked: bool = True):
    """(signal, (estimate, reference, scale)) for every signal the traces can score, one at a
    time (a joint's masked estimate exists only while it is scored). ``masked=False``: the
    joint and closed-loop estimates as recorded, for a caller that keeps only the samples
    with a finite ``s_true`` itself (no masked copy)."""
    s_true = traces["s_true"].to_numpy(dtype=float)
    for sig in PHASE_SIGNALS:
        if sig in traces:
            yield sig, (traces[sig].to_numpy(dtype=float), s_true, 100.0)
    for sig, (des, act) in (*JOINT_SIGNALS.items(), *CLOSED_LOOP_SIGNALS.items()):
        if des in traces and act in traces:
            d = traces[des].to_numpy(dtype=float)
            yield sig, (np.where(np.isfinite(s_true), d, np.nan) if masked else d, traces[act].to_numpy(dtype=float), 1.0)


def signal_pairs(traces: pd.DataFrame) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """signal -> (estimate, reference, scale) for every signal the traces can score."""
    return dict(iter_signal_pairs(traces))


def codes_by_appearance(labels) -> tuple[np.ndarray, np.ndarray, list]:
    """``pd.factorize(labels)`` as (raw codes, remap, names): label i is ``names[remap[raw[i]]]``,
    codes in order of first appearance. A categorical without missing values keeps its own
    integer codes (no hashing of every sample, no recoded copy)."""
    cat = labels.array if isinstance(labels, pd.Series) else labels
    if isinstance(cat, pd.Categorical) and len(cat):
        c = cat.codes
        if c.min() >= 0:
            heads = c[run_starts(c)]
            present, first = np.unique(heads, return_index=True)
            order = present[np.argsort(first, kind="stable")]
            remap = np.full(len(cat.categories), -1, dtype=np.int64)
            remap[order] = np.arange(len(order))
            return c, remap, list(cat.categories[order])
    codes, names = pd.factorize(labels, use_na_sentinel=False)  # a missing label is a label of its own
    return codes, np.arange(len(names), dtype=np.int64), list(names)


def _group_cells(modes, subjects):
    """Cell code per sample (one cell per mode x subject) and the groups as cell sets.

    Groups, in the row order of the table: pooled ``(all, all)``; per mode (order of first
    appearance) ``(mode, all)`` then ``(mode, subject)`` for each subject recorded in that
    mode; then ``(all, subject)`` per subject. Returns (cell, labels, membership) with
    membership a (n_groups, n_cells) bool matrix.
    """
    from .grouped_sums import cell_codes

    m_raw, m_remap, m_names = codes_by_appearance(modes)
    s_raw, s_remap, s_names = codes_by_appearance(subjects)
    n_s = max(len(s_names), 1)
    n_cells = len(m_names) * n_s
    cell = np.empty(len(m_raw), dtype=np.int64 if n_cells >= 2**31 else np.int32)
    cell_codes(m_raw, m_remap, s_raw, s_remap, n_s, cell)  # remap[m] * n_s + remap[s], one pass
    runs = run_starts(cell)
    present, k = np.unique(cell[runs], return_index=True)  # traces come in runs of one trial
    first = runs[k]
    order = present[np.lexsort((first, present // n_s))]  # by mode, then first appearance
    labels: list[tuple[str, str]] = [(ALL, ALL)]
    rows: list[np.ndarray] = [present]
    for mi, m in enumerate(m_names):
        cells_m = order[order // n_s == mi]
        labels.append((str(m), ALL))
        rows.append(cells_m)
        for c in cells_m:
            labels.append((str(m), str(s_names[c % n_s])))
            rows.append(np.array([c]))
    for si, s in enumerate(s_names):
        labels.append((ALL, str(s)))
        rows.append(present[present % n_s == si])
    member = np.zeros((len(rows), n_cells), dtype=bool)
    for g, cells in enumerate(rows):
        member[g, cells] = True
    return cell, labels, member


#: samples per chunk of the grouped sums (a chunk is summed from zero, then added to the totals)
CHUNK = 1 << 18


def _pair_moments(est, ref, keep, cell, n_cells, scale=1.0, circular=False):
    """Per cell over the finite pairs where ``keep``, est and ref scaled by ``scale``: (moments,
    circular sums). Moments: n, mean est, mean ref, centred sums (est, ref, cross), sum d, sum d^2
    (d = est - ref); circular sums (zeros unless ``circular``): sum and sum of squares of the
    unscaled circular error. Two passes (sums and means, then centred sums), compiled
    (``grouped_sums``)."""
    from .grouped_sums import centred_sums, pair_sums

    est, ref = np.ascontiguousarray(est, dtype=float), np.ascontiguousarray(ref, dtype=float)
    n, se, sr, s1_c, s2_c = pair_sums(est, ref, keep, cell, n_cells, float(scale), CHUNK, bool(circular))
    with np.errstate(invalid="ignore", divide="ignore"):
        me, mr = se / n, sr / n
    return (n, me, mr, *centred_sums(est, ref, keep, cell, me, mr, float(scale), CHUNK)), (s1_c, s2_c)


def _group_error_stats(moments, member):
    """ME, RMSE, r per group from cell moments (pooled variance formula); n per group."""
    n, me, mr, m2e, m2r, cer, sd, sdd = moments
    w = member.astype(float)
    ng = w @ n
    nz = np.where(n > 0, n, 0.0)
    me0, mr0 = np.where(n > 0, me, 0.0), np.where(n > 0, mr, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        gme = (w @ (nz * me0)) / ng
        gmr = (w @ (nz * mr0)) / ng
        dev_e = me0[None, :] - gme[:, None]
        dev_r = mr0[None, :] - gmr[:, None]
        g_m2e = w @ m2e + (w * nz * dev_e * dev_e).sum(axis=1)
        g_m2r = w @ m2r + (w * nz * dev_r * dev_r).sum(axis=1)
        g_cer = w @ cer + (w * nz * dev_e * dev_r).sum(axis=1)
        mean_d = (w @ sd) / ng
        rmse = np.sqrt((w @ sdd) / ng)
        corr = np.where((g_m2e > 0) & (g_m2r > 0), g_cer / np.sqrt(g_m2e * g_m2r), 0.0)
    return ng, {"ME": mean_d, "RMSE": rmse, "r": np.clip(corr, -1.0, 1.0)}


def _group_sums(values, mask, cell, n_cells, member):
    """n, sum and max of ``values[mask]`` per group."""
    c, v = cell[mask], values[mask]
    n = np.bincount(c, minlength=n_cells).astype(float)
    s2 = np.bincount(c, v * v, n_cells)
    top = np.full(n_cells, -np.inf)
    np.maximum.at(top, c, v)
    w = member.astype(float)
    gmax = np.where(member, top[None, :], -np.inf).max(axis=1) if n_cells else np.zeros(len(member))
    return w @ n, w @ s2, gmax


def compute_metrics(traces: pd.DataFrame, pairs=None) -> pd.DataFrame:
    """Long table ``mode, subject, signal, metric, value`` incl. pooled ``all`` rows.

    One grouped pass: sums per mode x subject cell (compiled, ``grouped_sums``), pooled into the
    ``all`` groups with the parallel-variance formula (two-pass accuracy, no per-group masks).
    """
    cell, labels, member = _group_cells(traces["mode"], traces["subject"])
    n_cells = member.shape[1]
    scored = np.isfinite(traces["s_true"].to_numpy(dtype=float))
    # every pair is scored where s_true is finite: the kernels skip the other samples (no masked copies)
    keep = scored if pairs is None else np.ones(len(cell), dtype=bool)
    rows = []
    for sig, (est, ref, scale) in (pairs.items() if pairs is not None else iter_signal_pairs(traces, masked=False)):
        moments, (s1, s2) = _pair_moments(est, ref, keep, cell, n_cells, scale, circular=sig in PHASE_SIGNALS)
        ng, st = _group_error_stats(moments, member)
        circ = None
        if sig in PHASE_SIGNALS:
            n_c = moments[0]  # the circular errors are of the same pairs
            w = member.astype(float)
            with np.errstate(invalid="ignore", divide="ignore"):
                n_g = w @ n_c
                circ = {"ME_circ": (w @ s1) / n_g * scale, "RMSE_circ": np.sqrt((w @ s2) / n_g) * scale}
        for g, (mode, subj) in enumerate(labels):
            if ng[g] < MIN_SAMPLES:
                continue
            for metric in METRICS:
                rows.append((mode, subj, sig, metric, float(st[metric][g])))
            if circ is not None:
                for metric in CIRCULAR_METRICS:
                    rows.append((mode, subj, sig, metric, float(circ[metric][g])))
    for sig in (c for c in CURRENT_SIGNALS if c in traces):
        cur = np.abs(traces[sig].to_numpy(dtype=float))
        n, s2, peak = _group_sums(cur, scored & np.isfinite(cur), cell, n_cells, member)
        for g, (mode, subj) in enumerate(labels):
            if n[g] >= MIN_SAMPLES:
                rows.append((mode, subj, sig, "peak", float(peak[g])))
                rows.append((mode, subj, sig, "RMS", float(np.sqrt(s2[g] / n[g]))))
    return pd.DataFrame(rows, columns=["mode", "subject", "signal", "metric", "value"])


def mlflow_metrics(metrics: pd.DataFrame) -> dict[str, float]:
    """Pooled-over-subjects rows as stable MLflow keys ``{signal}.{metric}.{mode}`` (metric lower case)."""
    pooled = metrics[metrics["subject"] == ALL]
    return {f"{r.signal}.{r.metric.lower()}.{r.mode}": float(r.value) for r in pooled.itertuples()}
