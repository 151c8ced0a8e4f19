"""Config schemas of the pipeline stages, stored in Hydra's ConfigStore as ``schema/<group>/<name>``.

Their own group keeps them out of the options Hydra lists for ``<group>`` (after a typo, say):
those are the entries of ``conf/<group>/``, each of which starts from its schema
(``defaults: [/schema/<group>/<name>@_here_, _self_]``).

A stage's parameters and defaults are written once, in its class's ``__init__`` signature;
``@stage(group, name)`` builds the schema dataclass from it (``_target_`` = the class, one
typed field per parameter), so ``gaitexp`` and Python construct the same object by default.
"""
from __future__ import annotations

import copy
import dataclasses
import importlib
import inspect
import pkgutil
import sys
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, Dict, List, Optional

from omegaconf import MISSING

SCHEMA_GROUP = "schema"  # ConfigStore group of the schemas: schema/<group>/<name>
_SCHEMAS: dict[tuple[str, str], type] = {}
#: (group, name) -> (stage class, preset): the class an entry builds and its entry-specific defaults
_STAGES: dict[tuple[str, str], tuple[type, dict]] = {}

#: packages whose modules declare schemas (imported by register_all)
SCHEMA_PACKAGES = (
    "gaitexp.datasets",
    "gaitexp.segmentation",
    "gaitexp.estimators",
    "gaitexp.smoothers",
    "gaitexp.control",
    "gaitexp.plant",
    "gaitexp.evaluation",
    "gaitexp.tracking",
)

_PRIMITIVES = (int, float, bool, str)


def conf_name(group: str, name: str) -> str:
    """Schema class name of entry ``group/name``: ``time_based`` -> ``TimeBasedConf``,
    ``smoother/none`` -> ``NoSmootherConf`` (the name compose errors show)."""
    if name == "none":
        return f"No{group[:1].upper()}{group[1:]}Conf"
    return "".join(p[:1].upper() + p[1:] for p in name.split("_")) + "Conf"


def config_type(tp) -> Any:
    """The OmegaConf field type for a parameter annotation: primitives, dataclasses, Optional,
    sequences as ``List[...]``, mappings as ``Dict[str, ...]``; ``Any`` for what OmegaConf lacks."""
    if tp is inspect.Parameter.empty or tp is Any:
        return Any
    if tp in _PRIMITIVES or (isinstance(tp, type) and dataclasses.is_dataclass(tp)):
        return tp
    if tp in (list, tuple) or tp is Sequence:
        return List[Any]
    if tp is dict or tp is Mapping:
        return Dict[str, Any]
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        members = [a for a in args if a is not type(None)]
        mapped = {config_type(a) for a in members}
        inner = mapped.pop() if len(mapped) == 1 else Any
        return Optional[inner] if len(members) < len(args) and inner is not Any else inner
    if origin in (list, tuple, Sequence, typing.Sequence):
        items = [a for a in args if a is not Ellipsis]
        inner = config_type(items[0]) if len(set(items)) == 1 else Any
        return List[inner] if inner is Any or inner in _PRIMITIVES else List[Any]
    if origin in (dict, Mapping, typing.Mapping):
        inner = config_type(args[1]) if len(args) == 2 else Any
        return Dict[str, inner if inner in _PRIMITIVES else Any]
    return Any


def _config_value(value):
    """A default as a config value: tuples/sequences -> lists, mappings -> dicts (recursively)."""
    if isinstance(value, Mapping):
        return {k: _config_value(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_config_value(v) for v in value]
    return value


def _field(default):
    if default is inspect.Parameter.empty:
        return dataclasses.field(default=MISSING)
    if dataclasses.is_dataclass(default) and not isinstance(default, type):
        return dataclasses.field(default_factory=lambda d=default: copy.deepcopy(d))
    value = _config_value(default)
    if isinstance(value, (list, dict)):
        return dataclasses.field(default_factory=lambda v=value: copy.deepcopy(v))
    return dataclasses.field(default=value)


def init_parameters(cls: type) -> dict[str, inspect.Parameter]:
    """The keyword parameters of ``cls.__init__`` (no self, ``*args``, ``**kwargs``)."""
    sig = inspect.signature(cls.__init__)
    skip = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
    return {k: p for i, (k, p) in enumerate(sig.parameters.items()) if i > 0 and p.kind not in skip}


def schema_from_init(cls: type, schema_name: str, target: str, preset: Mapping | None = None) -> type:
    """Dataclass ``schema_name`` with ``_target_ = target`` and one field per ``__init__``
    parameter (its annotation mapped by ``config_type``, its default or the preset's value)."""
    preset = dict(preset or {})
    params = init_parameters(cls)
    unknown = sorted(set(preset) - set(params))
    if unknown:
        raise TypeError(f"{schema_name}: preset {unknown} are not parameters of {cls.__qualname__}.__init__")
    hints = typing.get_type_hints(cls.__init__)
    fields = [("_target_", str, dataclasses.field(default=target))]
    for k, p in params.items():
        fields.append((k, config_type(hints.get(k, p.annotation)), _field(preset.get(k, p.default))))
    conf = dataclasses.make_dataclass(schema_name, fields)
    conf.__module__ = cls.__module__
    conf.__doc__ = f"Schema of ``{target}``, generated from its ``__init__`` signature."
    return conf


def stage(group: str, name: str, *, target: str | None = None, preset: Mapping | None = None):
    """Class decorator: config entry ``group/name`` builds this class; its schema is generated
    from ``__init__`` (``preset``: entry-specific defaults, e.g. ``{"partner": "derivative"}``;
    ``target``: the import path when it is not ``<module>.<class>``). Stack it for variants."""

    def deco(cls):
        schema_name = conf_name(group, name)
        conf = schema_from_init(cls, schema_name, target or f"{cls.__module__}.{cls.__qualname__}", preset)
        module = sys.modules[cls.__module__]
        if getattr(module, schema_name, conf) is not conf and (group, name) not in _SCHEMAS:
            raise TypeError(f"{cls.__module__}.{schema_name} already exists (stage {group}/{name})")
        setattr(module, schema_name, conf)  # importable by name, so configs pickle to sweep workers
        _SCHEMAS[(group, name)] = conf
        _STAGES[(group, name)] = (cls, dict(preset or {}))
        return cls

    return deco


def as_dict(group) -> dict:
    """A nested parameter group (a dataclass default, or a dict / DictConfig from a config) as a dict."""
    if dataclasses.is_dataclass(group) and not isinstance(group, type):
        return dataclasses.asdict(group)
    return dict(group)


def stages() -> dict[tuple[str, str], tuple[type, dict]]:
    """Every ``@stage`` entry: (group, name) -> (class, preset); imports the stage modules."""
    _import_all()
    return dict(_STAGES)


def _import_all() -> None:
    for pkg_name in SCHEMA_PACKAGES:
        pkg = importlib.import_module(pkg_name)
        for mod in pkgutil.walk_packages(pkg.__path__, prefix=pkg_name + "."):
            importlib.import_module(mod.name)


_STORED: dict = {}  # ConfigStore instance -> the schemas stored in it


def register_all() -> dict[tuple[str, str], type]:
    """Import every schema-declaring module and store the schemas (idempotent: once per
    ConfigStore and set of schemas; storing them again took ~80 ms per call, e.g. per
    ``gaitexp.compose``)."""
    from hydra.core.config_store import ConfigStore

    from .root import register_root

    cs = ConfigStore.instance()
    if _STORED.get(id(cs)) == set(_SCHEMAS) and _SCHEMAS:
        return dict(_SCHEMAS)
    _import_all()
    for (group, name), cls in _SCHEMAS.items():
        cs.store(group=f"{SCHEMA_GROUP}/{group}", name=name, node=cls)
    register_root(cs)
    _STORED[id(cs)] = set(_SCHEMAS)
    return dict(_SCHEMAS)
