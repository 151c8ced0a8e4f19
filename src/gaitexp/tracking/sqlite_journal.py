"""The journal mode of a fresh SQLite MLflow store: SQLite's write-ahead log where the file is on
a local filesystem.

In SQLite's default journal (``delete``) every committed transaction creates, syncs and deletes
a rollback-journal file and syncs the database: each MLflow call that writes (a job's
``create_run``, ``log_batch``, ``set_terminated``, the ~150 schema migrations of a fresh store)
waits for several ``fsync`` calls, 18 ms per commit on this project's VM under load against
2.9 ms with the write-ahead log (``wal``), which appends to ``mlflow.db-wal`` and syncs it once.
The mode is a property of the file (SQLite keeps it), so it is set once, on the empty file,
before MLflow creates its schema in it; MLflow's own SQLite-to-SQLite copy
(``mlflow.store.fs2db``) writes in the same mode. Durability is SQLite's default (``synchronous``
unchanged). An existing store keeps the mode it has.

The write-ahead log needs every process that opens the file on one machine (it shares memory
through ``mlflow.db-shm``): a store on a network filesystem that several nodes open keeps the
rollback journal (``tracking.sqlite_journal=delete``, chosen automatically for the network
filesystem types in ``NETWORK_FILESYSTEMS``)."""
from __future__ import annotations

import logging
import os
import sqlite3
from pathlib import Path

log = logging.getLogger(__name__)

JOURNAL_MODES = ("wal", "delete")
NETWORK_FILESYSTEMS = {
    "nfs", "nfs4", "cifs", "smb3", "smbfs", "lustre", "gpfs", "beegfs", "ceph", "glusterfs", "fuse.glusterfs",
    "fuse.sshfs", "fuse.cephfs", "9p", "afs", "panfs", "ocfs2", "gfs2", "wekafs", "fuse.juicefs",
}  # fmt: skip


def filesystem_type(path: Path) -> str | None:
    """The type of the filesystem holding ``path`` (Linux ``/proc/self/mounts``; None elsewhere)."""
    try:
        mounts = Path("/proc/self/mounts").read_text().splitlines()
    except OSError:
        return None
    target = os.path.realpath(path)
    best, kind = "", None
    for line in mounts:
        parts = line.split()
        if len(parts) < 3:
            continue
        point = parts[1].replace("\\040", " ")
        inside = target == point or target.startswith(point.rstrip("/") + "/")
        if inside and len(point) >= len(best):
            best, kind = point, parts[2]
    return kind


def journal_for(db_path: Path, requested: str) -> str:
    """The journal mode a fresh store at ``db_path`` gets: ``requested``, except ``delete`` on a network filesystem."""
    if requested not in JOURNAL_MODES:
        raise ValueError(f"tracking.sqlite_journal={requested!r}: expected one of {', '.join(JOURNAL_MODES)}")
    if requested == "wal" and filesystem_type(db_path.parent) in NETWORK_FILESYSTEMS:
        return "delete"
    return requested


def create_store_file(db_path: Path, requested: str) -> str:
    """Create the empty SQLite file of a fresh store in its journal mode (``journal_for``); MLflow
    then creates its schema in it. Returns the mode set. Call only where ``db_path`` does not exist
    yet, under the store's creation lock."""
    mode = journal_for(db_path, requested)
    if mode == "delete":  # SQLite's default: MLflow creates the file itself
        return mode
    con = sqlite3.connect(str(db_path))
    try:
        got = con.execute("PRAGMA journal_mode=WAL").fetchone()[0]
    finally:
        con.close()
    if str(got).lower() != "wal":
        log.warning("%s: SQLite kept journal mode %s (write-ahead log not available here)", db_path, got)
    return str(got).lower()


def checkpoint(db_path: Path) -> None:
    """Move a write-ahead log's transactions into the database file (SQLite's
    ``wal_checkpoint(TRUNCATE)``), so that ``mlflow.db`` alone holds every run: SQLite does it
    when the last connection closes, which a process that exits without closing its
    connections (the ``gaitexp`` command, a SLURM job) leaves to the next one. No log, or an
    empty one: nothing to do. Never raises (a busy store is checkpointed by a later call)."""
    db_path = Path(db_path)
    wal = db_path.with_name(db_path.name + "-wal")
    try:
        if not db_path.is_file() or not wal.is_file() or wal.stat().st_size == 0:
            return
        con = sqlite3.connect(str(db_path), timeout=20.0)
        try:
            con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        finally:
            con.close()
    except (OSError, sqlite3.Error) as exc:
        log.debug("%s: no checkpoint (%s)", db_path, exc)

