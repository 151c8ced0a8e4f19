"""The launcher's loky workers: shared pool, let go at the end of a command."""
import os
import time
from pathlib import Path

from joblib import delayed

from gaitexp.engine.launcher_pool import launcher_pool, release_workers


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


def test_end_command_lets_the_workers_go_and_freezes_the_collector(tmp_path):
    """In a process about to exit: the idle workers are terminated and the objects alive are
    frozen (the exit's cycle collection has nothing to walk); the process still runs its exit
    handlers (a logging file handler is flushed and closed)."""
    import subprocess
    import sys

    log = tmp_path / "exit.log"
    code = (
        "import gc, logging, os, sys; from joblib import delayed; "
        "from gaitexp.engine.launcher_pool import launcher_pool; from gaitexp.entry.command_exit import end_command; "
        f"logging.basicConfig(filename={str(log)!r}, level=logging.INFO); "
        "pids = set(launcher_pool(2)(delayed(os.getpid)() for _ in range(2))); "
        "logging.info('last line'); end_command(); print(gc.get_freeze_count(), *sorted(pids))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120).stdout.split()
    frozen, pids = int(out[0]), [int(p) for p in out[1:]]
    assert frozen > 10_000  # gaitexp's imports: far more objects than that
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.05)
    assert pids and not any(_alive(p) for p in pids)
    assert log.read_text().strip().endswith("last line")


def test_job_status_warm_imports_the_job_stack_before_the_jobs(tmp_path):
    """The compose pass of a pipeline whose jobs will all run imports what those jobs import
    (MLflow's SQLAlchemy store only when tracking is on), so loky's leak guard measures the
    worker at its working size; without ``warm`` the pass imports none of it."""
    import subprocess
    import sys

    stack = ["gaitexp.engine.job", "matplotlib.figure", "matplotlib.backends.backend_agg", "mlflow.store.tracking.sqlalchemy_store"]

    def imported(overrides, warm):
        code = (
            "import sys; from gaitexp.pipelines.runner import job_status; "
            f"kind, _ = job_status({overrides!r}, look_up=False, warm={warm}); assert kind == 'todo', kind; "
            f"print(*[m in sys.modules for m in {stack!r}])"
        )
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180, cwd=tmp_path)
        assert out.returncode == 0, out.stderr[-2000:]
        return dict(zip(stack, (w == "True" for w in out.stdout.split())))

    uri = f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}"
    assert imported([uri], warm=True) == dict.fromkeys(stack, True)
    assert imported([uri], warm=False) == dict.fromkeys(stack, False)
    no_tracking = imported(["tracking=none"], warm=True)
    assert not no_tracking.pop("mlflow.store.tracking.sqlalchemy_store") and all(no_tracking.values())
