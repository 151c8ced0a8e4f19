"""Compiled batch loops (piecewise_kernel, kalman_kernel) == the streaming twins / Python references."""
import numpy as np
import pytest

from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.estimators.time_based import StrideHistory, predicted_durations
from gaitexp.trials.profiles import ModeProfile
from gaitexp.smoothers.kalman import KalmanSmoother
from gaitexp.smoothers.kalman_adaptive import AdaptiveKalmanSmoother

GRID = np.linspace(0, 1, 101)


def lw_thigh(s, amp=1.0):
    s = np.asarray(s, float)
    return amp * np.where(s < 0.55, 22 - 37 * np.sin(np.pi / 2 * s / 0.55) ** 2,
                          np.where(s < 0.86, -15 + 43 * np.sin(np.pi / 2 * (s - 0.55) / 0.31) ** 2,
                                   28 - 6 * np.sin(np.pi / 2 * (s - 0.86) / 0.14) ** 2))


def profiles():
    rng = np.random.default_rng(1)
    out = {}
    for mode, amp, dur in (("LW", 1.0, 1.1), ("SA", 1.3, 1.3), ("*", 1.1, 1.2)):
        curves = np.vstack([lw_thigh(GRID, amp) + rng.normal(0, 1.0, len(GRID)) for _ in range(6)])
        out[mode] = ModeProfile(mode=mode, phase=GRID, curves={"thigh_deg": curves}, duration_s=rng.normal(dur, 0.05, 6))
    return out


def stream(seed=0, n_cyc=40, rate_hz=100.0):
    """Mixed-mode stream with NaN runs, a time gap (recording break), a missed and an extra heel strike."""
    rng = np.random.default_rng(seed)
    dur = rng.normal(1.15, 0.08, n_cyc)
    modes = rng.choice(["LW", "SA", "RD"], n_cyc)  # RD has no model: global fallback
    t_parts, x_parts, lab_parts, hs = [], [], [], []
    t0 = 0.0
    for k in range(n_cyc):
        n = int(dur[k] * rate_hz)
        tk = t0 + np.arange(n) / rate_hz
        hs.append(sum(len(p) for p in t_parts))
        t_parts.append(tk)
        x_parts.append(lw_thigh(np.arange(n) / n, 1.3 if modes[k] == "SA" else 1.0) + rng.normal(0, 0.4, n))
        lab_parts.append(np.full(n, modes[k], dtype=object))
        t0 = tk[-1] + 1 / rate_hz + (0.8 if k == 20 else 0.0)  # one gap > max_gap_s
    t, x, labels = np.concatenate(t_parts), np.concatenate(x_parts), np.concatenate(lab_parts)
    x[150:154] = np.nan
    x[900] = np.nan
    resets = np.array(sorted(set(hs) - {hs[7]} | {hs[12] + 40}))  # a missed and an extra heel strike
    return t, x, labels, resets


def run_online(twin_of, t, x, labels, resets):
    hs = np.zeros(len(t), dtype=bool)
    hs[resets] = True
    on = twin_of.online(labels[0])
    return np.array([on.update(float(t[i]), float(x[i]), bool(hs[i]), labels[i]) for i in range(len(t))])


@pytest.mark.parametrize("retraction", [True, False])
def test_piecewise_kernel_equals_streaming(retraction):
    est = PiecewiseSigmoidEstimator(retraction=retraction).fit(profiles())
    t, x, labels, resets = stream()
    b = est.estimate(t, x, resets, labels)
    on = run_online(est, t, x, labels, resets)
    np.testing.assert_allclose(b.s_hat, on[:, 0], atol=1e-12, rtol=0)
    assert np.array_equal(b.stage, on[:, 1].astype(np.int8))
    assert np.isnan(b.s_hat[150:154]).all() and set(np.unique(b.stage)) == ({0, 1, 2} if retraction else {0, 1})


def test_kalman_kernel_equals_streaming():
    est = PiecewiseSigmoidEstimator().fit(profiles())
    sm = KalmanSmoother().fit(profiles())
    t, x, labels, resets = stream(seed=2)
    s_hat = est.estimate(t, x, resets, labels).s_hat
    b = sm.smooth(t, s_hat, resets, labels)
    on = run_online(sm, t, s_hat, labels, resets)
    np.testing.assert_allclose(b.s_tilde, on[:, 0], atol=1e-12, rtol=0)
    np.testing.assert_allclose(b.rate_per_s, on[:, 1], atol=1e-12, rtol=0)


@pytest.mark.parametrize("kw", [
    {},
    {"gate": 1.5, "rate_gate": 2.0, "sigma_t": 0.05, "sigma_t_per_phase": 0.1, "monotone": False},
    {"noise_model": "profile", "n_strides": 1, "normalise_by_mode": False},
    {"n_strides": 0, "model_by": "global"},
])  # fmt: skip
def test_adaptive_kernel_equals_streaming(kw):
    est = PiecewiseSigmoidEstimator().fit(profiles())
    sm = AdaptiveKalmanSmoother(**kw).fit(profiles())
    t, x, labels, resets = stream(seed=4)
    s_hat = est.estimate(t, x, resets, labels).s_hat
    b = sm.smooth(t, s_hat, resets, labels)
    on = run_online(sm, t, s_hat, labels, resets)
    np.testing.assert_allclose(b.s_tilde, on[:, 0], atol=1e-12, rtol=0)
    np.testing.assert_allclose(b.rate_per_s, on[:, 1], atol=1e-12, rtol=0)


@pytest.mark.parametrize("n_strides,normalise", [(8, True), (3, False), (1, True), (0, True)])
def test_stride_predictions_equal_python_history(n_strides, normalise):
    sm = AdaptiveKalmanSmoother(n_strides=n_strides, normalise_by_mode=normalise).fit(profiles())
    t, _, labels, resets = stream(seed=5)
    priors = {k: 1.0 / r for k, r in sm.prior_rate_per_s_.items()}
    hist = StrideHistory(priors, n_strides, normalise, sm.min_ratio, sm.max_ratio)
    want = predicted_durations(t, resets, labels, hist, sm.max_gap_s)[1]
    got = sm.predicted(t, resets, labels)
    assert len(got) == len(want) == 40
    np.testing.assert_array_equal(got, want)


TWO_LANE_SMOOTHERS = {  # name -> (smoother, stream seed)
    "kalman_adaptive": (lambda: AdaptiveKalmanSmoother(gate=1.5, noise_model="profile"), 6),
    "kalman": (KalmanSmoother, 9),
}


@pytest.mark.parametrize("smoother,n", [("kalman_adaptive", n) for n in (1, 2, 3, 57, 150, 260, 400)]
                         + [("kalman", n) for n in (1, 2, 57, 150, 260, 400)])
def test_two_lanes_equal_streaming_on_short_streams(smoother, n):
    """The interleaved lanes of ``adaptive_loop`` / ``kalman_loop`` (split at the segment start
    nearest n/2, the longer lane's rest alone) on streams of one sample, one, two and several segments."""
    make, seed = TWO_LANE_SMOOTHERS[smoother]
    est = PiecewiseSigmoidEstimator().fit(profiles())
    sm = make().fit(profiles())
    t, x, labels, resets = stream(seed=seed)
    t, x, labels = t[:n], x[:n], labels[:n]
    resets = resets[resets < n]
    s_hat = est.estimate(t, x, resets, labels).s_hat
    b = sm.smooth(t, s_hat, resets, labels)
    on = run_online(sm, t, s_hat, labels, resets)
    np.testing.assert_allclose(b.s_tilde, on[:, 0], atol=1e-12, rtol=0)
    np.testing.assert_allclose(b.rate_per_s, on[:, 1], atol=1e-12, rtol=0)


def test_segments_with_breaks_equal_numpy_reference():
    from gaitexp.trials.recording import segments_with_breaks, stream_breaks

    rng = np.random.default_rng(7)
    for _ in range(200):
        n = int(rng.integers(0, 300))
        steps = rng.choice([0.01, 0.0, -0.02, 0.9, np.nan], n, p=[0.85, 0.04, 0.04, 0.04, 0.03])
        t = np.cumsum(steps)
        r = rng.integers(-3, n + 3, int(rng.integers(0, 20)))  # unsorted, duplicates, out of range
        brk = stream_breaks(t, 0.5)
        rr = r[(r > 0) & (r < n)]
        want = np.unique(np.concatenate([np.zeros(min(n, 1), dtype=np.int64), rr, np.flatnonzero(brk)])).astype(np.int64)
        starts, seg_break = segments_with_breaks(t, r, 0.5)
        assert starts.dtype == np.int64 and seg_break.dtype == bool
        np.testing.assert_array_equal(starts, want)
        np.testing.assert_array_equal(seg_break, brk[want])


def test_segment_model_codes_equal_per_segment_lookup():
    """Label -> model key per segment (runs of equal labels looked up once) == one lookup per segment."""
    from gaitexp.trials.recording import per_label

    rng = np.random.default_rng(8)
    est = PiecewiseSigmoidEstimator().fit(profiles())
    pool = np.array(["LW", "SA", "RD", None, np.nan, "*"], dtype=object)
    for k in range(60):
        n = int(rng.integers(0, 120))
        labels = (np.array(rng.choice(["LW", "SA", "XX"], n)) if k % 3 == 0 else
                  np.repeat(pool[rng.integers(0, len(pool), 12)], 10)[:n] if k % 3 == 1 else
                  pool[rng.integers(0, len(pool), n)])
        starts = np.unique(np.concatenate([[0], rng.integers(0, max(n, 1), 15)])) if n else np.zeros(0, np.int64)
        want = [est.model_key(m) for m in labels[starts]]
        assert est.segment_models(labels, starts) == want
        codes, names = est.segment_model_codes(labels, starts)
        assert names == list(dict.fromkeys(want)) and [names[c] for c in codes] == want
        got = per_label(labels[starts], len(starts), lambda m: float(len(str(m))), float)
        np.testing.assert_array_equal(got, [float(len(str(m))) for m in labels[starts]])
