"""Headline MLflow metrics: s_tilde first, steady modes, circular twins only where they differ, a cap."""
import itertools

from gaitexp.tracking.headline_metrics import CIRC_TOL_PCT, headline_metrics

MODES = ["all", "LW", "RA", "RD", "SA", "SD", "LW-RA", "RA-LW"]


def full_table(circ_shift: float = 0.0) -> dict[str, float]:
    m = {}
    for sig, met, mode in itertools.product(("s_hat", "s_tilde"), ("me", "rmse", "r"), MODES):
        m[f"{sig}.{met}.{mode}"] = 3.0
    for sig, met, mode in itertools.product(("s_hat", "s_tilde"), ("me_circ", "rmse_circ"), MODES):
        m[f"{sig}.{met}.{mode}"] = 3.0 + (circ_shift if (sig, mode) == ("s_hat", "RD") else 0.0)
    for sig, met, mode in itertools.product(("knee", "ankle"), ("me", "rmse", "r"), MODES):
        m[f"{sig}.{met}.{mode}"] = 2.0
    return m


def test_order_steady_modes_and_no_equal_circular_twins():
    h = headline_metrics(full_table())
    keys = list(h)
    assert keys[0] == "s_tilde.rmse.all"
    assert "s_tilde.rmse.LW-RA" in h and "s_hat.rmse.LW-RA" not in h and "s_tilde.me.LW-RA" not in h
    assert not [k for k in h if "_circ" in k]
    assert "knee.rmse.SD" in h and "knee.me.all" not in h
    assert len(h) <= 80


def test_circular_twin_logged_where_it_differs():
    h = headline_metrics(full_table(circ_shift=2 * CIRC_TOL_PCT))
    assert [k for k in h if "_circ" in k] == ["s_hat.rmse_circ.RD", "s_hat.me_circ.RD"]
    assert not [k for k in headline_metrics(full_table(circ_shift=CIRC_TOL_PCT / 2)) if "_circ" in k]


def test_cap_keeps_the_first_entries():
    h = headline_metrics(full_table(), max_metrics=10)
    assert list(h)[:2] == ["s_tilde.rmse.all", "s_tilde.rmse.LW"] and len(h) == 10


def test_trigger_report_after_the_phase_and_circular_s_tilde_before_the_joints():
    m = full_table()
    for met in ("n_recorded", "n_matched", "n_false", "matched_pct", "false_pct", "latency_median_ms", "latency_p90_ms"):
        for mode in MODES:
            m[f"heel_strike.{met}.{mode}"] = 1.0
    m["s_tilde.rmse_circ.all"] = 1.0  # differs from s_tilde.rmse.all (3.0)
    keys = list(headline_metrics(m))
    hs = [k for k in keys if k.startswith("heel_strike.")]
    assert hs[:7] == [f"heel_strike.{x}.all" for x in ("n_recorded", "n_matched", "n_false", "matched_pct", "false_pct",
                                                       "latency_median_ms", "latency_p90_ms")]
    assert "heel_strike.matched_pct.LW" in hs and "heel_strike.n_false.LW" not in hs and "heel_strike.matched_pct.LW-RA" not in hs
    assert keys.index("s_hat.r.SD") < keys.index(hs[0]) < keys.index("s_tilde.rmse_circ.all") < keys.index("knee.rmse.all")
