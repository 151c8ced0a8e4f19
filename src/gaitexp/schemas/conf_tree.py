"""The project's config tree: the ``conf/`` folder whose YAML entries the schemas type."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path


def conf_dir() -> Path:
    """The project's ``conf/`` folder (src layout: two levels above the package)."""
    pkg = Path(__file__).resolve().parents[1]
    for cand in (pkg / "conf", pkg.parents[1] / "conf"):
        if (cand / "config.yaml").is_file():
            return cand
    raise FileNotFoundError("gaitexp: cannot find conf/config.yaml (install with `pip install -e .` from a clone)")


@lru_cache(maxsize=1)
def default_dataset() -> str:
    """The ``dataset`` entry of ``conf/config.yaml``'s defaults list."""
    import yaml

    for entry in yaml.safe_load((conf_dir() / "config.yaml").read_text()).get("defaults", []):
        if isinstance(entry, dict) and "dataset" in entry:
            return str(entry["dataset"])
    return "synthetic"
