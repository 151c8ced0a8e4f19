"""segmentation=thigh and segmentation=foot_acc: detection on synthetic and real gait, causality, config."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitexp.cycles import cycles_from_heel_strikes
from gaitexp.datasets.testing import gait_frame
from gaitexp.segmentation import FootAccSegmenter, ThighSegmenter
from gaitexp.trial import Trial

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def trial_of(df, **kw):
    return Trial(data=df, subject="S", trial="t", **kw)


def lags(trial, idx):
    t = trial.time_s
    hs = t[trial.heel_strike_idx]
    d = t[idx]
    return np.array([d[np.argmin(np.abs(d - h))] - h for h in hs])


@pytest.mark.parametrize("rate", [100.0, 200.0])
def test_thigh_one_event_per_stride_causal(rate):
    tr = trial_of(gait_frame(duration_s=12, rate_hz=rate, stride_s=1.1))
    seg = ThighSegmenter()
    idx = seg.detect(tr)
    assert seg.report_["n_detected"] == len(idx)
    # first heel strike at 1.1 s; the thigh maximum at 0.83*1.1 s precedes it, so every HS is found
    lg = lags(tr, idx)
    assert len(idx) == len(tr.heel_strike_idx) + 0 or len(idx) == len(tr.heel_strike_idx) + 1
    assert np.all(np.abs(lg) < 0.08)
    assert seg.lookahead_s_["lookahead_s_max"] <= 1e-9  # causal: no event before its confirmation
    ct = cycles_from_heel_strikes(tr, idx)
    assert ct.counts()["ok"] >= len(idx) - 2


def test_thigh_is_causal_prefix_invariant():
    df = gait_frame(duration_s=10)
    full = ThighSegmenter().detect(trial_of(df))
    cut = 1300
    part = ThighSegmenter().detect(trial_of(df.iloc[:cut].copy()))
    assert np.array_equal(part, full[full < cut - 1][: len(part)])


def test_thigh_non_causal_reports_lookahead():
    seg = ThighSegmenter(delay_s=0.0, drop_deg=3.0, causal=False)
    seg.detect(trial_of(gait_frame()))
    assert seg.lookahead_s_["lookahead_s_max"] > 0.0


def test_thigh_ignores_small_stance_bumps():
    df = gait_frame(duration_s=10)
    s = np.mod(df["time_s"].to_numpy() / 1.1, 1)
    df["thigh_deg"] += 4.0 * np.exp(-(((s - 0.25) / 0.04) ** 2))  # a 4 deg bump in stance
    idx = ThighSegmenter().detect(trial_of(df))
    assert len(idx) <= 9


def test_foot_acc_hits_impacts_and_rejects_toe_off():
    tr = trial_of(gait_frame(duration_s=12))
    seg = FootAccSegmenter()
    idx = seg.detect(tr)
    hs = tr.heel_strike_idx
    assert len(idx) == len(hs)
    lg = lags(tr, idx)
    assert np.all((lg >= 0.0) & (lg <= 0.03))  # the impact peaks ~15 ms after the heel strike
    assert seg.report_["n_rejected_gate"] >= len(hs) - 1  # toe-off peaks
    cross = FootAccSegmenter(mark="crossing").detect(tr)
    assert np.all(cross <= idx)


def test_foot_acc_refractory_and_gates():
    df = gait_frame(duration_s=10)
    t = df["time_s"].to_numpy()
    for h in t[df["heel_strike"].to_numpy()]:  # a second bounce 60 ms after each impact
        df["foot_acc_up_mps2"] += 10.0 * np.exp(-(((t - h - 0.075) / 0.006) ** 2))
    tr = trial_of(df)
    seg = FootAccSegmenter()
    idx = seg.detect(tr)
    assert len(idx) == len(tr.heel_strike_idx)
    assert seg.report_["n_rejected_refractory"] >= len(idx) - 1
    assert len(FootAccSegmenter(gate="thigh_level").detect(tr)) == len(idx)
    # offline gate: a thigh maximum at the very end of the trial has no prominence yet
    assert len(idx) - 1 <= len(FootAccSegmenter(gate="thigh_max").detect(tr)) <= len(idx)
    assert len(FootAccSegmenter(gate="none").detect(tr)) > len(idx)  # toe-off peaks get in


def test_config_entries_compose():
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from gaitexp.schemas import register_all

    register_all()
    conf = Path(__file__).resolve().parents[1] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base=None):
        for name, cls in (("thigh", ThighSegmenter), ("foot_acc", FootAccSegmenter)):
            cfg = compose(overrides=[f"+segmentation={name}"])
            assert isinstance(instantiate(cfg.segmentation), cls)
        cfg = compose(overrides=["+segmentation=thigh", "segmentation.delay_s=0.1"])
        assert instantiate(cfg.segmentation).delay_s == 0.1
        with pytest.raises(Exception):  # a mistyped key fails at compose time (schema)
            compose(overrides=["+segmentation=thigh", "segmentation.drop_degs=3"])


@pytest.mark.real_data
def test_real_data_hit_rates():
    root = DATA / "real"
    if not root.is_dir():
        pytest.skip("../shared/data absent")
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from segmentation_accuracy import match

    from gaitexp.datasets.tidy import TidyDataset

    trials = TidyDataset(str(root), pattern="*/*_[1]_[LR].parquet").load()
    trials += TidyDataset(str(root / "xsens")).load()
    rows = {"thigh": [], "foot_acc": []}
    for tr in trials:
        rows["thigh"] += match(tr, ThighSegmenter().detect(tr), 0.2)
        if tr.column("foot_acc_up_mps2") is not None:
            rows["foot_acc"] += match(tr, FootAccSegmenter().detect(tr), 0.2)
    for name, r in rows.items():
        hit = np.mean([x["hit"] for x in r])
        assert hit >= 0.95, (name, hit)
    lag = np.nanmedian([x["lag_s"] for x in rows["foot_acc"]])
    assert 0.0 < lag < 0.05
