"""Content hash of a job's composed config: the identity a resumed sweep matches jobs by.

The hash covers the resolved task config (every stage, seed, name, figures) minus the
top-level keys that only say *where* results go (``tracking`` by default: store URI,
experiment, resume switch). Hydra's own node (runtime, output dirs, job number) is not
part of the task config at all, so the same job hashes the same in any sweep, in any
position, on any launcher.
"""
from __future__ import annotations

import hashlib
import json

from omegaconf import DictConfig, OmegaConf

#: tag holding the hash on every job run
HASH_TAG = "gaitexp.config_hash"
DEFAULT_EXCLUDE = ("tracking", "hydra")


def hashable_config(cfg: DictConfig | dict, exclude: tuple[str, ...] | list[str] = DEFAULT_EXCLUDE) -> dict:
    """The resolved config as plain data, without the excluded top-level keys."""
    data = OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)
    return {k: v for k, v in data.items() if k not in set(exclude)}


def config_hash(cfg: DictConfig | dict, exclude: tuple[str, ...] | list[str] = DEFAULT_EXCLUDE) -> str:
    """sha256 (hex, 64 chars) of the canonical JSON of ``hashable_config(cfg)``."""
    text = json.dumps(hashable_config(cfg, exclude), sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()
