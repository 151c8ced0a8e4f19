"""The files of one job folder, written once: traces, metrics, phase bins, config, summary, figures."""
from __future__ import annotations

import json
import pickle
from pathlib import Path

from omegaconf import DictConfig, OmegaConf


def write_outputs(result, cfg: DictConfig, out: Path) -> None:
    from .evaluation.phase_bins import write_phase_bins
    from .export.portable import write_fold_models
    from .tracking.compact_traces import write_traces

    out.mkdir(parents=True, exist_ok=True)
    write_traces(result.traces, out / "traces.parquet")  # compact: float32, zstd (tracking/compact_traces.py)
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
