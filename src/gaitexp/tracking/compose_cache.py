"""Per-process cache of composed defaults lists: a sweep job's compose in milliseconds.

Hydra composes every job from scratch (parse the overrides, build the defaults tree, load
and merge ~30 YAML files and structured configs): ~0.2 s per job for gaitexp's config tree,
the largest per-job cost of a sweep whose jobs compute for ~0.1 s. Jobs of one sweep differ
mostly in *value* overrides (``seed=3``, ``smoother.sigma_b=0.5``), which Hydra applies
after the merge. ``CachingConfigLoader`` therefore caches, per process, the merged config of
each distinct set of *defaults-affecting* overrides (config-group choices, ``+group=``,
``~group``, and all ``hydra.*`` overrides) and applies each job's value overrides to a copy,
exactly as Hydra's ``ConfigLoaderImpl._load_configuration_impl`` does (same classification
of overrides, same order, same struct/readonly flags, same ``hydra.overrides`` / ``choices``
/ ``override_dirname`` bookkeeping; ``tests/test_compose_cache.py`` checks the result equals
Hydra's own compose, errors included). Written against Hydra 1.3 (pinned ``<1.4``).

The cache lives in this module (a loky / Ray worker keeps it across the jobs it runs; the
loader object itself is pickled per task; not under ``hydra_plugins/``, whose modules Hydra
re-executes at every plugin scan, i.e. at every joblib job) and holds at most
``MAX_ENTRIES`` configs. The config repository used to classify overrides (group or value)
is cached the same way, per search path and ``hydra.*`` overrides; a cache miss composes
with a fresh one, as Hydra does.
Editing a YAML file *during* a sweep is not picked up by workers that already composed it.
"""
from __future__ import annotations

import copy
import os
from collections import OrderedDict

from hydra._internal.config_loader_impl import ConfigLoaderImpl, get_overrides_dirname
from hydra._internal.defaults_list import create_defaults_list
from hydra.conf import ConfigSourceInfo
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import Override
from hydra.core.utils import JobRuntime
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict

MAX_ENTRIES = 32
_CACHE: OrderedDict[tuple, tuple] = OrderedDict()
_REPOS: dict[tuple, object] = {}
STATS = {"hits": 0, "misses": 0}


def clear() -> None:
    _CACHE.clear()
    _REPOS.clear()
    STATS.update(hits=0, misses=0)


def _is_value_override(o: Override, repo) -> bool:
    """Hydra's own split (``defaults_list.Overrides``): applied after the merge, not a defaults change."""
    if o.is_sweep_override() or o.is_hydra_override():
        return False
    return isinstance(o.value(), dict) or not repo.group_exists(o.key_or_group)


class CachingConfigLoader(ConfigLoaderImpl):
    """``ConfigLoaderImpl`` with the per-process defaults-list cache described above."""

    @classmethod
    def wrap(cls, loader: ConfigLoaderImpl) -> CachingConfigLoader:
        if isinstance(loader, cls) or type(loader) is not ConfigLoaderImpl:
            return loader  # already cached, or somebody else's loader: leave it alone
        new = cls.__new__(cls)
        new.__dict__.update(loader.__dict__)
        return new

    def _load_configuration_impl(
        self,
        config_name,
        overrides,
        run_mode: RunMode,
        from_shell: bool = True,
        validate_sweep_overrides: bool = True,
    ) -> DictConfig:
        from hydra import __version__, version

        self.ensure_main_config_source_available()
        parsed = OverridesParser.create().parse_overrides(overrides=overrides)
        if validate_sweep_overrides:
            self.validate_sweep_overrides_legal(overrides=parsed, run_mode=run_mode, from_shell=from_shell)
        search_path = tuple((e.provider, e.path) for e in self.config_search_path.get_path())
        hydra_lines = [o.input_line for o in parsed if o.is_hydra_override()]
        repo_key = (search_path, config_name, tuple(hydra_lines))
        if repo_key not in _REPOS:  # only hydra.searchpath overrides shape the repository
            _REPOS[repo_key] = self._parse_overrides_and_create_caching_repo(config_name, hydra_lines)[1]
        is_value = [_is_value_override(o, _REPOS[repo_key]) for o in parsed]
        values = [o for o, v in zip(parsed, is_value) if v]
        shaping = [o for o, v in zip(parsed, is_value) if not v]
        key = (search_path, config_name, run_mode, tuple(o.input_line for o in shaping))
        hit = _CACHE.get(key)
        if hit is None:
            STATS["misses"] += 1
            repo = self._parse_overrides_and_create_caching_repo(config_name, overrides)[1]
            defaults = create_defaults_list(
                repo=repo, config_name=config_name, overrides_list=shaping, prepend_hydra=True,
                skip_missing=run_mode == RunMode.MULTIRUN,
            )  # fmt: skip
            base = self._compose_config_from_defaults_list(defaults=defaults.defaults, repo=repo)
            OmegaConf.set_struct(base, True)
            OmegaConf.set_readonly(base.hydra, False)
            ConfigLoaderImpl._apply_overrides_to_config(defaults.config_overrides, base)  # hydra.* values
            sources = [ConfigSourceInfo(path=x.path, schema=x.scheme(), provider=x.provider) for x in repo.get_sources()]
            hit = (base, dict(defaults.overrides.known_choices), sources)
            _CACHE[key] = hit
            while len(_CACHE) > MAX_ENTRIES:
                _CACHE.popitem(last=False)
        else:
            STATS["hits"] += 1
            _CACHE.move_to_end(key)
        base, choices, sources = hit
        cfg = copy.deepcopy(base)
        ConfigLoaderImpl._apply_overrides_to_config(values, cfg)

        # from here on: Hydra 1.3's _load_configuration_impl, line for line
        app_overrides = []
        for override in parsed:
            if override.is_hydra_override():
                cfg.hydra.overrides.hydra.append(override.input_line)
            else:
                cfg.hydra.overrides.task.append(override.input_line)
                app_overrides.append(override)
        with open_dict(cfg.hydra):
            cfg.hydra.runtime.choices.update(choices)
            for key_ in cfg.hydra.job.env_copy:
                cfg.hydra.job.env_set[key_] = os.environ[key_]
        cfg.hydra.runtime.version = __version__
        cfg.hydra.runtime.version_base = version.getbase()
        cfg.hydra.runtime.cwd = os.getcwd()
        cfg.hydra.runtime.config_sources = copy.deepcopy(sources)
        if "name" not in cfg.hydra.job:
            cfg.hydra.job.name = JobRuntime().get("name")
        cfg.hydra.job.override_dirname = get_overrides_dirname(
            overrides=app_overrides,
            kv_sep=cfg.hydra.job.config.override_dirname.kv_sep,
            item_sep=cfg.hydra.job.config.override_dirname.item_sep,
            exclude_keys=cfg.hydra.job.config.override_dirname.exclude_keys,
        )
        cfg.hydra.job.config_name = config_name
        return cfg
