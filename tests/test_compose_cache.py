"""The sweep compose cache gives exactly Hydra's own compose, errors included."""
from __future__ import annotations

import pytest
from hydra import initialize_config_dir
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from hydra._internal.utils import create_config_search_path
from hydra.types import RunMode
from omegaconf import OmegaConf

from gaitexp.app import conf_dir
from gaitexp.schemas import register_all
from gaitexp.tracking import compose_cache
from gaitexp.tracking.compose_cache import CachingConfigLoader

OVERRIDE_SETS = [
    [],
    ["seed=1"],
    ["seed=2", "smoother.sigma_b=0.3", "dataset.modes=[LW,RA]"],
    ["estimator=atan2_int", "seed=4"],  # a group choice
    ["smoother=none", "estimator=atan2_dot", "name=other"],
    ["+experiment=realtime", "seed=1"],  # a bundle (@package _global_)
    ["hydra/launcher=joblib", "hydra.launcher.n_jobs=3", "seed=5"],  # hydra group + value
    ["hydra.job.chdir=true", "seed=6"],
    ["+extra_key=7", "++seed=8"],  # add a new key, force-add an existing one
    ["~plant"],  # delete a group from the defaults list
    ["estimator={_target_: gaitexp.estimators.time_based.TimeBasedEstimator}"],  # dict value on a group key
    ["figures.enabled=false", "seed=1"],
]
BAD = [
    ["no_such_key=1"],  # not in the struct config
    ["seed=not_an_int"],  # wrong type
    ["estimator=no_such_estimator"],  # unknown group option
    ["+estimator=atan2_int"],  # group added twice
    ["~figures.n_cycles"],  # deleting a key of a structured config
]


@pytest.fixture(scope="module")
def loaders():
    register_all()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        search_path = create_config_search_path(str(conf_dir()))
        yield ConfigLoaderImpl(config_search_path=search_path), CachingConfigLoader.wrap(
            ConfigLoaderImpl(config_search_path=search_path)
        )


def _both(loaders, overrides, run_mode=RunMode.RUN):
    hydra_loader, cached = loaders
    a = hydra_loader.load_configuration("config", list(overrides), run_mode)
    b = cached.load_configuration("config", list(overrides), run_mode)
    return a, b


def _same(a, b) -> None:
    assert OmegaConf.to_container(a) == OmegaConf.to_container(b)
    assert OmegaConf.to_yaml(a) == OmegaConf.to_yaml(b)  # key order too
    for node in ("", "hydra", "estimator", "smoother"):
        na, nb = (OmegaConf.select(c, node) if node else c for c in (a, b))
        if na is not None:
            assert OmegaConf.is_struct(na) == OmegaConf.is_struct(nb), node
            assert OmegaConf.is_readonly(na) == OmegaConf.is_readonly(nb), node


@pytest.mark.parametrize("overrides", OVERRIDE_SETS, ids=lambda o: " ".join(o) or "defaults")
def test_cached_compose_equals_hydra(loaders, overrides):
    _same(*_both(loaders, overrides))
    _same(*_both(loaders, overrides))  # the second one is a cache hit


def test_hits_share_no_state(loaders):
    _, cached = loaders
    compose_cache.clear()
    first = cached.load_configuration("config", ["seed=1"], RunMode.RUN)
    first.smoother.sigma_b = 123.0
    first.hydra.overrides.task.append("polluted=1")
    second = cached.load_configuration("config", ["seed=2"], RunMode.RUN)
    assert compose_cache.STATS == {"hits": 1, "misses": 1}
    assert second.smoother.sigma_b != 123.0 and second.seed == 2
    assert list(second.hydra.overrides.task) == ["seed=2"]


def test_group_choice_is_a_cache_key(loaders):
    _, cached = loaders
    compose_cache.clear()
    for est in ("atan2_int", "piecewise_sigmoid", "atan2_int"):
        cfg = cached.load_configuration("config", [f"estimator={est}"], RunMode.RUN)
        assert cfg.hydra.runtime.choices.estimator == est
    assert compose_cache.STATS == {"hits": 1, "misses": 2}


@pytest.mark.parametrize("overrides", BAD, ids=lambda o: " ".join(o))
def test_bad_overrides_fail_like_hydra(loaders, overrides):
    hydra_loader, cached = loaders
    with pytest.raises(Exception) as want:
        hydra_loader.load_configuration("config", list(overrides), RunMode.RUN)
    with pytest.raises(type(want.value)) as got:
        cached.load_configuration("config", list(overrides), RunMode.RUN)
    assert str(got.value) == str(want.value)


def test_sweep_override_in_run_mode_fails_like_hydra(loaders):
    hydra_loader, cached = loaders
    with pytest.raises(Exception) as want:
        hydra_loader.load_configuration("config", ["seed=1,2"], RunMode.RUN)
    with pytest.raises(type(want.value), match="Ambiguous value"):
        cached.load_configuration("config", ["seed=1,2"], RunMode.RUN)


def test_multirun_master_config_equals_hydra(loaders):
    _same(*_both(loaders, ["seed=1,2", "smoother=kalman,none"], RunMode.MULTIRUN))


def test_wrap_leaves_foreign_loaders_alone(loaders):
    hydra_loader, cached = loaders
    assert CachingConfigLoader.wrap(cached) is cached

    class Other(ConfigLoaderImpl):
        pass

    other = Other.__new__(Other)
    assert CachingConfigLoader.wrap(other) is other
    assert type(CachingConfigLoader.wrap(hydra_loader)) is CachingConfigLoader


def test_searchpath_override_adds_groups_like_hydra(loaders, tmp_path):
    (tmp_path / "smoother").mkdir()  # a user's own smoother entry in their own config folder
    (tmp_path / "smoother" / "my_kalman.yaml").write_text("defaults:\n  - kalman\n  - _self_\nsigma_b: 0.7\n")
    overrides = [f"hydra.searchpath=[file://{tmp_path}]", "smoother=my_kalman", "smoother.sigma_d1=3.0"]
    a, b = _both(loaders, overrides)
    _same(a, b)
    assert (b.smoother.sigma_b, b.smoother.sigma_d1, b.hydra.runtime.choices.smoother) == (0.7, 3.0, "my_kalman")
    _same(*_both(loaders, ["seed=3"]))  # and the search path does not leak into the next compose
