"""Prepared-data cache: loaded + repaired trials and their segmentation, shared by the jobs of a sweep.

Loading, repair and segmentation depend only on the dataset and segmentation config, the
input files and the code, not on the estimator, smoother, controller or plant a sweep
varies. Two content-addressed entries under ``<cache.dir>/prepared/<key>/``:

``trials.pkl``
    the dataset's trials plus its ``skipped_`` / ``repairs_`` report; the key covers the
    resolved ``dataset`` config, every input file's (path, size, mtime_ns) and the code
    version (gaitexp version + a hash of the loading/repair/segmentation sources).
``prepared.pkl``
    the output of ``prepared.prepare`` (true cycles, detected heel strikes, summary); the key
    adds the resolved ``segmentation`` config and the scored modes.

A changed file, config or code version is a new key (a miss). Entries are written to a
temporary file and renamed into place (atomic), under a ``filelock`` per key so two workers
that need the same entry compute it once; the newest ``MAX_ENTRIES`` stay, older ones are
pruned. In a process the last entry of each kind is also kept in memory (stages never
mutate trials). Switch: top-level ``cache.prepared`` (default true), ``cache.dir``.
A dataset whose input files cannot be listed (no ``input_files``) is never cached.
"""
from __future__ import annotations

import contextlib
import copy
import functools
import hashlib
import json
import logging
import os
import pickle
import shutil
import stat
import tempfile
import time
from pathlib import Path

from filelock import FileLock

from .prepared import Prepared
from .prepared import prepare as prepare_trials

log = logging.getLogger(__name__)

MAX_ENTRIES = 16
#: sources whose change invalidates a cached entry (relative to the package)
CODE_PARTS = ("datasets", "segmentation", "trials", "engine/prepared.py", "engine/prepared_cache.py")
_memory: dict[str, object] = {}
stats = {"hits": 0, "misses": 0}  # this process's lookups (both kinds), for tests and logs


class CachedTrials(list):
    """The trials of a dataset, remembering the cache entry they came from (for ``prepare``)."""

    key: str = ""
    root: Path = Path()
    segmentation: object = None


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """gaitexp version + hash of the sources that load, repair and segment (read once per
    process, as the job identity's ``config_hash.code_version``: ~1-7 ms a job otherwise)."""
    import gaitexp

    pkg = Path(gaitexp.__file__).resolve().parent
    h = hashlib.sha256(gaitexp.__version__.encode())
    for part in CODE_PARTS:
        p = pkg / part
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            if f.is_file():
                h.update(str(f.relative_to(pkg)).encode())
                h.update(f.read_bytes())
    return f"{gaitexp.__version__}+{h.hexdigest()[:16]}"


def reads_files(dataset_class) -> bool:
    """Whether a dataset class lists the files it reads (its own ``input_files``)."""
    from ..datasets.base import Dataset

    own = getattr(dataset_class, "input_files", None)
    return own is not None and own is not getattr(Dataset, "input_files", None)


def input_fingerprints(dataset) -> list[tuple[str, int, int]] | None:
    """(path, size, mtime_ns) of every file the dataset reads (+ JSON side-cars); [] for generated
    data; None when the dataset cannot list its files (then nothing is cached)."""
    from ..datasets.synthetic import SyntheticDataset

    if not reads_files(type(dataset)):
        return [] if isinstance(dataset, SyntheticDataset) else None
    rows = []
    real_dirs: dict[str, str] = {}
    for f in dataset.input_files():
        for p in (str(f), str(Path(f).with_suffix(".json"))):
            try:
                st = os.stat(p)
            except OSError:  # no such file (e.g. no side-car)
                continue
            if stat.S_ISREG(st.st_mode):
                rows.append((_real_path(p, real_dirs), int(st.st_size), int(st.st_mtime_ns)))
    return sorted(set(rows))


def _real_path(path: str, real_dirs: dict[str, str]) -> str:
    """``os.path.realpath(path)``, its folder resolved once per folder (``real_dirs``): the same
    string, ~2 µs instead of ~30 µs a file when a folder holds many."""
    folder, name = os.path.split(path)
    if name in ("", ".", "..") or os.path.islink(path):
        return os.path.realpath(path)
    real = real_dirs.get(folder)
    if real is None:
        real = real_dirs[folder] = os.path.realpath(folder)
    return os.path.join(real, name)


def digest(data) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _settings(cfg) -> tuple[bool, Path]:
    node = cfg.get("cache") if hasattr(cfg, "get") else None
    enabled = bool(node.get("prepared", True)) if node is not None else True
    root = Path(node.get("dir", "outputs/cache")) if node is not None else Path("outputs/cache")
    return enabled, root / "prepared"


def _container(node):
    from omegaconf import DictConfig, OmegaConf

    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def _read(path: Path):
    with open(path, "rb") as fh:
        return pickle.load(fh)


def _write(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)  # another worker may have pruned the entry meanwhile
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".pkl")
    try:
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(obj, fh, protocol=5)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _prune(root: Path, keep: int = MAX_ENTRIES) -> None:
    """Remove all but the ``keep`` most recently used entries. Workers of a sweep prune the
    same folder concurrently: an entry another one removed meanwhile is skipped."""
    entries = []
    for p in root.iterdir():
        try:
            if p.is_dir():
                entries.append((p.stat().st_mtime, p))
        except FileNotFoundError:
            continue
    entries.sort(key=lambda e: e[0], reverse=True)
    for _, old in entries[keep:]:
        shutil.rmtree(old, ignore_errors=True)


def cached(root: Path, key: str, name: str, compute):
    """The object stored under ``root/key/name``, computing and storing it on a miss."""
    mem = f"{root}/{key}/{name}"
    if mem in _memory:
        stats["hits"] += 1
        return _memory[mem]
    folder = root / key
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    with FileLock(str(folder / ".lock"), timeout=1800):
        if path.is_file():
            try:
                obj = _read(path)
                stats["hits"] += 1
                with contextlib.suppress(FileNotFoundError):  # pruned by another worker after the read
                    os.utime(folder)
                log.info("prepared cache: hit %s/%s", key[:12], name)
                _memory.clear() if len(_memory) >= 2 else None
                _memory[mem] = obj
                return obj
            except Exception as exc:  # a torn or foreign file: recompute and overwrite
                log.warning("prepared cache: unreadable %s (%s), recomputing", path, exc)
        stats["misses"] += 1
        t0 = time.perf_counter()
        obj = compute()
        _write(path, obj)
        log.info("prepared cache: stored %s/%s (%.2f s)", key[:12], name, time.perf_counter() - t0)
    _prune(root)
    _memory.clear() if len(_memory) >= 2 else None
    _memory[mem] = obj
    return obj


def load_trials(cfg, dataset) -> list:
    """``dataset.load()`` through the cache (restores ``skipped_`` / ``repairs_`` on a hit)."""
    enabled, root = _settings(cfg)
    inputs = input_fingerprints(dataset) if enabled else None
    if inputs is None:
        return dataset.load()
    key = digest({"dataset": _container(cfg.dataset), "inputs": inputs, "code": code_version()})

    def compute():
        return {"trials": dataset.load(), "skipped": dataset.skipped_, "repairs": dataset.repairs_}

    entry = cached(root, key, "trials.pkl", compute)
    dataset.skipped_, dataset.repairs_ = list(entry["skipped"]), dict(entry["repairs"])
    out = CachedTrials(entry["trials"])
    out.key, out.root, out.segmentation = key, root, _container(cfg.get("segmentation"))
    return out


def prepare(trials, segmenter, modes):
    """:func:`gaitexp.engine.prepared.prepare` through the cache when ``trials`` came from
    :func:`load_trials` (whose config names the segmenter); else computed as usual."""
    if not isinstance(trials, CachedTrials) or not trials.key:
        return prepare_trials(trials, segmenter, modes)
    key = digest({"trials": trials.key, "segmentation": trials.segmentation, "modes": list(modes)})
    index = {id(t): i for i, t in enumerate(trials)}

    def compute():
        prepared, summary = prepare_trials(trials, segmenter, modes)
        return {"items": [(index[id(p.trial)], p.truth, p.detected_idx, p.detected_lag_s, p.detected_since_max_s)
                          for p in prepared],
                "summary": summary}

    entry = cached(trials.root, key, "prepared.pkl", compute)
    items = [Prepared(trials[i], truth, det, lag, since) for i, truth, det, lag, since in entry["items"]]
    return items, copy.deepcopy(entry["summary"])
