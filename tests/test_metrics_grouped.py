"""compute_metrics (one grouped pass) equals the per-group masks it replaced, row for row."""
import numpy as np
import pandas as pd

from gaitexp.evaluation.metrics import (
    ALL, CIRCULAR_METRICS, CURRENT_SIGNALS, METRICS, MIN_SAMPLES, PHASE_SIGNALS, circular_stats, compute_metrics,
    error_stats, signal_pairs,
)


def reference_metrics(traces: pd.DataFrame) -> pd.DataFrame:
    """The straightforward definition: one boolean mask per (mode, subject) group."""
    pairs = signal_pairs(traces)
    modes = traces["mode"].to_numpy(dtype=object)
    subjects = traces["subject"].to_numpy(dtype=object)
    groups = [(ALL, ALL, np.ones(len(traces), dtype=bool))]
    for m in pd.unique(modes):
        sel_m = modes == m
        groups.append((m, ALL, sel_m))
        groups += [(m, s, sel_m & (subjects == s)) for s in pd.unique(subjects[sel_m])]
    groups += [(ALL, s, subjects == s) for s in pd.unique(subjects)]
    rows = []
    for sig, (est, ref, scale) in pairs.items():
        for mode, subj, sel in groups:
            st = error_stats(est[sel] * scale, ref[sel] * scale)
            if st is None:
                continue
            rows += [(mode, subj, sig, k, st[k]) for k in METRICS]
            if sig in PHASE_SIGNALS:
                circ = circular_stats(est[sel], ref[sel])
                rows += [(mode, subj, sig, k, circ[k] * scale) for k in CIRCULAR_METRICS]
    scored = np.isfinite(traces["s_true"].to_numpy(dtype=float))
    for sig in (c for c in CURRENT_SIGNALS if c in traces):
        cur = np.abs(traces[sig].to_numpy(dtype=float))
        for mode, subj, sel in groups:
            v = cur[sel & scored & np.isfinite(cur)]
            if len(v) >= MIN_SAMPLES:
                rows += [(mode, subj, sig, "peak", v.max()), (mode, subj, sig, "RMS", np.sqrt(np.mean(v * v)))]
    return pd.DataFrame(rows, columns=["mode", "subject", "signal", "metric", "value"])


def random_traces(seed: int = 0, n: int = 4000) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    # runs of samples per (subject, mode), like trials; one tiny group (2 samples) gets no row
    mode = np.repeat(rng.choice(["LW", "SA", "RD-LW"], n // 100), 100).astype(object)
    subject = np.repeat(rng.choice(["AB02", "AB01", "X"], n // 200), 200).astype(object)
    mode[:2], subject[:2] = "tiny", "solo"
    s_true = rng.random(n)
    s_true[rng.random(n) < 0.1] = np.nan
    s_hat = np.clip(s_true + rng.normal(0, 0.05, n), 0, 1)
    s_hat[rng.random(n) < 0.05] = np.nan
    knee = rng.normal(30, 20, n)
    return pd.DataFrame({
        "mode": mode, "subject": subject, "s_true": s_true, "s_hat": s_hat, "s_tilde": (s_true + 0.97) % 1.0,
        "knee_deg": knee, "knee_desired_deg": knee + rng.normal(1, 3, n),
        "ankle_deg": np.full(n, 5.0), "ankle_desired_deg": rng.normal(5, 1, n),  # constant reference: r = 0
        "knee_current_a": rng.normal(0, 2, n),
    })  # fmt: skip


def test_grouped_pass_equals_per_group_masks():
    tr = random_traces()
    got, want = compute_metrics(tr), reference_metrics(tr)
    assert len(got) == len(want) > 100
    assert (got[["mode", "subject", "signal", "metric"]].to_numpy() == want[["mode", "subject", "signal", "metric"]].to_numpy()).all()
    np.testing.assert_allclose(got["value"].to_numpy(), want["value"].to_numpy(dtype=float), rtol=1e-10, atol=1e-10)
    assert not ((got["mode"] == "tiny") & (got["subject"] == "solo")).any()  # < MIN_SAMPLES: no row
    r_ankle = got[(got["signal"] == "ankle") & (got["metric"] == "r")]["value"]
    assert (r_ankle == 0.0).all()


def test_grouped_pass_on_categorical_labels():
    tr = random_traces(seed=3)
    cat = tr.assign(mode=tr["mode"].astype("category"), subject=tr["subject"].astype("category"))
    pd.testing.assert_frame_equal(compute_metrics(cat), compute_metrics(tr))


def test_compiled_grouped_sums_equal_numpy_bincount_bit_for_bit():
    """The compiled sums add every sample to its cell in the order np.bincount (per chunk, then
    into the totals) and np.add.at (straight into the totals) did: the same floats, exactly."""
    from gaitexp.evaluation.grouped_sums import centred_sums, pair_sums, phase_bin_sums
    from gaitexp.evaluation.metrics import circular_error

    rng = np.random.default_rng(7)
    n, n_cells, chunk, scale = 10_007, 9, 1_000, 100.0
    est, ref = rng.random(n), rng.random(n)
    est[rng.random(n) < 0.05], ref[rng.random(n) < 0.05] = np.nan, np.inf
    cell = rng.integers(0, n_cells - 1, n).astype(np.int32)  # the last cell stays empty
    keep = rng.random(n) < 0.9  # e.g. where s_true is finite
    ok_all = np.isfinite(est) & np.isfinite(ref) & keep
    chunks = [(cell[a : a + chunk][ok], est[a : a + chunk][ok], ref[a : a + chunk][ok])
              for a in range(0, n, chunk) for ok in [ok_all[a : a + chunk]]]  # fmt: skip
    ref_n, ref_se, ref_sr = np.zeros(n_cells), np.zeros(n_cells), np.zeros(n_cells)
    for c, e, r in chunks:
        ref_n += np.bincount(c, minlength=n_cells)
        ref_se += np.bincount(c, e * scale, n_cells)
        ref_sr += np.bincount(c, r * scale, n_cells)
    got_n, got_se, got_sr, got_c1, got_c2 = pair_sums(est, ref, keep, cell, n_cells, scale, chunk, True)
    assert (got_n == ref_n).all() and (got_se == ref_se).all() and (got_sr == ref_sr).all()
    with np.errstate(invalid="ignore", divide="ignore"):
        me, mr = ref_se / ref_n, ref_sr / ref_n
    expect = [np.zeros(n_cells) for _ in range(5)]
    for c, e, r in chunks:
        e, r = e * scale, r * scale
        ec, rc, d = e - me[c], r - mr[c], e - r
        for acc, w in zip(expect, (ec * ec, rc * rc, ec * rc, d, d * d)):
            acc += np.bincount(c, w, n_cells)
    for got, want in zip(centred_sums(est, ref, keep, cell, me, mr, scale, chunk), expect):
        assert (got == want).all()
    circ = [np.zeros(n_cells) for _ in range(3)]
    for c, e, r in chunks:
        dv = circular_error(e, r)
        for acc, w in zip(circ, (np.ones(len(c)), dv, dv * dv)):
            acc += np.bincount(c, w, n_cells)
    for got, want in zip((got_n, got_c1, got_c2), circ):
        assert (got == want).all()
    assert not pair_sums(est, ref, keep, cell, n_cells, scale, chunk, False)[3].any()
    n_bins, modes = 20, rng.integers(0, 3, n)
    size = n_bins * 4
    want_n, want = np.zeros(size, dtype=np.int64), [np.zeros(size) for _ in range(4)]
    finite = np.isfinite(est) & np.isfinite(ref)
    e, r, m_code = est[finite], ref[finite], modes[finite]
    b = np.clip((r * n_bins).astype(int), 0, n_bins - 1)
    d, dc = (e - r) * 100.0, circular_error(e, r) * 100.0
    for cells in (b, b + n_bins * (m_code + 1)):
        want_n += np.bincount(cells, minlength=size)
        for acc, w in zip(want, (d, d * d, dc, dc * dc)):
            np.add.at(acc, cells, w)
    got_n, got = phase_bin_sums(est, ref, modes, n_bins, size)
    assert (got_n == want_n).all() and all((g == w).all() for g, w in zip(got, want))
