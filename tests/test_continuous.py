"""evaluation=continuous: labels hidden from non-oracle components, all strides scored, pooled groups."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from gaitexp.entry.app import conf_dir
from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
from gaitexp.evaluation.continuous import STEADY, TRANSITIONS, Continuous, mode_group
from gaitexp.evaluation.protocols import InSample
from gaitexp.engine.job import run_job
from gaitexp.schemas import register_all

from .test_piecewise_online import synthetic_trial

SEEN: list = []


class SpyEstimator(PiecewiseSigmoidEstimator):
    """Records which labels the job hands to ``estimate``."""

    def estimate(self, time_s, thigh_deg, reset_idx, mode_labels=None):
        SEEN.append((self.model_by, None if mode_labels is None else set(np.unique(np.asarray(mode_labels))), len(time_s)))
        return super().estimate(time_s, thigh_deg, reset_idx, mode_labels)


def test_labels_only_reach_the_oracle():
    proto = Continuous()
    labels = np.array(["LW", "SD"], dtype=object)
    assert proto.labels_for(PiecewiseSigmoidEstimator(model_by="global"), labels) is None
    assert proto.labels_for(PiecewiseSigmoidEstimator(model_by="mode"), labels) is labels
    assert InSample().labels_for(PiecewiseSigmoidEstimator(model_by="global"), labels) is labels  # other protocols


def test_groups_and_scored_modes():
    assert mode_group("LW") == STEADY and mode_group("LW-SD") == TRANSITIONS and mode_group("transition") == TRANSITIONS
    assert mode_group("unknown") is None
    trials = [synthetic_trial(["LW", "SD"], seed=0)]
    trials[0].data.loc[:5, "mode"] = "stand"
    assert Continuous().scored_modes(None, trials) == ["LW", "SD"]
    with pytest.raises(ValueError, match="folds"):
        Continuous(folds="kfold")
    assert len(Continuous(folds="loso").splits(["A", "B", "C"])) == 3


def write_dataset(root: Path) -> None:
    seqs = [["LW"] * 4 + ["LW-SD"] + ["SD"] * 3 + ["SD-LW"] + ["LW"] * 3, ["LW"] * 3 + ["SD"] * 3 + ["LW"] * 3]
    for subj in ("AB01", "AB02"):
        for k, seq in enumerate(seqs):
            shapes = [m.split("-")[-1] for m in seq]  # a transition stride looks like its landing terrain
            tr = synthetic_trial(shapes, subject=subj, seed=10 * k + int(subj[-1]))
            labels = np.array(seq + [seq[-1]], dtype=object)
            hs = tr.heel_strike_idx
            mode = np.empty(len(tr), dtype=object)
            for i, (a, b) in enumerate(zip(hs[:-1], hs[1:])):
                mode[a:b] = labels[i]
            mode[hs[-1] :] = labels[-1]
            df = tr.data.assign(mode=mode)
            df.to_parquet(root / f"{subj}_lap{k}_R.parquet", index=False)


@pytest.mark.parametrize("model_by", ["mode", "global"])
def test_job_hides_labels_and_adds_pooled_groups(tmp_path: Path, model_by: str):
    write_dataset(tmp_path)
    register_all()
    SEEN.clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(
            "config",
            overrides=[
                "dataset=tidy", f"dataset.root={tmp_path}", "evaluation=continuous", "evaluation.folds=loso",
                "tracking=none", f"model_by={model_by}", f"estimator._target_={__name__}.SpyEstimator",
            ],
        )  # fmt: skip
        result = run_job(cfg)
    # one call per fold (a segment-local estimator gets the fold's block of test trials): every
    # test sample estimated once
    assert len(SEEN) == 2 and sum(n for *_, n in SEEN) == len(result.traces)
    for seen_by, seen, _ in SEEN:
        assert seen_by == model_by
        assert (seen is None) == (model_by == "global")
    if model_by == "mode":
        assert {"LW-SD", "SD-LW"} <= set().union(*(seen for _, seen, _ in SEEN))
    m = result.metrics
    pooled = m[(m.subject == "all") & (m.signal == "s_tilde") & (m.metric == "RMSE")].set_index("mode")["value"]
    assert {STEADY, TRANSITIONS, "LW-SD", "SD", "all"} <= set(pooled.index)
    assert set(result.traces["fold"]) == {"AB01", "AB02"}
