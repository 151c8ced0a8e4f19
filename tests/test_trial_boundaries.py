"""Trial identity through the stream: no recursion or history crosses a trial boundary.

Trial B gives the same ŝ and s̃ whether its clock touches trial A's (continues 0.01 s after
A's last sample) or starts 100 s later, for every estimator x smoother entry (equal up to
the rounding of the shifted timestamps, 1e-9; leaked stride history shifts ŝ by ~0.1).
"""
from __future__ import annotations

import numpy as np
import pytest
from hydra.utils import instantiate

from gaitexp.entry.api import compose
from gaitexp.datasets.synthetic import SyntheticDataset
from gaitexp.engine.folds import concat_block, run_stream
from gaitexp.engine.prepared import prepare
from gaitexp.trials.profiles import build_profiles
from gaitexp.segmentation import EventSegmenter
from gaitexp.trials.trial import Trial

ESTIMATORS = ["piecewise_sigmoid", "atan2_int", "atan2_dot", "time_based", "adaptive_oscillator", "piecewise_online",
              "phase_hmm"]
SMOOTHERS = ["none", "kalman", "kalman_adaptive"]
MODES = ["LW", "SA"]


@pytest.fixture(scope="module")
def two_trials():
    trials = SyntheticDataset(n_subjects=2, strides_per_mode=6, modes=MODES, seed=3).load()
    train = [t for t in trials if t.subject == trials[0].subject]
    a, b = [t for t in trials if t.subject != trials[0].subject][:2]
    prep_train, _ = prepare(train, EventSegmenter(), MODES)
    return build_profiles([(p.trial, p.truth) for p in prep_train]), a, b


def shifted(trial: Trial, t0_s: float) -> Trial:
    data = trial.data.copy()
    data["time_s"] = data["time_s"] - data["time_s"].iloc[0] + t0_s
    return Trial(data, trial.subject, trial.trial, trial.side, trial.source, trial.rate_hz)


def stream_of_b(estimator, smoother, a: Trial, b: Trial, gap_s: float) -> dict[str, np.ndarray]:
    b = shifted(b, float(a.time_s[-1]) + gap_s)
    prepared, _ = prepare([a, b], EventSegmenter(), MODES)
    block = concat_block(prepared, tuple(estimator.signals))
    out = run_stream(estimator, smoother, block, block["mode"], block["mode"])
    n_a = len(a)
    return {k: v[n_a:] for k, v in out.items()}


@pytest.mark.parametrize("smoother_name", SMOOTHERS)
@pytest.mark.parametrize("estimator_name", ESTIMATORS)
def test_trial_b_is_the_same_whatever_its_clock(two_trials, estimator_name, smoother_name):
    profiles, a, b = two_trials
    cfg = compose([f"estimator={estimator_name}", f"smoother={smoother_name}"])
    estimator = instantiate(cfg.estimator).fit(profiles)
    smoother = instantiate(cfg.smoother).fit(profiles)
    touching = stream_of_b(estimator, smoother, a, b, 0.01)
    apart = stream_of_b(estimator, smoother, a, b, 100.0)
    assert np.isfinite(touching["s_hat"]).mean() > 0.9
    for key in ("s_hat", "s_tilde", "phase_rate_per_s"):
        np.testing.assert_allclose(touching[key], apart[key], rtol=0, atol=1e-9, err_msg=f"{estimator_name}+{smoother_name}: {key}")


def entries(group: str) -> list[str]:
    from gaitexp.entry.app import conf_dir

    return sorted(p.stem for p in (conf_dir() / group).glob("*.yaml"))


@pytest.fixture(scope="module")
def three_trials(two_trials):
    """Three test trials (two subjects' walking and stairs), prepared; each trial's clock
    continues 0.01 s after the one before (no time gap tells a stage that a trial ended)."""
    profiles, _, _ = two_trials
    trials = SyntheticDataset(n_subjects=3, strides_per_mode=6, modes=MODES, seed=5).load()
    test = [t for t in trials if t.subject != trials[0].subject][:3]
    for k in range(1, len(test)):
        test[k] = shifted(test[k], float(test[k - 1].time_s[-1]) + 0.01)
    prepared, _ = prepare(test, EventSegmenter(), MODES)
    assert len(prepared) == 3
    return profiles, prepared


def test_segment_local_stages_are_the_ones_declared():
    """The stages the engine runs over a whole block in one call (``segment_local``)."""
    local = set()
    for group in ("estimator", "smoother"):
        for name in entries(group):
            if instantiate(compose([f"{group}={name}"])[group]).segment_local:
                local.add(f"{group}={name}")
    assert local == {"estimator=piecewise_sigmoid", "smoother=kalman", "smoother=none"}


@pytest.mark.parametrize("smoother_name", entries("smoother"))
@pytest.mark.parametrize("estimator_name", entries("estimator"))
def test_a_block_of_trials_streams_as_each_trial_alone(three_trials, estimator_name, smoother_name):
    """run_stream over a block of three trials (one call for a ``segment_local`` stage, trial
    by trial for the others) gives exactly what each trial gives in a block of its own: a
    stage that carries a stride history across resets must not be declared segment-local."""
    profiles, prepared = three_trials
    cfg = compose([f"estimator={estimator_name}", f"smoother={smoother_name}"])
    estimator = instantiate(cfg.estimator).fit(profiles)
    smoother = instantiate(cfg.smoother).fit(profiles)
    block = concat_block(prepared, tuple(estimator.signals))
    together = run_stream(estimator, smoother, block, block["mode"], block["mode"])
    alone = []
    for p in prepared:
        one = concat_block([p], tuple(estimator.signals))
        alone.append(run_stream(estimator, smoother, one, one["mode"], one["mode"]))
    assert np.isfinite(together["s_tilde"]).mean() > 0.9
    assert set(together) == set(alone[0])
    for key in together:
        np.testing.assert_array_equal(together[key], np.concatenate([a[key] for a in alone]),
                                      err_msg=f"{estimator_name}+{smoother_name}: {key}")
