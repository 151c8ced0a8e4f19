"""segmentation=thigh and segmentation=foot_acc: detection on synthetic and real gait, causality, config."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gaitexp.trials.cycles import cycles_from_heel_strikes
from gaitexp.datasets.testing import gait_frame
from gaitexp.segmentation import FootAccSegmenter, ThighSegmenter
from gaitexp.trials.trial import Trial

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


def _swing(amp_deg, rate_hz=200.0, n=6, stride_s=1.0, plateau=False):
    """Thigh with one swing maximum of ``amp_deg`` per stride (raised cosine), optionally a
    small rise after the retraction (the stair-descent contact bump)."""
    t = np.arange(0, n * stride_s, 1 / rate_hz)
    s = np.mod(t / stride_s, 1.0)
    x = amp_deg / 2 * np.cos(2 * np.pi * (s - 0.8))  # maximum at s = 0.8
    if plateau:
        x += 8.0 * np.exp(-(((s - 0.98) / 0.03) ** 2))
    return t, x


def _event_delays(t, x, **kw):
    from gaitexp.segmentation.thigh import thigh_events

    base = dict(min_swing_deg=15.0, drop_deg=2.0, delay_s=0.2, refractory_s=0.4, causal=True)
    idx, _ = thigh_events(t, x, **{**base, **kw})
    d = t[idx] - (np.floor(t[idx] - 0.8) + 0.8)  # time after the preceding maximum
    return d[1:]  # the first swing starts mid-stride (smaller swing)


def test_thigh_delay_shrinks_with_the_swing():
    small = _event_delays(*_swing(25.0), delay_s_per_deg=0.01, ref_swing_deg=45.0)
    large = _event_delays(*_swing(65.0), delay_s_per_deg=0.01, ref_swing_deg=45.0)
    fixed = _event_delays(*_swing(65.0), delay_s_per_deg=0.0)
    # 0.2 s at a 45 deg swing, +-0.01 s per deg: 25 deg -> 0.4 s, 65 deg -> 0 (clipped; causal floor)
    assert np.allclose(small, 0.4, atol=0.01)
    assert np.all(large < 0.1) and np.allclose(fixed, 0.2, atol=0.01)


def test_thigh_retraction_end_fires_before_the_delay():
    t, x = _swing(30.0, plateau=True)
    late = _event_delays(t, x, delay_s=0.3, turn_deg=0.0)
    turn = _event_delays(t, x, delay_s=0.3, turn_deg=1.0)
    assert np.allclose(late, 0.3, atol=0.01)
    # the thigh rose 1 deg after the retraction (contact); the last late event falls past the end
    assert len(turn) == len(late) + 1 and np.all(turn[: len(late)] < late - 0.02)
    from gaitexp.segmentation.thigh import retraction_end

    y = np.array([5.0, 4.0, 3.0, 3.5, 4.1, 6.0])
    assert retraction_end(y, 0, 6, 1.0) == 4 and retraction_end(y, 0, 4, 1.0) == 4
    assert retraction_end(np.array([3.0, np.nan, 2.0, 2.5]), 0, 4, 1.0) == 4


def test_thigh_new_defaults_stay_causal_and_prefix_invariant():
    df = gait_frame(duration_s=10)
    seg = ThighSegmenter()
    assert seg.turn_deg > 0 and seg.delay_s_per_deg > 0
    full = seg.detect(trial_of(df))
    assert seg.lookahead_s_["lookahead_s_max"] <= 1e-9
    for cut in (700, 1111, 1500):
        part = ThighSegmenter().detect(trial_of(df.iloc[:cut].copy()))
        assert np.array_equal(part, full[full < cut][: len(part)])


@pytest.mark.slow
@pytest.mark.real_data
def test_real_data_thigh_hits_every_steady_mode():
    root = DATA / "real"
    if not root.is_dir():
        pytest.skip("../shared/data absent")
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from segmentation_accuracy import match

    from gaitexp.datasets.tidy import TidyDataset

    rows = []
    for tr in TidyDataset(str(root / "hipexo")).load():
        rows += match(tr, ThighSegmenter().detect(tr), 0.2)
    by_mode = {}
    for r in rows:
        by_mode.setdefault(r["mode"], []).append(r["hit"])
    rates = {m: float(np.mean(h)) for m, h in by_mode.items()}
    assert set(rates) == {"LW", "RA", "RD", "SA", "SD"}
    assert min(rates.values()) >= 0.95, rates
