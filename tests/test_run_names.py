"""Run names: a sweep's varying values, a single run's choices; never tracking/hydra keys; distinct."""
from omegaconf import OmegaConf

from gaitexp.tracking.run_names import (
    distinct_names, model_by_in_force, run_name, stage_params, sweep_axes, varying_keys,
)  # fmt: skip

URI = r"tracking.uri=sqlite\:////tmp/x/mlflow.db"


def test_sweep_child_named_by_its_varying_values():
    axes = sweep_axes(["estimator=atan2_int,atan2_dot", "smoother=kalman,kalman_adaptive", "dataset.n_subjects=2", URI])
    assert axes["varying"] == ["estimator", "smoother"]
    assert axes["fixed"] == {"dataset.n_subjects": "2"}
    name = run_name(["estimator=atan2_int", "smoother=kalman_adaptive", "dataset.n_subjects=2", URI], varying=axes["varying"])
    assert name == "atan2_int · kalman_adaptive"


def test_sweep_child_on_other_data_names_its_dataset(tmp_path):
    from gaitexp.tracking.run_names import job_name, write_sweep_axes

    real = ["dataset=tidy", "dataset.root=../shared/data/real", "figures.enabled=false", "cache.prepared=false"]
    axes = sweep_axes(["estimator=piecewise_sigmoid,atan2_int", "smoother=kalman,none", *real])
    write_sweep_axes(tmp_path, axes)
    choices = {"estimator": "piecewise_sigmoid", "smoother": "kalman", "dataset": "tidy"}
    child = job_name(["estimator=piecewise_sigmoid", "smoother=kalman", *real], choices, tmp_path)
    assert child == "piecewise_sigmoid · kalman · tidy · root=real"
    assert child != run_name([], {**choices, "dataset": "synthetic"})  # the default run of the same stages
    small = job_name(["estimator=atan2_int", "dataset=synthetic", "dataset.n_subjects=2"], choices, tmp_path)
    assert small == "atan2_int"  # the default dataset, other sizes: named by what varies


def test_figures_and_cache_keys_never_name_a_run():
    choices = {"estimator": "piecewise_sigmoid", "smoother": "kalman"}
    named = run_name(["dataset.root=/d/xsens", "figures.enabled=false", "cache.dir=/tmp/c", "figures.dpi=50"], choices)
    assert named == "piecewise_sigmoid · kalman · root=xsens"
    assert sweep_axes(["figures.enabled=true,false", "seed=1,2"])["varying"] == ["seed"]


def test_single_run_named_by_its_choices_and_overrides():
    choices = {"estimator": "piecewise_sigmoid", "smoother": "kalman", "dataset": "synthetic"}
    assert run_name([], choices) == "piecewise_sigmoid · kalman"
    assert run_name([URI], choices) == "piecewise_sigmoid · kalman"
    named = run_name(["dataset=tidy", "dataset.root=../shared/data/real", "hydra.run.dir=/x"], choices)
    assert named == "piecewise_sigmoid · kalman · tidy · root=real"


def test_value_axes_keep_their_key_and_clashing_keys_stay_full():
    jobs = [["estimator.retraction=true", "smoother.retraction=false"], ["estimator.retraction=false", "smoother.retraction=false"],
            ["estimator.retraction=true", "smoother.retraction=true"]]  # fmt: skip
    assert varying_keys(jobs) == ["estimator.retraction", "smoother.retraction"]
    names = distinct_names(jobs)
    assert names[0] == "estimator.retraction=true · smoother.retraction=false"
    assert len(set(names)) == 3


def test_names_made_distinct_when_values_collide():
    jobs = [["dataset.root=/a/real"], ["dataset.root=/b/real"]]  # same file name, different folders
    names = distinct_names(jobs)
    assert names == ["root=real", "root=real #2"]


def test_stage_params_and_model_by_in_force():
    cfg = OmegaConf.create({"model_by": None, "estimator": {"model_by": "mode"}, "smoother": {"model_by": "mode"}})
    assert model_by_in_force(cfg) == "mode"
    cfg.smoother.model_by = "global"
    assert model_by_in_force(cfg) == "estimator:mode smoother:global"
    cfg.model_by = "global"
    p = stage_params(cfg, {"estimator": "atan2_int", "smoother": "kalman", "hydra/launcher": "basic"})
    assert p == {"estimator": "atan2_int", "smoother": "kalman", "model_by": "global"}


def test_parsed_overrides_are_a_fresh_dict_each_time():
    """Parsed once per override list (cached), handed out as a copy: a caller's change stays its own."""
    from gaitexp.tracking.run_names import _parsed, parse_overrides

    first = parse_overrides(["seed=3", "smoother.sigma_b=0.5"])
    first["seed"] = "changed"
    assert parse_overrides(["seed=3", "smoother.sigma_b=0.5"]) == {"seed": "3", "smoother.sigma_b": "0.5"}
    assert _parsed.cache_info().hits >= 1
