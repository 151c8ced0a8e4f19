"""A Hydra ``ConfigLoader`` that composes each distinct selection of config-group entries once
per process and gives every job of that selection its own copy, with the job's value
overrides applied the way Hydra applies them.

Hydra's ``load_sweep_config`` builds a job's config in two steps (``ConfigLoaderImpl``):
the defaults tree from the config-group overrides (``estimator=atan2_int``,
``+experiment=best``, ``hydra/launcher=joblib``) and the merge of every config it lists
(~0.2 s for gaitexp's tree), then the value overrides (``seed=3``, ``dataset.root=...``)
applied one after another to that composed config, then the ``hydra.overrides`` /
``hydra.job.override_dirname`` / ``hydra.runtime`` bookkeeping. Jobs that differ only in
values (``seed=range(40)``) repeat the first step unchanged. Here that step is Hydra's own
``load_sweep_config`` of the job's group and ``hydra.*`` overrides alone, kept per process
(a template); a job is a copy of it (unpickled from the template pickled once: ~1 ms
against ~5 ms for ``copy.deepcopy``, the same config; a deep copy where the template does
not pickle), its value overrides applied by Hydra 1.3's rules
with OmegaConf's public API (:func:`apply_value_overrides`), and the bookkeeping redone as
Hydra does it. A job whose fast path raises (a bad key, a type
error) is composed by Hydra, so its error is Hydra's own. With ``hydra.searchpath`` set
(primary config or override) every job is Hydra's compose. ``tests/test_compose_memo.py``
compares the configs with Hydra's on group, value, ``+experiment``, ``hydra.*``,
interpolation and deletion overrides.

The templates live in this module (a loky worker keeps them between the jobs it runs,
the check's compose included), keyed by the loader's epoch (a new one per sweep: a conf
file edited between two sweeps of one process is read again), the config name, the
multirun's ``hydra.*`` overrides and the job's group overrides in order.

With a ``share_dir`` (the joblib launcher on 2+ workers: ``parallel_check``), a job's
composed config is also pickled there (cloudpickle, as loky ships Hydra's state: ~30 kB,
~2 ms to load against ~0.13 s to compose), so the worker that runs a job loads what the
worker that checked it composed.
"""
from __future__ import annotations

import copy
import hashlib
import importlib
import os
import pickle
import uuid
from collections import OrderedDict
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from hydra.core.config_loader import ConfigLoader
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.types import HydraContext
from omegaconf import DictConfig, OmegaConf, open_dict

from .delegating_loader import DelegatingLoader

MAX_TEMPLATES = 32  # distinct group selections kept per process (~0.3 MB each)
# Kept when Hydra's plugin scan runs this file again in the same module (Hydra's joblib launcher
# re-creates its Plugins singleton, and so re-scans, in every job of a worker).
_TEMPLATES: "OrderedDict[tuple, Template]" = globals().get("_TEMPLATES", OrderedDict())


MAX_PARSED = 4096  # override strings kept parsed per process
_PARSED: Dict[str, object] = {}


class Template:
    """A composed template and its pickle (None where it does not pickle): every job's copy
    is unpickled from the same bytes, ~5x faster than ``copy.deepcopy`` of the config."""

    def __init__(self, cfg: DictConfig) -> None:
        self.cfg = cfg
        try:
            self.blob: Optional[bytes] = pickle.dumps(cfg, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # e.g. a class of the config not importable by its name
            self.blob = None

    def copy(self) -> DictConfig:
        if self.blob is not None:
            try:
                return pickle.loads(self.blob)
            except Exception:
                self.blob = None
        return copy.deepcopy(self.cfg)


class FastPathDeclined(Exception):
    """An override the fast path leaves to Hydra's compose (which then raises Hydra's own error)."""


def parsed_overrides(overrides: List[str]) -> list:
    """Hydra's ``parse_overrides`` of the list, each string parsed once per process (~0.5 ms a
    string; the jobs of a sweep share all their overrides but one or two); a string that does
    not parse raises Hydra's own error. The ``Override`` objects are shared: only read."""
    out = []
    for s in overrides:
        o = _PARSED.get(s)
        if o is None:
            (o,) = OverridesParser.create().parse_overrides(overrides=[s])
            if len(_PARSED) >= MAX_PARSED:
                _PARSED.clear()
            _PARSED[s] = o
        out.append(o)
    return out


def apply_value_overrides(overrides: list, cfg: DictConfig) -> None:
    """Hydra 1.3's value-override rules (``key=v``, ``+key=v``, ``++key=v``, ``~key[=v]``) with
    OmegaConf's public API; anything Hydra would reject raises, so the caller composes the job
    with Hydra and the user sees Hydra's error."""
    for o in overrides:
        if o.package is not None:
            raise FastPathDeclined(o.input_line)
        key, value = o.key_or_group, o.value()
        if isinstance(value, (dict, list)):  # the parsed override is shared between jobs (``parsed_overrides``)
            value = copy.deepcopy(value)
        if o.is_delete():
            current = OmegaConf.select(cfg, key, throw_on_missing=False)
            if current is None or (value is not None and value != current):
                raise FastPathDeclined(o.input_line)
            parent, _, leaf = key.rpartition(".")
            with open_dict(cfg):
                del (OmegaConf.select(cfg, parent) if parent else cfg)[leaf]
        elif o.is_add():
            if OmegaConf.select(cfg, key, throw_on_missing=False) is not None and not isinstance(value, (dict, list)):
                raise FastPathDeclined(o.input_line)
            OmegaConf.update(cfg, key, value, merge=True, force_add=True)
        elif o.is_force_add():
            OmegaConf.update(cfg, key, value, merge=True, force_add=True)
        else:
            OmegaConf.update(cfg, key, value, merge=True)


def overrides_dirname(overrides: list, exclude_keys, item_sep: str, kv_sep: str) -> str:
    """``hydra.job.override_dirname`` as Hydra 1.3 forms it: the sorted override lines not
    excluded, joined by ``item_sep``, every ``=`` replaced by ``kv_sep``."""
    lines = sorted(o.input_line for o in overrides if o.key_or_group not in exclude_keys)
    return item_sep.join(lines).replace("=", kv_sep)


class MemoisedCompose(DelegatingLoader):
    """Hydra's loader, with ``load_sweep_config`` memoised per group selection (see module)."""

    def __init__(self, loader: ConfigLoader, share_dir: Optional[str] = None) -> None:
        super().__init__(loader)
        self.share_dir = share_dir  # a folder the processes of one sweep hand each other composed jobs in
        self.epoch = uuid.uuid4().hex
        self.groups: Dict[str, set] = {}
        self.templates_made = 0  # Hydra composes of a template in this process (tests, profiles)
        self.jobs_composed_by_hydra = 0  # jobs the fast path left to Hydra's compose

    def __reduce__(self):
        """Rebuilt by this module as imported where it is loaded (Hydra's plugin scan may load
        this file a second time: the class pickled by reference would not be found as itself),
        so a worker's templates are its module's, kept between the jobs it runs."""
        here = importlib.import_module(__name__)
        return here._rebuilt, (self.loader, self.share_dir, self.epoch, self.groups)

    # ---------------------------------------------------------------- the fast path
    def is_group(self, key: str) -> bool:
        parent, _, name = key.rpartition("/")
        if parent not in self.groups:
            self.groups[parent] = set(self.loader.list_groups(parent))
        return name in self.groups[parent]

    def split(self, overrides: List[str]) -> Optional[Tuple[list, List[bool]]]:
        """The parsed overrides and, per override, whether it is a value override (not a group
        entry, not ``hydra.*``) as Hydra's defaults list tells them apart
        (``defaults_list.Overrides``); None where the fast path does not apply."""
        parsed = parsed_overrides(overrides)
        is_value = []
        for o in parsed:
            if o.is_sweep_override() or o.get_key_element().lstrip("~+") == "hydra.searchpath":
                return None
            is_value.append(not o.is_hydra_override() and (isinstance(o.value(), dict) or not self.is_group(o.key_or_group)))
        return parsed, is_value

    def load_sweep_config(self, master_config: DictConfig, sweep_overrides: List[str]) -> DictConfig:
        """Hydra's ``load_sweep_config`` result: from the shared folder when a process of this
        sweep composed the same job already, else from this process's template (made once)."""
        shared = self.shared_file(master_config, sweep_overrides)
        if shared is not None:
            from joblib.externals import cloudpickle  # as loky ships Hydra's state: Hydra reloads plugin modules
        if shared is not None and shared.is_file():
            try:
                cfg = cloudpickle.loads(shared.read_bytes())
                cfg.hydra.runtime.cwd = os.getcwd()
                OmegaConf.copy_cache(from_config=master_config, to_config=cfg)
                return cfg
            except Exception:  # a partial or foreign file: composed again below
                pass
        cfg = self.compose(master_config, sweep_overrides)
        if shared is not None:
            try:
                tmp = shared.with_name(f"{shared.name}.{os.getpid()}.tmp")
                tmp.write_bytes(cloudpickle.dumps(cfg))
                os.replace(tmp, shared)  # whole or absent for a reader
            except Exception:
                pass
        return cfg

    def shared_file(self, master_config: DictConfig, sweep_overrides: List[str]) -> Optional[Path]:
        if not self.share_dir:
            return None
        hydra_overrides = OmegaConf.to_container(master_config.hydra.overrides.hydra)
        ident = repr((self.epoch, master_config.hydra.job.config_name, hydra_overrides, list(sweep_overrides)))
        return Path(self.share_dir) / f"{hashlib.sha1(ident.encode()).hexdigest()}.pkl"

    def compose(self, master_config: DictConfig, sweep_overrides: List[str]) -> DictConfig:
        hydra_overrides = list(OmegaConf.to_container(master_config.hydra.overrides.hydra))
        try:
            plan = self.split(hydra_overrides + list(sweep_overrides))
        except Exception:
            plan = None  # Hydra's parser error, raised below by Hydra itself
        if plan is None or OmegaConf.select(master_config, "hydra.searchpath", default=None):
            self.jobs_composed_by_hydra += 1
            return self.loader.load_sweep_config(master_config, sweep_overrides)
        parsed, is_value = plan
        own = list(zip(sweep_overrides, is_value[len(hydra_overrides):]))
        key = (self.epoch, master_config.hydra.job.config_name, tuple(hydra_overrides), tuple(o for o, v in own if not v))
        template = _TEMPLATES.get(key)
        if template is None:
            template = Template(self.loader.load_sweep_config(master_config, [o for o, v in own if not v]))
            self.templates_made += 1
            _TEMPLATES[key] = template
            while len(_TEMPLATES) > MAX_TEMPLATES:
                _TEMPLATES.popitem(last=False)
        else:
            _TEMPLATES.move_to_end(key)
        try:
            cfg = self.with_values(template, parsed, is_value)
        except Exception:  # Hydra's own compose raises Hydra's own error (or composes it)
            self.jobs_composed_by_hydra += 1
            return self.loader.load_sweep_config(master_config, sweep_overrides)
        OmegaConf.copy_cache(from_config=master_config, to_config=cfg)
        return cfg

    @staticmethod
    def with_values(template: Template, parsed: list, is_value: List[bool]) -> DictConfig:
        """The template's copy with the value overrides applied and Hydra's bookkeeping redone
        (``ConfigLoaderImpl._load_configuration_impl`` after its defaults-list compose)."""
        cfg = template.copy()
        apply_value_overrides([o for o, v in zip(parsed, is_value) if v], cfg)
        app = [o for o in parsed if not o.is_hydra_override()]  # Hydra's task overrides, in order
        cfg.hydra.overrides.task = [o.input_line for o in app]
        with open_dict(cfg.hydra):
            for k in cfg.hydra.job.env_copy:
                cfg.hydra.job.env_set[k] = os.environ[k]
        cfg.hydra.runtime.cwd = os.getcwd()
        cfg.hydra.job.override_dirname = overrides_dirname(
            overrides=app,
            kv_sep=cfg.hydra.job.config.override_dirname.kv_sep,
            item_sep=cfg.hydra.job.config.override_dirname.item_sep,
            exclude_keys=cfg.hydra.job.config.override_dirname.exclude_keys,
        )
        return cfg


def _rebuilt(loader: ConfigLoader, share_dir: Optional[str], epoch: str, groups: dict) -> MemoisedCompose:
    memo = MemoisedCompose(loader, share_dir)
    memo.epoch, memo.groups = epoch, groups
    return memo


def memoised(hydra_context: HydraContext, share_dir: Optional[str] = None) -> HydraContext:
    """The same Hydra context, its config loader memoised (a new epoch: this sweep's templates;
    ``share_dir``: composed jobs handed from one process of the sweep to another)."""
    loader = hydra_context.config_loader
    if isinstance(loader, MemoisedCompose):
        loader = loader.loader
    return HydraContext(config_loader=MemoisedCompose(loader, share_dir), callbacks=hydra_context.callbacks)
