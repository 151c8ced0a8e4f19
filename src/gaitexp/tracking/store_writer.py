"""A sweep's MLflow writer: the store work of a basic- or joblib-launcher multirun, in a process of its own.

With Hydra's basic launcher every job runs in the driver, one after another, and its MLflow run
(create, params + metrics, artifact copies, terminal status: ~0.15 s for a tiny job, more with
figures) and the store's creation (MLflow's import and schema migrations: seconds) would take
the driver's time. This process does them instead, on the second core, while the driver
composes and computes the next job (``writer_client.py`` starts it, sends it requests and waits
for it at the end of the sweep). With the joblib launcher the jobs run in loky workers, which
write their runs into the sweep's run spool instead (``run_spool.py``): the writer logs what is
spooled whenever it is idle and when the driver asks (``spool``). It runs the same ``MlflowTracker`` code under the same file
lock as a job would, so the store's guarantees are unchanged (a resumable job is terminated
FINISHED only if its identity has no FINISHED run yet).

Protocol: pickled requests on stdin, one pickled reply per request on the original stdout
(the process's own prints go to stderr). Requests: ``open`` (the tracker's settings; creates or
opens the store), ``import`` (modules a later request needs), ``call`` (a tracker method: ``reap_stale``, ``start_parent``,
``refresh_parent``, ``end_parent``, ...), ``find`` (config hashes -> FINISHED runs), ``log`` (one
job's run; the job's ``gaitexp_job.json`` then gets its run id), ``spool`` (the run spool's
folder: every run in it logged now) and ``close``. End of input (the
driver died) ends the process after the requests already sent. SIGINT is ignored: Ctrl-C
reaches the driver, which waits for this process's last reply.
"""
from __future__ import annotations

import importlib
import logging
import math
import os
import pickle
import queue
import signal
import sys
import threading
import time
from pathlib import Path

from . import faults

log = logging.getLogger("gaitexp")

JOB_TOKEN_TAG = "gaitexp.job_token"  # one job's run, found again when the writer died while logging it
POOLED_KEY = "s_tilde.rmse.all"


def answer(run) -> tuple[str, float] | None:
    """A FINISHED run as (run id, pooled s̃ RMSE): what a resume look-up needs."""
    if run is None:
        return None
    return run.info.run_id, float(run.data.metrics.get(POOLED_KEY, math.nan))


class Handler:
    """Executes requests: in the writer process, and in the driver when the writer died."""

    def __init__(self) -> None:
        self.tracker = None  # the sweep's (its multirun config's ``tracking``)
        self.trackers: dict[str, object] = {}  # a job's own ``tracking`` settings -> its tracker
        self.spool: Path | None = None  # a joblib sweep's run spool (``run_spool.py``), once announced

    def tracker_for(self, settings: dict):
        from .mlflow_store import MlflowTracker

        key = repr(sorted(settings.items()))
        if key not in self.trackers:
            self.trackers[key] = MlflowTracker(**settings)
        return self.trackers[key]

    def __call__(self, req: dict, recovering: bool = False):
        op = req["op"]
        if op == "open":
            from .mlflow_store import MlflowTracker

            self.tracker = MlflowTracker(**req["tracking"])
            with self.tracker.lock():  # a fresh store's schema, created here
                pass
            return None
        if op == "call":
            return getattr(self.tracker, req["method"])(*req.get("args", ()), **req.get("kwargs", {}))
        if op == "import":  # modules a later request needs, imported while the writer would wait anyway
            import importlib

            for name in req["modules"]:
                importlib.import_module(name)
            return None
        if op == "find":
            return [answer(self.tracker_for(settings).find_finished(h)) for settings, h in req["items"]]
        if op == "log":
            return self.log(req, recovering)
        if op == "spool":
            self.spool = Path(req["dir"])
            return self.log_spooled(recovering)
        if op == "close":
            from .mlflow_store import checkpoint_open_stores

            checkpoint_open_stores()
            return None
        raise ValueError(f"store writer: unknown request {op!r}")

    def log(self, req: dict, recovering: bool) -> tuple[str | None, bool]:
        """One job's run (``MlflowTracker.log_job``), then its record completed in its folder.
        A FINISHED job whose run cannot be logged becomes a failed job with a FAILED run, as in
        the job itself. ``recovering``: the writer died with this request unanswered; a run it
        left (tag ``gaitexp.job_token``) is taken when terminated, else ended KILLED and logged again."""
        from .sweep_summary import write_job_status

        t0 = time.perf_counter()
        tracker = self.tracker_for(req["tracking"])
        kw, record = dict(req["kwargs"]), dict(req["record"])
        if kw.get("parent_run_id") is None and req.get("sweep_dir") is not None:  # the parent run this writer made
            kw["parent_run_id"] = tracker.parent_of(req["sweep_dir"])
        result = self.left_by_dead_writer(tracker, kw["tags"][JOB_TOKEN_TAG]) if recovering else None
        try:
            run_id, dup = result or tracker.log_job(**kw)
            if not recovering:
                faults.writer_exit_after(kw["params"])
            record.update(run_id=run_id, status="skipped" if dup else record["status"])
            if dup:
                log.info("job #%s %s: skipped (already finished: %s, by a concurrent job)", record["job_num"],
                         record["overrides"], run_id)  # fmt: skip
            if kw.get("status", "FINISHED") == "FINISHED" and not dup:
                tracker.refresh_parent_soon(kw.get("parent_run_id"), req.get("sweep_dir"))
        except Exception as exc:
            run_id, dup = None, False
            error = f"{type(exc).__name__}: {exc}"[:5000]
            log.error("job #%s: could not log its run: %s", record["job_num"], error)
            if kw.get("status", "FINISHED") == "FINISHED":
                record.update(status="failed", error=error)
                try:
                    run_id = tracker.log_job(**{**kw, "metrics": {}, "status": "FAILED", "end_time": None,
                                                     "tags": {**kw["tags"], "gaitexp.error": error}})[0]  # fmt: skip
                except Exception as exc2:
                    log.error("job #%s: could not log the FAILED run: %s", record["job_num"], exc2)
            record["run_id"] = run_id
        record.pop("run_pending", None)
        record["writer_s"] = time.perf_counter() - t0
        write_job_status(Path(record["output_dir"]), record)
        return run_id, dup

    def log_spooled(self, recovering: bool = False) -> int:
        """Every run request in the spool, logged in job order, each deleted once its job's record
        is complete; returns how many. ``recovering``: the writer died, some may be half done."""
        from . import run_spool

        done = 0
        for path in run_spool.pending(self.spool) if self.spool is not None else ():
            try:
                req = pickle.loads(path.read_bytes())
            except (OSError, pickle.UnpicklingError, EOFError) as exc:
                log.error("store writer: spooled run %s unreadable: %s", path.name, exc)
                continue
            self.log(req, recovering)
            path.unlink(missing_ok=True)
            done += 1
        return done

    def left_by_dead_writer(self, t, token: str) -> tuple[str, bool] | None:
        """The run a dead writer terminated for this job (its id, whether a duplicate), or None;
        a run it left RUNNING is ended KILLED (the job is then logged again)."""
        with t.lock():
            client = t.client()
            runs = client.search_runs(t._experiment_ids(client), filter_string=f"tags.`{JOB_TOKEN_TAG}` = '{token}'")
            for r in runs:
                if r.info.status == "FINISHED":
                    return r.info.run_id, False
                if r.info.status == "KILLED" and r.data.tags.get("gaitexp.duplicate_of"):
                    return r.data.tags["gaitexp.duplicate_of"], True
            for r in runs:
                if r.info.status == "RUNNING":
                    client.set_terminated(r.info.run_id, status="KILLED")
        return None


SPOOL_POLL_S = 0.1  # how often an idle writer looks for spooled runs (a joblib sweep's workers')


def _requests(inp, box: queue.Queue) -> None:
    """The driver's requests, read in a thread of their own (the writer also polls the spool)."""
    try:
        while True:
            box.put(pickle.load(inp))
    except (EOFError, pickle.UnpicklingError, OSError):
        box.put(None)


def serve(inp, out) -> None:
    """Answer requests from ``inp`` on ``out`` until ``close`` or the end of ``inp``; in between,
    log the runs a joblib sweep's workers spooled (``run_spool.py``), once one was announced."""
    handle = Handler()
    box: queue.Queue = queue.Queue()
    threading.Thread(target=_requests, args=(inp, box), name="gaitexp-writer-requests", daemon=True).start()
    while True:
        try:
            req = box.get(timeout=SPOOL_POLL_S if handle.spool is not None else None)
        except queue.Empty:
            try:
                handle.log_spooled()
            except Exception as exc:  # each job's own problem is in its record; this is the spool's
                log.error("store writer: spooled runs: %s: %s", type(exc).__name__, exc)
            continue
        if req is None:
            break
        try:
            reply = {"id": req["id"], "ok": True, "result": handle(req)}
        except Exception as exc:
            log.error("store writer: %s failed: %s: %s", req.get("method", req["op"]), type(exc).__name__, exc)
            reply = {"id": req["id"], "ok": False, "error": f"{type(exc).__name__}: {exc}"}
        try:
            pickle.dump(reply, out)
            out.flush()
        except (BrokenPipeError, OSError):  # the driver is gone: finish what it sent
            pass
        if req["op"] == "close":
            return
    if handle.spool is not None:  # the driver is gone: the runs spooled so far, logged all the same
        handle.log_spooled()
    if handle.tracker is not None:
        from .mlflow_store import checkpoint_open_stores

        checkpoint_open_stores()


LOG_FORMAT = "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"


class ForkedWriter:
    """The writer as a fork of the calling process: Python, NumPy, pandas, Hydra and gaitexp are
    imported already (a fresh interpreter would import them again: ~1 s of CPU); only MLflow is
    imported in it. Only where the caller has no other thread (a fork copies none of them) and
    has not imported MLflow (its cached stores hold SQLite connections, which must not cross a fork)."""

    def __init__(self, preload: tuple[str, ...] = ()) -> None:
        """``preload``: modules the writer imports before it reads its first request (a spare
        writer forked before its store is known: ``writer_client.fork_spare``)."""
        req_r, req_w = os.pipe()
        rep_r, rep_w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:  # the writer
            code = 1
            try:
                os.close(req_w)
                os.close(rep_r)
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                root = logging.getLogger()
                for h in list(root.handlers):  # the driver's handlers (its job's log file) are not the writer's
                    root.removeHandler(h)
                logging.basicConfig(level=logging.INFO, stream=sys.stderr, format=LOG_FORMAT, force=True)
                for name in preload:
                    try:
                        importlib.import_module(name)
                    except Exception:  # the request that needs it raises its error
                        pass
                with os.fdopen(req_r, "rb") as inp, os.fdopen(rep_w, "wb") as out:
                    serve(inp, out)
                code = 0
            finally:
                logging.shutdown()
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(code)  # not the driver's exit handlers
        os.close(req_r)
        os.close(rep_w)
        self.pid = pid
        self.stdin = os.fdopen(req_w, "wb")
        self.stdout = os.fdopen(rep_r, "rb")
        self.returncode = None

    def poll(self):
        if self.returncode is None:
            done, status = os.waitpid(self.pid, os.WNOHANG)
            if done:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float) -> int:
        end = time.monotonic() + timeout
        while self.poll() is None:
            if time.monotonic() > end:
                raise TimeoutError(f"store writer (pid {self.pid}) still running after {timeout} s")
            time.sleep(0.01)
        return self.returncode

    def kill(self) -> None:
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.poll()


def main() -> None:
    """``python -m gaitexp.tracking.store_writer``: the writer in a fresh interpreter."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # prints cannot corrupt the replies
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format=LOG_FORMAT)
    serve(sys.stdin.buffer, out)
    out.close()


if __name__ == "__main__":
    main()
