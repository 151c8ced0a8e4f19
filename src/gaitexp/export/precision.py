"""Measure the float32 build against the double build (and the double build against Python).

    python -m gaitexp.export.precision dataset=tidy dataset.root=../shared/data/real [overrides...]

Runs the job in memory (``tracking=none``, float64 traces), writes its folder to a temporary
directory, exports every fold to C, compiles the double and the ``-DGAITEXP_FLOAT32`` replay,
replays every trial through both (fed the columns the export reads) and prints, per output
column, max |float32 - double| (for the phases also on the cycle: a wrapped phase near 1 is
near 0) and max |double - Python|; for a streamed job also how many
samples' heel-strike flag differs from the job's (the trigger in C, in either build).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

COLUMNS = ("s_hat", "s_tilde", "knee_desired_deg", "ankle_desired_deg")
PHASES = ("s_hat", "s_tilde")


def measure(overrides: list[str]) -> dict:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from ..schemas.conf_tree import conf_dir
    from ..engine.job import run_job
    from ..tracking.job_folder import write_outputs
    from ..schemas import register_all
    from .c_export import export_c
    from .replay import compile_replay, device_frame, max_abs_diff, max_circular_diff, replay_frame, trial_groups

    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["tracking=none", "figures.enabled=false", *overrides])
    GlobalHydra.instance().clear()
    result = run_job(cfg)
    f32_vs_f64 = dict.fromkeys(COLUMNS, 0.0)
    f64_vs_py = dict.fromkeys(COLUMNS, 0.0)
    f32_circular = dict.fromkeys(PHASES, 0.0)  # phases: distance on the cycle (a wrapped phase near 1 is near 0)
    n_samples = 0
    hs_diff = {"double": 0, "float32": 0, "n_heel_strikes": 0}  # samples whose heel-strike flag differs from the job's streamed one
    with tempfile.TemporaryDirectory(prefix="gaitexp_precision_") as tmp:
        job = Path(tmp) / "job"
        write_outputs(result, cfg, job)
        for k, fold in enumerate(result.models):
            src = Path(tmp) / f"c{k}"
            inputs = export_c(job, src, str(fold))["inputs"]
            exe64, exe32 = compile_replay(src), compile_replay(src, float32=True)
            traces = result.traces[result.traces["fold"] == str(fold)]
            for _, d in trial_groups(traces):
                frame = device_frame(d, inputs)
                a, b = replay_frame(exe64, frame), replay_frame(exe32, frame)
                if "heel_strike_rt" in d:  # a streamed job: the heel strikes are the C trigger's
                    ref = d["heel_strike_rt"].to_numpy(bool)
                    hs_diff["n_heel_strikes"] += int(ref.sum())
                    hs_diff["double"] += int(((a["heel_strike"].to_numpy() == 1) != ref).sum())
                    hs_diff["float32"] += int(((b["heel_strike"].to_numpy() == 1) != ref).sum())
                for col in PHASES:
                    f32_circular[col] = max(f32_circular[col], max_circular_diff(b[col], a[col]))
                for col in COLUMNS:
                    f32_vs_f64[col] = max(f32_vs_f64[col], max_abs_diff(b[col], a[col]))
                    f64_vs_py[col] = max(f64_vs_py[col], max_abs_diff(a[col], d[col].to_numpy(float)))
                n_samples += len(d)
    return {"float32_vs_double": f32_vs_f64, "double_vs_python": f64_vs_py, "n_samples": n_samples, "heel_strike_diff": hs_diff,
            "float32_vs_double_circular": f32_circular,
            "n_trials": int(result.summary.get("n_trials_scored", 0)), "n_folds": len(result.models)}


def main(argv=None) -> int:
    overrides = list(sys.argv[1:] if argv is None else argv)
    res = measure(overrides)
    print(f"{res['n_samples']} samples, {res['n_trials']} trials, {res['n_folds']} fold(s); overrides: {' '.join(overrides) or '(defaults)'}")
    print(f"{'column':<20} {'max|f32-f64|':>14} {'circular':>10} {'max|f64-python|':>16}")
    for col in COLUMNS:
        a, b = res["float32_vs_double"][col], res["double_vs_python"][col]
        c = f"{res['float32_vs_double_circular'][col]:>10.3g}" if col in PHASES else f"{'':>10}"
        print(f"{col:<20} {a:>14.3g} {c} {b:>16.3g}" + ("" if np.isfinite(a) else "  (NaN mismatch)"))
    hs = res["heel_strike_diff"]
    if hs["n_heel_strikes"]:
        print(f"heel-strike samples differing from the job's {hs['n_heel_strikes']} streamed heel strikes: "
              f"double {hs['double']}, float32 {hs['float32']}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
