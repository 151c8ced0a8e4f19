"""Content hash of a job's composed config: the identity a resumed sweep matches jobs by.

The hash covers the resolved task config (every stage, seed) minus ``NOT_RESULT_KEYS``,
the top-level keys that cannot change a job's numbers: ``tracking`` (store URI, resume
switch), ``hydra`` (runtime, output dirs, launcher), ``name`` (the MLflow experiment) and
``figures`` (plot settings), ``cache`` (the prepared-data cache gives equal results). The same job hashes the same in any sweep, pipeline or
single run, in any position, on any launcher: this is the one job identity of gaitexp.
"""
from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

#: tag holding the hash on every job run
HASH_TAG = "gaitexp.config_hash"
NOT_RESULT_KEYS = ("tracking", "hydra", "name", "figures", "cache")


def hashable_config(cfg: DictConfig | dict, exclude: tuple[str, ...] | list[str] = NOT_RESULT_KEYS) -> dict:
    """The resolved config as plain data, without the excluded top-level keys (never resolved:
    a sweep's composed config, its ``hydra`` node included, hashes like the job's task config)."""
    skip = set(exclude)
    if not isinstance(cfg, DictConfig):
        return {k: v for k, v in dict(cfg).items() if k not in skip}
    out = {}
    for k in cfg:
        if k in skip:
            continue
        if OmegaConf.is_missing(cfg, k):
            out[k] = "???"  # as ``to_container`` gives a missing value
            continue
        v = cfg[k]
        out[k] = OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
    return out


def config_hash(cfg: DictConfig | dict, exclude: tuple[str, ...] | list[str] = NOT_RESULT_KEYS, code: str | None = None,
                inputs: list | None = None) -> str:
    """sha256 (hex, 64 chars) of the canonical JSON of ``hashable_config(cfg)``, the code
    version (default: :func:`code_version`) and the input files' fingerprints (see
    :func:`input_fingerprints`): a code change or a changed data file is a new job."""
    data = {"config": hashable_config(cfg, exclude), "code": code_version() if code is None else code}
    if inputs:
        data["inputs"] = [list(x) for x in inputs]
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


#: parts of the package that cannot change a job's numbers (the ways in, reports, the job's folder and run, export)
NOT_RESULT_CODE = ("entry", "pipelines", "tracking", "export")


@lru_cache(maxsize=1)
def code_version() -> str:
    """Package version + short content hash of the code that computes a job and the config tree."""
    import gaitexp

    pkg = Path(gaitexp.__file__).resolve().parent
    conf = pkg.parents[1] / "conf"
    h = hashlib.sha256(gaitexp.__version__.encode())
    files = [p for p in sorted(pkg.rglob("*.py")) if p.relative_to(pkg).parts[0] not in NOT_RESULT_CODE]
    files += sorted(conf.rglob("*.yaml")) if conf.is_dir() else []
    files += sorted(pkg.rglob("*.json"))
    for p in files:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return f"{gaitexp.__version__}+{h.hexdigest()[:12]}"


def input_fingerprints(cfg, memo: dict | None = None) -> list[tuple[str, int, int]]:
    """(absolute path, size, mtime_ns) of every file the job's dataset reads, JSON side-cars
    included (the prepared-data cache's fingerprints); none for generated data. ``memo``: the
    fingerprints of each dataset setting seen before in it (a batch of jobs checked at once,
    which read the files once; ~12 ms a job on the real recordings)."""
    from hydra.utils import get_class, instantiate

    from ..engine.prepared_cache import input_fingerprints as dataset_fingerprints
    from ..engine.prepared_cache import reads_files

    try:
        if not reads_files(get_class(cfg.dataset._target_)):  # generated data: nothing to instantiate (~5 ms a job)
            return []
        key = None
        if memo is not None:
            key = json.dumps(OmegaConf.to_container(cfg.dataset, resolve=True), sort_keys=True, default=str)
            if key in memo:
                return list(memo[key])
        found = dataset_fingerprints(instantiate(cfg.dataset)) or []
        if key is not None:
            memo[key] = list(found)
        return found
    except Exception:  # e.g. a missing folder: the job itself fails with the dataset's message
        return []
