"""MLflow tracking: one run per job, a parent run per multirun, safe under parallel jobs.

Default store: SQLite ``<root>/mlflow.db`` with artifacts under ``<root>/mlartifacts``
(``root`` = ``outputs`` of the working directory). ``tracking.uri`` points elsewhere
(another SQLite file, or an ``http://`` server).

Parallel safety: two processes opening a fresh SQLite store race on schema creation and
SQLite allows one writer at a time, so every store access of a job happens inside an
exclusive file lock next to the database, in one short section at the end of the job.
Only the explicit ``MlflowClient`` API is used (never the fluent active-run state), so a
reused worker process (joblib/loky) cannot leak a run into the next job; the client (a
stateless handle on the store) is cached per process and URI.

Resume: every job run carries the content hash of its composed config
(``gaitexp.config_hash``). ``find_finished`` looks a hash up; ``log_job`` re-checks
inside the same locked section that terminates the run FINISHED, so two sweep jobs with the
same config can never both leave a FINISHED run in one SQLite store.
"""
from __future__ import annotations

import contextlib
import fcntl
import functools
import logging
import os
import socket
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..schemas import schema
from .config_hash import HASH_TAG

log = logging.getLogger(__name__)

# No network traffic of gaitexp's own accord: MLflow 3 sends usage telemetry from a background
# thread unless told not to. Opt in with MLFLOW_DISABLE_TELEMETRY=false.
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")

PARENT_RUN_FILE = "mlflow_parent_run.txt"
_CLIENTS: dict[str, object] = {}


def _process_tags() -> dict[str, str]:
    return {"gaitexp.host": socket.gethostname(), "gaitexp.pid": str(os.getpid())}


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@functools.lru_cache(maxsize=1)
def _git_commit() -> str:
    try:
        here = Path(__file__).resolve().parent
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=5, check=False
        )
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


class MlflowTracker:
    """Logs finished jobs to MLflow. ``enabled=False`` turns tracking off (files are still written)."""

    def __init__(
        self,
        enabled: bool = True,
        uri: str | None = None,
        root: str = "outputs",
        experiment: str = "gaitexp",
        log_traces: bool = True,
        resume: bool = True,
        hash_exclude: tuple[str, ...] | list[str] = ("tracking",),
    ):
        self.enabled = enabled
        self.resume = resume
        self.hash_exclude = tuple(hash_exclude)
        self.root = Path(root).expanduser().resolve()
        self.uri = uri or f"sqlite:///{self.root / 'mlflow.db'}"
        self.experiment = experiment
        self.log_traces = log_traces

    @property
    def is_sqlite(self) -> bool:
        return self.uri.startswith("sqlite:")

    @property
    def artifact_location(self) -> str | None:
        return (self.root / "mlartifacts").as_uri() if self.is_sqlite else None

    @contextlib.contextmanager
    def lock(self):
        """Exclusive inter-process lock around store access (SQLite only; servers serialise themselves)."""
        import mlflow.tracking  # noqa: F401  (seconds on first import: never inside the lock)

        if not self.is_sqlite:
            yield
            return
        db_path = Path(self.uri.split("sqlite:///", 1)[1])
        db_path.parent.mkdir(parents=True, exist_ok=True)
        ready = Path(str(db_path) + ".ready")  # the schema exists: opening the store is read-only
        if ready.exists() and db_path.exists() and self.uri not in _CLIENTS:
            self._open_store()  # seconds on a busy machine: outside the lock once the schema is there
        with open(str(db_path) + ".lock", "a+") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                if not (ready.exists() and db_path.exists()):
                    self._open_store()  # creates the schema of a fresh store, serialised
                    ready.touch()
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def _open_store(self) -> None:
        """Build the cached client and its store now (MLflow opens the store lazily, on first use)."""
        _ = self.client()._tracking_client.store

    def client(self):
        if self.uri not in _CLIENTS:
            from mlflow.tracking import MlflowClient

            _CLIENTS[self.uri] = MlflowClient(tracking_uri=self.uri)
        return _CLIENTS[self.uri]

    def experiment_id(self, client) -> str:
        exp = client.get_experiment_by_name(self.experiment)
        if exp is not None:
            return exp.experiment_id
        return client.create_experiment(self.experiment, artifact_location=self.artifact_location)

    # parent runs --------------------------------------------------------------
    def start_parent(self, sweep_dir: Path, tags: dict[str, str]) -> str | None:
        if not self.enabled:
            return None
        with self.lock():
            client = self.client()
            exp_id = self.experiment_id(client)
            tags = {**tags, **_process_tags(), "gaitexp.kind": "sweep"}
            run = client.create_run(exp_id, run_name=f"sweep {sweep_dir.name}", tags=tags)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        (sweep_dir / PARENT_RUN_FILE).write_text(run.info.run_id)
        return run.info.run_id

    def end_parent(
        self, sweep_dir: Path, status: str = "FINISHED", metrics: dict | None = None, artifacts: tuple[Path, ...] = ()
    ) -> None:
        f = sweep_dir / PARENT_RUN_FILE
        if not self.enabled or not f.exists():
            return
        run_id = f.read_text().strip()
        with self.lock():
            client = self.client()
            if metrics:
                from mlflow.entities import Metric

                now = int(time.time() * 1000)
                client.log_batch(run_id, metrics=[Metric(k, float(v), now, 0) for k, v in metrics.items()])
            for path in artifacts:
                if Path(path).is_file():
                    client.log_artifact(run_id, str(path))
            client.set_terminated(run_id, status=status)

    # resume -------------------------------------------------------------------
    def _search_hash(self, client, exp_id: str, config_hash: str):
        runs = client.search_runs(
            [exp_id],
            filter_string=f"tags.`{HASH_TAG}` = '{config_hash}' and attributes.status = 'FINISHED'",
            max_results=1,
        )
        return runs[0] if runs else None

    def find_finished(self, config_hash: str):
        """The FINISHED run of this experiment with this config hash (an mlflow ``Run``), or None."""
        if not self.enabled:
            return None
        with self.lock():
            client = self.client()
            exp = client.get_experiment_by_name(self.experiment)
            return None if exp is None else self._search_hash(client, exp.experiment_id, config_hash)

    def children(self, parent_run_id: str) -> dict[str, int]:
        """Status -> number of child runs of a sweep's parent run."""
        if not self.enabled or not parent_run_id:
            return {}
        with self.lock():
            client = self.client()
            exp_id = self.experiment_id(client)
            runs, token, counts = None, None, {}
            while runs is None or token:
                runs = client.search_runs(
                    [exp_id], filter_string=f"tags.`mlflow.parentRunId` = '{parent_run_id}'",
                    max_results=1000, page_token=token,
                )  # fmt: skip
                for r in runs:
                    counts[r.info.status] = counts.get(r.info.status, 0) + 1
                token = runs.token
            return counts

    def reap_stale(self) -> int:
        """Mark RUNNING runs left by dead processes of this host (killed jobs, interrupted sweeps) KILLED."""
        if not self.enabled:
            return 0
        host, n = socket.gethostname(), 0
        with self.lock():
            client = self.client()
            exp_id = self.experiment_id(client)
            for r in client.search_runs([exp_id], filter_string="attributes.status = 'RUNNING'", max_results=5000):
                pid = r.data.tags.get("gaitexp.pid")
                if r.data.tags.get("gaitexp.host") == host and pid and pid.isdigit() and not _pid_alive(int(pid)):
                    client.set_terminated(r.info.run_id, status="KILLED")
                    n += 1
        return n

    @staticmethod
    def parent_of(sweep_dir: Path | None) -> str | None:
        if sweep_dir is None:
            return None
        f = Path(sweep_dir) / PARENT_RUN_FILE
        return f.read_text().strip() if f.exists() else None

    # job runs -----------------------------------------------------------------
    def log_job(
        self,
        run_name: str,
        params: dict[str, str],
        metrics: dict[str, float],
        tags: dict[str, str],
        artifact_dir: Path | None,
        parent_run_id: str | None = None,
        status: str = "FINISHED",
        skip_artifacts: tuple[str, ...] = (),
        config_hash: str | None = None,
        dedupe: bool = True,
    ) -> tuple[str | None, bool]:
        """Create, fill and terminate one run; returns ``(run id, False)``.

        With a ``config_hash`` and ``dedupe``, a FINISHED job whose hash already has a FINISHED
        run is not logged again: returns ``(existing run id, True)``. Without a hash, or with
        ``dedupe=False`` (the hash is still tagged), it always logs."""
        if not self.enabled:
            return None, False
        from mlflow.entities import Metric, Param

        tags = {**tags, **_process_tags(), "mlflow.source.git.commit": _git_commit()}
        if config_hash:
            tags[HASH_TAG] = config_hash
        if parent_run_id:
            tags["mlflow.parentRunId"] = parent_run_id
        now = int(time.time() * 1000)
        dedupe = dedupe and bool(config_hash) and status == "FINISHED"
        plist = [Param(k, str(v)[:6000]) for k, v in params.items()]
        mlist = [Metric(k, float(v), now, 0) for k, v in metrics.items()]
        # 1. locked: create the run (RUNNING) with params, metrics, tags
        with self.lock():
            client = self.client()
            exp_id = self.experiment_id(client)
            if dedupe:
                existing = self._search_hash(client, exp_id, config_hash)
                if existing is not None:
                    return existing.info.run_id, True
            tags["gaitexp.output_dir"] = str(artifact_dir or "")
            run = client.create_run(exp_id, run_name=run_name, tags=tags)
            rid = run.info.run_id
            try:
                _log_batches(client, rid, plist, mlist)
                repo = self._artifact_repo(client, rid)
                if repo is None:  # no direct repository handle: copy under the lock (slower)
                    self._log_files(lambda f, a: client.log_artifact(rid, f, artifact_path=a), artifact_dir, skip_artifacts)
            except Exception:
                client.set_terminated(rid, status="FAILED")
                raise
        # 2. unlocked: copy the files (artifact repository only, no tracking-store access)
        try:
            if repo is not None:
                self._log_files(repo.log_artifact, artifact_dir, skip_artifacts)
        except Exception:
            with self.lock():
                client.set_terminated(rid, status="FAILED")
            raise
        # 3. locked: the last duplicate check and the terminal status, atomically
        with self.lock():
            if dedupe:
                existing = self._search_hash(client, exp_id, config_hash)
                if existing is not None:  # a concurrent job with the same config finished first
                    client.set_tag(rid, "gaitexp.duplicate_of", existing.info.run_id)
                    client.set_terminated(rid, status="KILLED")
                    return existing.info.run_id, True
            client.set_terminated(rid, status=status)
        return rid, False

    @staticmethod
    def _artifact_repo(client, run_id: str):
        get = getattr(getattr(client, "_tracking_client", None), "_get_artifact_repo", None)
        try:
            return get(run_id) if get is not None else None
        except Exception:
            return None

    @staticmethod
    def _log_files(log, artifact_dir: Path | None, skip: tuple[str, ...]) -> None:
        """``log(local_path, artifact_path)`` for every file of the job folder (``*.log`` under logs/)."""
        if artifact_dir is None:
            return
        for path in sorted(Path(artifact_dir).rglob("*")):
            if not path.is_file() or path.name in skip:
                continue
            if path.name.endswith(".log"):
                log(str(path), "logs")
            else:
                rel = str(path.parent.relative_to(artifact_dir))
                log(str(path), None if rel == "." else rel)


@schema("tracking", "mlflow")
@dataclass
class MlflowConf:
    _target_: str = "gaitexp.tracking.mlflow_store.MlflowTracker"
    enabled: bool = True
    uri: str | None = None
    root: str = "outputs"
    experiment: str = "${name}"
    log_traces: bool = True
    resume: bool = True  # multirun: skip a job whose config hash already has a FINISHED run
    hash_exclude: list[str] = field(default_factory=lambda: ["tracking"])  # top-level keys outside the hash


@schema("tracking", "none")
@dataclass
class NoTrackingConf(MlflowConf):
    """``tracking=none``: the same tracker switched off (job files are still written)."""

    enabled: bool = False
    log_traces: bool = False
    resume: bool = False


def _log_batches(client, run_id: str, params: list, metrics: list) -> None:
    """As few ``log_batch`` calls (one transaction each) as MLflow's limits allow:
    <= 100 params, <= 1000 metrics and <= 1000 entries per call."""
    while params or metrics:
        p, params = params[:100], params[100:]
        m, metrics = metrics[: 1000 - len(p)], metrics[1000 - len(p) :]
        client.log_batch(run_id, params=p, metrics=m)


def flatten(d, prefix: str = "") -> dict[str, str]:
    """Nested dict -> ``{"a.b.c": value}`` (lists as their string)."""
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out
