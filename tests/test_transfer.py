"""evaluation=transfer: fit on another dataset, score the job's; missing modes; config; real data."""
from pathlib import Path

import numpy as np
import pytest

from gaitexp.datasets.base import Dataset
from gaitexp.datasets.synthetic import SyntheticDataset
from gaitexp.estimators.time_based import TimeBasedEstimator
from gaitexp.evaluation.transfer import Transfer
from gaitexp.engine.stages import Stages
from gaitexp.engine.job import evaluate_stages
from gaitexp.control.virtual_constraints import VirtualConstraints
from gaitexp.plant.none import NoPlant
from gaitexp.segmentation.events import EventSegmenter
from gaitexp.smoothers.kalman_adaptive import AdaptiveKalmanSmoother

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real"
SMALL = {"n_subjects": 2, "strides_per_mode": 5, "seed": 3}


def stages():
    return Stages(TimeBasedEstimator(), AdaptiveKalmanSmoother(), VirtualConstraints(), NoPlant())


@pytest.fixture(scope="module")
def test_trials():
    return SyntheticDataset(n_subjects=2, strides_per_mode=5, modes=["LW", "SA"], seed=11).load()


def test_one_fold_named_by_the_training_set_scores_every_test_subject(test_trials):
    proto = Transfer(train_dataset="synthetic", train_options=SMALL)
    r = evaluate_stages(stages(), test_trials, proto, EventSegmenter(), Dataset(modes=["LW", "SA"]))
    assert set(r.traces["fold"].astype(str)) == {"train:synthetic"}
    assert set(r.traces["subject"].astype(str)) == {"SYN01", "SYN02"}
    assert list(r.models) == ["train:synthetic"]
    # the fit saw the training set's cycles, not the scored ones: its profiles are the generator's seed-3 subjects
    prof = r.models["train:synthetic"]["profiles"]["LW"]
    assert prof.n_cycles > 0
    tr = r.summary["transfer"]
    assert tr["train"] == "synthetic" and tr["n_modes_left_out"] == 0 and tr["n_train_trials"] > 0
    m = r.metrics
    row = m[(m["signal"] == "s_tilde") & (m["metric"] == "RMSE") & (m["subject"] == "all") & (m["mode"] == "all")]
    assert len(row) == 1 and np.isfinite(row["value"].iloc[0])


def test_the_fit_depends_on_the_training_set_only(test_trials):
    """Another training set (another generator seed) gives other numbers on the same test trials."""
    ds = Dataset(modes=["LW", "SA"])
    a = evaluate_stages(stages(), test_trials, Transfer(train_dataset="synthetic", train_options=SMALL), EventSegmenter(), ds)
    b = evaluate_stages(stages(), test_trials, Transfer(train_dataset="synthetic", train_options={**SMALL, "seed": 4}),
                        EventSegmenter(), ds)
    assert not np.allclose(a.traces["s_tilde"].to_numpy(), b.traces["s_tilde"].to_numpy())


def test_a_scored_mode_the_training_set_lacks_is_an_error_or_left_out(test_trials):
    only_lw = {**SMALL, "modes": ["LW"]}
    ds = Dataset(modes=["LW", "SA"])
    with pytest.raises(ValueError, match=r"training set synthetic has no valid stride of mode\(s\) \['SA'\]"):
        evaluate_stages(stages(), test_trials, Transfer(train_dataset="synthetic", train_options=only_lw), EventSegmenter(), ds)
    r = evaluate_stages(stages(), test_trials, Transfer(train_dataset="synthetic", train_options=only_lw, missing_modes="drop"),
                        EventSegmenter(), ds)
    assert r.summary["modes"] == ["LW"]
    assert r.summary["transfer"]["modes_left_out"] == ["SA"] and r.summary["transfer"]["n_modes_left_out"] == 1
    scored = set(r.metrics["mode"]) - {"all"}
    assert scored == {"LW"}


def test_settings_are_checked_in_one_line(tmp_path):
    with pytest.raises(ValueError, match="evaluation.train_root=DIR"):
        Transfer().training_trials(Dataset())  # the entry's defaults compose; the job stops here
    with pytest.raises(ValueError, match="train_dataset"):
        Transfer(train_dataset="camargo")
    with pytest.raises(ValueError, match="missing_modes"):
        Transfer(train_root=str(tmp_path), missing_modes="ignore")
    with pytest.raises(ValueError, match="no such folder"):
        Transfer(train_root=str(tmp_path / "absent")).training_trials(Dataset())


def test_config_entry_composes():
    from gaitexp.entry.api import compose
    from hydra.utils import instantiate

    cfg = compose(["evaluation=transfer", "evaluation.train_dataset=synthetic"])
    proto = instantiate(cfg.evaluation)
    assert isinstance(proto, Transfer) and proto.fold_name == "train:synthetic"


@pytest.mark.skipif(not DATA.is_dir(), reason="needs ../shared/data/real")
def test_real_hipexo_to_xsens_through_the_cli_job(tmp_path):
    import gaitexp

    r = gaitexp.run(["dataset=tidy", f"dataset.root={DATA / 'xsens'}", "evaluation=transfer",
                     f"evaluation.train_root={DATA / 'hipexo'}", "estimator=time_based", "smoother=kalman_adaptive",
                     "tracking=none", "figures.enabled=false"], output_dir=tmp_path)
    assert set(r.traces["fold"].astype(str)) == {"train:hipexo"}
    assert r.summary["transfer"]["train_subjects"] == ["AB01", "AB02", "AB03", "AB04", "AB05", "AB06"]
    assert (tmp_path / "metrics.parquet").is_file()
