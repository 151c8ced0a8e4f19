"""benchmarks/realtime_setting_choice.py: each held-out subject's setting is chosen on the others only."""
from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from realtime_setting_choice import choose, grid_points, point_name, pooled  # noqa: E402


def test_grid_is_the_product_and_names_drop_the_group():
    pts = grid_points(["segmentation.delay_max_s=0,0.3", "smoother.mid_stride_anchor_gain=0.7,1"])
    assert len(pts) == 4 and pts[1] == ["segmentation.delay_max_s=0", "smoother.mid_stride_anchor_gain=1"]
    assert point_name(pts[2]) == "delay_max_s=0.3__mid_stride_anchor_gain=0.7"


def test_held_out_subject_does_not_choose_its_own_setting():
    n = pd.Series({"A": 1.0, "B": 1.0, "C": 2.0})  # scored samples: C counts twice
    scores = {"a": pd.Series({"A": 4.0, "B": 1.0, "C": 1.0}), "b": pd.Series({"A": 1.0, "B": 3.0, "C": 3.0})}
    res = choose(scores, n)
    # A's own best is "b", but on B and C "a" is: A gets "a" and its error there
    assert res["folds"]["A"] == {"chosen": "a", "rmse_circ_pct": 4.0}
    assert res["folds"]["B"]["chosen"] == "a"  # on A and C: a 2.45 %, b 2.52 %
    assert res["folds"]["C"] == {"chosen": "b", "rmse_circ_pct": 3.0}  # on A and B: a 2.92 %, b 2.24 %
    held = pd.Series({"A": 4.0, "B": 1.0, "C": 3.0})
    assert res["subject_wise_choice_pct"] == pytest.approx(pooled(held, n, "ABC"))
    assert res["best_on_all_subjects"] == "a"
