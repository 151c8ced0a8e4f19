"""The launcher's loky workers: shared pool, let go at the end of a command."""
import os
import time
from pathlib import Path

from joblib import delayed

from gaitexp.launcher_pool import launcher_pool, release_workers


def _alive(pid: int) -> bool:
    status = Path(f"/proc/{pid}/status")
    try:
        return "\tZ" not in next(line for line in status.read_text().splitlines() if line.startswith("State:"))
    except (FileNotFoundError, StopIteration):
        return False


def test_release_workers_terminates_the_idle_pool_and_a_new_one_starts():
    pids = set(launcher_pool(2)(delayed(os.getpid)() for _ in range(4)))
    assert pids and os.getpid() not in pids and all(_alive(p) for p in pids)
    release_workers()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    assert not any(_alive(p) for p in pids)
    again = set(launcher_pool(2)(delayed(os.getpid)() for _ in range(2)))  # the next command's pool
    assert again and not again & pids
    release_workers()
