"""The metrics a job logs to MLflow: a curated headline set (the full table stays in ``metrics.parquet``).

Keys are the stable ``{signal}.{metric}.{mode}`` of ``evaluation.metrics.mlflow_metrics``
(``s_tilde.rmse.all``, ``s_hat.me.LW``, ...), pooled over subjects. Logged, first to last:

1. ``s_tilde`` then ``s_hat``: RMSE, ME, r, pooled (``all``) then per steady mode
   (``LW``, ``RA``, ...); ``s_tilde`` RMSE also per transition (``LW-RA``, ...);
2. the trigger report, when the job detected its heel strikes (``heel_strike``,
   ``evaluation/heel_strikes.py``): every metric pooled, then ``matched_pct``, ``false_pct``
   and ``latency_median_ms`` per steady mode;
3. circular twins of s̃ ``rmse_circ`` / ``me_circ`` (pooled and steady modes), then joint
   angles (``knee``, ``ankle``; desired from s̃ vs recorded): RMSE pooled and per steady mode;
4. closed loop, when a plant runs: ``{joint}_sim_vs_desired`` RMSE pooled and per steady mode,
   ``{joint}_sim_vs_ref`` RMSE pooled, motor current ``peak`` / ``rms`` pooled;
5. anything else the protocol adds (e.g. continuous-walking extras) pooled only;
6. circular twins of ŝ.

A circular twin is logged only where it can differ from its plain value: when ``|circ -
plain| > CIRC_TOL_PCT`` (% of a cycle). They differ only when an estimate sits across the 0/1
wrap from the truth (e.g. a late or false heel strike), so mostly they are equal and left out.

At most ``MAX_METRICS`` keys: past it the later entries are dropped (and counted in the log).
"""
from __future__ import annotations

import logging
import math
from collections.abc import Mapping

from ..evaluation import heel_strikes as hs

log = logging.getLogger(__name__)

MAX_METRICS = 128
CIRC_TOL_PCT = 0.05  # % of a cycle: a circular twin closer than this to its plain value is not logged
PHASE = ("s_tilde", "s_hat")
PHASE_METRICS = ("rmse", "me", "r")
JOINTS = ("knee", "ankle")
HEEL_STRIKE = hs.SIGNAL
HEEL_STRIKE_METRICS = hs.COUNT_METRICS + hs.RATE_METRICS + hs.LATENCY_METRICS
HEEL_STRIKE_PER_MODE = ("matched_pct", "false_pct", "latency_median_ms")
ALL = "all"


def _split(key: str) -> tuple[str, str, str] | None:
    parts = key.split(".")
    if len(parts) < 3:
        return None
    return parts[0], parts[1], ".".join(parts[2:])


def headline_metrics(all_metrics: Mapping[str, float], max_metrics: int = MAX_METRICS) -> dict[str, float]:
    """Ordered headline subset of ``mlflow_metrics(...)`` (see the module doc for the rule)."""
    by: dict[tuple[str, str], dict[str, float]] = {}
    for key, value in all_metrics.items():
        s = _split(key)
        if s is not None:
            by.setdefault((s[0], s[1]), {})[s[2]] = float(value)
    modes = sorted({m for d in by.values() for m in d if m != ALL})
    order = [ALL, *(m for m in modes if "-" not in m)]  # pooled + steady modes
    transitions = [m for m in modes if "-" in m]
    out: dict[str, float] = {}

    def take(signal: str, metric: str, which=order) -> None:
        d = by.get((signal, metric), {})
        for m in which:
            if m in d:
                out[f"{signal}.{metric}.{m}"] = d[m]

    def circular(sig: str) -> None:
        for met in ("rmse", "me"):
            plain, circ = by.get((sig, met), {}), by.get((sig, f"{met}_circ"), {})
            for m in order:
                if m in circ and m in plain and _differs(circ[m], plain[m]):
                    out[f"{sig}.{met}_circ.{m}"] = circ[m]

    for sig in PHASE:
        for met in PHASE_METRICS:
            take(sig, met, order + transitions if (sig, met) == ("s_tilde", "rmse") else order)
    for met in HEEL_STRIKE_METRICS:
        take(HEEL_STRIKE, met, [ALL])
    for met in HEEL_STRIKE_PER_MODE:
        take(HEEL_STRIKE, met, order[1:])
    circular("s_tilde")
    for j in JOINTS:
        take(j, "rmse")
    for j in JOINTS:
        take(f"{j}_sim_vs_desired", "rmse")
    for j in JOINTS:
        take(f"{j}_sim_vs_ref", "rmse", [ALL])
        for met in ("peak", "rms"):
            take(f"{j}_current_a", met, [ALL])
    known = {*PHASE, *JOINTS, HEEL_STRIKE} | {f"{j}_{s}" for j in JOINTS for s in ("sim_vs_desired", "sim_vs_ref", "current_a")}
    for (sig, met), d in by.items():
        if sig not in known and ALL in d:
            out[f"{sig}.{met}.{ALL}"] = d[ALL]
    circular("s_hat")
    if len(out) > max_metrics:
        log.info("headline metrics: %d keys, logging the first %d (all in metrics.parquet)", len(out), max_metrics)
        out = dict(list(out.items())[:max_metrics])
    return out


def _differs(a: float, b: float) -> bool:
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.isfinite(a) != math.isfinite(b)
    return abs(a - b) > CIRC_TOL_PCT


def job_metrics(metrics_table) -> dict[str, float]:
    """Headline MLflow metrics of a job's long ``metrics`` table (what ``gaitexp`` logs)."""
    from ..evaluation.metrics import mlflow_metrics

    return headline_metrics(mlflow_metrics(metrics_table))
