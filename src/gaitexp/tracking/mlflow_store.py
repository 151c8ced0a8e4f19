"""MLflow tracking: one run per job, a parent run per multirun, safe under parallel jobs.

Default store: SQLite ``<root>/mlflow.db`` (``root`` = ``outputs`` of the working
directory). ``tracking.uri`` points elsewhere (another SQLite file, or an ``http://``
server). Artifacts of a SQLite store live beside it, in ``<folder of mlflow.db>/mlartifacts``
(``tracking.artifacts`` names another folder or URI); a server keeps its own artifact store.
The location is fixed when the experiment is created.

The experiment is set up for MLflow's UI (``mlflow.experimentKind`` = custom model
development, a description, the results view); runs carry their true start/end times, a
readable name (``run_names.py``), source/user/git tags, and a sweep's parent run shows the
sweep's results table (``sweep_table.py``) as its description. The UI's side bar ("Model
training" or GenAI) is the browser's, not the experiment's: MLflow 3 takes it from the link's
``workflowType`` parameter, else from the choice last made in that browser (GenAI until then),
and reads no tag for it, so links gaitexp prints or writes carry ``workflowType=machine_learning``.

A fresh SQLite store is created in SQLite's write-ahead-log journal mode (one sync per
commit instead of several; ``tracking.sqlite_journal=delete`` and stores on a network
filesystem keep SQLite's default rollback journal: ``sqlite_journal.py``).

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
import math
import functools
import getpass
import json
import logging
import os
import shlex
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from filelock import FileLock

from ..schemas import stage
from .config_hash import HASH_TAG

log = logging.getLogger(__name__)

# No network traffic of gaitexp's own accord: MLflow 3 sends usage telemetry from a background
# thread unless told not to. Opt in with MLFLOW_DISABLE_TELEMETRY=false.
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")

PARENT_RUN_FILE = "mlflow_parent_run.txt"
PARENT_TABLE_STAMP = ".mlflow_parent_table.stamp"  # mtime: the last refresh of the parent's table; text: its seconds
REFRESH_EVERY_S = 15.0  # the parent's live table: refreshed at most this often per sweep ...
REFRESH_COST_SHARE = 0.05  # ... and at most this share of one worker's time (a refresh reads every child)
_CLIENTS: dict[str, object] = {}
_EXPERIMENTS: dict[tuple[str, str], str] = {}  # (uri, name) -> id, set up for the UI in this process
EXPERIMENT_KIND = "custom_model_development"  # MLflow 3 UI: the experiment's type in its header (untagged, the
# UI infers one and writes it back); it does not choose the side bar (see the module docstring)
UI_BASE = "http://127.0.0.1:5000"  # `mlflow ui` default address
# A saved view of the runs table (MLflow's "shared view": an experiment tag the UI reads when the
# URL names its key): best s_tilde.rmse.all first, with the headline metric and stage columns shown.
RESULTS_VIEW_KEY = "gaitexp-results"
RESULTS_VIEW = {
    "searchFilter": "", "orderByKey": "metrics.`s_tilde.rmse.all`", "orderByAsc": True,
    "selectedColumns": [
        "attributes.`Source`", "metrics.`s_tilde.rmse.all`", "metrics.`s_hat.rmse.all`", "metrics.`knee.rmse.all`",
        "params.`estimator`", "params.`smoother`", "params.`dataset`", "params.`model_by`",
    ],
}  # fmt: skip
EXPERIMENT_DESCRIPTION = (
    "gaitexp: gait-phase estimation experiments. One run per job (dataset -> estimator -> smoother -> "
    "controller -> metrics); a sweep is a parent run whose description is its results table, best first.\n\n"
    "Key metric: `s_tilde.rmse.all` (smoothed phase RMSE, % of the gait cycle, pooled; lower is better). "
    "Per-mode: `s_tilde.rmse.<mode>`. Params `estimator`, `smoother`, ... name each stage's entry. "
    "Full tables: each run's `metrics.parquet`; traces: `traces.parquet`; figures: `*.png`."
)


def _process_tags() -> dict[str, str]:
    return {"gaitexp.host": socket.gethostname(), "gaitexp.pid": str(os.getpid())}


def _user() -> str:
    try:
        return getpass.getuser()
    except Exception:
        return "unknown"


def command_line() -> str:
    """The command this process runs, as typed (``gaitexp -m estimator=...``)."""
    argv = list(sys.argv)
    if argv:
        argv[0] = Path(argv[0]).name
    return " ".join(shlex.quote(a) for a in argv)


def source_tags() -> dict[str, str]:
    """What fills the UI's "Source", "User" and "Version" columns."""
    return {
        "mlflow.source.name": "gaitexp", "mlflow.source.type": "LOCAL", "mlflow.user": _user(),
        "mlflow.source.git.commit": _git_commit(),
    }  # fmt: skip


def _ms(t: float | None) -> int:
    return int((time.time() if t is None else t) * 1000)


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


@stage("tracking", "none", preset={"enabled": False, "log_traces": False, "resume": False})  # job files only
@stage("tracking", "mlflow")
class MlflowTracker:
    """Logs finished jobs to MLflow. ``enabled=False`` turns tracking off (files are still written)."""

    def __init__(
        self,
        enabled: bool = True,
        uri: str | None = None,
        root: str = "outputs",
        experiment: str = "gaitexp",
        log_traces: bool = True,  # log traces.parquet (per-sample table; float32 + zstd: ~15-25 MB per 10^6 samples)
        resume: bool = True,  # multirun: skip a job whose config hash already has a FINISHED run
        artifacts: str | None = None,  # artifact folder/URI of a new experiment (default: beside a SQLite store)
        sqlite_journal: str = "wal",  # a fresh SQLite store's journal: wal (write-ahead log) | delete (sqlite_journal.py)
        writer: str = "auto",  # basic/joblib-launcher multirun: MLflow calls in a forked process of their own where it can be forked (store_writer.py) | process (a fresh interpreter if not) | inline
    ):
        if writer not in ("auto", "process", "inline"):
            raise ValueError(f"tracking.writer={writer!r}: expected auto, process or inline")
        self.enabled = enabled
        self.writer = writer
        self.sqlite_journal = sqlite_journal
        self.artifacts = artifacts
        self.resume = resume
        self.root = Path(root).expanduser().resolve()
        self.uri = uri or f"sqlite:///{self.root / 'mlflow.db'}"
        self.experiment = experiment
        self.log_traces = log_traces

    @property
    def is_sqlite(self) -> bool:
        return self.uri.startswith("sqlite:")

    @property
    def db_path(self) -> Path | None:
        return Path(self.uri.split("sqlite:///", 1)[1]) if self.is_sqlite else None

    @property
    def artifact_location(self) -> str | None:
        """Where a new experiment keeps its artifacts: ``tracking.artifacts``, else beside the SQLite file."""
        if self.artifacts:
            a = str(self.artifacts)
            return a if "://" in a else Path(a).expanduser().resolve().as_uri()
        return (self.db_path.resolve().parent / "mlartifacts").as_uri() if self.is_sqlite else None

    def ui_base(self) -> str:
        """The UI that shows this store: the server itself, else `mlflow ui`'s default address."""
        return self.uri.rstrip("/") if self.uri.startswith(("http://", "https://")) else UI_BASE

    def ui_link(self, exp_id: str) -> str:
        """Opens the experiment's "Model training" runs table, best ``s_tilde.rmse.all`` first, headline columns."""
        return f"{self.ui_base()}/#/experiments/{exp_id}/runs?workflowType=machine_learning&viewStateShareKey={RESULTS_VIEW_KEY}"

    @contextlib.contextmanager
    def lock(self):
        """Exclusive inter-process lock around store access (SQLite only; servers serialise themselves)."""
        import mlflow.tracking  # noqa: F401  (seconds on first import: never inside the lock)

        if not self.is_sqlite:
            yield
            return
        db_path = self.db_path
        db_path.parent.mkdir(parents=True, exist_ok=True)
        ready = Path(str(db_path) + ".ready")  # the schema exists: opening the store is read-only
        if ready.exists() and db_path.exists() and self.uri not in _CLIENTS:
            self._open_store()  # seconds on a busy machine: outside the lock once the schema is there
        with FileLock(str(db_path) + ".lock"):  # blocks until no other process holds it
            if not (ready.exists() and db_path.exists()):
                if not db_path.exists():
                    from .sqlite_journal import create_store_file

                    create_store_file(db_path, self.sqlite_journal)  # the empty file in its journal mode
                self._open_store()  # creates the schema of a fresh store, serialised
                ready.touch()
            yield

    def _open_store(self) -> None:
        """Build the cached client's store now (MLflow opens it lazily, on the first call: for a
        fresh SQLite file that call creates the schema); one public call, one row read."""
        self.client().search_experiments(max_results=1)

    def client(self):
        if self.uri not in _CLIENTS:
            from mlflow.tracking import MlflowClient

            _CLIENTS[self.uri] = MlflowClient(tracking_uri=self.uri)
        return _CLIENTS[self.uri]

    def experiment_id(self, client) -> str:
        """The experiment's id; created (or, made by an older gaitexp, tagged) for the UI once per process."""
        key = (self.uri, self.experiment)
        if key in _EXPERIMENTS:
            return _EXPERIMENTS[key]
        tags = {
            "mlflow.experimentKind": EXPERIMENT_KIND, "mlflow.note.content": EXPERIMENT_DESCRIPTION,
            f"mlflow.sharedViewState.{RESULTS_VIEW_KEY}": json.dumps(RESULTS_VIEW),
        }  # fmt: skip
        exp = client.get_experiment_by_name(self.experiment)
        if exp is None:
            exp_id = client.create_experiment(self.experiment, artifact_location=self.artifact_location, tags=tags)
        else:
            exp_id = exp.experiment_id
            for k, v in tags.items():
                if k not in exp.tags:
                    client.set_experiment_tag(exp_id, k, v)
        _EXPERIMENTS[key] = exp_id
        return exp_id

    # parent runs --------------------------------------------------------------
    def start_parent(
        self, sweep_dir: Path, tags: dict[str, str], params: dict[str, str] | None = None,
        start_time: float | None = None, name: str | None = None,
    ) -> str | None:  # fmt: skip
        """Create the sweep's parent run (``start_time``: the sweep's start, Unix seconds)."""
        if not self.enabled:
            return None
        from mlflow.entities import Param

        with self.lock():
            client = self.client()
            exp_id = self.experiment_id(client)
            tags = {
                **tags, **_process_tags(), **source_tags(), "gaitexp.kind": "sweep", "gaitexp.command": command_line(),
                "mlflow.note.content": f"**{name or 'sweep'}** — sweep in progress; its results table appears here as jobs finish.",
            }  # fmt: skip
            run = client.create_run(exp_id, start_time=_ms(start_time), run_name=name or f"sweep {sweep_dir.name}", tags=tags)
            if params:
                _log_batches(client, run.info.run_id, [Param(k, str(v)[:6000]) for k, v in params.items()], [])
        sweep_dir.mkdir(parents=True, exist_ok=True)
        (sweep_dir / PARENT_RUN_FILE).write_text(run.info.run_id)
        return run.info.run_id

    def refresh_parent(self, parent_run_id: str, extra_run_ids: tuple[str, ...] = (), final: bool = False,
                       out_dir: Path | None = None, skipped_ids: set[str] = frozenset(),
                       figure: bool = True) -> ParentTable:  # fmt: skip
        """Write the sweep's results table into the parent's description (and, ``final``, its artifacts:
        the table as CSV and Markdown, with ``figure`` the comparison figure).

        Rows: the parent's children plus ``extra_run_ids`` (earlier runs a resumed sweep skipped).
        Returns the rows (``sweep_table.ChildRow``) and the children's statuses, from one read."""
        if not self.enabled or not parent_run_id:
            return ParentTable([], {})
        from . import sweep_table as T

        with self.lock():
            client = self.client()
            exp_id = self.experiment_id(client)
            runs = self._children_runs(client, exp_id, parent_run_id)
            children = _status_counts(runs)
            have = {r.info.run_id for r in runs}
            for rid in [r for r in dict.fromkeys(extra_run_ids) if r and r not in have]:
                try:
                    runs.append(client.get_run(rid))
                except Exception as exc:  # a deleted run: the table says so in the log only
                    log.warning("sweep table: run %s not found: %s", rid, exc)
            parent = client.get_run(parent_run_id)
            rows = T.rows_from_runs(runs, set(skipped_ids))
            title = parent.info.run_name or "sweep"
            note = T.markdown(rows, exp_id, title, complete=final)
            client.set_tag(parent_run_id, "mlflow.note.content", note)
            if rows and math.isfinite(rows[0].pooled):
                client.set_tag(parent_run_id, "gaitexp.best_run_id", rows[0].run_id)
                client.set_tag(parent_run_id, "gaitexp.best_run_name", rows[0].name)
        if final and out_dir is not None and rows:
            out_dir.mkdir(parents=True, exist_ok=True)
            files = [out_dir / T.RESULTS_CSV, out_dir / T.RESULTS_MD]
            files[0].write_text(T.to_csv(rows))
            files[1].write_text(note)  # final: the complete table
            fig = T.comparison_figure(rows, out_dir / T.COMPARISON_PNG) if figure else None
            with self.lock():
                for f in files + ([fig] if fig else []):
                    self.client().log_artifact(parent_run_id, str(f))
        return ParentTable(rows, children)

    def refresh_parent_soon(self, parent_run_id: str | None, sweep_dir: Path | None) -> None:
        """After a child finished: refresh the parent's table, at most every ``REFRESH_EVERY_S``
        per sweep and at most ``REFRESH_COST_SHARE`` of a worker's time: the stamp file holds
        the last refresh's seconds, and the next waits 1 / share times as long.

        A refresh reads every child run and redraws the table and its figure (~0.6 s for 200
        children), so with a fixed interval it became a growing part of each job in a large
        sweep. Never raises (the table is complete at the end of the sweep anyway)."""
        if not self.enabled or not parent_run_id or sweep_dir is None:
            return
        stamp = Path(sweep_dir) / PARENT_TABLE_STAMP
        try:
            if stamp.exists():
                try:
                    last_s = float(stamp.read_text() or 0.0)
                except ValueError:
                    last_s = 0.0
                if time.time() - stamp.stat().st_mtime < max(REFRESH_EVERY_S, last_s / REFRESH_COST_SHARE):
                    return
            stamp.touch()  # claimed: the other workers wait for the next interval
            t0 = time.perf_counter()
            self.refresh_parent(parent_run_id)
            stamp.write_text(f"{time.perf_counter() - t0:.3f}")
        except Exception as exc:
            log.warning("sweep table: could not update the parent run %s: %s", parent_run_id, exc)

    def experiment_link(self) -> str | None:
        """UI link of this tracker's experiment (None when tracking is off or the store cannot be read)."""
        if not self.enabled:
            return None
        exp_id = _EXPERIMENTS.get((self.uri, self.experiment))
        if exp_id is None:
            try:
                with self.lock():
                    exp_id = self.experiment_id(self.client())
            except Exception:
                return None
        return self.ui_link(exp_id)

    @staticmethod
    def _experiment_ids(client, first: str | None = None) -> list[str]:
        """Every experiment of the store (``first``, when given, first)."""
        return list(dict.fromkeys([*([first] if first else []), *(e.experiment_id for e in client.search_experiments())]))

    def _children_runs(self, client, exp_id: str, parent_run_id: str) -> list:
        """The parent's child runs, in any experiment of the store (``gaitexp-pipeline run all``
        logs each pipeline's jobs to its own experiment under one parent)."""
        exp_ids = self._experiment_ids(client, exp_id)
        runs, token, out = None, None, []
        while runs is None or token:
            runs = client.search_runs(
                exp_ids, filter_string=f"tags.`mlflow.parentRunId` = '{parent_run_id}'", max_results=1000, page_token=token
            )
            out += list(runs)
            token = runs.token
        return out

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
            client.set_terminated(run_id, status=status, end_time=_ms(None))

    # resume -------------------------------------------------------------------
    def _search_hash(self, client, exp_id: str | list[str], config_hash: str):
        runs = client.search_runs(
            [exp_id] if isinstance(exp_id, str) else exp_id,
            filter_string=f"tags.`{HASH_TAG}` = '{config_hash}' and attributes.status = 'FINISHED'",
            max_results=1,
        )
        return runs[0] if runs else None

    def find_finished(self, config_hash: str):
        """A FINISHED run with this job identity in any experiment of the store (an mlflow
        ``Run``), or None: a pipeline's job and the same job of a CLI sweep are found alike."""
        if not self.enabled:
            return None
        with self.lock():
            client = self.client()
            exp_ids = self._experiment_ids(client)
            return self._search_hash(client, exp_ids, config_hash) if exp_ids else None  # one query

    def children(self, parent_run_id: str) -> dict[str, int]:
        """Status -> number of child runs of a sweep's parent run."""
        if not self.enabled or not parent_run_id:
            return {}
        with self.lock():
            client = self.client()
            return _status_counts(self._children_runs(client, self.experiment_id(client), parent_run_id))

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
        start_time: float | None = None,
        end_time: float | None = None,
    ) -> tuple[str | None, bool]:
        """Create, fill and terminate one run; returns ``(run id, False)``.

        ``start_time`` / ``end_time`` (Unix seconds): the job's own start and end (default: now),
        so the run's duration is the job's, not the few ms of logging at its end.

        With a ``config_hash`` and ``dedupe``, a FINISHED job whose hash already has a FINISHED
        run when it terminates (a concurrent job with the same config finished first) ends
        KILLED, tagged ``gaitexp.duplicate_of``: returns ``(existing run id, True)``. Without a hash, or with
        ``dedupe=False`` (the hash is still tagged), it always logs."""
        if not self.enabled:
            return None, False
        from mlflow.entities import Metric, Param

        tags = {**source_tags(), **tags, **_process_tags()}
        if config_hash:
            tags[HASH_TAG] = config_hash
        if parent_run_id:
            tags["mlflow.parentRunId"] = parent_run_id
        now = int(time.time() * 1000)
        dedupe = dedupe and bool(config_hash) and status == "FINISHED"
        plist = [Param(k, str(v)[:6000]) for k, v in params.items()]
        mlist = [Metric(k, float(v), now, 0) for k, v in metrics.items()]
        # 1. locked: create the run (RUNNING) with params, metrics, tags. No duplicate look-up
        # here: the job looked its hash up when it started (``find_finished``), and the one
        # check that makes two FINISHED runs impossible is 3.'s, atomic with the terminal status
        with self.lock():
            client = self.client()
            exp_id = self.experiment_id(client)
            tags["gaitexp.output_dir"] = str(artifact_dir or "")
            run = client.create_run(exp_id, start_time=_ms(start_time), run_name=run_name, tags=tags)
            rid = run.info.run_id
            try:
                files = self._artifact_files(artifact_dir, skip_artifacts)
                _log_batches(client, rid, plist, mlist)
                if files:  # the first copy reads the run's artifact location from the store (MLflow keeps it per run)
                    client.log_artifact(rid, *files[0])
            except Exception:
                client.set_terminated(rid, status="FAILED")
                raise
        # 2. unlocked: copy the other files (to the artifact location read above)
        try:
            for local, artifact_path in files[1:]:
                client.log_artifact(rid, local, artifact_path)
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
            client.set_terminated(rid, status=status, end_time=_ms(end_time))
        return rid, False

    @staticmethod
    def _artifact_files(artifact_dir: Path | None, skip: tuple[str, ...]) -> list[tuple[str, str | None]]:
        """(local path, artifact folder) of every file of the job folder but ``skip`` (``*.log`` under logs/)."""
        if artifact_dir is None:
            return []
        files = []
        for path in sorted(Path(artifact_dir).rglob("*")):
            if not path.is_file() or path.name in skip:
                continue
            if path.name.endswith(".log"):
                files.append((str(path), "logs"))
            else:
                rel = str(path.parent.relative_to(artifact_dir))
                files.append((str(path), None if rel == "." else rel))
        return files


@dataclass
class ParentTable:
    """What a refresh of a sweep's parent run read: its results rows and its children's statuses."""

    rows: list  # sweep_table.ChildRow, best first
    children: dict[str, int]  # status -> number of child runs


def checkpoint_open_stores() -> None:
    """Every SQLite store this process opened a client on: its write-ahead log moved into the
    database file (``sqlite_journal.checkpoint``)."""
    from .sqlite_journal import checkpoint

    for uri in list(_CLIENTS):
        if uri.startswith("sqlite:///"):
            checkpoint(Path(uri.split("sqlite:///", 1)[1]))


def _status_counts(runs) -> dict[str, int]:
    counts: dict[str, int] = {}
    for r in runs:
        counts[r.info.status] = counts.get(r.info.status, 0) + 1
    return counts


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
