"""Smoother tuning: per-mode selection on training results, and the experiment's grid."""
from __future__ import annotations

import pytest

from gaitexp.entry.tune import select_per_mode, to_markdown


def _row(b, d1, d2, **rmse):
    return {"params": {"smoother.sigma_b": b, "smoother.sigma_d1": d1, "smoother.sigma_d2": d2},
            "metrics": {f"s_tilde.rmse.{m}": v for m, v in rmse.items()}}  # fmt: skip


def test_each_mode_gets_its_own_best_grid_point():
    rows = [
        _row(0.2, 0.05, 1.0, LW=3.0, SA=9.0, all=5.0),
        _row(1.5, 0.05, 1.0, LW=4.0, SA=6.0, all=4.5),
        _row(0.5, 0.12, 3.0, LW=3.5, SA=float("nan"), all=4.0),
    ]
    best = select_per_mode(rows)
    assert set(best) == {"LW", "SA"}  # the pooled "all" is not a mode
    assert best["LW"]["params"]["smoother.sigma_b"] == 0.2 and best["LW"]["train_rmse"] == 3.0
    assert best["SA"]["params"]["smoother.sigma_b"] == 1.5 and best["SA"]["train_rmse"] == 6.0


def test_markdown_table_lists_every_mode():
    result = {"grid_jobs": 2, "held_out": ["SYN05"], "default_params": {"smoother.sigma_b": 0.5,
              "smoother.sigma_d1": 0.05, "smoother.sigma_d2": 2.0},
              "per_mode": [{"mode": "LW", "sigma_b": 0.2, "sigma_d1": 0.05, "sigma_d2": 1.0, "train_rmse": 3.0,
                            "held_out_rmse_tuned": 3.2, "held_out_rmse_default": 3.6}]}  # fmt: skip
    md = to_markdown(result)
    assert "| LW | 0.2 | 0.05 | 1 | 3.00 | 3.20 | 3.60 |" in md


def test_tune_experiment_grid_is_27_jobs_on_training_subjects():
    from hydra import compose, initialize_config_dir

    from gaitexp.entry.app import conf_dir
    from gaitexp.schemas import register_all

    register_all()
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        cfg = compose("config", ["+experiment=tune_smoother"], return_hydra_config=True)
    params = cfg.hydra.sweeper.params
    assert sorted(params) == ["smoother.sigma_b", "smoother.sigma_d1", "smoother.sigma_d2"]
    sizes = [len(str(v).split(",")) for v in params.values()]
    assert sizes[0] * sizes[1] * sizes[2] == 27
    assert list(cfg.dataset.subjects) == ["SYN01", "SYN02", "SYN03", "SYN04"] and cfg.dataset.n_subjects == 6
    assert cfg.evaluation._target_.endswith("LeaveOneSubjectOut")


@pytest.mark.slow
def test_tuner_end_to_end_through_the_engine(tmp_path):
    """Grid = a Hydra multirun; the held-out re-runs are multiruns of gaitexp too (logged runs)."""
    import json

    from gaitexp.entry.app import run_cli
    from gaitexp.entry.tune import main

    store = f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}"
    grid = ["+experiment=tune_smoother", "dataset.strides_per_mode=3", "dataset.modes=[LW,SA]",
            "smoother.sigma_b=0.05,0.5", "smoother.sigma_d1=2.0",  # the command line beats the grid's params
            "smoother.sigma_d2=7.0", store, f"hydra.sweep.dir={tmp_path / 'grid'}"]  # fmt: skip
    assert run_cli(["-m", *grid]).finished == 2
    assert main(["--sweep-dir", str(tmp_path / "grid"), "--held-out", "SYN05,SYN06"]) == 0
    result = json.loads((tmp_path / "grid" / "tune_result.json").read_text())
    assert result["grid_jobs"] == 2 and {r["mode"] for r in result["per_mode"]} == {"LW", "SA"}
    for r in result["per_mode"]:
        assert r["held_out_rmse_tuned"] > 0 and r["held_out_rmse_default"] > 0
    held = sorted(p.name for p in (tmp_path / "grid" / "held_out").iterdir())
    assert "defaults" in held and len(held) >= 2  # each setting ran as its own multirun
