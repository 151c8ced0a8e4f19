"""A SLURM job's SIGTERM (scancel, preemption, time limit) ends it as a failed job.

SLURM sends SIGTERM to a job it cancels, preempts or stops at its time limit, and SIGKILL
``KillWait`` seconds later (30 s by default); submitit only logs "Bypassing signal SIGTERM",
so the job would die leaving no run and no record (*lost* in the sweep summary, and Hydra's
submitit launcher stops the sweep at it). While a gaitexp job computes under SLURM
(``SLURM_JOB_ID`` set, main thread; ``guard.arm()`` to ``guard.ending()``), the first
SIGTERM raises :class:`JobTerminated` in it instead: the job ends like any failing job, with
a FAILED run carrying the error, a ``failed`` record in its folder and its result returned
to the launcher, and a resume runs it again. Outside that span (the resume check before,
logging the outcome after) a SIGTERM is only logged, as is any later one (``srun`` passes the
signal on as well).
"""
from __future__ import annotations

import logging
import os
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

log = logging.getLogger(__name__)


class JobTerminated(BaseException):
    """SIGTERM reached the job. A BaseException, like KeyboardInterrupt, so that no
    ``except Exception`` inside the computation swallows it."""


class TerminationGuard:
    """Turns the first SIGTERM between ``arm()`` and ``ending()`` into :class:`JobTerminated`."""

    def __init__(self) -> None:
        self.raised = False
        self._armed = False

    def arm(self) -> None:
        """The computation starts: a SIGTERM from now on fails the job."""
        self._armed = True

    def ending(self) -> None:
        """The job logs its outcome: a SIGTERM no longer interrupts it."""
        self._armed = False

    def handle(self, signum: int, frame) -> None:
        job = os.environ.get("SLURM_JOB_ID", "?")
        if self.raised or not self._armed:
            log.warning("SIGTERM (SLURM job %s) outside the computation: the job logs its outcome first", job)
            return
        self.raised = True
        raise JobTerminated(f"SIGTERM from SLURM (job {job}): cancelled (scancel), preempted or out of time")


@contextmanager
def sigterm_fails_the_job() -> Iterator[TerminationGuard]:
    """Within the block, under SLURM, the guard's handler receives SIGTERM."""
    guard = TerminationGuard()
    if not os.environ.get("SLURM_JOB_ID") or threading.current_thread() is not threading.main_thread():
        yield guard
        return
    previous = signal.signal(signal.SIGTERM, guard.handle)
    try:
        yield guard
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)  # None: set outside Python
