"""An unchanged pipeline: its tables and figures are kept when the same jobs and code made them.

After a pipeline's outs are written, :func:`build_record` notes in ``<out>/pipeline.json``
(``built_from``) what they were made from: the source (:func:`source_version`), the working
folder, the pipeline file's digest, every job's label, overrides, config hash (the identity
``tracking.config_hash`` gives it) and FINISHED run, each dataset config with the
fingerprints of the input files that hash covers, the state of each SQLite store (its files'
size and mtime, taken before and after a look-up of every job: unchanged in between, so every
job was FINISHED in that state) and each artefact's size and mtime.

:func:`current_build` answers a new run from that note without composing a job. Composing
is a function of the overrides, the config tree and the code (all in the source version)
and of the working folder, so the same ones give the same configs; the input files are
listed again by their dataset (a new, removed or touched file is a new identity); a store
whose files are as noted still holds every run FINISHED, else each job is looked up in it
(FINISHED, the same run). Then every job is reused from its run, and the outs are kept when
the pipeline file and every artefact are as written, else written again from those runs.
Anything else: None, and the pipeline runs as before.
"""
from __future__ import annotations

import hashlib
import json
import os
from functools import lru_cache
from pathlib import Path

#: what the outs' bytes depend on beside the jobs and the gaitexp source
LIBRARIES = ("hydra-core", "omegaconf", "numpy", "pandas", "pyarrow", "matplotlib", "mlflow")


@lru_cache(maxsize=1)
def source_version() -> str:
    """The job code's ``code_version`` (computing code + config tree) + every file of the code
    it leaves out (how jobs are composed and named, how outs are written, the paper's numbers)
    and of gaitexp's Hydra plugins + the libraries' versions: equal sources compose equal
    configs and write equal outs."""
    from importlib.metadata import PackageNotFoundError, version

    import gaitexp

    from ..tracking.config_hash import NOT_RESULT_CODE, code_version

    pkg = Path(gaitexp.__file__).resolve().parent
    h = hashlib.sha256(code_version().encode())
    for folder in [pkg / part for part in NOT_RESULT_CODE] + [pkg.parent / "hydra_plugins"]:
        for p in sorted(q for q in folder.rglob("*") if q.is_file() and q.suffix in (".py", ".csv", ".json")):
            h.update(str(p.relative_to(pkg.parent)).encode())
            h.update(p.read_bytes())
    for dist in LIBRARIES:
        try:
            h.update(f"{dist}={version(dist)}".encode())
        except PackageNotFoundError:
            h.update(f"{dist}=-".encode())
    return h.hexdigest()[:16]


def file_digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def store_state(uri: str | None) -> list | None:
    """A SQLite store's files as ``[name, size, mtime_ns]`` (the database, its ``-wal`` and
    ``-journal`` when present): any write changes them. None for any other store.

    A store in write-ahead-log mode (``tracking/sqlite_journal.py``) is checkpointed first, its
    log's transactions moved into the database, and an empty log is left out: SQLite checkpoints
    and deletes the log when the last connection closes, which would otherwise change the state
    of a store nothing wrote to after it was taken."""
    if not uri or not uri.startswith("sqlite:///"):
        return None
    db = Path(uri[len("sqlite:///") :])
    from ..tracking.sqlite_journal import checkpoint

    wal = db.with_name(db.name + "-wal")
    checkpoint(db)
    rows = []
    for p in (db, wal, db.with_name(db.name + "-journal")):
        try:
            st = p.stat()
        except OSError:
            continue
        if p == wal and st.st_size == 0:
            continue
        rows.append([p.name, st.st_size, st.st_mtime_ns])
    return rows or None


def looked_up_states(jobs: list[dict]) -> dict[str, list | None] | None:
    """Store URI -> its state, when every job (``tracking_uri``, ``config_hash``, ``run_id``) is
    FINISHED in its store as that run (the run a new look-up would reuse); None if one is not.
    A state is None when the store changed during the look-ups (or is no SQLite file): no
    later run can skip its look-ups."""
    from ..tracking.mlflow_store import MlflowTracker

    states = {}
    for uri in dict.fromkeys(j["tracking_uri"] for j in jobs):
        before = store_state(uri)
        tracker = MlflowTracker(uri=uri)
        for j in (j for j in jobs if j["tracking_uri"] == uri):
            try:
                run = tracker.find_finished(j["config_hash"])
            except Exception:  # a store problem: the jobs' own look-ups report it
                return None
            if run is None or run.info.run_id != j["run_id"]:
                return None
        after = store_state(uri)
        states[uri] = after if before is not None and before == after else None
    return states


def _fingerprints(dataset: dict) -> list:
    """The dataset's input files now, as the job identity fingerprints them (JSON-shaped)."""
    from omegaconf import OmegaConf

    from ..tracking.config_hash import input_fingerprints

    return [list(x) for x in input_fingerprints(OmegaConf.create({"dataset": dataset}))]


def build_record(spec, jobs, artefacts: list[Path], out_dir: Path) -> dict | None:
    """What the outs just written were made from (see the module doc), or None when they cannot
    be kept next time: a job not reused or ran, without a store, or whose identity changed
    between the pass before launch and the job itself (an input file written meanwhile)."""
    rows, datasets = [], []
    for j in jobs:
        ident, rec = j.identity, j.record
        if j.status not in ("ran", "reused") or not rec.get("tracking_uri") or not rec.get("run_id"):
            return None
        if not ident or ident.get("config_hash") != rec.get("config_hash"):
            return None
        ds = {"config": ident["dataset"], "inputs": ident["inputs"]}
        if ds not in datasets:
            datasets.append(ds)
        rows.append({"label": j.label, "overrides": list(j.overrides), "config_hash": rec["config_hash"],
                     "run_id": rec["run_id"], "tracking_uri": rec["tracking_uri"], "output_dir": rec.get("output_dir", ""),
                     "code_version": rec.get("code_version", ""), "dataset": datasets.index(ds)})  # fmt: skip
    try:
        json.dumps(datasets)
    except (TypeError, ValueError):  # a dataset config JSON cannot hold: its files cannot be listed again
        return None
    states = looked_up_states(rows)
    if states is None:
        return None
    files = []
    for p in artefacts:
        st = Path(p).stat()
        files.append([str(Path(p).relative_to(out_dir)), st.st_size, st.st_mtime_ns])
    return {"source": source_version(), "cwd": os.getcwd(), "spec": file_digest(spec.path), "jobs": rows,
            "datasets": datasets, "stores": states, "files": files}  # fmt: skip


def current_build(spec, planned: list[tuple[str, list[str]]], out_dir: Path) -> tuple[dict, bool] | None:
    """The ``built_from`` note of ``out_dir`` when its jobs are these (``(label, overrides)`` in
    order) with the same identities, each still FINISHED as the same run, and whether its outs
    are current too (the same pipeline file, every artefact as written); else None. A store
    whose files changed since is looked up again and, every job FINISHED as noted, its new
    state written to the note."""
    manifest = out_dir / "pipeline.json"
    try:
        built = json.loads(manifest.read_text()).get("built_from")
    except (OSError, ValueError):
        return None
    if not built or built.get("source") != source_version() or built.get("cwd") != os.getcwd():
        return None
    if [[j["label"], j["overrides"]] for j in built["jobs"]] != [[label, list(ov)] for label, ov in planned]:
        return None
    for ds in built["datasets"]:
        try:
            if _fingerprints(ds["config"]) != ds["inputs"]:
                return None
        except Exception:  # the dataset cannot list its files now: the jobs report it
            return None
    stale = [uri for uri, state in built["stores"].items() if state is None or store_state(uri) != state]
    if stale:
        states = looked_up_states([j for j in built["jobs"] if j["tracking_uri"] in stale])
        if states is None:
            return None
        built["stores"].update(states)
        data = json.loads(manifest.read_text())
        data["built_from"] = built
        manifest.write_text(json.dumps(data, indent=2))
    return built, built.get("spec") == file_digest(spec.path) and all(_as_written(out_dir / rel, size, mtime_ns)
                                                                       for rel, size, mtime_ns in built["files"])


def _as_written(path: Path, size: int, mtime_ns: int) -> bool:
    try:
        st = path.stat()
    except OSError:
        return False
    return (st.st_size, st.st_mtime_ns) == (size, mtime_ns)
