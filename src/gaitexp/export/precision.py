"""Measure the float32 build against the double build (and the double build against Python).

    python -m gaitexp.export.precision dataset=tidy dataset.root=../shared/data/real [overrides...]

Runs the job in memory (``tracking=none``, float64 traces), writes its folder to a temporary
directory, exports every fold to C, compiles the double and the ``-DGAITEXP_FLOAT32`` replay,
replays every trial through both (with the recorded knee/ankle angles as encoder inputs
when present) and prints, per output column, max |float32 - double| and max |double - Python|.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

COLUMNS = ("s_hat", "s_tilde", "knee_desired_deg", "ankle_desired_deg")


def measure(overrides: list[str]) -> dict:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from ..schemas.conf_tree import conf_dir
    from ..engine.job import run_job
    from ..tracking.job_folder import write_outputs
    from ..schemas import register_all
    from .c_export import export_c
    from .replay import compile_replay, max_abs_diff, replay, trial_groups

    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["tracking=none", "figures.enabled=false", *overrides])
    GlobalHydra.instance().clear()
    result = run_job(cfg)
    f32_vs_f64 = dict.fromkeys(COLUMNS, 0.0)
    f64_vs_py = dict.fromkeys(COLUMNS, 0.0)
    n_samples = 0
    with tempfile.TemporaryDirectory(prefix="gaitexp_precision_") as tmp:
        job = Path(tmp) / "job"
        write_outputs(result, cfg, job)
        for k, fold in enumerate(result.models):
            src = Path(tmp) / f"c{k}"
            export_c(job, src, str(fold))
            exe64, exe32 = compile_replay(src), compile_replay(src, float32=True)
            traces = result.traces[result.traces["fold"] == str(fold)]
            for _, d in trial_groups(traces):
                args = (d["time_s"].to_numpy(), d["thigh_deg"].to_numpy(float), d["heel_strike_detected"].to_numpy(), d["mode"].to_numpy())
                a, b = replay(exe64, *args), replay(exe32, *args)
                for col in COLUMNS:
                    f32_vs_f64[col] = max(f32_vs_f64[col], max_abs_diff(b[col], a[col]))
                    f64_vs_py[col] = max(f64_vs_py[col], max_abs_diff(a[col], d[col].to_numpy(float)))
                n_samples += len(d)
    return {"float32_vs_double": f32_vs_f64, "double_vs_python": f64_vs_py, "n_samples": n_samples,
            "n_trials": int(result.summary.get("n_trials_scored", 0)), "n_folds": len(result.models)}


def main(argv=None) -> int:
    overrides = list(sys.argv[1:] if argv is None else argv)
    res = measure(overrides)
    print(f"{res['n_samples']} samples, {res['n_trials']} trials, {res['n_folds']} fold(s); overrides: {' '.join(overrides) or '(defaults)'}")
    print(f"{'column':<20} {'max|f32-f64|':>14} {'max|f64-python|':>16}")
    for col in COLUMNS:
        a, b = res["float32_vs_double"][col], res["double_vs_python"][col]
        print(f"{col:<20} {a:>14.3g} {b:>16.3g}" + ("" if np.isfinite(a) else "  (NaN mismatch)"))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
