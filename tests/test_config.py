"""Every config entry composes and instantiates; typed schemas reject typos at compose time."""
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import ConfigCompositionException
from hydra.utils import instantiate
from omegaconf.errors import ConfigKeyError, ValidationError

from gaitexp.entry.app import conf_dir, group_listing
from gaitexp.schemas import register_all

from .conftest import PROJECT, run_cli

CONF = conf_dir()
GROUPS = sorted(p.name for p in CONF.iterdir() if p.is_dir() and p.name not in ("experiment", "hydra"))
#: groups that add settings to another node (no node of their own): the trigger presets
PRESET_GROUPS = ("trigger_preset", "trigger_settings")
ENTRIES = [(g, f.stem) for g in GROUPS if g not in PRESET_GROUPS for f in sorted((CONF / g).glob("*.yaml"))]
EXPERIMENTS = sorted(f.stem for f in (CONF / "experiment").glob("*.yaml"))


@pytest.fixture(scope="module", autouse=True)
def hydra_ctx():
    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        yield
    GlobalHydra.instance().clear()


def test_conf_is_the_project_folder():
    assert CONF == PROJECT / "conf"
    assert {"dataset", "segmentation", "estimator", "smoother", "controller", "plant", "evaluation", "tracking"} <= set(GROUPS)


@pytest.mark.parametrize("group,entry", ENTRIES, ids=[f"{g}={e}" for g, e in ENTRIES])
def test_every_entry_composes_and_instantiates(group, entry):
    cfg = compose(config_name="config", overrides=[f"{group}={entry}"])
    node = cfg[group]
    assert "_target_" in node, f"{group}/{entry} has no _target_"
    obj = instantiate(node)
    assert obj is not None


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_experiment_bundle_composes(name):
    cfg = compose(config_name="config", overrides=[f"+experiment={name}"])
    assert cfg.estimator._target_


THIGH_REALTIME = {"stance_bump_swing_deg": 20.0, "stance_bump_phase": 0.4, "delay_max_s": 0.3}
THIGH_OFFLINE = {"stance_bump_swing_deg": 0.0, "stance_bump_phase": 0.5, "delay_max_s": 0.0}


def trigger_settings(overrides):
    seg = compose(config_name="config", overrides=overrides).segmentation
    return {k: seg[k] for k in THIGH_REALTIME} if "stance_bump_swing_deg" in seg else None


@pytest.mark.parametrize("overrides,expected", [
    (["segmentation=thigh"], THIGH_OFFLINE),  # offline thigh jobs: the trigger's own defaults
    (["+experiment=realtime", "segmentation=thigh"], THIGH_REALTIME),  # the device: trigger_preset=realtime
    (["+experiment=realtime", "segmentation=thigh", "trigger_preset=offline"], THIGH_OFFLINE),
    (["+experiment=realtime", "segmentation=thigh", "segmentation.delay_max_s=0"], {**THIGH_REALTIME, "delay_max_s": 0.0}),
    (["trigger_preset=realtime", "segmentation=thigh"], THIGH_REALTIME),
    (["+experiment=realtime"], None),  # foot_acc: no realtime settings file, none of the thigh keys
])
def test_trigger_preset_merges_its_settings_into_the_segmentation(overrides, expected):
    assert trigger_settings(overrides) == expected


#: the device's tracker noise (chosen subject-wise on HipExo, docs/streaming.md); kalman_fused's own defaults differ
DEVICE_NOISE = {"sigma_b": 0.01, "time_noise_scale": 1.0, "thigh_noise_scale": 1.5}


@pytest.mark.parametrize("overrides", [["+experiment=realtime"], ["+experiment=realtime", "segmentation=thigh"],
                                       ["+experiment=realtime", "segmentation=events", "smoother.wrap=false"]])
def test_realtime_tracker_has_the_device_noise_settings(overrides):
    sm = compose(config_name="config", overrides=overrides).smoother
    assert {k: sm[k] for k in DEVICE_NOISE} == DEVICE_NOISE
    plain = compose(config_name="config", overrides=["smoother=kalman_fused"]).smoother
    assert {k: plain[k] for k in DEVICE_NOISE} == {"sigma_b": 0.2, "time_noise_scale": 1.5, "thigh_noise_scale": 2.0}
    again = compose(config_name="config", overrides=[*overrides, "smoother.sigma_b=0.2"]).smoother
    assert again.sigma_b == 0.2  # the command line still wins


def test_realtime_foot_acc_trigger_is_the_offline_one():
    online = compose(config_name="config", overrides=["+experiment=realtime"]).segmentation
    offline = compose(config_name="config", overrides=["segmentation=foot_acc"]).segmentation
    assert online == offline


def test_mistyped_key_fails_naming_it():
    with pytest.raises((ConfigCompositionException, ConfigKeyError)) as exc:
        compose(config_name="config", overrides=["estimator.retracton=false"])
    assert "retracton" in str(exc.value)


def test_wrong_type_fails_naming_key():
    with pytest.raises((ConfigCompositionException, ValidationError)) as exc:
        compose(config_name="config", overrides=["estimator.hysteresis_deg=lots"])
    assert "hysteresis_deg" in str(exc.value)


def test_unknown_top_level_key_fails():
    with pytest.raises((ConfigCompositionException, ConfigKeyError)) as exc:
        compose(config_name="config", overrides=["sede=3"])
    assert "sede" in str(exc.value)


def test_help_lists_groups_and_entries(tmp_path: Path):
    proc = run_cli(["--help"], cwd=tmp_path, timeout=120)
    for group in GROUPS:
        assert f"{group}:" in proc.stdout
    assert "piecewise_sigmoid" in proc.stdout and "base_" not in proc.stdout
    assert group_listing().count("\n") >= len(GROUPS) - 1


@pytest.mark.parametrize("group", [g for g in GROUPS if g != "trigger_settings"])  # chosen by trigger_preset
def test_a_mistyped_entry_lists_only_the_entries_a_user_can_choose(group):
    """Hydra's answer to ``estimator=piecewise`` lists the group's options: the entries of
    ``conf/<group>/``, not the typed schemas (registered as ``schema/<group>/<name>``)."""
    from hydra.errors import MissingConfigException

    with pytest.raises(MissingConfigException) as exc:
        compose(config_name="config", overrides=[f"{group}=no_such_entry"])
    listed = str(exc.value).split(f"Available options in '{group}':")[1].split("Config search path")[0].split()
    assert listed == sorted(f.stem for f in (CONF / group).glob("*.yaml"))


def test_cli_mistyped_override_fails_fast(tmp_path: Path):
    proc = run_cli(["estimator.retracton=false"], cwd=tmp_path, check=False, timeout=120)
    assert proc.returncode != 0
    assert "retracton" in proc.stderr + proc.stdout
    assert not (tmp_path / "outputs" / "mlflow.db").exists()
