"""build_profiles: rows per mode in trial and cycle order, absent signals without memory, summaries."""
import numpy as np
import pytest

from gaitexp.entry.api import compose
from gaitexp.trials.cycles import cycles_from_heel_strikes, resample_cycle
from gaitexp.datasets.testing import gait_frame
from gaitexp.engine.fold_models import profiles_doc
from gaitexp.engine.job import run_job
from gaitexp.trials.profiles import PHASE_GRID, SIGNALS, ProfileSummary, build_profiles
from gaitexp.trials.trial import Trial


def _items():
    a = Trial(gait_frame(seed=1, mode=["LW", "RA", "LW", "RA", "RA", "LW"]), subject="S1", trial="a")
    b_frame = gait_frame(seed=2, mode=["SA", "LW"]).drop(columns=["knee_deg", "ankle_deg"])  # a thigh-only trial
    b = Trial(b_frame, subject="S2", trial="b")
    c = Trial(gait_frame(seed=3, mode="SA").drop(columns=["knee_deg", "ankle_deg"]), subject="S3", trial="c")
    return [(t, cycles_from_heel_strikes(t)) for t in (a, b, c)]


def test_rows_follow_trial_and_cycle_order_per_mode_and_in_the_global_key():
    items = _items()
    profiles = build_profiles(items)
    expected: dict[str, dict] = {}
    for trial, cycles in items:  # the reference: every valid cycle resampled on its own
        valid = cycles.valid_columns()
        for start, end, mode, dur in zip(valid["start"], valid["end"], valid["mode"], valid["duration_s"]):
            cols = [trial.column(s) for s in SIGNALS]
            rows = {s: (resample_cycle([c], trial.time_s, int(start), int(end), PHASE_GRID)[0] if c is not None
                        else np.full(len(PHASE_GRID), np.nan)) for s, c in zip(SIGNALS, cols)}  # fmt: skip
            for key in (mode, "*"):
                e = expected.setdefault(key, {"rows": {s: [] for s in SIGNALS}, "dur": [], "subjects": set()})
                for s in SIGNALS:
                    e["rows"][s].append(rows[s])
                e["dur"].append(dur)
                e["subjects"].add(trial.subject)
    assert list(profiles) == ["LW", "*", "RA", "SA"]  # a trial's first mode, the global key, then first seen
    for key, e in expected.items():
        p = profiles[key]
        np.testing.assert_array_equal(p.duration_s, e["dur"])
        assert p.subjects == sorted(e["subjects"])
        for s in SIGNALS:
            np.testing.assert_array_equal(p.curves[s], np.vstack(e["rows"][s]))
    assert not profiles["SA"].has("knee_deg") and profiles["SA"].has("thigh_deg") and profiles["LW"].has("knee_deg")


def test_a_signal_no_trial_of_the_mode_has_takes_no_memory():
    sa = build_profiles(_items())["SA"]  # SA cycles come only from the thigh-only trials
    for s in ("knee_deg", "ankle_deg"):
        c = sa.curves[s]
        assert c.shape == (sa.n_cycles, len(PHASE_GRID)) and c.strides == (0, 0) and not c.flags.writeable
        assert np.isnan(c).all()
    assert sa.curves["thigh_deg"].flags.writeable and sa.curves["thigh_deg"].strides != (0, 0)


def test_summary_keeps_means_spreads_and_counts():
    for key, p in build_profiles(_items()).items():
        sm = p.summary()
        assert isinstance(sm, ProfileSummary) and sm.n_cycles == p.n_cycles and sm.subjects == p.subjects
        assert sm.mean_duration_s == p.mean_duration_s
        for s in SIGNALS:
            assert sm.has(s) == p.has(s)
            if p.has(s):
                np.testing.assert_array_equal(sm.mean(s), p.mean(s))
                np.testing.assert_array_equal(sm.std(s), p.std(s))
            else:
                assert np.isnan(sm.mean(s)).all()
    profiles = build_profiles(_items())
    assert profiles_doc({k: p.summary() for k, p in profiles.items()}) == profiles_doc(profiles)


def test_a_job_keeps_profile_summaries_not_training_cycles():
    r = run_job(compose(["dataset.n_subjects=2", "evaluation=loso", "figures.enabled=false", "cache.prepared=false"]))
    assert len(r.models) == 2
    for fitted in r.models.values():
        assert all(isinstance(p, ProfileSummary) for p in fitted["profiles"].values())
        assert fitted["profiles"]["*"].n_cycles > 0 and fitted["profiles"]["*"].has("knee_deg")


def test_fold_cycles_give_each_fold_the_profiles_build_profiles_makes():
    from gaitexp.trials.profiles import FoldCycles

    items = _items()
    folds = [[items[0], items[1]], [items[1], items[2]], [items[0], items[2]]]  # leave-one-trial-out training sets
    source = FoldCycles(items, uses=len(folds))
    for k, train in enumerate(folds):
        got, want = source.profiles([t for t, _ in train]), build_profiles(train)
        assert list(got) == list(want)
        for key in want:
            np.testing.assert_array_equal(got[key].duration_s, want[key].duration_s)
            assert got[key].subjects == want[key].subjects
            for s in SIGNALS:
                np.testing.assert_array_equal(got[key].curves[s], want[key].curves[s])
                assert got[key].curves[s].strides == want[key].curves[s].strides  # absent signals take no memory here too
        assert bool(source.by_trial) == (k < len(folds) - 1)  # the resampled cycles are let go after the last fold


@pytest.mark.filterwarnings("ignore:Mean of empty slice:RuntimeWarning", "ignore:Degrees of freedom:RuntimeWarning")
def test_mean_and_spread_are_numpys_nan_functions_to_the_bit():
    from gaitexp.trials.profiles import nan_mean, nan_std

    rng = np.random.default_rng(7)
    for n in (1, 2, 37, 1500):
        a = rng.normal(rng.uniform(-40, 40), rng.uniform(0.1, 25), (n, 101))
        b = a.copy()
        b[rng.integers(0, n, 3), rng.integers(0, 101, 3)] = np.nan
        absent = np.broadcast_to(np.nan, (n, 101))  # a signal none of the mode's trials has
        all_nan = np.full((n, 101), np.nan)  # an ordinary array: NumPy's path
        for x in (a, b, absent, all_nan):
            np.testing.assert_array_equal(nan_mean(x), np.nanmean(x, axis=0))
            np.testing.assert_array_equal(nan_std(x), np.nanstd(x, axis=0))


def test_compiled_resampling_is_numpys_interp_with_nan_and_exact_grid_hits():
    """Knee angles with NaN inside valid cycles (the verdicts check the thigh only), cycles of
    100 samples at 100 Hz (every grid point an exact sample), and irregular ones."""
    from gaitexp.trials.profiles import resample_trial_cycles

    rng = np.random.default_rng(7)
    with_nan = 0
    for seed in range(20):
        frame = gait_frame(seed=seed, mode=["LW", "RA", "SA"][seed % 3])
        knee = frame["knee_deg"].to_numpy().copy()
        knee[rng.integers(0, len(knee), rng.integers(1, 40))] = np.nan
        knee[rng.integers(0, len(knee), 3)] = rng.choice([np.inf, -np.inf])
        frame["knee_deg"] = knee
        if seed % 2:
            frame["time_s"] = np.arange(len(frame)) / 100.0
            hs = np.zeros(len(frame), dtype=bool)
            hs[::100] = True
            frame["heel_strike"] = hs
        trial = Trial(frame, subject="S1", trial=f"t{seed}")
        cycles = cycles_from_heel_strikes(trial)
        tc = resample_trial_cycles(trial, cycles)
        valid = cycles.valid_columns()
        assert len(valid["start"]) > 3
        with_nan += bool(np.isnan(tc.curves).any())
        for c, (start, end) in enumerate(zip(valid["start"], valid["end"])):
            want = resample_cycle([trial.column(SIGNALS[j]) for j in tc.rows], trial.time_s, int(start), int(end), PHASE_GRID)
            for jj in range(len(tc.rows)):
                np.testing.assert_array_equal(tc.curves[jj, c], want[jj])
    assert with_nan >= 10  # the NaN rules are exercised
