"""Cycle verdicts and the gap check's long steps against plain reference versions."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from gaitexp.trials.cycles import GAP_FACTOR, MAX_RELATIVE_DURATION, MIN_RELATIVE_DURATION, cycles_from_heel_strikes, long_steps
from gaitexp.datasets.testing import gait_frame
from gaitexp.engine.prepared import restrict_truth
from gaitexp.trials.trial import Trial


def reference_verdicts(trial: Trial) -> list[str]:
    """The verdicts as cumulative counts over the samples and np.select: the definition."""
    t, hs, thigh = trial.time_s, trial.heel_strike_idx, trial.thigh_deg
    codes = pd.factorize(trial.data["mode"])[0]
    a, b = hs[:-1], hs[1:]
    dt = np.diff(t)
    dur = t[b] - t[a]
    med = np.median(dur)
    step = np.r_[0, np.cumsum(dt > GAP_FACTOR * np.median(dt))]
    bad = np.r_[0, np.cumsum(~np.isfinite(thigh))]
    change = np.r_[0, np.cumsum(codes[1:] != codes[:-1])]
    return np.select(
        [dur < MIN_RELATIVE_DURATION * med, dur > MAX_RELATIVE_DURATION * med, step[b] - step[a] > 0,
         bad[b] - bad[a] > 0, change[b - 1] - change[a] > 0],
        ["too_short", "too_long", "gap", "nan", "mode_change"], default="ok").tolist()  # fmt: skip


def damaged_trial(seed: int) -> Trial:
    """A walk with dropped samples (gaps), NaN angles, label changes and extra/missing heel strikes."""
    rng = np.random.default_rng(seed)
    frame = gait_frame(duration_s=30.0, seed=seed, mode=list(rng.choice(["LW", "SA", "RA"], 30)))
    keep = np.ones(len(frame), dtype=bool)
    for start in rng.integers(0, len(frame) - 20, rng.integers(0, 4)):
        keep[start : start + rng.integers(2, 15)] = False  # a dropout: one long step
    frame = frame[keep].reset_index(drop=True)
    frame.loc[rng.integers(0, len(frame), rng.integers(0, 4)), "thigh_deg"] = np.nan
    hs = frame["heel_strike"].to_numpy().copy()
    hs[rng.integers(0, len(frame), rng.integers(0, 3))] = True  # extra strikes: short cycles
    hs[rng.choice(np.flatnonzero(hs), rng.integers(0, 3), replace=False)] = False  # missed ones: long cycles
    frame["heel_strike"] = hs
    return Trial(frame, subject="S1", trial=f"t{seed}")


def edge_trial(where: str) -> Trial:
    """Damage at a cycle's edges: the step into or out of a heel strike is long, the angle at
    the sample before or at a heel strike is NaN, the label changes at or just after one."""
    frame = gait_frame(duration_s=12.0, seed=4)
    hs = np.flatnonzero(frame["heel_strike"].to_numpy())
    k = hs[4]
    if where == "step_into":
        frame = frame.drop(index=range(k - 6, k)).reset_index(drop=True)
    elif where == "step_out":
        frame = frame.drop(index=range(k + 1, k + 7)).reset_index(drop=True)
    elif where in ("nan_before", "nan_at"):
        frame.loc[k - (where == "nan_before"), "thigh_deg"] = np.nan
    else:  # label_at / label_after: the label from sample k (or k + 1) on
        frame.loc[k + (where == "label_after") :, "mode"] = "SA"
    return Trial(frame, subject="S1", trial=where)


@pytest.mark.parametrize("where", ["step_into", "step_out", "nan_before", "nan_at", "label_at", "label_after"])
def test_verdicts_at_cycle_edges_are_the_reference_ones(where):
    trial = edge_trial(where)
    verdicts = cycles_from_heel_strikes(trial).verdict.tolist()
    assert verdicts == reference_verdicts(trial)
    assert (set(verdicts) == {"ok"}) == (where == "label_at")  # a label change at a heel strike is a clean mode boundary


@pytest.mark.parametrize("seed", range(12))
def test_verdicts_are_the_reference_ones(seed):
    trial = damaged_trial(seed)
    cycles = cycles_from_heel_strikes(trial)
    assert cycles.verdict.tolist() == reference_verdicts(trial)
    assert all(type(v) is str for v in cycles.verdict)


def test_damaged_trials_reach_every_verdict():
    """The trials above exercise each verdict (else the comparison proves little)."""
    seen = set()
    for seed in range(12):
        seen.update(reference_verdicts(damaged_trial(seed)))
    assert seen == {"ok", "too_short", "too_long", "gap", "nan", "mode_change"}


def test_long_steps_are_the_steps_over_three_median_steps():
    rng = np.random.default_rng(0)
    for dt in [np.full(50, 0.005), 0.005 + rng.uniform(0, 1e-4, 50), np.r_[np.full(30, 0.005), 0.02, np.full(9, 0.005)],
               rng.uniform(0.001, 0.01, 40), np.r_[0.005, 0.0151, 0.005], np.zeros(0)]:  # fmt: skip
        want = np.flatnonzero(dt > GAP_FACTOR * np.median(dt)) if len(dt) else []
        assert long_steps(dt).tolist() == list(want)


def test_restrict_truth_shares_arrays_only_when_nothing_is_dropped():
    trial = Trial(gait_frame(duration_s=12.0, mode=["LW"] * 4 + ["SA"] * 8), subject="S1", trial="t")
    cycles = cycles_from_heel_strikes(trial)
    kept = restrict_truth(cycles, ["LW", "SA"])
    assert kept.s_true is cycles.s_true and kept.verdict.tolist() == cycles.verdict.tolist()
    only_lw = restrict_truth(cycles, ["LW"])
    sa = (cycles.columns["mode"] == "SA") & (cycles.verdict == "ok")
    assert sa.any() and (only_lw.verdict[sa] == "mode_not_scored").all()
    dropped = np.isin(cycles.cycle_id, np.flatnonzero(sa))
    assert np.isnan(only_lw.s_true[dropped]).all() and (only_lw.cycle_id[dropped] == -1).all()
    assert np.isfinite(cycles.s_true[dropped]).all()  # the given table is unchanged


def test_verdict_counts_most_frequent_first_ties_by_name():
    trial = damaged_trial(3)
    cycles = cycles_from_heel_strikes(trial)
    names, counts = np.unique(cycles.verdict.astype(str), return_counts=True)
    order = np.argsort(-counts, kind="stable")
    assert list(cycles.verdict_counts().items()) == [(str(names[i]), int(counts[i])) for i in order]


def reference_phase(trial: Trial, verdicts: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """The true phase and cycle id written out in NumPy: (t - t_hs) / (t_next_hs - t_hs) over every ok cycle."""
    t, hs = trial.time_s, trial.heel_strike_idx
    s_true, cycle_id = np.full(len(t), np.nan), np.full(len(t), -1, dtype=np.int32)
    for k, (a, b) in enumerate(zip(hs[:-1], hs[1:])):
        if verdicts[k] == "ok":
            s_true[a:b] = (t[a:b] - t[a]) / (t[b] - t[a])
            cycle_id[a:b] = k
    return s_true, cycle_id


@pytest.mark.parametrize("seed", range(12))
def test_true_phase_and_cycle_ids_are_the_reference_ones(seed):
    trial = damaged_trial(seed)
    cycles = cycles_from_heel_strikes(trial)
    s_true, cycle_id = reference_phase(trial, reference_verdicts(trial))
    np.testing.assert_array_equal(cycles.s_true, s_true)  # the same floats (NaN where no valid cycle)
    np.testing.assert_array_equal(cycles.cycle_id, cycle_id)
    hs = trial.heel_strike_idx
    assert cycles.columns["duration_s"].tolist() == (trial.time_s[hs[1:]] - trial.time_s[hs[:-1]]).tolist()


def test_median_of_the_cycle_durations_is_numpys():
    from gaitexp.trials.cycles import _median

    rng = np.random.default_rng(1)
    for n in [1, 2, 3, 4, 23, 24]:
        for _ in range(50):
            x = rng.uniform(0.8, 1.4, n) if rng.random() < 0.8 else np.round(rng.uniform(0.8, 1.4, n), 2)
            assert _median(x) == float(np.median(x))
        x[0] = np.nan
        assert np.isnan(_median(x)) and np.isnan(np.median(x))
