"""The files of one job folder, written once: traces, metrics, phase bins, config, summary, figures."""
from __future__ import annotations

import json
import pickle
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from omegaconf import DictConfig, OmegaConf


TRACES_FILE = "traces.parquet"


class JobFolder:
    """One job's folder, written once. ``traces.parquet`` is written on a thread from the moment
    the job's traces table is complete (:meth:`start_traces`, ``run_job``'s ``on_traces``), while
    the job scores the same read-only table; :meth:`write` makes the other files and the figures
    and returns when the traces file is complete, or raises its error after the other files."""

    def __init__(self, out: Path):
        self.out = Path(out)
        self._pool: ThreadPoolExecutor | None = None
        self._traces = None

    def start_traces(self, traces) -> None:
        from .compact_traces import write_traces

        self.out.mkdir(parents=True, exist_ok=True)
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="traces")
        self._traces = self._pool.submit(write_traces, traces, self.out / TRACES_FILE)  # float32, zstd (compact_traces.py)

    def write(self, result, cfg: DictConfig) -> None:
        if self._traces is None:
            self.start_traces(result.traces)
        try:
            _write_the_rest(result, cfg, self.out)
        finally:
            self._pool.shutdown(wait=True)
        self._traces.result()

    def abandon(self) -> None:
        """The job failed after :meth:`start_traces`: wait for the writer and remove its file
        (a failed job's folder holds its error, not a traces table of an unscored job)."""
        if self._pool is None:
            return
        self._pool.shutdown(wait=True)
        (self.out / TRACES_FILE).unlink(missing_ok=True)


def write_outputs(result, cfg: DictConfig, out: Path) -> None:
    """Write the job folder of a finished ``result`` (:class:`JobFolder`: ``traces.parquet`` on a
    thread while the other files and the figures are made from the same read-only traces)."""
    JobFolder(out).write(result, cfg)


def _write_the_rest(result, cfg: DictConfig, out: Path) -> None:
    from ..evaluation.phase_bins import write_phase_bins
    from ..engine.fold_models import write_fold_models

    result.metrics.to_parquet(out / "metrics.parquet", index=False)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    (out / "summary.json").write_text(json.dumps(result.summary, indent=2, default=str))
    write_fold_models(result, cfg, out)  # models/fold_<name>.json (docs/export.md)
    fitted = {fold: {k: v for k, v in m.items() if k != "profiles"} for fold, m in result.models.items()}
    with open(out / "models.pkl", "wb") as fh:  # the fitted stages per fold (not the per-cycle training profiles)
        pickle.dump(fitted, fh)
    bins = write_phase_bins(result.traces, out)
    if cfg.figures.enabled:
        from .job_figures import phase_bin_figure, phase_vs_truth

        if len(bins):
            phase_bin_figure(bins, out / "phase_bin_error.png", dpi=cfg.figures.dpi)

        phase_vs_truth(result.traces, out / "phase_vs_truth.png", n_cycles=cfg.figures.n_cycles, dpi=cfg.figures.dpi)
        if "knee_sim_deg" in result.traces:  # closed loop (plant=prosthesis)
            from .job_figures import realtime_tracking

            realtime_tracking(result.traces, out / "realtime_tracking.png", n_cycles=cfg.figures.n_cycles, dpi=cfg.figures.dpi)
