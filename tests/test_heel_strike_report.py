"""Trigger report: one-to-one nearest matching within 100 ms, scope, counts, rates, latencies, job rows."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from gaitexp.evaluation.heel_strikes import (
    SIGNAL,
    match_heel_strikes,
    trial_events,
    trigger_report,
)

RATE_HZ = 200.0


def pairs(rec, det, tol=0.1):
    r, d = match_heel_strikes(np.asarray(rec, float), np.asarray(det, float), tol)
    return list(zip(r.tolist(), d.tolist()))


def test_nearest_detection_wins_and_each_event_is_used_once():
    # 1.0: two candidates, the nearer matches and the other is left over; 2.0: nothing within 100 ms;
    # 3.0: 2.95 (50 ms) beats 3.08 (80 ms)
    assert pairs([1.0, 2.0, 3.0], [1.05, 1.02, 2.15, 2.95, 3.08]) == [(0, 1), (2, 3)]


def test_matching_is_one_to_one_across_neighbouring_heel_strikes():
    # one detection within 100 ms of two recorded heel strikes goes to the nearer one only
    assert pairs([1.0, 1.15], [1.08]) == [(1, 0)]
    # with a second detection each recorded heel strike gets its nearest free one
    assert pairs([1.0, 1.15], [1.0, 1.08]) == [(0, 0), (1, 1)]
    # a greedy left-to-right pass would give 1.0 the 1.08 detection and leave 1.15 unmatched
    assert pairs([1.0, 1.15], [1.08, 1.3]) == [(1, 0)]


def test_tolerance_is_inclusive_on_the_sample_grid():
    t = np.arange(600) / RATE_HZ
    assert pairs([t[200]], [t[220]]) == [(0, 0)]  # exactly 100 ms late
    assert pairs([t[200]], [t[221]]) == []  # 105 ms late
    assert pairs([t[200]], [t[180]]) == [(0, 0)]  # 100 ms early
    assert pairs([], [1.0]) == [] and pairs([1.0], []) == []


def _trial(n_s=10.0):
    """200 Hz trial, recorded heel strikes every 1 s from 1 s to 9 s; strides 1-3 s LW, 3-6 s RA scored,
    6-9 s not scored (standing / unlabelled)."""
    t = np.arange(int(n_s * RATE_HZ)) / RATE_HZ
    rec = (np.arange(1, 10) * RATE_HZ).astype(int)
    scored = (t >= 1.0) & (t < 6.0)
    mode = np.where(t < 3.0, "LW", np.where(t < 6.0, "RA", "stand")).astype(object)
    return t, rec, scored, mode


def test_trial_events_scope_modes_and_latency():
    t, rec, scored, mode = _trial()
    det = [
        204,  # 1 s + 20 ms: matched (LW)
        412,  # 2 s + 60 ms: matched (LW)
        500,  # 2.5 s: false, mid-stride LW
        # 3 s: missed (RA, opens the first RA stride)
        790,  # 4 s - 50 ms: matched (RA), early
        1010,  # 5 s + 50 ms: matched (RA)
        # 6 s: closes the last scored stride (RA): missed
        1500,  # 7.5 s: not scored, not counted
        1604,  # 8 s + 20 ms: matches an out-of-scope heel strike: not counted
    ]
    ev = trial_events(t, rec, det, scored, mode, "S1")
    counts = ev.groupby(["kind", "mode"]).size().to_dict()
    assert counts == {("matched", "LW"): 2, ("matched", "RA"): 2, ("missed", "RA"): 2, ("false", "LW"): 1}
    lat = ev.loc[ev["kind"] == "matched", "latency_ms"].to_numpy()
    np.testing.assert_allclose(np.sort(lat), [-50.0, 20.0, 50.0, 60.0])
    assert (ev["subject"] == "S1").all()


def test_report_counts_rates_and_latency_quantiles():
    t, rec, scored, mode = _trial()
    det = [204, 412, 500, 790, 1010]
    ev = pd.concat([trial_events(t, rec, det, scored, mode, "S1"), trial_events(t, rec, [], scored, mode, "S2")])
    rep = trigger_report(ev)
    assert set(rep["signal"]) == {SIGNAL}
    v = {(r.mode, r.subject, r.metric): r.value for r in rep.itertuples()}
    # S1: 6 recorded heel strikes in scope (1-6 s), 4 matched, 3 s and 6 s missed, 2.5 s false; S2: 6 missed
    assert v[("all", "all", "n_recorded")] == 12 and v[("all", "all", "n_matched")] == 4
    assert v[("all", "all", "n_missed")] == 8 and v[("all", "all", "n_false")] == 1 and v[("all", "all", "n_detected")] == 5
    assert v[("all", "all", "matched_pct")] == pytest.approx(100 * 4 / 12)
    assert v[("all", "all", "false_pct")] == pytest.approx(100 * 1 / 12)
    assert v[("all", "all", "latency_median_ms")] == pytest.approx(np.median([20, 60, -50, 50]))
    assert v[("all", "all", "latency_p90_ms")] == pytest.approx(np.quantile([20, 60, -50, 50], 0.9))
    assert v[("LW", "S1", "matched_pct")] == 100.0 and v[("LW", "S1", "false_pct")] == 50.0
    # S2 has no detections: counts and rates, but no latency rows (never a NaN)
    assert v[("all", "S2", "matched_pct")] == 0.0 and ("all", "S2", "latency_median_ms") not in v
    assert rep["value"].notna().all()
    # group order as compute_metrics: pooled, per mode (then mode x subject), per subject
    keys = list(dict.fromkeys(zip(rep["mode"], rep["subject"])))
    assert keys == [("all", "all"), ("LW", "all"), ("LW", "S1"), ("LW", "S2"), ("RA", "all"), ("RA", "S1"), ("RA", "S2"),
                    ("all", "S1"), ("all", "S2")]


def _job(overrides):
    from gaitexp.entry.app import conf_dir
    from gaitexp.engine.job import run_job
    from gaitexp.schemas import register_all

    register_all()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["dataset.n_subjects=2", "dataset.strides_per_mode=5",
                                                       "dataset.modes=[LW,SA]", *overrides])
    GlobalHydra.instance().clear()
    return run_job(cfg)


def _report(result) -> dict:
    m = result.metrics[result.metrics["signal"] == SIGNAL]
    return {(r.mode, r.subject, r.metric): r.value for r in m.itertuples()}


def test_job_reports_detected_heel_strikes_only():
    """Recorded heel strikes: no report. The thigh detector: rows per mode, and the summary."""
    assert not (_job([]).metrics["signal"] == SIGNAL).any()
    res = _job(["segmentation=thigh"])
    v = _report(res)
    assert v[("all", "all", "n_matched")] + v[("all", "all", "n_missed")] == v[("all", "all", "n_recorded")] > 0
    assert {("LW", "all", "matched_pct"), ("SA", "all", "matched_pct")} <= set(v)
    hs = res.summary["heel_strikes"]
    assert hs["tolerance_ms"] == 100.0 and hs["detections"] == "batch, segmentation=thigh"
    assert hs["by_mode"]["all"]["n_recorded"] == v[("all", "all", "n_recorded")]


def test_streamed_heel_strikes_of_the_segmentation_give_the_batch_report():
    """A streaming plant replaying the segmentation's heel strikes reports exactly what the batch job does."""
    batch = _report(_job(["segmentation=thigh"]))
    streamed = _job(["segmentation=thigh", "controller=virtual_constraint_pd", "plant=prosthesis",
                     "plant.phase_source=stream", "plant.heel_strike_from=segmentation"])
    assert streamed.summary["heel_strikes"]["detections"] == "streamed, segmentation=thigh"
    assert _report(streamed) == batch
