"""estimator=piecewise_online: batch == streaming, bounded memory, fallback, adaptation."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.estimators.piecewise_online import (
    DEFAULT_PRIOR_PATH,
    F_PHIMIN,
    OnlinePrior,
    PiecewiseOnlineEstimator,
)
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.trials.profiles import build_profiles
from gaitexp.trials.trial import Trial

RATE_HZ = 100.0
#: stage key points (phase, thigh deg) of two synthetic "terrains": level-walk-like, descent-like
SHAPES = {
    "LW": [(0.0, 20.0), (0.5, -18.0), (0.84, 27.0), (1.0, 20.0)],
    "SD": [(0.0, 16.0), (0.37, 9.0), (0.77, 33.0), (1.0, 16.0)],
}


def stride_curve(mode: str, s: np.ndarray) -> np.ndarray:
    """Cosine-eased piecewise curve through the mode's key points (monotonic between them)."""
    pts = SHAPES[mode]
    out = np.empty_like(s)
    for (s0, y0), (s1, y1) in zip(pts[:-1], pts[1:]):
        sel = (s >= s0) & (s <= s1)
        u = (s[sel] - s0) / (s1 - s0)
        out[sel] = y0 + (y1 - y0) * 0.5 * (1 - np.cos(np.pi * u))
    return out


def synthetic_trial(modes: list[str], subject="S1", trial="t1", duration_s=1.1, noise_deg=0.3, seed=0, drop_hs=()) -> Trial:
    """Strides of the given modes in sequence; ``drop_hs`` removes heel strikes (missed events)."""
    rng = np.random.default_rng(seed)
    t_parts, x_parts, m_parts, hs = [], [], [], []
    t0 = 0.0
    for i, mode in enumerate(modes):
        dur = duration_s * (1 + 0.03 * rng.standard_normal())
        n = int(round(dur * RATE_HZ))
        s = np.arange(n) / n
        t_parts.append(t0 + s * dur)
        x_parts.append(stride_curve(mode, s) + noise_deg * rng.standard_normal(n))
        m_parts.append(np.full(n, mode, dtype=object))
        hs.append(sum(len(p) for p in t_parts[:-1]))
        t0 += dur
    # one closing sample at the last heel strike
    t_parts.append(np.array([t0]))
    x_parts.append(np.array([stride_curve(modes[-1], np.array([1.0]))[0]]))
    m_parts.append(np.array([modes[-1]], dtype=object))
    hs.append(sum(len(p) for p in t_parts[:-1]))
    t = np.concatenate(t_parts)
    flags = np.zeros(len(t), dtype=bool)
    keep = [h for i, h in enumerate(hs) if i not in set(drop_hs)]
    flags[keep] = True
    df = pd.DataFrame({"time_s": t, "thigh_deg": np.concatenate(x_parts), "heel_strike": flags, "mode": np.concatenate(m_parts)})
    return Trial(df, subject=subject, trial=trial, rate_hz=RATE_HZ)


def fitted(modes=("LW",) * 12, **kw) -> PiecewiseOnlineEstimator:
    tr = synthetic_trial(list(modes), seed=1)
    return PiecewiseOnlineEstimator(**kw).fit(build_profiles([(tr, cycles_from_heel_strikes(tr))]))


def stream(trials: list[Trial]):
    t = np.concatenate([tr.time_s for tr in trials])
    x = np.concatenate([tr.thigh_deg for tr in trials])
    offs = np.cumsum([0] + [len(tr) for tr in trials])
    resets = np.unique(np.concatenate([tr.heel_strike_idx + o for tr, o in zip(trials, offs[:-1])] + [offs[:-1]]))
    s_true = np.concatenate([cycles_from_heel_strikes(tr).s_true for tr in trials])
    return t, x, resets, s_true


def run_online(est, t, x, resets):
    on = est.online()
    hs = np.zeros(len(t), dtype=bool)
    hs[resets] = True
    out = np.array([on.update(a, b, c) for a, b, c in zip(t.tolist(), x.tolist(), hs.tolist())])
    return out[:, 0], out[:, 1].astype(int), on


def test_batch_equals_streaming_through_switch_gap_nan_and_missed_heel_strike():
    est = fitted()
    a = synthetic_trial(["LW"] * 5 + ["SD"] * 5 + ["LW"] * 4, seed=2, drop_hs=[7])  # one missed heel strike
    b = synthetic_trial(["SD"] * 4 + ["LW"] * 3, trial="t2", seed=3)  # second recording: time restarts
    t, x, resets, _ = stream([a, b])
    x[300:303] = np.nan
    batch = est.estimate(t, x, resets)
    s_on, st_on, _ = run_online(est, t, x, resets)
    both = np.isfinite(batch.s_hat)
    assert np.array_equal(both, np.isfinite(s_on))
    assert np.max(np.abs(batch.s_hat[both] - s_on[both])) < 1e-9
    assert np.array_equal(batch.stage, st_on)


def test_streaming_memory_is_bounded():
    est = fitted()
    t, x, resets, _ = stream([synthetic_trial(["LW", "SD", "LW", "LW"] * 60, seed=4)])
    on = est.online()
    hs = np.zeros(len(t), dtype=bool)
    hs[resets] = True

    def footprint():
        sizes = {}
        for obj in (on, on.cal):
            for k, v in vars(obj).items():
                sizes[(id(obj), k)] = v.nbytes if isinstance(v, np.ndarray) else len(v) if isinstance(v, (list, tuple, dict)) else 0
        return sizes

    marks = {}
    for i, (a, b, c) in enumerate(zip(t, x, hs)):
        on.update(a, b, c)
        if i in (len(t) // 20, len(t) - 1):
            marks[i] = (footprint(), on.state_nbytes())
    first, last = marks.values()
    assert first == last
    assert on.cal.count == len(on.cal.ring)  # the ring is full and did not grow


def test_implausible_stride_falls_back_to_prior():
    est = fitted()
    tr = synthetic_trial(["SD"] * 8, seed=5, drop_hs=[4])  # stride 3 spans two strides (2.2 s)
    t, x, resets, _ = stream([tr])
    rows = est.estimate(t, x, resets).extra["stride_rows"]
    learned = est.estimate(t, x, resets).extra["learned"]
    prior_row = est.calibrator().prior_row
    # segments: 0..7 strides (one is the long one), index 0 starts the recording
    long_seg = int(np.argmax(np.diff(np.append(resets, len(t)))))
    assert not learned[long_seg]
    assert np.allclose(rows[long_seg + 1], prior_row)  # the stride after the implausible one uses the prior
    assert not np.allclose(rows[long_seg], prior_row)  # before it the calibration had adapted to SD
    assert rows[long_seg, F_PHIMIN] > prior_row[F_PHIMIN] + 10
    hold = fitted(on_implausible="hold").estimate(t, x, resets).extra["stride_rows"]
    assert np.allclose(hold[long_seg + 1], hold[long_seg])


def per_stride_rmse(s_hat, s_true, resets, n):
    ends = np.append(resets[1:], n)
    out = []
    for a, e in zip(resets, ends):
        ok = np.isfinite(s_true[a:e])
        out.append(np.sqrt(np.mean((s_hat[a:e][ok] - s_true[a:e][ok]) ** 2)) if ok.sum() > 10 else np.nan)
    return np.array(out)


def test_adapts_after_a_mode_switch_without_labels():
    train = synthetic_trial(["LW"] * 12, seed=1)  # prior: level walking only
    profiles = build_profiles([(train, cycles_from_heel_strikes(train))])
    fast = PiecewiseOnlineEstimator(prior_weight=0.0, n_strides=2, decay=0.5).fit(profiles)
    default = PiecewiseOnlineEstimator().fit(profiles)  # shrinks towards the prior: adapts less far
    fixed = PiecewiseSigmoidEstimator(model_by="global").fit(profiles)
    tr = synthetic_trial(["LW"] * 4 + ["SD"] * 8, seed=6)
    t, x, resets, s_true = stream([tr])
    err = {k: per_stride_rmse(e.estimate(t, x, resets).s_hat, s_true, resets, len(t)) for k, e in
           (("fast", fast), ("default", default), ("fixed", fixed))}  # fmt: skip
    first_sd = 4
    assert err["fast"][first_sd] > 3 * err["fast"][first_sd + 2]  # prior on the first SD stride, adapted after 2
    assert np.nanmax(err["fast"][first_sd + 2 :]) < 0.05
    assert np.nanmax(err["default"][first_sd + 3 :]) < err["default"][first_sd]
    assert np.nanmean(err["default"][first_sd + 2 :]) < 0.3 * np.nanmean(err["fixed"][first_sd + 2 :])


def test_default_prior_ships_and_loads():
    prior = OnlinePrior.load(DEFAULT_PRIOR_PATH)
    assert len(prior.features) == 7 and len(prior.shapes) == 3
    est = PiecewiseOnlineEstimator(prior="default").fit(None)
    t, x, resets, s_true = stream([synthetic_trial(["LW"] * 6, seed=7)])
    s_hat = est.estimate(t, x, resets).s_hat
    ok = np.isfinite(s_true)
    assert np.sqrt(np.mean((s_hat[ok] - s_true[ok]) ** 2)) < 0.1


def test_rejects_mode_labels():
    with pytest.raises(ValueError, match="model_by"):
        PiecewiseOnlineEstimator(model_by="mode")
