"""Job cache: a finished job is reused when its key is unchanged.

key = sha256 of
  * the composed job config (resolved YAML) minus keys that do not change results
    (``tracking``, ``name``, ``figures``),
  * the fingerprints (relative path, size, mtime) of its input files (the pipeline's ``deps``),
  * the gaitexp code version: package version + a content hash of ``src/gaitexp/**.py`` and
    ``conf/**.yaml`` (the pipeline machinery itself excluded, so editing a table writer does
    not invalidate jobs). A content hash, not the git commit, so uncommitted edits count.

Entries live in ``<outputs>/.cache/<key>/`` (metrics.parquet, summary.json, config.yaml, any
other DataFrame of the job result as ``<name>.parquet``, ``done.json`` written last).
"""
from __future__ import annotations

import glob
import hashlib
import json
import os
from functools import lru_cache
from pathlib import Path

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

NOT_RESULT_KEYS = ("tracking", "name", "figures")
DONE = "done.json"
#: kept job output -> its file in a cache entry
KEPT_FILES = {"traces": "traces.parquet", "models": "models.pkl", "phase_bins": "phase_bins.parquet"}


@lru_cache(maxsize=1)
def code_version() -> str:
    """Package version + short content hash of the job code and the config tree."""
    import gaitexp
    from ..app import conf_dir

    pkg = Path(gaitexp.__file__).resolve().parent
    h = hashlib.sha256(gaitexp.__version__.encode())
    files = [p for p in sorted(pkg.rglob("*.py")) if "pipelines" not in p.relative_to(pkg).parts[:1]]
    files = [p for p in files if p.name != "pipeline_cli.py"]
    files += sorted(conf_dir().rglob("*.yaml"))
    for p in files:
        h.update(str(p.name).encode())
        h.update(p.read_bytes())
    return f"{gaitexp.__version__}+{h.hexdigest()[:12]}"


def result_config(cfg) -> dict:
    """The resolved job config without the keys that cannot change results."""
    d = OmegaConf.to_container(cfg, resolve=True)
    for k in NOT_RESULT_KEYS:
        d.pop(k, None)
    return d


def resolve_deps(deps: list[str], cfg) -> list[str]:
    """Interpolate ``${...}`` in every dep pattern with the job config; deps naming a key the
    job's config lacks (e.g. ``dataset.root`` for the synthetic dataset) do not apply."""
    plain = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    out = []
    for i, pattern in enumerate(deps):
        node = OmegaConf.create({"cfg": plain, "dep": pattern.replace("${", "${cfg.")})
        try:
            out.append(str(node.dep))
        except OmegaConfBaseException:
            continue
    return out


def fingerprint_files(patterns: list[str]) -> list[tuple[str, int, int]]:
    """(path, size, mtime_ns) of every file matching the glob patterns (recursive ``**``)."""
    rows = set()
    for pat in patterns:
        for f in glob.glob(os.path.expanduser(pat), recursive=True):
            if os.path.isfile(f):
                st = os.stat(f)
                rows.add((os.path.abspath(f), st.st_size, st.st_mtime_ns))
    return sorted(rows)


def job_key(cfg, deps: list[str]) -> tuple[str, dict]:
    """Cache key of one composed job and the facts it was computed from."""
    files = fingerprint_files(resolve_deps(deps, cfg))
    facts = {
        "config": result_config(cfg),
        "inputs": files,
        "code": code_version(),
    }
    blob = json.dumps(facts, sort_keys=True, default=str).encode()
    key = hashlib.sha256(blob).hexdigest()[:20]
    return key, {"n_input_files": len(files), "input_bytes": sum(s for _, s, _ in files), "code": facts["code"]}


class JobCache:
    """Folder of finished jobs keyed by :func:`job_key`."""

    def __init__(self, root: Path):
        self.root = Path(root)

    def path(self, key: str) -> Path:
        return self.root / key

    def has(self, key: str, keep: list[str] = ()) -> bool:
        p = self.path(key)
        if not (p / DONE).is_file():
            return False
        return all((p / KEPT_FILES.get(k, f"{k}.parquet")).is_file() for k in keep)

    def info(self, key: str) -> dict:
        return json.loads((self.path(key) / DONE).read_text())
