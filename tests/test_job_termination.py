"""SIGTERM under SLURM fails the job instead of killing it (``gaitexp.tracking.termination``).

Without a cluster: ``SLURM_JOB_ID`` is set by hand, and the signal is sent to the process that
runs the job (the real cluster: ``tests/test_slurm_sweep.py``).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from .test_sweep import children, sweep

GUARD = """
import os, signal, time
from gaitexp.tracking.termination import JobTerminated, sigterm_fails_the_job
with sigterm_fails_the_job() as guard:
    print("installed", signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL)
    os.kill(os.getpid(), signal.SIGTERM)  # during the resume check: raised when the computation starts
    try:
        guard.arm()
        print("not raised at arm")
    except JobTerminated as exc:
        print("raised at arm", exc)
    os.kill(os.getpid(), signal.SIGTERM)  # a second SIGTERM: logged only
    guard.ending()
with sigterm_fails_the_job() as guard:
    guard.arm()
    try:
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
        print("not raised")
    except JobTerminated as exc:
        print("raised", exc)
    guard.ending()
with sigterm_fails_the_job() as guard:
    guard.arm()
    guard.ending()
    os.kill(os.getpid(), signal.SIGTERM)  # while the outcome is logged: logged only
print("restored", signal.getsignal(signal.SIGTERM) is signal.SIG_DFL)
"""


def _run_guard(env: dict) -> list[str]:
    proc = subprocess.run([sys.executable, "-c", GUARD], capture_output=True, text=True, timeout=120, env=env)
    return [proc.returncode, *proc.stdout.splitlines()]


def test_guard_raises_once_before_ending_under_slurm_only():
    env = {k: v for k, v in os.environ.items() if not k.startswith("SLURM_")}
    got = _run_guard({**env, "SLURM_JOB_ID": "42"})
    error = "SIGTERM from SLURM (job 42): cancelled (scancel), preempted or out of time"
    assert got == [0, "installed True", f"raised at arm {error}", f"raised {error}", "restored True"], got
    outside = subprocess.run([sys.executable, "-c", GUARD.split("    os.kill")[0]], capture_output=True, text=True, env=env)
    assert outside.stdout.split() == ["installed", "False"], outside.stderr[-2000:]  # not under SLURM: untouched


@pytest.mark.slow
def test_sigterm_during_a_job_fails_only_that_job(tmp_path):
    """A multirun on the basic launcher (jobs in the driver process) 'under SLURM': SIGTERM while
    job seed=1 hangs makes it a FAILED run; the other jobs run and the sweep ends normally."""
    result: dict = {}
    env_before = os.environ.get("SLURM_JOB_ID")
    os.environ["SLURM_JOB_ID"] = "7"  # sweep() passes the environment on
    try:
        t = threading.Thread(target=lambda: result.update(out=sweep(tmp_path, ["seed=0,1,2"], "s", fault="hang@seed=1")))
        t.start()
        deadline = time.monotonic() + 300
        log = None
        while time.monotonic() < deadline and log is None:
            log = next((f for f in (tmp_path / "s").glob("1/*.log") if "-> hanging (pid" in f.read_text()), None)
            time.sleep(0.3)
        assert log is not None, "job seed=1 did not start hanging"
        pid = int(log.read_text().split("-> hanging (pid ")[1].split(")")[0])
        os.kill(pid, signal.SIGTERM)
        t.join(timeout=300)
    finally:
        os.environ.pop("SLURM_JOB_ID") if env_before is None else os.environ.update(SLURM_JOB_ID=env_before)
    proc, s = result["out"]
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert (s["finished"], s["failed"], s["lost"], s["interrupted"]) == (2, 1, 0, False), s
    assert "JobTerminated: SIGTERM from SLURM (job 7)" in s["failures"][0]["error"]
    status = {r.data.params["seed"]: r.info.status for r in children(tmp_path, s["parent_run_id"])}
    assert status == {"0": "FINISHED", "1": "FAILED", "2": "FINISHED"}, status
    assert (Path(s["sweep_dir"]) / "1" / "error.txt").is_file()
