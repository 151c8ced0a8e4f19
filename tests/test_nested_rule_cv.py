"""Choice rules for kalman_fused's per-mode scales (scale_rules) and their nested CV (nested_rule_cv)."""
import numpy as np
import pytest

from gaitexp.tuning import nested_cv as N
from gaitexp.tuning import nested_rule_cv as NR
from gaitexp.tuning import scale_rules as R

POINTS = [{"thigh_noise_scale": a, "time_noise_scale": b} for a in (1.0, 4.0, 1000.0) for b in (0.5, 1000.0)]


def table():
    """3 modes: mode 0 many samples, mode 2 few; the pooled optimum is point 2."""
    rng = np.random.default_rng(3)
    n = np.tile(np.array([10000.0, 5000.0, 50.0]), (len(POINTS), 1))
    mse = 4.0 + rng.uniform(0, 2, size=n.shape)
    mse[2, :2] = 3.0
    mse[5, 2] = 1.0  # the small mode alone prefers point 5
    return mse * n, n


def test_shrink_runs_from_the_per_mode_choice_to_the_pooled_one():
    sse, n = table()
    idx = np.arange(len(POINTS))
    own = R.rule_choice("per_mode", sse, n, idx, POINTS)
    pool = R.rule_choice("pooled", sse, n, idx, POINTS)
    assert own[2] == 5 and set(pool) == {2}
    np.testing.assert_array_equal(R.rule_choice("shrink:0", sse, n, idx, POINTS), own)
    np.testing.assert_array_equal(R.rule_choice("shrink:1e12", sse, n, idx, POINTS), pool)
    mid = R.rule_choice("shrink:500", sse, n, idx, POINTS)  # the 50-sample mode follows the pool, the others keep theirs
    assert mid[2] == 2 and list(mid[:2]) == list(own[:2])
    np.testing.assert_array_equal(R.rule_choice("min_samples:1000", sse, n, idx, POINTS), [own[0], own[1], 2])


def test_one_input_rules_pick_only_points_that_switch_the_other_input_off():
    sse, n = table()
    idx = np.arange(len(POINTS))
    assert all(POINTS[i]["time_noise_scale"] >= R.OFF for i in R.rule_choice("thigh_only", sse, n, idx, POINTS))
    assert all(POINTS[i]["thigh_noise_scale"] >= R.OFF for i in R.rule_choice("time_only", sse, n, idx, POINTS))
    with pytest.raises(ValueError, match="unknown scale rule 'shrunk:3'"):
        R.rule_choice("shrunk:3", sse, n, idx, POINTS)


def test_global_settings_are_chosen_once_for_all_modes():
    points = [{**p, "gate": g} for g in (1.0, 2.0) for p in POINTS]
    sse, n = table()
    sse2 = np.vstack([sse * 1.1, sse])  # gate 2 is better everywhere
    c = R.choose("per_mode", sse2, np.vstack([n, n]), points)
    assert all(points[i]["gate"] == 2.0 for i in c)
    s = R.settings_of(c, points, ["LW", "SD", "RD"])
    assert s["gate"] == 2.0 and set(s["mode_scales"]) == {"LW", "SD", "RD"}


SYN = ["dataset=synthetic", "dataset.n_subjects=4", "dataset.strides_per_mode=5", "dataset.modes=[LW,SD]", "+experiment=best"]
GRID = {"thigh_noise_scale": [1.0, 4.0, 1000.0], "time_noise_scale": [0.5, 1000.0]}


@pytest.fixture(scope="module")
def nested(tmp_path_factory):
    path = tmp_path_factory.mktemp("rule_cv") / "table.npz"
    r = NR.nested_rule_cv(SYN, GRID, ["per_mode", "shrink:500", "pooled"], ["select", "guard", "rule:per_mode"], table_path=path)
    return r, path


def test_per_mode_rule_reproduces_nested_cv_and_lookups_match_filtering(nested):
    r, _ = nested
    plain = N.nested_cv(SYN, GRID, per_mode=True)
    s = r["strategies"]["rule:per_mode"]
    assert s["outer_rmse_pooled"] == pytest.approx(plain["outer_rmse_pooled"], rel=1e-12)
    assert [f["outer_rmse"] for f in s["folds"]] == pytest.approx([f["outer_rmse"] for f in plain["folds"]], rel=1e-12)
    for name, st in r["strategies"].items():
        assert st["check_max_rel_diff"] < 1e-12, name  # table look-ups = filtering with the chosen settings
    # every (training set, held-out) pair of 3, 2 and 1 held-out subjects: 4 + 12 + 12
    assert r["n_pairs"] == 4 * 1 + 6 * 2 + 4 * 3


def test_select_and_guard_report_their_rule_per_fold(nested):
    r, path = nested
    sel, guard = r["strategies"]["select"], r["strategies"]["guard"]
    for f in sel["folds"]:
        assert f["rule"] in ("per_mode", "shrink:500", "pooled")
        assert f["outer_over_seen"] == pytest.approx(f["outer_rmse"] / f["seen_rmse"])
    for m, rule in guard["chosen_on_all_subjects"]["per_mode_rule"].items():
        assert rule in (guard["chosen_on_all_subjects"]["rule"], "thigh_only", "time_only")
    assert "| select |" in NR.to_markdown(r)
    again = NR.nested_rule_cv(SYN, {"thigh_noise_scale": [1.0, 1000.0], "time_noise_scale": [1000.0]}, ["per_mode"],
                              ["rule:per_mode"], table_path=path)  # a sub-grid read from the saved table
    assert again["strategies"]["rule:per_mode"]["check_max_rel_diff"] < 1e-12
    with pytest.raises(SystemExit, match="another grid"):
        NR.nested_rule_cv(SYN, {"thigh_noise_scale": [3.0], "time_noise_scale": [0.5]}, ["per_mode"], ["rule:per_mode"], table_path=path)
