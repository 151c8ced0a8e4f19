"""smoother=kalman_fused: noise tables learned in fit, resets, NaN input, batch == streaming, config."""
from pathlib import Path

import numpy as np
import pytest

from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.trials.profiles import ModeProfile, build_profiles
from gaitexp.smoothers.kalman_fused import FusedKalmanSmoother, cycle_stream, estimator_error_rms

from .conftest import tracked_phase

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real"


@pytest.fixture(scope="module")
def synthetic():
    from gaitexp.datasets.synthetic import SyntheticDataset

    trials = SyntheticDataset(n_subjects=2, strides_per_mode=6, modes=["LW", "SA", "SD"], seed=5).load()
    prof = build_profiles([(t, cycles_from_heel_strikes(t)) for t in trials])
    return trials, prof


def ramp(T=1.2, n=6, rate_hz=100.0):
    t = np.arange(0, n * T, 1 / rate_hz)
    s = (t / T) % 1.0
    return t, s, np.flatnonzero(np.diff(s) < 0) + 1


def flat_profiles(T=1.0, durations=None):
    d = np.array(durations if durations is not None else [T])
    p = ModeProfile(mode="*", phase=np.linspace(0, 1, 11), curves={}, duration_s=d)
    return {"*": p, "LW": p}


def test_cycle_stream_lays_cycles_end_to_end(synthetic):
    _, prof = synthetic
    p = prof["LW"]
    t, x, phase, resets = cycle_stream(p)
    g = len(p.phase) - 1
    assert len(t) == p.n_cycles * g and list(resets[:2]) == [0, g]
    assert np.all(np.diff(t) > 0)  # strictly increasing: one continuous stream
    np.testing.assert_allclose(t[g] - t[0], p.duration_s[0])
    np.testing.assert_array_equal(x[:g], p.curves["thigh_deg"][0, :-1])


def test_fit_learns_per_mode_tables_from_the_training_cycles(synthetic):
    _, prof = synthetic
    sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator()).fit(prof)
    assert set(sm.noise_keys_) == set(prof)
    assert sm.thigh_sigma_.shape == (len(prof), 101)
    assert np.all((sm.thigh_sigma_ >= sm.sigma_thigh_min) & (sm.thigh_sigma_ <= sm.sigma_thigh_max))
    # the table is the (smoothed, scaled) RMS error of the estimator on those very cycles
    est = PiecewiseSigmoidEstimator().fit(prof)
    raw, _ = estimator_error_rms(est, prof["SD"], "SD")
    row = sm.thigh_sigma_[sm.noise_row("SD")]
    mid = slice(10, 90)
    np.testing.assert_allclose(row[mid], np.clip(sm._circular_mean(raw)[mid] * sm.thigh_noise_scale,
                                                 sm.sigma_thigh_min, sm.sigma_thigh_max))
    assert not np.allclose(sm.thigh_sigma_[sm.noise_row("LW")], row)  # mode-dependent
    for key in prof:  # stride-time noise from the training durations
        d = prof[key].duration_s
        assert sm.duration_cv_[sm.noise_row(key)] == pytest.approx(np.std(d) / np.mean(d))
    # fitted on other cycles -> other tables (nothing is learned outside fit)
    other = build_profiles([(t, cycles_from_heel_strikes(t)) for t in synthetic[0][:2]])
    sm2 = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator()).fit(other)
    assert not np.allclose(sm2.thigh_sigma_[sm2.noise_row("LW")], sm.thigh_sigma_[sm.noise_row("LW")])
    assert sm.noise_row("no-such-mode") == sm.noise_row("*")


def test_fit_without_estimator_uses_profile_slope(synthetic):
    _, prof = synthetic
    sm = FusedKalmanSmoother().fit(prof)
    assert np.all(np.isfinite(sm.thigh_sigma_)) and np.all(sm.rate_sigma_ == sm.sigma_d2)


def test_restarts_at_heel_strikes_with_history_rate():
    t, s, resets = ramp(T=1.2)
    noisy = np.clip(s + np.random.default_rng(0).normal(0, 0.05, len(s)), 0, 1)
    sm = FusedKalmanSmoother(time_noise_scale=0.5).fit(flat_profiles(T=1.0, durations=[0.9, 1.0, 1.1]))
    out = sm.smooth(t, noisy, resets)
    assert np.all(out.s_tilde[resets] < 0.05)  # phase restarts at 0
    assert np.all(out.s_tilde[resets - 1] > 0.9)
    # first stride restarts at the training prior, later ones at 1 / the measured stride
    assert out.rate_per_s[1] == pytest.approx(1.0, abs=0.05)
    assert out.rate_per_s[resets[2]] == pytest.approx(1 / 1.2, abs=1e-6)
    late = slice(resets[2], resets[3])
    assert np.sqrt(np.mean((out.s_tilde[late] - s[late]) ** 2)) < 0.02


def test_leans_on_timing_where_the_thigh_is_uninformative():
    t, s, resets = ramp(T=1.0)
    bad = np.clip(s + 0.3 * np.sin(7 * t), 0, 1)  # a biased, useless thigh phase
    prof = flat_profiles(T=1.0, durations=[0.98, 1.0, 1.02])
    trusting = FusedKalmanSmoother(sigma_thigh_min=0.02, sigma_thigh_max=0.02, gate=1e9).fit(prof)
    sceptic = FusedKalmanSmoother(sigma_thigh_min=1.0, sigma_thigh_max=1.0, gate=1e9).fit(prof)
    e_t = trusting.smooth(t, bad, resets).s_tilde - s
    e_s = sceptic.smooth(t, bad, resets).s_tilde - s
    assert np.sqrt(np.mean(e_s**2)) < 0.5 * np.sqrt(np.mean(e_t**2))


def test_nan_input_runs_on_stride_time_alone():
    t, s, resets = ramp(T=1.0)
    sm = FusedKalmanSmoother().fit(flat_profiles(T=1.0))
    out = sm.smooth(t, np.full(len(t), np.nan), resets)
    assert np.all(np.isfinite(out.s_tilde)) and np.all(np.isfinite(out.rate_per_s))
    inner = slice(resets[0], resets[-1])
    assert np.max(np.abs(out.s_tilde[inner] - s[inner])) < 0.02  # time since heel strike / 1.0 s
    gap = s.copy()
    gap[150:190] = np.nan
    assert np.all(np.isfinite(sm.smooth(t, gap, resets).s_tilde))


def test_invalid_noise_settings_are_named():
    with pytest.raises(ValueError, match="sigma_time0"):
        FusedKalmanSmoother(sigma_time0=0.0)
    with pytest.raises(ValueError, match="sigma_thigh_min"):
        FusedKalmanSmoother(sigma_thigh_min=0.5, sigma_thigh_max=0.1)


def test_batch_equals_streaming_with_labels_nan_and_breaks(synthetic):
    trials, prof = synthetic
    est = PiecewiseSigmoidEstimator().fit(prof)
    sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(), rate_noise_scale=20.0).fit(prof)
    for trial in trials[:3]:
        t, x, labels = trial.time_s, trial.thigh_deg.astype(float).copy(), trial.mode
        x[50:58] = np.nan
        resets = trial.heel_strike_idx
        b_est = est.estimate(t, x, resets, labels)
        b = sm.smooth(t, b_est.s_hat, resets, labels)
        out = tracked_phase(est, sm, t, x, resets, labels)
        np.testing.assert_allclose(out[:, 0], b.s_tilde, atol=1e-9, rtol=0)
        np.testing.assert_allclose(out[:, 1], b.rate_per_s, atol=1e-9, rtol=0)
    # a recording break (time jump) restarts the stride history in both paths
    t = np.cumsum(np.random.default_rng(1).uniform(0.004, 0.012, 1200))
    t[600:] += 2.0
    s_hat = np.clip((t % 1.1) / 1.1 + np.random.default_rng(2).normal(0, 0.05, len(t)), 0, 1)
    s_hat[100:104] = np.nan
    resets = np.union1d(np.flatnonzero(np.diff(t % 1.1) < 0) + 1, [600])
    b = sm.smooth(t, s_hat, resets)
    on = sm.online()
    hs = np.zeros(len(t), bool)
    hs[resets] = True
    st = np.array([on.update(ti, si, h) for ti, si, h in zip(t, s_hat, hs)])
    np.testing.assert_allclose(st[:, 0], b.s_tilde, atol=1e-9, rtol=0)
    np.testing.assert_allclose(st[:, 1], b.rate_per_s, atol=1e-9, rtol=0)


def test_mid_stride_anchor_is_learned_per_mode_and_batch_equals_streaming(synthetic):
    """mid_stride_anchor=thigh_min: per mode the thigh-minimum phase and the training strides' phase
    where the estimator passes it; it acts only on strides restarted from a thigh maximum, and the
    compiled batch pass equals the streaming twin (with labels, NaN and a table row per segment)."""
    trials, prof = synthetic
    est = PiecewiseSigmoidEstimator().fit(prof)
    kw = dict(thigh_estimator=PiecewiseSigmoidEstimator(), wrap=True, reset_lag=True, reset_anchor="thigh_max")
    sm = FusedKalmanSmoother(mid_stride_anchor="thigh_min", **kw).fit(prof)
    off = FusedKalmanSmoother(**kw).fit(prof)
    assert off.mid_anchor_rows() is None
    cross, phase = sm.mid_anchor_rows()
    for key in ("LW", "SA"):
        r = sm.noise_keys_.index(key)
        assert cross[r] == pytest.approx(est.models_[key].s_stance_end)  # the estimator's stance end: the thigh minimum
        assert cross[r] < phase[r] < cross[r] + 0.15  # passed just after it
    assert FusedKalmanSmoother(mid_stride_anchor="thigh_min", model_by="global", **kw).fit(prof).mid_anchor_rows() is None
    with pytest.raises(ValueError, match="mid_stride_anchor"):
        FusedKalmanSmoother(mid_stride_anchor="thigh_max")
    with pytest.raises(ValueError, match="mid_stride_anchor_gain"):
        FusedKalmanSmoother(mid_stride_anchor_gain=1.5)
    walker = FusedKalmanSmoother(mid_stride_anchor="thigh_min", mid_stride_anchor_gain=0.6, thigh_history_prior_strides=4.0,
                                 **kw).fit(prof)
    rng = np.random.default_rng(3)
    moved = 0.0
    for trial in trials[:3]:
        t, x, labels = trial.time_s, trial.thigh_deg.astype(float).copy(), trial.mode
        x[50:58] = np.nan
        resets = trial.heel_strike_idx
        # restarts 60 ms late, each from a thigh maximum seen 0.2-0.3 s before (one without: no anchor there)
        lag = np.zeros(len(t))
        since = np.full(len(t), np.nan)
        lag[resets] = 0.06
        since[resets] = rng.uniform(0.2, 0.3, len(resets))
        since[resets[1]] = np.nan
        s_hat = est.estimate(t, x, resets, labels).s_hat
        anchored = sm.smooth(t, s_hat, resets, labels, reset_lag_s=lag, reset_since_max_s=since).s_tilde
        for smoother in (sm, walker):
            b = smoother.smooth(t, s_hat, resets, labels, reset_lag_s=lag, reset_since_max_s=since)
            on = smoother.online(labels[0])
            hs = np.zeros(len(t), bool)
            hs[resets] = True
            st = np.array([on.update(t[i], s_hat[i], bool(hs[i]), labels[i], lag[i], since[i]) for i in range(len(t))])
            np.testing.assert_allclose(st[:, 0], b.s_tilde, atol=1e-9, rtol=0)
            np.testing.assert_allclose(st[:, 1], b.rate_per_s, atol=1e-9, rtol=0)
        ref = off.smooth(t, s_hat, resets, labels, reset_lag_s=lag, reset_since_max_s=since).s_tilde
        moved = max(moved, float(np.max(np.abs(anchored - ref))))
    assert moved > 1e-3  # the anchor corrected something


def test_every_stride_kalman_walker_anchor_batch_equals_streaming(synthetic):
    """The anchor of +experiment=best (recorded heel strikes): in every stride, a Kalman update with
    the training spread of the crossing phase as its variance, the phase and variance also from the
    walker's own strides; the compiled batch pass equals the streaming twin (labels, NaN, a
    recording break), and each option changes the phase."""
    trials, prof = synthetic
    est = PiecewiseSigmoidEstimator().fit(prof)
    kw = dict(thigh_estimator=PiecewiseSigmoidEstimator(), history_cv_prior_strides=4.0, thigh_history_prior_strides=8.0,
              mid_stride_anchor="thigh_min", mid_stride_anchor_every_stride=True)
    variants = {"fixed": FusedKalmanSmoother(mid_stride_anchor_gain=0.4, **kw),
                "kalman": FusedKalmanSmoother(mid_stride_anchor_kalman=True, **kw),
                "kalman_walker": FusedKalmanSmoother(mid_stride_anchor_kalman=True, mid_stride_anchor_walker_prior_strides=8.0,
                                                     **kw),
                "fixed_walker": FusedKalmanSmoother(mid_stride_anchor_gain=0.4, mid_stride_anchor_walker_prior_strides=2.0,
                                                    **kw)}
    kw.pop("mid_stride_anchor")
    variants["off"] = FusedKalmanSmoother(**kw)
    for sm in variants.values():
        sm.fit(prof)
    var = variants["kalman"].mid_anchor_var_rows()
    r = variants["kalman"].noise_keys_.index("LW")
    assert 0.0 < var[r] < 0.01 and variants["fixed"].mid_anchor_var_rows() is None
    with pytest.raises(ValueError, match="walker_prior_strides"):
        FusedKalmanSmoother(mid_stride_anchor_walker_prior_strides=-1)
    outs = {k: [] for k in variants}
    for trial in trials[:3]:
        t, x, labels = trial.time_s.copy(), trial.thigh_deg.astype(float).copy(), trial.mode
        x[50:58] = np.nan
        t[len(t) // 2:] += 3.0  # a recording break: the walker's strides are forgotten
        resets = trial.heel_strike_idx
        s_hat = est.estimate(t, x, resets, labels).s_hat
        hs = np.zeros(len(t), bool)
        hs[resets] = True
        for name, sm in variants.items():
            b = sm.smooth(t, s_hat, resets, labels)
            on = sm.online(labels[0])
            st = np.array([on.update(t[i], s_hat[i], bool(hs[i]), labels[i]) for i in range(len(t))])
            np.testing.assert_allclose(st[:, 0], b.s_tilde, atol=1e-9, rtol=0, err_msg=name)
            np.testing.assert_allclose(st[:, 1], b.rate_per_s, atol=1e-9, rtol=0, err_msg=name)
            outs[name].append(b.s_tilde)
    cat = {k: np.concatenate(v) for k, v in outs.items()}
    for a, b in (("fixed", "off"), ("kalman", "fixed"), ("kalman_walker", "kalman"), ("fixed_walker", "fixed")):
        assert np.max(np.abs(cat[a] - cat[b])) > 1e-4, (a, b)


@pytest.mark.parametrize("n_bins", [1, 5])
def test_batch_equals_streaming_with_the_walkers_thigh_error_per_phase_bin(synthetic, n_bins):
    """thigh_history_bins: the walker's thigh-error ratio per phase bin, the same in both paths."""
    trials, prof = synthetic
    est = PiecewiseSigmoidEstimator().fit(prof)
    sm = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator(), thigh_history_prior_strides=2.0,
                             history_cv_prior_strides=4.0, thigh_history_bins=n_bins, n_strides=4).fit(prof)
    off = sm.with_scales(thigh_history_prior_strides=0.0)
    moved = 0.0
    for trial in trials[:3]:
        t, x, labels = trial.time_s, trial.thigh_deg.astype(float).copy(), trial.mode
        x[50:58] = np.nan
        t = t.copy()
        t[len(t) // 2:] += 2.0  # a recording break empties the walker's history
        resets = trial.heel_strike_idx
        s_hat = est.estimate(t, x, resets, labels).s_hat
        b = sm.smooth(t, s_hat, resets, labels)
        out = tracked_phase(est, sm, t, x, resets, labels)
        np.testing.assert_allclose(out[:, 0], b.s_tilde, atol=1e-9, rtol=0)
        np.testing.assert_allclose(out[:, 1], b.rate_per_s, atol=1e-9, rtol=0)
        moved = max(moved, float(np.max(np.abs(b.s_tilde - off.smooth(t, s_hat, resets, labels).s_tilde))))
    assert moved > 1e-6  # the walker's thigh error changes the phase


def test_thigh_history_bins_ratios_per_bin_match_the_stride_ratio():
    """One bin is the whole stride's ratio; more bins split its sums by the stride-time phase."""
    from gaitexp.smoothers.kalman_fused import phase_bin

    sm = FusedKalmanSmoother(thigh_history_bins=4)
    sm.thigh_raw_ = np.full((1, 11), 0.05)
    sm.thigh_scale_ = np.ones(1)
    sm.thigh_ref_ = np.array([0.0025])
    sm.thigh_ref_bins_ = np.full((1, 4), 0.0025)
    tau = np.linspace(0.0, 0.99, 100)
    ys = tau + np.where(tau >= 0.745, 0.1, 0.0)  # the walker's thigh phase wrong in the last quarter only
    ratios = sm.stride_ratios(sm.bin_sums(ys, tau, 1.0), 1.0, 0)
    np.testing.assert_allclose(ratios[:3], 0.0, atol=1e-12)
    assert ratios[3] == pytest.approx(0.01 / 0.0025)
    assert [phase_bin(p, 4) for p in (-0.1, 0.0, 0.26, 0.99, 1.5)] == [0, 0, 1, 3, 3]
    with pytest.raises(ValueError, match="thigh_history_bins"):
        FusedKalmanSmoother(thigh_history_bins=0)


def test_config_entry_and_experiment_bundle():
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.utils import instantiate

    from gaitexp.entry.app import conf_dir
    from gaitexp.schemas import register_all

    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["smoother=kalman_fused"])
        best = compose(config_name="config", overrides=["+experiment=best"])
    GlobalHydra.instance().clear()
    sm = instantiate(cfg.smoother)
    ref = FusedKalmanSmoother()
    assert isinstance(sm, FusedKalmanSmoother) and sm.thigh_estimator is None
    for k in ("thigh_noise_scale", "time_noise_scale", "gate", "sigma_time0", "n_strides"):
        assert getattr(sm, k) == getattr(ref, k)
    assert best.smoother.thigh_estimator._target_ == best.estimator._target_
    b = instantiate(best.smoother)
    assert isinstance(b.thigh_estimator, PiecewiseSigmoidEstimator)


@pytest.mark.slow
@pytest.mark.skipif(not DATA.is_dir(), reason="needs ../shared/data/real")
def test_real_data_fit_on_two_subjects_scores_the_third():
    """Fit on AB01+AB02, score AB03: fused beats the stride-time filter pooled (measured, not asserted per mode)."""
    from gaitexp.datasets.tidy import TidyDataset
    from gaitexp.estimators.time_based import TimeBasedEstimator
    from gaitexp.smoothers.kalman_adaptive import AdaptiveKalmanSmoother

    trials = TidyDataset(str(DATA), subjects=["AB01", "AB02", "AB03"]).load()
    cyc = {id(t): cycles_from_heel_strikes(t) for t in trials}
    train = [t for t in trials if t.subject != "AB03"]
    test = [t for t in trials if t.subject == "AB03"][:20]
    prof = build_profiles([(t, cyc[id(t)]) for t in train])
    ps, tb = PiecewiseSigmoidEstimator().fit(prof), TimeBasedEstimator().fit(prof)
    fused = FusedKalmanSmoother(thigh_estimator=PiecewiseSigmoidEstimator()).fit(prof)
    ka = AdaptiveKalmanSmoother().fit(prof)
    err_f, err_t = [], []
    for tr in test:
        c = cyc[id(tr)]
        r = tr.heel_strike_idx
        ok = np.isfinite(c.s_true)
        sf = fused.smooth(tr.time_s, ps.estimate(tr.time_s, tr.thigh_deg, r, tr.mode).s_hat, r, tr.mode).s_tilde
        st = ka.smooth(tr.time_s, tb.estimate(tr.time_s, tr.thigh_deg, r, tr.mode).s_hat, r, tr.mode).s_tilde
        err_f.append((sf - c.s_true)[ok])
        err_t.append((st - c.s_true)[ok])
    rmse = lambda e: float(np.sqrt(np.mean(np.concatenate(e) ** 2)))  # noqa: E731
    assert rmse(err_f) < rmse(err_t)
