"""The driver's job runner (``hydra_plugins/gaitexp_sweeper/driver_jobs.py``) does what Hydra's
``run_job`` does: the same task config, Hydra config, job folder, working folder, environment,
callbacks and ``JobReturn``."""
from __future__ import annotations

import importlib
import os

import pytest
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.core.hydra_config import HydraConfig
from hydra.core.utils import JobStatus, run_job, setup_globals
from hydra.types import HydraContext, RunMode
from omegaconf import OmegaConf, open_dict, read_write

from gaitexp.schemas import register_all
from gaitexp.schemas.conf_tree import conf_dir

JOB = ["dataset=synthetic", "seed=3", "estimator=atan2_int"]


class Recorder:
    def __init__(self):
        self.calls = []

    def on_job_start(self, config, task_function, **kw):
        self.calls.append(("start", OmegaConf.to_container(config, resolve=False)))

    def on_job_end(self, config, job_return, **kw):
        self.calls.append(("end", OmegaConf.to_container(config, resolve=False), job_return.status))


def seen(cfg):
    """What a task sees: its config, Hydra's config of the job, the working folder, the environment."""
    return {
        "cfg": OmegaConf.to_container(cfg, resolve=True), "struct": OmegaConf.is_struct(cfg), "type": OmegaConf.get_type(cfg),
        "hydra": OmegaConf.to_container(HydraConfig.get(), resolve=False), "output_dir": HydraConfig.get().runtime.output_dir,
        "num": HydraConfig.get().job.num, "cwd": os.getcwd(), "env": os.environ.get("GAITEXP_DRIVER_JOBS_TEST"),
    }  # fmt: skip


@pytest.fixture()
def compose_job(tmp_path):
    register_all()
    setup_globals()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        driver_jobs = importlib.import_module("hydra_plugins.gaitexp_sweeper.driver_jobs")
        loader = GlobalHydra.instance().config_loader()

        def make(name, master_overrides=(), job=JOB, num=4):
            master = loader.load_configuration("config", [f"hydra.sweep.dir={tmp_path / name}", *master_overrides], RunMode.MULTIRUN)
            HydraConfig.instance().set_config(master)
            cfg = loader.load_sweep_config(master, list(job))
            with read_write(cfg.hydra), open_dict(cfg.hydra):  # as the launcher numbers a job
                cfg.hydra.job.id = num
                cfg.hydra.job.num = num
            return cfg, loader

        yield make, driver_jobs
    GlobalHydra.instance().clear()


def both(compose_job, task, master_overrides=(), job=JOB):
    """(Hydra's JobReturn, its callbacks' calls), (the driver's, its calls): the same job, each in its own folder."""
    make, driver_jobs = compose_job
    out = []
    for name, runner in (("run_h", None), ("run_d", driver_jobs.run_job)):
        cfg, loader = make(name, master_overrides, job)
        before, rec = HydraConfig.instance().cfg, Recorder()
        ctx = HydraContext(config_loader=loader, callbacks=rec)
        if runner is None:
            ret = run_job(task_function=task, config=cfg, job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir",
                          hydra_context=ctx)  # fmt: skip
        else:
            ret = runner(task_function=task, config=cfg, hydra_context=ctx)
        assert HydraConfig.instance().cfg is before  # the multirun's Hydra config back after the job
        out.append((ret, rec.calls, name))
    return out


def same(a, b, a_name="run_h", b_name="run_d"):
    """Equal up to the job folder's name (each runner got its own sweep folder)."""
    return str(a).replace(f"/{a_name}", "/X") == str(b).replace(f"/{b_name}", "/X")


def test_a_job_runs_as_in_hydras_run_job(compose_job):
    (h, h_calls, _), (d, d_calls, _) = both(compose_job, seen)
    assert h.status is d.status is JobStatus.COMPLETED
    hv, dv = h.return_value, d.return_value
    assert hv["cfg"] == dv["cfg"] and hv["struct"] == dv["struct"] and hv["type"] is dv["type"]
    assert same(hv["hydra"], dv["hydra"]) and same(hv["output_dir"], dv["output_dir"]) and hv["num"] == dv["num"] == 4
    assert hv["cwd"] == dv["cwd"] == os.getcwd()
    assert OmegaConf.to_container(h.cfg) == OmegaConf.to_container(d.cfg) and "hydra" not in d.cfg
    assert OmegaConf.is_struct(h.cfg) == OmegaConf.is_struct(d.cfg) and OmegaConf.get_type(h.cfg) is OmegaConf.get_type(d.cfg)
    assert same(OmegaConf.to_container(h.hydra_cfg), OmegaConf.to_container(d.hydra_cfg))
    assert (h.overrides, h.task_name, h.working_dir) == (d.overrides, d.task_name, d.working_dir)
    assert same(h_calls, d_calls) and [c[0] for c in d_calls] == ["start", "end"]
    assert os.path.isdir(dv["output_dir"]) and not os.path.exists(os.path.join(dv["output_dir"], ".hydra"))


@pytest.mark.parametrize("subdir", ["${hydra:job.num}_x", "${hydra.job.num}_${hydra.job.id}", "job_${seed}"])
def test_folder_interpolations_resolve_as_in_hydra(compose_job, subdir):
    (h, _, _), (d, _, _) = both(compose_job, seen, [f"hydra.sweep.subdir={subdir}"])
    assert same(h.return_value["output_dir"], d.return_value["output_dir"])
    assert os.path.basename(d.return_value["output_dir"]) in ("4_x", "4_4", "job_3")


def test_hydra_folder_chdir_and_env_as_in_hydra(compose_job):
    extra = ["hydra.output_subdir=.hydra", "hydra.job.chdir=true", "+hydra.job.env_set.GAITEXP_DRIVER_JOBS_TEST=on"]
    (h, _, _), (d, _, _) = both(compose_job, seen, extra)
    hv, dv = h.return_value, d.return_value
    assert dv["cwd"] == dv["output_dir"] and same(hv["cwd"], dv["cwd"]) and hv["env"] == dv["env"] == "on"
    assert "GAITEXP_DRIVER_JOBS_TEST" not in os.environ and same(h.working_dir, d.working_dir)
    for name in ("config.yaml", "hydra.yaml", "overrides.yaml"):
        h_text, d_text = (open(os.path.join(r.return_value["output_dir"], ".hydra", name)).read() for r in (h, d))
        assert same(h_text, d_text), name


def test_a_failing_task_is_returned_failed(compose_job):
    def fails(cfg):
        raise ValueError("no such data")

    (h, h_calls, _), (d, d_calls, _) = both(compose_job, fails)
    assert h.status is d.status is JobStatus.FAILED and [c[2] for c in d_calls if c[0] == "end"] == [JobStatus.FAILED]
    with pytest.raises(ValueError, match="no such data"):
        d.return_value
