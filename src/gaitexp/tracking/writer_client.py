"""The driver's side of a sweep's MLflow writer process (``store_writer.py``).

A multirun on Hydra's basic or joblib launcher with ``tracking.writer=auto`` (the default, where
the writer can be forked) or ``process`` starts the writer when it starts (the sweep callback;
the ``gaitexp`` command forks it at its own start where its command line asks for such a
multirun: :func:`fork_spare`), so MLflow's import and the store's creation overlap the driver's
start-up and composes (and the joblib
workers' start); each job then hands its run to the writer (the basic launcher's through the
pipe, a joblib worker's through the run spool: ``SpoolClient``) and goes on to the next job.
Safety:

- the sweep's end (``on_multirun_end``, or the abort after an interrupted launcher) waits for
  every request, so the summary, the parent's table and the command's exit see every run;
- a job's ``gaitexp_job.json`` is written when it ends (status, timings, ``run_pending``) and
  completed with its run id by the writer;
- if the writer dies, the driver does what it left undone itself, in order (a run the writer
  left RUNNING is ended KILLED and logged again; one it terminated is taken as is: tag
  ``gaitexp.job_token``), so no run is lost and none is logged twice;
- a job's resume look-up uses the answer the sweeper's check got for it (one request for the
  whole batch) or asks the writer; a job logged twice in one sweep is still terminated FINISHED
  once (the check in ``log_job``, under the store lock).
"""
from __future__ import annotations

import logging
import os
import pickle
import subprocess
import sys
import threading
import uuid
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from . import run_spool
from .store_writer import JOB_TOKEN_TAG, ForkedWriter, Handler, answer

log = logging.getLogger("gaitexp")

_ACTIVE: dict[str, "StoreWriter"] = {}  # sweep folder -> the writer of the multirun in progress
_SPARE: dict[str, ForkedWriter] = {}  # "proc": a writer forked at the command's start (``fork_spare``)
#: what a spare writer imports while the command starts: MLflow's client and SQLite store (~2 s of CPU)
SPARE_PRELOAD = ("mlflow.tracking", "mlflow.store.tracking.sqlalchemy_store")
_NO_WRITER_FLAGS = ("--cfg", "-c", "--help", "-h", "--hydra-help", "--info", "-i", "--shell-completion", "-sc",
                    "--version", "--experimental-rerun")  # fmt: skip
_NO_WRITER_OVERRIDES = ("tracking=none", "tracking.enabled=false", "tracking.enabled=False", "tracking.writer=inline")


def can_fork() -> bool:
    """A fork is safe here: no other thread (a fork copies none) and MLflow not imported (its
    cached stores hold SQLite connections, which must not cross a fork)."""
    return hasattr(os, "fork") and threading.active_count() == 1 and "mlflow" not in sys.modules


BASIC = "core_plugins.basic_launcher.BasicLauncher"
JOBLIB = "hydra_joblib_launcher.joblib_launcher.JoblibLauncher"


def uses_spool(config: DictConfig) -> bool:
    """The multirun's jobs run in joblib's loky workers: they reach the writer through the run spool."""
    return str(OmegaConf.select(config, "hydra.launcher._target_", default="")).endswith(JOBLIB)


def wanted(config: DictConfig) -> bool:
    """A multirun on Hydra's basic or joblib launcher, tracked, with ``tracking.writer=process``,
    or with ``auto`` (the default) where the writer can be forked: the ``gaitexp`` command. In a
    process that cannot fork it (MLflow imported, threads running: a notebook, a test run)
    ``auto`` logs inline, since a fresh interpreter's start-up would cost more than a small sweep
    gains. The joblib launcher's workers hand their runs over through the run spool."""
    launcher = str(OmegaConf.select(config, "hydra.launcher._target_", default=""))
    mode = str(OmegaConf.select(config, "tracking.writer", default="inline"))
    return (
        launcher.endswith((BASIC, JOBLIB))
        and bool(OmegaConf.select(config, "tracking.enabled", default=False))
        and (mode == "process" or (mode == "auto" and can_fork()))
        and str(OmegaConf.select(config, "tracking._target_", default="")).endswith("mlflow_store.MlflowTracker")
    )


def may_use_writer(argv: list[str]) -> bool:
    """Whether a ``gaitexp`` command line may start a multirun whose runs a forked writer logs (a
    multirun, tracked, the basic or joblib launcher), as far as its arguments tell before the
    config is composed: where it says so, :func:`fork_spare` starts the writer right away."""
    if not any(a in ("-m", "--multirun") for a in argv) or any(a.split("=", 1)[0] in _NO_WRITER_FLAGS for a in argv):
        return False
    for a in argv:
        if a in _NO_WRITER_OVERRIDES:
            return False
        if a.startswith("hydra/launcher=") and a.split("=", 1)[1] not in ("basic", "joblib"):
            return False
    return True


def fork_spare() -> None:
    """Fork the sweep's writer now, at the command's start, before Hydra composes the config
    (~1.5-2 s): it imports MLflow meanwhile (``SPARE_PRELOAD``) and waits for its store
    (``open``), so the store is ready ~2 s earlier than with a writer forked when the multirun
    starts; the first jobs' runs wait less, and so does the sweep's end. The sweep's
    :class:`StoreWriter` takes it (:func:`take_spare`); a command that needs none ends it
    (:func:`drop_spare`). Only where a fork is safe (:func:`can_fork`)."""
    if "proc" not in _SPARE and can_fork():
        _SPARE["proc"] = ForkedWriter(preload=SPARE_PRELOAD)


def take_spare() -> ForkedWriter | None:
    return _SPARE.pop("proc", None)


def drop_spare() -> None:
    """End a spare writer no sweep took (it has only imported MLflow)."""
    proc = _SPARE.pop("proc", None)
    if proc is not None:
        for f in (proc.stdin, proc.stdout):
            try:
                f.close()
            except OSError:
                pass
        proc.kill()


def tracker_settings(config: DictConfig) -> dict:
    """The tracker's constructor arguments (``tracking`` without ``_target_``), resolved."""
    node = OmegaConf.to_container(config.tracking, resolve=True)
    node.pop("_target_", None)
    return node


def store_uri(settings: dict) -> str:
    from .mlflow_store import MlflowTracker

    return MlflowTracker(**settings).uri


def store_exists(settings: dict) -> bool:
    from .mlflow_store import MlflowTracker

    db = MlflowTracker(**settings).db_path
    return db is None or db.exists()


def start(config: DictConfig) -> "StoreWriter":
    writer = StoreWriter(tracker_settings(config))
    _ACTIVE[str(config.hydra.sweep.dir)] = writer
    return writer


def active(sweep_dir) -> "StoreWriter | SpoolClient | None":
    """The writer of the multirun whose folder is ``sweep_dir``: in the driver its client, in a
    joblib worker of that driver the run spool (None: jobs log themselves)."""
    if sweep_dir is None:
        return None
    writer = _ACTIVE.get(str(sweep_dir))
    if writer is not None:
        return writer
    d = run_spool.owned_by_parent(sweep_dir)
    return SpoolClient(d) if d is not None else None


def stop(sweep_dir) -> None:
    """Wait for the writer of ``sweep_dir`` to finish every request, then let it exit."""
    writer = _ACTIVE.pop(str(sweep_dir), None)
    if writer is not None:
        writer.close()


class SpoolClient:
    """A joblib worker's side of the writer: runs into the sweep's spool, resume answers from the
    sweeper's check (``run_spool.py``); the worker opens the store only for a job the check did
    not look up."""

    def __init__(self, d: Path) -> None:
        self.dir = d

    def find(self, settings: dict, config_hash: str) -> tuple[str, float] | None:
        answers, uri = run_spool.read_answers(self.dir), store_uri(settings)
        if (uri, config_hash) in answers["known"]:
            return answers["known"][(uri, config_hash)]
        if uri in answers["fresh"]:
            return None
        from .mlflow_store import MlflowTracker

        return answer(MlflowTracker(**settings).find_finished(config_hash))

    def log(self, settings: dict, kwargs: dict, record: dict, sweep_dir) -> None:
        kwargs = {**kwargs, "tags": {**kwargs["tags"], JOB_TOKEN_TAG: uuid.uuid4().hex}}
        req = {"op": "log", "tracking": settings, "kwargs": kwargs, "record": record, "sweep_dir": sweep_dir}
        run_spool.put(self.dir, req, record.get("job_num"))


class StoreWriter:
    """Requests to the writer process; each answered in order, by the writer or, once it died, here."""

    def __init__(self, settings: dict) -> None:
        self.settings = settings
        self.kind = "forked" if can_fork() else "a fresh interpreter"
        if self.kind == "forked":
            self.proc = take_spare() or ForkedWriter()
        else:  # a fork copies no thread and must not share MLflow's open stores: a fresh interpreter
            env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
            self.proc = subprocess.Popen([sys.executable, "-m", "gaitexp.tracking.store_writer"], stdin=subprocess.PIPE,
                                         stdout=subprocess.PIPE, env=env)  # fmt: skip
        self.lock = threading.Condition()
        self.sent: dict[int, dict] = {}  # id -> request not answered yet
        self.replies: dict[int, dict] = {}
        self.next_id = 0
        self.dead = False
        self.local: Handler | None = None  # the driver's own handler, once the writer died
        self.known: dict[tuple[str, str], tuple | None] = {}  # (store, config hash) -> the sweeper's check's look-up
        # a store this sweep creates holds no run to resume: no look-up waits for the writer to open it
        # (a concurrent command's run of the same job is still caught when the job's run is terminated)
        self.fresh = {store_uri(settings)} if not store_exists(settings) else set()
        self.reader = threading.Thread(target=self._read, name="gaitexp-store-writer-replies", daemon=True)
        self.reader.start()
        self.open_req = self.send({"op": "open", "tracking": settings}, wait=False)
        self.spool: Path | None = None  # a joblib sweep's run spool, once opened

    def open_spool(self, sweep_dir) -> None:
        """The run spool of a joblib sweep, announced to the writer (after the parent run: each
        spooled run is logged under it)."""
        self.spool = run_spool.create(sweep_dir)
        self.send({"op": "spool", "dir": str(self.spool)}, wait=False)

    def share_answers(self) -> None:
        """The resume look-ups made so far, for the workers' jobs (before they are launched)."""
        if self.spool is not None:
            run_spool.write_answers(self.spool, self.known, self.fresh)

    # transport -------------------------------------------------------------------------------
    def _read(self) -> None:
        try:
            while True:
                reply = pickle.load(self.proc.stdout)
                with self.lock:
                    self.replies[reply["id"]] = reply
                    self.sent.pop(reply["id"], None)
                    self.lock.notify_all()
        except Exception:  # EOF: the writer exited (or died)
            pass
        with self.lock:
            self.dead = True
            self.lock.notify_all()

    def send(self, req: dict, wait: bool = True):
        """Send ``req``; with ``wait`` its result (raises RuntimeError on the writer's error), else its id."""
        with self.lock:
            rid = self.next_id
            self.next_id += 1
            req = {**req, "id": rid}
            self.sent[rid] = req
            if not self.dead:
                try:
                    pickle.dump(req, self.proc.stdin)
                    self.proc.stdin.flush()
                except (BrokenPipeError, OSError):
                    self.dead = True
        return self.result(rid) if wait else rid

    def result(self, rid: int):
        """The reply to request ``rid``, waited for; if the writer died first, everything it left
        undone up to ``rid`` is done here."""
        with self.lock:
            while rid not in self.replies and not self.dead:
                self.lock.wait()
        if rid not in self.replies:
            self._take_over()
        reply = self.replies.pop(rid)
        if not reply["ok"]:
            raise RuntimeError(f"store writer: {reply['error']}")
        return reply["result"]

    def _take_over(self) -> None:
        """The writer is gone: its unanswered requests, in order, in this process."""
        with self.lock:
            undone = [self.sent.pop(k) for k in sorted(self.sent)]
        if undone and self.local is None:
            log.warning("store writer (pid %s) ended with %d request(s) unanswered: this process does them",
                        self.proc.pid, len(undone))  # fmt: skip
        if self.local is None:
            self.local = Handler()
            if not any(r["op"] == "open" for r in undone):  # the writer had opened the store: so does this process
                try:
                    self.local({"op": "open", "tracking": self.settings})
                except Exception as exc:  # each request below then reports its own error
                    log.error("store writer's store, opened here: %s: %s", type(exc).__name__, exc)
        for req in undone:
            try:
                reply = {"id": req["id"], "ok": True, "result": self.local(req, recovering=req["op"] in ("log", "spool"))}
            except Exception as exc:
                log.error("store writer's request %s, done here: %s: %s", req.get("method", req["op"]), type(exc).__name__, exc)
                reply = {"id": req["id"], "ok": False, "error": f"{type(exc).__name__}: {exc}"}
            with self.lock:
                self.replies[req["id"]] = reply

    # what the sweep asks ---------------------------------------------------------------------
    def call(self, method: str, *args, wait: bool = True, **kwargs):
        """``MlflowTracker.<method>(*args, **kwargs)`` in the writer."""
        return self.send({"op": "call", "method": method, "args": args, "kwargs": kwargs}, wait=wait)

    def start_parent(self, *args, **kwargs) -> None:
        """The sweep's parent run, created by the writer (its jobs' runs are logged under it there)."""
        self.call("start_parent", *args, wait=False, **kwargs)

    def look_up(self, items: list[tuple[dict, str]]) -> None:
        """Resume look-ups of a batch, (a job's tracker settings, its config hash) each, in one
        request; each job takes its answer (:meth:`find`)."""
        ask = []
        for settings, chash in items:
            if store_uri(settings) in self.fresh:
                self.known[(store_uri(settings), chash)] = None
            else:
                ask.append((settings, chash))
        if ask:
            found = self.send({"op": "find", "items": ask})
            self.known.update({(store_uri(st), h): found[i] for i, (st, h) in enumerate(ask)})

    def answer(self, settings: dict, config_hash: str):
        """The batch look-up's answer for this job: (run id, pooled s̃ RMSE), None (not found) or
        ``False`` (not looked up)."""
        return self.known.get((store_uri(settings), config_hash), False)

    def find(self, settings: dict, config_hash: str) -> tuple[str, float] | None:
        """(run id, pooled s̃ RMSE) of a FINISHED run with this identity in the job's store, or None."""
        key = (store_uri(settings), config_hash)
        if key in self.known:
            return self.known.pop(key)
        if key[0] in self.fresh:
            return None
        return self.send({"op": "find", "items": [(settings, config_hash)]})[0]

    def log(self, settings: dict, kwargs: dict, record: dict, sweep_dir) -> None:
        """One job's run (``MlflowTracker(**settings).log_job(**kwargs)``), logged while the driver
        goes on; a ``parent_run_id`` of None: the sweep's parent run, which the writer created."""
        kwargs = {**kwargs, "tags": {**kwargs["tags"], JOB_TOKEN_TAG: uuid.uuid4().hex}}
        self.send({"op": "log", "tracking": settings, "kwargs": kwargs, "record": record, "sweep_dir": sweep_dir}, wait=False)

    def tracker(self) -> "WriterTracker":
        """The tracker's methods, run in the writer (each waited for)."""
        return WriterTracker(self)

    def drain(self) -> None:
        """Every request sent so far answered and every spooled run logged (by the writer, or here)."""
        if self.spool is not None:  # the launcher has returned: every worker's run is in the spool
            try:
                self.send({"op": "spool", "dir": str(self.spool)})
            except RuntimeError as exc:
                log.error("store writer: spooled runs: %s", exc)
        with self.lock:
            last = self.next_id - 1
        if last >= 0:
            try:
                self.result(last) if last in self.sent or last in self.replies else None
            except RuntimeError:
                pass
        with self.lock:
            self.replies.clear()

    def close(self) -> None:
        """The writer's last request, then its exit (waited for)."""
        try:
            self.send({"op": "close"})
        except RuntimeError as exc:
            log.warning("store writer: %s", exc)
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=60)
        except (subprocess.TimeoutExpired, TimeoutError):
            log.warning("store writer (pid %s) did not exit: ended", self.proc.pid)
            self.proc.kill()
        if self.spool is not None:
            left = run_spool.pending(self.spool)
            if left:
                log.error("store writer: %d spooled run(s) not logged, kept in %s", len(left), self.spool)
            run_spool.remove(self.spool)


class WriterTracker:
    """``MlflowTracker``'s methods called in the writer process (the sweep's end: table, parent run)."""

    enabled = True

    def __init__(self, writer: StoreWriter) -> None:
        self._writer = writer

    @staticmethod
    def parent_of(sweep_dir):
        from .mlflow_store import MlflowTracker

        return MlflowTracker.parent_of(sweep_dir)

    def __getattr__(self, name: str):
        return lambda *args, **kwargs: self._writer.call(name, *args, **kwargs)
