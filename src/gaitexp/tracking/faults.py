"""Test-only fault injection for sweep robustness checks (never set in normal use).

``GAITEXP_FAULT`` holds ``;``-separated rules ``ACTION@KEY=VALUE``, matched against the
job's composed config (dotted key, compared as strings), e.g.
``GAITEXP_FAULT="raise@seed=3;exit@seed=5"``:

- ``raise``: the job raises ``InjectedFault`` (recorded as a FAILED job);
- ``exit``: the job's process dies at once with ``os._exit(137)`` after its computation and
  before anything is logged (a worker killed mid-run);
- ``hang``: the job sleeps after its computation, before anything is logged, for at most an
  hour, until something ends it (a SLURM job cancelled with ``scancel``);
- ``writer_exit``: the sweep's MLflow writer process (``store_writer.py``) dies with
  ``os._exit(137)`` right after it terminated the job's run, before the job's record and its
  reply (the case in which the driver could log the run twice).

It lives in the environment, not in the config, so the job's config hash is the same with
and without the fault: a resume after removing the fault re-runs exactly those jobs.
"""
from __future__ import annotations

import logging
import os
import time

from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)
ENV = "GAITEXP_FAULT"
ACTIONS = ("raise", "exit", "hang", "writer_exit")
HANG_S = 3600.0


class InjectedFault(RuntimeError):
    """Raised by a ``raise@...`` rule."""


def rules(text: str | None = None) -> list[tuple[str, str, str]]:
    text = os.environ.get(ENV, "") if text is None else text
    out = []
    for rule in filter(None, (r.strip() for r in text.split(";"))):
        action, _, cond = rule.partition("@")
        key, _, value = cond.partition("=")
        if action not in ACTIONS or not key:
            raise ValueError(f"{ENV}: bad rule {rule!r} (want ACTION@key=value, ACTION one of {', '.join(ACTIONS)})")
        out.append((action, key.strip(), value.strip()))
    return out


def writer_exit_after(params: dict) -> None:
    """In the store writer, after a job's run was terminated: a ``writer_exit`` rule matching the
    job's params (its flattened config) kills the writer."""
    for action, key, value in rules():
        if action == "writer_exit" and key in params and str(params[key]) == value:
            log.error("injected fault: %s=%s -> killing the store writer (os._exit)", key, value)
            logging.shutdown()
            os._exit(137)


def maybe_inject(cfg: DictConfig) -> None:
    """Apply the first matching rule of ``GAITEXP_FAULT`` to this job (no-op when unset)."""
    for action, key, value in rules():
        if action == "writer_exit":
            continue
        got = OmegaConf.select(cfg, key, default=None)
        if got is None or str(got) != value:
            continue
        if action == "raise":
            raise InjectedFault(f"injected fault: {key}={value}")
        if action == "hang":
            log.error("injected fault: %s=%s -> hanging (pid %d) until the job is ended", key, value, os.getpid())
            time.sleep(HANG_S)
            return
        log.error("injected fault: %s=%s -> killing this worker (os._exit)", key, value)
        logging.shutdown()
        os._exit(137)
