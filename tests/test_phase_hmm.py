"""estimator=phase_hmm: the forward filter locks onto the phase from the thigh alone, wraps at the
heel strikes, ignores the reported ones, follows the mode label; batch == streaming. Its wraps as the
device's heel strikes (plant.heel_strike_from=phase: gaitexp.streaming.PhaseWrap)."""
import math

import numpy as np
import pytest

from gaitexp.estimators.phase_hmm import PhaseHmmEstimator, cycle_velocity_deg_s
from gaitexp.estimators.time_based import TimeBasedEstimator
from gaitexp.smoothers.none import NoSmoother
from gaitexp.streaming import PhaseTracker, PhaseWrap
from gaitexp.trials.profiles import ModeProfile

GRID = np.linspace(0, 1, 101)


def thigh(s, amp=20.0):
    return 5.0 + amp * np.cos(2 * np.pi * s) + 4.0 * np.sin(4 * np.pi * s)


def profile(mode, T=1.0, amp=20.0, n=12, seed=0):
    rng = np.random.default_rng(seed)
    curves = thigh(GRID[None, :], amp) + rng.normal(0, 1.0, (n, 1))  # per-cycle offsets
    return ModeProfile(mode=mode, phase=GRID, curves={"thigh_deg": curves}, duration_s=rng.uniform(0.95, 1.05, n) * T)


def fitted(**kw):
    return PhaseHmmEstimator(**kw).fit({"*": profile("*"), "LW": profile("LW"), "SD": profile("SD", 0.8, 30.0, seed=1)})


def walk(T=1.1, amp=20.0, seconds=40.0, seed=3):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, 0.005)
    s = (t / T) % 1.0
    return t, s, thigh(s, amp) + rng.normal(0, 0.5, len(t))


def circ_rmse(a, b):
    d = (a - b + 0.5) % 1.0 - 0.5
    return float(np.sqrt(np.nanmean(d**2)))


def test_velocity_of_a_cosine_cycle():
    s = GRID[None, :]
    # a 0.04 s window on a 2 s cycle is two grid steps back: the difference is exact on the grid
    v = cycle_velocity_deg_s(20.0 * np.cos(2 * np.pi * s), GRID, np.array([2.0]), 0.04)
    k = GRID[:-1]
    assert v[0] == pytest.approx(20.0 * (np.cos(2 * np.pi * k) - np.cos(2 * np.pi * (k - 0.02))) / 0.04, abs=1e-9)


def test_locks_onto_a_slower_walker_and_wraps_at_the_heel_strikes():
    t, s, x = walk(T=1.1)  # 10 % slower than the training strides
    r = fitted().estimate(t, x, np.zeros(0, dtype=np.int64), np.full(len(t), "LW", dtype=object))
    late = t > 5.0
    assert circ_rmse(r.s_hat[late], s[late]) < 0.02
    wraps = np.flatnonzero(np.diff(r.s_hat) < -0.5) + 1
    true = np.flatnonzero(np.diff(s) < -0.5) + 1
    true = true[t[true] > 5.0]
    nearest = np.abs(t[wraps][None, :] - t[true][:, None]).min(axis=1)
    assert np.all(nearest < 0.03)  # every heel strike has a wrap within 30 ms


def test_reported_heel_strikes_change_nothing():
    t, s, x = walk(seconds=10.0)
    est = fitted()
    a = est.estimate(t, x, np.zeros(0, dtype=np.int64)).s_hat
    b = est.estimate(t, x, np.arange(0, len(t), 97)).s_hat
    assert np.array_equal(a, b)


def test_the_label_picks_the_model():
    t, s, x = walk(T=0.8, amp=30.0, seconds=20.0)  # walks like the SD model
    est = fitted()
    late = t > 5.0
    sd = est.estimate(t, x, np.zeros(0, dtype=np.int64), np.full(len(t), "SD", dtype=object)).s_hat
    lw = est.estimate(t, x, np.zeros(0, dtype=np.int64), np.full(len(t), "LW", dtype=object)).s_hat
    assert circ_rmse(sd[late], s[late]) < circ_rmse(lw[late], s[late])
    glob = PhaseHmmEstimator(model_by="global").fit({"*": profile("*"), "SD": profile("SD", 0.8, 30.0, seed=1)})
    assert np.array_equal(glob.estimate(t, x, np.zeros(0, dtype=np.int64), np.full(len(t), "SD", dtype=object)).s_hat,
                          glob.estimate(t, x, np.zeros(0, dtype=np.int64)).s_hat)


def test_batch_equals_streaming_with_gaps_breaks_and_mode_changes():
    rng = np.random.default_rng(4)
    t = np.cumsum(rng.uniform(0.004, 0.012, 3000))
    t[1500:] -= t[1500] - 0.003  # the clock restarts: a new recording
    t[2200:] += 1.0  # a gap longer than max_gap_s: another one
    s = (t % 1.05) / 1.05
    x = thigh(s) + rng.normal(0, 0.5, len(t))
    x[[40, 41, 1000, 1500, 2600]] = np.nan
    modes = np.where((np.arange(len(t)) // 400) % 2 == 0, "LW", "SD").astype(object)
    modes[100:150] = "stand"  # no model of its own: the global one
    est = fitted()
    batch = est.estimate(t, x, np.zeros(0, dtype=np.int64), modes).s_hat
    online = est.online(modes[0])
    stream = np.array([online.update(t[i], x[i], False, modes[i])[0] for i in range(len(t))])
    assert np.array_equal(np.isnan(batch), np.isnan(x)) and np.array_equal(np.isnan(stream), np.isnan(x))
    np.testing.assert_array_equal(batch, stream)


def test_a_break_forgets_the_walker():
    t, s, x = walk(seconds=8.0)
    est = fitted()
    t2 = np.concatenate([t, t[-1] + 2.0 + t])  # the same walk again after a 2 s gap
    out = est.estimate(t2, np.concatenate([x, x]), np.zeros(0, dtype=np.int64)).s_hat
    np.testing.assert_allclose(out[len(t):], out[: len(t)], rtol=0, atol=1e-9)  # dt rounds differently later on


def test_bad_settings_and_thin_training_data_are_named():
    with pytest.raises(ValueError, match="likelihood_weight"):
        PhaseHmmEstimator(likelihood_weight=0.0)
    with pytest.raises(ValueError, match="rate_levels"):
        PhaseHmmEstimator(rate_levels=(1.0, -0.5))
    est = PhaseHmmEstimator().fit({"*": profile("*"), "RA": profile("RA", n=1)})  # RA: too thin, the global model
    assert est.modes_on_global_ == ["RA"] and est.model_key("RA") == "*"
    with pytest.raises(ValueError, match="fewer than 2 with a complete thigh_deg curve"):
        PhaseHmmEstimator().fit({"*": profile("*", n=1)})


# heel strikes where the phase wraps ------------------------------------------------------------
def fired(phases, times=None, max_gap_s=0.5):
    w = PhaseWrap(max_gap_s)
    times = np.arange(len(phases)) * 0.01 if times is None else times
    return [i for i, (t, s) in enumerate(zip(times, phases)) if w.update(float(t), float(s))]


def test_one_heel_strike_per_forward_wrap_at_the_wrap_sample():
    s = (np.arange(0, 400) / 100.0) % 1.0  # four cycles of 100 samples
    assert fired(s) == [100, 200, 300]  # the first cycle arms it


def test_dither_across_the_wrap_reports_one_and_backwards_none():
    s = [0.3, 0.5, 0.8, 0.98, 0.01, 0.99, 0.02, 0.97, 0.03, 0.1]
    assert fired(s) == [4]  # disarmed until the phase is back in mid-stride
    assert fired([0.5, 0.3, 0.1, 0.02, 0.98, 0.9, 0.7, 0.5]) == []  # a phase running backwards over the wrap


def test_a_break_or_a_nan_phase_disarms():
    s = [0.5, 0.9, 0.1]
    assert fired(s, times=[0.0, 0.01, 0.02]) == [2]
    assert fired(s, times=[0.0, 0.01, 0.8]) == []  # gap > max_gap_s: the estimator restarted
    assert fired([0.5, math.nan, 0.9, 0.1]) == []


def tracker(**kw):
    sm = NoSmoother().fit({"*": profile("*"), "LW": profile("LW"), "SD": profile("SD", 0.8, 30.0, seed=1)})
    return PhaseTracker(fitted(), sm, None, heel_strikes_from_phase=True, **kw)


def test_tracker_reports_a_heel_strike_near_every_true_one_and_restarts_the_rate_there():
    t, s, x = walk(T=1.1)
    tr = tracker()
    out = [tr.update(float(t[i]), float(x[i]), heel_strike=(i % 50 == 0), mode="LW") for i in range(len(t))]
    hs = np.flatnonzero([p.heel_strike for p in out])
    assert hs[0] == 0  # the tracker's forced start
    true = np.flatnonzero(np.diff(s) < -0.5) + 1
    true = true[t[true] > 5.0]
    det = hs[t[hs] > 4.95]
    assert len(det) == len(true) and np.all(np.abs(t[det] - t[true]) < 0.03)  # the reported flags are not read
    rate = np.array([p.rate_per_s for p in out])
    assert np.all(rate[det] == tr.sm.smoother.prior_rate("LW"))  # the smoother restarts at the wrap
    assert rate[t > 5.0].min() > -20.0  # no -1/dt (-200 /s) spike where s_hat drops from 1 to 0


def test_only_a_self_timed_estimator_places_heel_strikes():
    est = TimeBasedEstimator().fit({"*": profile("*")})
    with pytest.raises(ValueError, match="estimator=time_based restarts its phase at heel strikes"):
        PhaseTracker(est, NoSmoother().fit({"*": profile("*")}), None, heel_strikes_from_phase=True)


def test_realtime_hmm_job_reports_the_wraps_against_the_recorded_heel_strikes():
    import gaitexp

    r = gaitexp.run(["+experiment=realtime_hmm", "tracking=none", "figures.enabled=false"])
    m = r.metrics
    pooled = m[(m["mode"] == "all") & (m["subject"] == "all") & (m["signal"] == "heel_strike")].set_index("metric")["value"]
    assert pooled["n_recorded"] > 50 and pooled["matched_pct"] > 90 and pooled["false_pct"] < 10
    assert r.summary["heel_strikes"]["detections"].startswith("streamed, where the phase wraps")
    hs = r.traces["heel_strike_rt"].to_numpy(bool)
    assert 0.5 * pooled["n_recorded"] < hs.sum() < 2 * pooled["n_recorded"]


def test_heel_strikes_from_phase_need_a_self_timed_estimator_in_a_job():
    import gaitexp

    with pytest.raises(ValueError, match="plant.heel_strike_from=phase: estimator=piecewise_sigmoid restarts"):
        gaitexp.run(["+experiment=realtime_hmm", "estimator=piecewise_sigmoid", "tracking=none", "figures.enabled=false"])
