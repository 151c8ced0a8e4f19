"""A joblib sweep's run spool: the folder through which the launcher's workers hand their jobs'
MLflow runs to the sweep's store writer (``store_writer.py``).

With ``hydra/launcher=joblib`` the jobs run in loky workers, processes the driver did not fork
and cannot hand a pipe. Each worker writes a finished job's run request (what the basic
launcher's jobs send the writer through its pipe: tracker settings, ``log_job`` arguments,
the job's record) as one file into ``<sweep dir>/.gaitexp_store_writer/`` (written to a
temporary name, then renamed: a reader sees a whole request or none), and goes on. The
writer logs the spooled requests in file order and deletes each once the job's record is
complete; what a dead writer left is logged by the driver at the sweep's end (the
``gaitexp.job_token`` tag finds a run the writer had terminated). The driver also leaves the
sweeper's resume look-ups there (``answers.pkl``), so a worker's job takes its answer
without opening the store, and the workers never import MLflow.

A worker takes the spool only when its ``owner.json`` names the worker's parent process as
the driver (a folder left by an earlier, killed sweep in the same place is not used: the
job then logs its own run).
"""
from __future__ import annotations

import json
import os
import pickle
import uuid
from pathlib import Path

SPOOL_DIR = ".gaitexp_store_writer"
OWNER_FILE = "owner.json"
ANSWERS_FILE = "answers.pkl"
SUFFIX = ".run.pkl"


def spool_dir(sweep_dir) -> Path:
    return Path(sweep_dir).resolve() / SPOOL_DIR


def create(sweep_dir) -> Path:
    """The sweep's spool, owned by this (driver) process; a request left by an earlier sweep in
    the same place is kept for that sweep's resume (its job is logged by nobody: it re-runs)."""
    d = spool_dir(sweep_dir)
    d.mkdir(parents=True, exist_ok=True)
    for f in d.glob(f"*{SUFFIX}"):  # an earlier, killed sweep's: its job counts as lost and re-runs
        f.unlink(missing_ok=True)
    (d / ANSWERS_FILE).unlink(missing_ok=True)
    _write_atomic(d / OWNER_FILE, json.dumps({"driver_pid": os.getpid()}).encode())
    return d


def owned_by_parent(sweep_dir) -> Path | None:
    """The spool of ``sweep_dir`` when this process's parent (the driver that started the loky
    workers) owns it, else None."""
    if sweep_dir is None:
        return None
    d = spool_dir(sweep_dir)
    try:
        owner = json.loads((d / OWNER_FILE).read_text())
    except (OSError, ValueError):
        return None
    return d if owner.get("driver_pid") == os.getppid() else None


def put(d: Path, req: dict, job_num) -> Path:
    """One run request into the spool (whole or absent for the writer)."""
    try:
        num = f"{int(job_num):08d}"
    except (TypeError, ValueError):
        num = "x"
    path = d / f"{num}-{uuid.uuid4().hex}{SUFFIX}"
    _write_atomic(path, pickle.dumps(req))
    return path


def pending(d: Path) -> list[Path]:
    """The spooled requests not logged yet, in job order."""
    try:
        return sorted(p for p in d.iterdir() if p.name.endswith(SUFFIX))
    except FileNotFoundError:
        return []


def write_answers(d: Path, known: dict, fresh: set) -> None:
    """The sweeper's resume look-ups, ``{(store uri, config hash): answer or None}``, and the
    stores this sweep created (nothing to look up there), for the workers' jobs."""
    _write_atomic(d / ANSWERS_FILE, pickle.dumps({"known": dict(known), "fresh": set(fresh)}))


def read_answers(d: Path) -> dict:
    try:
        return pickle.loads((d / ANSWERS_FILE).read_bytes())
    except (OSError, pickle.UnpicklingError, EOFError):
        return {"known": {}, "fresh": set()}


def remove_owner(sweep_dir) -> None:
    """No worker takes the spool of ``sweep_dir`` any more (a sweep without a writer there)."""
    (spool_dir(sweep_dir) / OWNER_FILE).unlink(missing_ok=True)


def remove(d: Path) -> None:
    """The spool, once nothing in it is pending (a request left is kept, for a look at it)."""
    if pending(d):
        return
    for name in (OWNER_FILE, ANSWERS_FILE):
        (d / name).unlink(missing_ok=True)
    try:
        d.rmdir()
    except OSError:
        pass


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
