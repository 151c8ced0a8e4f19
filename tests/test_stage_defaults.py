"""Every config entry builds the object Python builds with no arguments: one set of defaults.

The schema of ``conf/<group>/<name>.yaml`` is generated from the stage class's ``__init__``
(``gaitexp.schemas.stage``); these tests compose each entry with no overrides, instantiate it
and compare it with ``cls(**preset)``, parameter by parameter and attribute by attribute.
"""
from __future__ import annotations

import dataclasses
import inspect
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, ListConfig, OmegaConf

from gaitexp.entry.app import conf_dir
from gaitexp.schemas import register_all, stage, stages
from gaitexp.schemas.registry import _SCHEMAS, config_type, init_parameters

STAGES = stages()
ENTRIES = sorted(STAGES)
IDS = [f"{g}={n}" for g, n in ENTRIES]


@pytest.fixture(scope="module")
def composed():
    """(group, name) -> composed group node (no overrides besides the entry choice)."""
    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        out = {(g, n): compose(config_name="config", overrides=[f"{g}={n}"])[g] for g, n in ENTRIES}
    GlobalHydra.instance().clear()
    return out


def plain(x):
    """Config values and Python defaults on one footing: sequences as lists, mappings as dicts."""
    if isinstance(x, (DictConfig, ListConfig)):
        x = OmegaConf.to_container(x, resolve=True)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        x = dataclasses.asdict(x)
    if isinstance(x, Mapping):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    return x


def state(x, depth: int = 0):
    """Comparable snapshot of an object's attributes (recursively; NaN-safe, arrays as lists)."""
    if depth > 8:
        return f"<{type(x).__qualname__}>"
    x = plain(x) if isinstance(x, (DictConfig, ListConfig, Mapping, list, tuple)) else x
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    if x is None or isinstance(x, (bool, int, float, str, Path, re.Pattern)):
        return x
    if isinstance(x, dict):
        return {k: state(v, depth + 1) for k, v in x.items()}
    if isinstance(x, list):
        return [state(v, depth + 1) for v in x]
    if isinstance(x, np.ndarray):
        return ["ndarray", x.dtype.str, state(x.tolist(), depth + 1)]
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return [type(x).__qualname__, state(dataclasses.asdict(x), depth + 1)]
    if callable(x) and hasattr(x, "__qualname__"):
        return f"<callable {x.__qualname__}>"
    if hasattr(x, "__dict__"):
        return [type(x).__qualname__, state(vars(x), depth + 1)]
    return repr(x)


def test_every_entry_is_a_stage():
    """No hand-written schema left: each ConfigStore entry is generated from a class signature."""
    register_all()
    assert set(_SCHEMAS) == set(STAGES)
    yaml_entries = {(p.parent.name, p.stem) for p in conf_dir().glob("*/*.yaml")
                    if p.parent.name not in ("experiment", "hydra")
                    # presets, not stages: a selector and the partial segmentation nodes it merges
                    and p.parent.name not in ("trigger_preset", "trigger_settings")}
    assert yaml_entries == set(STAGES)


@pytest.mark.parametrize("group,name", ENTRIES, ids=IDS)
def test_composed_defaults_are_the_signature_defaults(composed, group, name):
    cls, preset = STAGES[(group, name)]
    node = plain(composed[(group, name)])
    assert get_class(node.pop("_target_")) is cls
    params = init_parameters(cls)
    assert set(node) == set(params), f"{group}/{name}: config keys differ from {cls.__name__}.__init__"
    for key, p in params.items():
        if p.default is inspect.Parameter.empty:
            assert node[key] is not None, f"{group}/{name}: the entry's YAML sets required {key!r}"
            continue
        assert node[key] == plain(preset.get(key, p.default)), f"{group}/{name}.{key}"


@pytest.mark.parametrize("group,name", ENTRIES, ids=IDS)
def test_cli_object_equals_python_object(composed, group, name):
    cls, preset = STAGES[(group, name)]
    node = composed[(group, name)]
    required = {k: node[k] for k, p in init_parameters(cls).items() if p.default is inspect.Parameter.empty}
    from_cli = instantiate(node)
    from_python = cls(**preset, **required)
    assert type(from_cli) is cls
    assert state(from_cli) == state(from_python)


def test_state_sees_a_changed_default(composed):
    """The comparison above can fail: one changed parameter shows up in the state."""
    cls, preset = STAGES[("estimator", "piecewise_sigmoid")]
    assert state(cls(**preset)) != state(cls(**preset, hysteresis_deg=3.0))


def test_config_types():
    @dataclasses.dataclass
    class Group:
        a: float = 1.0

    assert config_type(float) is float
    assert config_type(float | None) == Optional[float]
    assert config_type(tuple[str, ...]) == List[str]
    assert config_type(list[str] | None) == Optional[List[str]]
    assert config_type(Mapping[str, str]) == Dict[str, str]
    assert config_type(tuple[str, ...] | list[str]) == List[str]
    assert config_type(str | int) is Any  # OmegaConf has no unions
    assert config_type(Group) is Group
    assert config_type(inspect.Parameter.empty) is Any


@dataclasses.dataclass
class Gains:
    kp: float = 1.0


class Toy:
    def __init__(self, n: int = 3, names: tuple[str, ...] = ("a",), gains: Gains = Gains(), root: str | None = None):
        pass


def test_generated_schema_copies_mutable_defaults_and_checks_presets():
    stage("test_group", "toy", preset={"n": 5})(Toy)
    conf = _SCHEMAS.pop(("test_group", "toy"))
    from gaitexp.schemas.registry import _STAGES

    _STAGES.pop(("test_group", "toy"))
    assert conf.__name__ == "ToyConf" and conf.__module__ == __name__
    one, two = conf(), conf()
    assert one.n == 5 and one.names == ["a"] and one.names is not two.names and one.gains is not two.gains
    cfg = OmegaConf.structured(conf)
    assert OmegaConf.to_container(cfg) == {"_target_": f"{__name__}.Toy", "n": 5, "names": ["a"],
                                           "gains": {"kp": 1.0}, "root": None}
    with pytest.raises(Exception, match="n"):
        OmegaConf.merge(cfg, {"n": "three"})
    with pytest.raises(TypeError, match="not parameters"):
        stage("test_group", "bad", preset={"nn": 1})(Toy)
