"""A fresh SQLite MLflow store's journal mode: write-ahead log on a local filesystem, SQLite's
rollback journal when asked or on a network filesystem; runs logged alike in both."""
import sqlite3

import pytest

from gaitexp.tracking import sqlite_journal
from gaitexp.tracking.audit import audit_store
from gaitexp.tracking.mlflow_store import MlflowTracker


def journal_mode(db) -> str:
    con = sqlite3.connect(str(db))
    try:
        return con.execute("PRAGMA journal_mode").fetchone()[0].lower()
    finally:
        con.close()


@pytest.mark.parametrize("requested", ["wal", "delete"])
def test_fresh_store_gets_its_journal_and_logs_runs(tmp_path, requested):
    tracker = MlflowTracker(root=str(tmp_path / "outputs"), experiment="j", sqlite_journal=requested)
    rid, dup = tracker.log_job("a", {"seed": 0}, {"m": 1.0}, {}, None, config_hash="h")
    assert rid and not dup
    assert journal_mode(tracker.db_path) == requested
    assert audit_store(tracker.uri, "j").by_status == {"FINISHED": 1}
    assert tracker.find_finished("h").info.run_id == rid


def test_network_filesystem_keeps_the_rollback_journal(tmp_path, monkeypatch):
    monkeypatch.setattr(sqlite_journal, "filesystem_type", lambda path: "nfs4")
    tracker = MlflowTracker(root=str(tmp_path / "outputs"), experiment="j")
    tracker.log_job("a", {"seed": 0}, {"m": 1.0}, {}, None, config_hash="h")
    assert journal_mode(tracker.db_path) == "delete"


def test_existing_store_keeps_its_mode(tmp_path):
    MlflowTracker(root=str(tmp_path / "outputs"), experiment="j", sqlite_journal="delete").log_job(
        "a", {}, {"m": 1.0}, {}, None, config_hash="h1"
    )
    tracker = MlflowTracker(root=str(tmp_path / "outputs"), experiment="j")  # wal asked: the store exists
    tracker.log_job("b", {}, {"m": 2.0}, {}, None, config_hash="h2")
    assert journal_mode(tracker.db_path) == "delete"


def test_filesystem_type_of_the_longest_mount_point(tmp_path, monkeypatch):
    mounts = "/dev/vda / ext4 rw 0 0\nserver:/home /home nfs4 rw 0 0\nproc /proc proc rw 0 0\n"
    monkeypatch.setattr(sqlite_journal.Path, "read_text", lambda self: mounts)
    monkeypatch.setattr(sqlite_journal.os.path, "realpath", lambda p: str(p))
    assert sqlite_journal.filesystem_type("/home/me/outputs") == "nfs4"
    assert sqlite_journal.filesystem_type("/homework/outputs") == "ext4"
    assert sqlite_journal.journal_for(sqlite_journal.Path("/home/me/mlflow.db"), "wal") == "delete"


def test_unknown_journal_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="tracking.sqlite_journal='WAL2': expected one of wal, delete"):
        sqlite_journal.journal_for(tmp_path / "mlflow.db", "WAL2")


def test_checkpoint_leaves_every_run_in_the_database_file(tmp_path):
    """After a checkpoint (the end of a ``gaitexp`` command) a copy of ``mlflow.db`` alone holds every run."""
    import shutil

    from gaitexp.tracking.mlflow_store import checkpoint_open_stores

    tracker = MlflowTracker(root=str(tmp_path / "outputs"), experiment="j")
    tracker.log_job("a", {"seed": 0}, {"m": 1.0}, {}, None, config_hash="h")
    wal = tracker.db_path.with_name("mlflow.db-wal")
    assert wal.stat().st_size > 0  # the run is in the log: MLflow's connections are still open
    checkpoint_open_stores()
    assert wal.stat().st_size == 0
    shutil.copy(tracker.db_path, tmp_path / "copy.db")
    assert audit_store(f"sqlite:///{tmp_path / 'copy.db'}", "j").by_status == {"FINISHED": 1}


def test_store_state_is_taken_after_a_checkpoint_and_leaves_an_empty_log_out(tmp_path):
    from gaitexp.pipelines.unchanged import store_state

    tracker = MlflowTracker(root=str(tmp_path / "outputs"), experiment="j")
    tracker.log_job("a", {"seed": 0}, {"m": 1.0}, {}, None, config_hash="h")
    state = store_state(tracker.uri)
    assert [name for name, _, _ in state] == ["mlflow.db"]  # the log moved into the database, then left out
    assert store_state(tracker.uri) == state
    tracker.log_job("b", {"seed": 1}, {"m": 2.0}, {}, None, config_hash="h2")
    assert store_state(tracker.uri) != state  # a write still changes it
