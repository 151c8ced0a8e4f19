"""The memoised compose of a sweep's jobs gives Hydra's own ``load_sweep_config`` result."""
from __future__ import annotations

import importlib

import pytest
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import HydraException
from hydra.types import RunMode
from omegaconf import OmegaConf

from gaitexp.schemas import register_all
from gaitexp.schemas.conf_tree import conf_dir


compose_memo = MemoisedCompose = None  # set by the fixture: the module as the sweepers import it

MASTER = ["hydra.sweep.dir=/tmp/gaitexp_memo_sweep", "hydra.job.config.override_dirname.exclude_keys=[seed]",
          "estimator=atan2_int,time_based", "seed=range(3)"]  # fmt: skip
JOBS = [
    [],
    ["seed=1"],
    ["seed=2"],  # same template as seed=1
    ["estimator=atan2_int", "seed=7"],
    ["seed=7", "estimator=atan2_int"],  # value before group: task order kept
    ["estimator=time_based", "smoother=none", "evaluation=loso", "dataset.strides_per_mode=4"],
    ["+experiment=best", "seed=3"],
    ["+experiment=best", "estimator=time_based", "seed=3"],
    ["dataset=tidy", "dataset.root=/tmp/nowhere", "tracking=none"],
    ["name=${estimator._target_}", "seed=5"],  # interpolation, resolved against the job's config
    ["++new_key.deep=3", "model_by=mode"],
    ["hydra.job.chdir=true", "seed=4"],
    ["+hydra.job.env_set.GAITEXP_MEMO_TEST=1", "seed=4"],
    ["hydra/launcher=joblib", "seed=2", "dataset.modes=[LW]"],
    ['dataset.modes=["LW","RA"]', "seed=2"],
    ["+note_for_memo=hello", "seed=1"],  # add
    ["+note_for_memo=hello", "~note_for_memo", "seed=1"],  # add, then delete
]


@pytest.fixture()
def loaders():
    global compose_memo, MemoisedCompose
    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        # the module as the sweepers import it, after Hydra's plugin scan (which may load it again)
        compose_memo = importlib.import_module("hydra_plugins.gaitexp_sweeper.compose_memo")
        MemoisedCompose = compose_memo.MemoisedCompose
        loader = GlobalHydra.instance().config_loader()
        master = loader.load_configuration("config", MASTER, RunMode.MULTIRUN)
        yield loader, MemoisedCompose(loader), master
    GlobalHydra.instance().clear()


def as_compared(cfg):
    """The whole config unresolved (hydra node included), the job's part resolved, the flags."""
    resolved = {k: OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
                for k, v in cfg.items() if k != "hydra"}  # fmt: skip
    flags = (OmegaConf.is_struct(cfg), OmegaConf.is_readonly(cfg.hydra), OmegaConf.is_struct(cfg.hydra))
    return OmegaConf.to_container(cfg, resolve=False), resolved, flags


def test_memoised_configs_equal_hydras_own(loaders):
    loader, memo, master = loaders
    for job in JOBS + JOBS:  # the second pass: every template reused
        expected = loader.load_sweep_config(master, list(job))
        got = memo.load_sweep_config(master, list(job))
        assert as_compared(got) == as_compared(expected), job
        assert got.hydra.overrides.task == expected.hydra.overrides.task
        assert got.hydra.job.override_dirname == expected.hydra.job.override_dirname
    templates = {tuple(o for o in job if not o.startswith(("seed", "dataset.", "name", "~", "++", "model_by", "dataset")))
                 for job in JOBS}  # fmt: skip
    assert memo.templates_made <= len(templates) < len(JOBS)  # composed once per group selection, not per job
    assert memo.jobs_composed_by_hydra == 0  # every valid job took the fast path
    assert all(t.blob is not None for t in compose_memo._TEMPLATES.values())  # each job's copy unpickled, not deep-copied


def test_each_job_gets_its_own_copy(loaders):
    loader, memo, master = loaders
    a = memo.load_sweep_config(master, ["seed=1"])
    a.hydra.job.num = 99  # the launcher writes the job's number into its config
    b = memo.load_sweep_config(master, ["seed=1"])
    assert OmegaConf.is_missing(b.hydra.job, "num") and b.seed == 1


@pytest.mark.parametrize("job", [["seed.nope=1"], ["estimator=no_such_estimator"], ["no_such_key=1"], ["seed=[1"],
                                 ["~figures.n_cycles"], ["seed=a,b"]])
def test_a_bad_job_raises_hydras_own_error(loaders, job):
    loader, memo, master = loaders
    with pytest.raises(HydraException) as expected:
        loader.load_sweep_config(master, job)
    with pytest.raises(HydraException) as got:
        memo.load_sweep_config(master, job)
    assert type(got.value) is type(expected.value) and str(got.value) == str(expected.value)


def test_a_new_loader_does_not_reuse_another_sweeps_templates(loaders):
    loader, memo, master = loaders
    memo.load_sweep_config(master, ["seed=1"])
    other = MemoisedCompose(loader)
    other.load_sweep_config(master, ["seed=1"])
    assert other.templates_made == 1 and len(compose_memo._TEMPLATES) <= compose_memo.MAX_TEMPLATES


def test_a_job_composed_in_one_process_is_loaded_in_another(loaders, tmp_path):
    import pickle

    loader, _, master = loaders
    checker = MemoisedCompose(loader, share_dir=str(tmp_path))
    runner = pickle.loads(pickle.dumps(checker))  # as shipped to another loky worker: same sweep, empty counters
    compose_memo._TEMPLATES.clear()  # the other process holds no template
    for job in JOBS[:8]:
        checker.load_sweep_config(master, list(job))
    made = checker.templates_made
    compose_memo._TEMPLATES.clear()
    for job in JOBS[:8]:
        got = runner.load_sweep_config(master, list(job))
        assert as_compared(got) == as_compared(loader.load_sweep_config(master, list(job))), job
    assert made > 0 and runner.templates_made == 0 and len(list(tmp_path.glob("*.pkl"))) == 8
    assert type(runner) is MemoisedCompose and runner.epoch == checker.epoch


def test_templates_survive_the_plugin_rescan_of_each_joblib_job(loaders):
    from hydra.core.singleton import Singleton

    loader, memo, master = loaders
    memo.load_sweep_config(master, ["seed=1"])
    kept, cls = dict(compose_memo._TEMPLATES), compose_memo.MemoisedCompose
    Singleton.set_state(Singleton.get_state())  # what Hydra's joblib launcher does before every job: a plugin re-scan
    assert compose_memo.MemoisedCompose is not cls  # the module was run again ...
    assert dict(compose_memo._TEMPLATES) == kept  # ... and kept this process's templates
