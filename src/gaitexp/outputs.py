"""The files of one job folder, written once: traces, metrics, phase bins, config, summary, figures."""
from __future__ import annotations

import json
import pickle
from pathlib import Path

from omegaconf import DictConfig, OmegaConf


def write_outputs(result, cfg: DictConfig, out: Path) -> None:
    """Write the job folder; returns once every file is written (an error in any is raised).

    ``traces.parquet`` is written on a thread of its own while the other files and the figures
    are made: Arrow encodes and compresses it without the GIL, so on a multi-core machine its
    ~2 s per 12 M rows overlap the figures' and phase bins' ~1 s instead of adding to them.
    The thread reads its own shallow copy of the traces frame (the same arrays)."""
    from concurrent.futures import ThreadPoolExecutor

    out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(1, thread_name_prefix="job-traces") as pool:
        from .tracking.compact_traces import write_traces

        traces = pool.submit(write_traces, result.traces.copy(deep=False), out / "traces.parquet")
        try:
            _write_the_rest(result, cfg, out)
        except BaseException:
            traces.exception()  # the traces file finished (or failed) too; this error is the one raised
            raise
        traces.result()  # its error, if any, is raised here


def _write_the_rest(result, cfg: DictConfig, out: Path) -> None:
    from .evaluation.phase_bins import write_phase_bins
    from .export.portable import write_fold_models

    result.metrics.to_parquet(out / "metrics.parquet", index=False)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    (out / "summary.json").write_text(json.dumps(result.summary, indent=2, default=str))
    write_fold_models(result, cfg, out)  # models/fold_<name>.json (docs/export.md)
    fitted = {fold: {k: v for k, v in m.items() if k != "profiles"} for fold, m in result.models.items()}
    with open(out / "models.pkl", "wb") as fh:  # the fitted stages per fold (not the per-cycle training profiles)
        pickle.dump(fitted, fh)
    write_phase_bins(result.traces, out, figure=bool(cfg.figures.enabled), dpi=cfg.figures.dpi)
    if cfg.figures.enabled:
        from .figures import phase_vs_truth

        phase_vs_truth(result.traces, out / "phase_vs_truth.png", n_cycles=cfg.figures.n_cycles, dpi=cfg.figures.dpi)
        if "knee_sim_deg" in result.traces:  # closed loop (plant=prosthesis)
            from .figures import realtime_tracking

            realtime_tracking(result.traces, out / "realtime_tracking.png", n_cycles=cfg.figures.n_cycles, dpi=cfg.figures.dpi)
