"""Collects ``@schema`` dataclasses and stores them in Hydra's ConfigStore as ``<group>/base_<name>``."""
from __future__ import annotations

import importlib
import pkgutil

_SCHEMAS: dict[tuple[str, str], type] = {}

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


def schema(group: str, name: str):
    """Class decorator: register a dataclass as the schema of config entry ``group/name``."""

    def deco(cls):
        _SCHEMAS[(group, name)] = cls
        return cls

    return deco


def _import_all() -> None:
    for pkg_name in SCHEMA_PACKAGES:
        pkg = importlib.import_module(pkg_name)
        for mod in pkgutil.walk_packages(pkg.__path__, prefix=pkg_name + "."):
            importlib.import_module(mod.name)


def register_all() -> dict[tuple[str, str], type]:
    """Import every schema-declaring module and store the schemas (idempotent)."""
    from hydra.core.config_store import ConfigStore

    from .root import register_root

    _import_all()
    cs = ConfigStore.instance()
    for (group, name), cls in _SCHEMAS.items():
        cs.store(group=group, name=f"base_{name}", node=cls)
    register_root(cs)
    return dict(_SCHEMAS)
