"""A SLURM job's SIGTERM (scancel, preemption, time limit) ends it as a failed job.

SLURM sends SIGTERM to a job it cancels, preempts or stops at its time limit, and SIGKILL
``KillWait`` seconds later (30 s by default); submitit only logs "Bypassing signal SIGTERM",
so the job would die leaving no run and no record (*lost* in the sweep summary, and Hydra's
submitit launcher stops the sweep at it). While a gaitexp job computes under SLURM
(``SLURM_JOB_ID`` set, main thread; ``guard.arm()`` to ``guard.ending()``), the first
SIGTERM raises :class:`JobTerminated` in it instead: the job ends like any failing job, with
a FAILED run carrying the error, a ``failed`` record in its folder and its result returned
to the launcher, and a resume runs it again. A SIGTERM during the resume check before is
raised at ``arm()``; one while the job logs its outcome, and any later one (``srun`` passes
the signal on as well), is only logged.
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
    """Turns the first SIGTERM before ``ending()`` into :class:`JobTerminated` (at ``arm()`` at the earliest)."""

    def __init__(self) -> None:
        self.raised = False
        self._armed = False
        self._pending = False  # a SIGTERM came before arm()
        self._ending = False

    def arm(self) -> None:
        """The computation starts: a SIGTERM from now on (or one that came earlier) fails the job."""
        self._armed = True
        if self._pending and not self.raised:
            self.raised = True
            raise self._error()

    def ending(self) -> None:
        """The job logs its outcome: a SIGTERM no longer interrupts it."""
        self._armed, self._ending = False, True

    @staticmethod
    def _error() -> JobTerminated:
        job = os.environ.get("SLURM_JOB_ID", "?")
        return JobTerminated(f"SIGTERM from SLURM (job {job}): cancelled (scancel), preempted or out of time")

    def handle(self, signum: int, frame) -> None:
        job = os.environ.get("SLURM_JOB_ID", "?")
        if self._armed and not self.raised:
            self.raised = True
            raise self._error()
        if not (self.raised or self._ending):
            self._pending = True
            log.warning("SIGTERM (SLURM job %s) before the computation: the job fails when it starts computing", job)
        else:
            log.warning("SIGTERM (SLURM job %s) while the job logs its outcome: it ends after that", job)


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
