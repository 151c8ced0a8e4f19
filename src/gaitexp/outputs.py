"""The files of one job folder, written once: traces, metrics, phase bins, config, summary, figures."""
from __future__ import annotations

import json
import pickle
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from omegaconf import DictConfig, OmegaConf


def write_outputs(result, cfg: DictConfig, out: Path) -> None:
    """Write the job folder. ``traces.parquet`` is written on a thread while the other files
    and the figures are made from the same (read-only) traces; it is complete, or its error
    raised, when this returns."""
    out.mkdir(parents=True, exist_ok=True)
    from .tracking.compact_traces import write_traces

    with ThreadPoolExecutor(1, thread_name_prefix="traces") as pool:
        traces = pool.submit(write_traces, result.traces, out / "traces.parquet")  # float32, zstd (compact_traces.py)
        _write_the_rest(result, cfg, out)
        traces.result()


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
