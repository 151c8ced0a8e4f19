"""Every segmenter's streaming twin reports the batch detect()'s heel strikes, to the sample."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gaitexp.datasets.testing import gait_frame
from gaitexp.segmentation import EventSegmenter, FootAccSegmenter, ThighSegmenter
from gaitexp.segmentation.thigh import ScalarLowpass, causal_lowpass
from gaitexp.trials.trial import Trial

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real"

CAUSAL = {
    "events": lambda: EventSegmenter(),
    "foot_acc": lambda: FootAccSegmenter(),
    "foot_acc_thigh_level": lambda: FootAccSegmenter(gate="thigh_level", gate_frac=0.3, min_jerk_mps3=300.0),
    "foot_acc_none_prior": lambda: FootAccSegmenter(gate="none", min_stride_phase=0.6, latency_s=0.02),
    "thigh": lambda: ThighSegmenter(),
    "thigh_fixed_delay": lambda: ThighSegmenter(delay_s=0.14, delay_s_per_deg=0.0, turn_deg=0.0),
    "thigh_lowpass_prior": lambda: ThighSegmenter(lowpass_hz=8.0, min_stride_phase=0.6),
    "thigh_stance_bump": lambda: ThighSegmenter(stance_bump_swing_deg=20.0, stance_bump_phase=0.5),
    "thigh_delay_cap": lambda: ThighSegmenter(delay_max_s=0.1, stance_bump_swing_deg=20.0, stance_bump_phase=0.4),
}


def streamed(seg, trial: Trial) -> tuple[list[int], list[float]]:
    """The twin fed row by row from the trial's own table, as a device reads its sensors."""
    tw = seg.online(trial.rate_hz)
    df = trial.data
    acc = df["foot_acc_up_mps2"] if "foot_acc_up_mps2" in df else None
    idx, lag = [], []
    for i, (t, x, hs) in enumerate(zip(df["time_s"], df["thigh_deg"], df["heel_strike"])):
        a = float(acc.iat[i]) if acc is not None else math.nan
        if tw.update(float(t), float(x), a, bool(hs)):
            idx.append(i)
            lag.append(tw.lag_s)
    return idx, lag


def synthetic_trials() -> list[Trial]:
    out = []
    for seed, rate in ((0, 100.0), (1, 200.0)):
        df = gait_frame(duration_s=12, rate_hz=rate, stride_s=1.0 + 0.1 * seed, seed=seed)
        df.loc[df.index[300:306], "thigh_deg"] = np.nan  # a short hole
        out.append(Trial(data=df, subject="S", trial=f"t{seed}"))
    return out


@pytest.mark.parametrize("name", sorted(CAUSAL))
def test_twin_equals_detect_on_synthetic(name):
    for tr in synthetic_trials():
        seg = CAUSAL[name]()
        idx = seg.detect(tr)
        got, lag = streamed(CAUSAL[name](), tr)
        assert got == idx.tolist(), name
        assert np.allclose(lag, seg.lag_s_)
        assert len(idx) >= 8


@pytest.mark.real_data
@pytest.mark.parametrize("name", sorted(CAUSAL))
def test_twin_equals_detect_on_real_recordings(name):
    if not DATA.is_dir():
        pytest.skip("../shared/data absent")
    from gaitexp.datasets.tidy import TidyDataset

    trials = TidyDataset(str(DATA / "xsens")).load()
    trials += TidyDataset(str(DATA / "hipexo"), pattern="AB0[1-6]_C*_ZI_1_[LR].parquet").load()
    for tr in trials:
        if name.startswith("foot_acc") and tr.column("foot_acc_up_mps2") is None:
            continue
        idx = CAUSAL[name]().detect(tr)
        assert streamed(CAUSAL[name](), tr)[0] == idx.tolist(), (name, tr.trial)


def test_batch_detect_is_causal_prefix_invariant():
    tr = synthetic_trials()[0]
    for name, make in CAUSAL.items():
        full = make().detect(tr)
        for cut in (555, 1000):
            part = make().detect(Trial(data=tr.data.iloc[:cut].copy(), subject="S", trial="p"))
            assert np.array_equal(part, full[full < cut]), name


@pytest.mark.parametrize("seg, what", [
    (FootAccSegmenter(mark="peak"), "mark=peak"),
    (FootAccSegmenter(gate="thigh_max"), "gate=thigh_max"),
    (ThighSegmenter(causal=False), "causal=false"),
    (ThighSegmenter(lowpass_hz=8.0), "lowpass_hz"),  # without the sensor rate
])
def test_look_ahead_options_are_refused_for_streaming(seg, what):
    with pytest.raises(ValueError, match=what.split("=")[0]):
        seg.online()


def test_scalar_lowpass_is_the_batch_filter():
    rng = np.random.default_rng(0)
    x = np.cumsum(rng.normal(0, 1, 2000))
    x[[0, 1, 500, 501, 502]] = np.nan
    f = ScalarLowpass(200.0, 8.0)
    y = np.array([f(float(v)) for v in x])
    ref = causal_lowpass(x, 200.0, 8.0)
    assert np.array_equal(np.isnan(y), np.isnan(ref))
    assert np.allclose(y[np.isfinite(y)], ref[np.isfinite(ref)], atol=1e-9, rtol=0)


def test_mark_peak_moves_the_twins_crossings_to_the_peak():
    tr = synthetic_trials()[0]
    cross = FootAccSegmenter(mark="crossing").detect(tr)
    peak = FootAccSegmenter(mark="peak").detect(tr)
    assert len(cross) == len(peak) and np.all(peak >= cross)
    assert np.all(tr.time_s[peak] - tr.time_s[cross] <= 0.03 + 1e-9)


def test_stance_bump_is_ignored_by_the_thigh_twin():
    """A flexion bump in stance (from the third stride on: the running stride time is known) restarts the
    default trigger mid-stride; with ``stance_bump_swing_deg`` above its rise it is ignored and only the swing
    maxima are reported."""
    df = gait_frame(duration_s=12, rate_hz=200.0, stride_s=1.0, seed=0)
    t = df["time_s"].to_numpy()
    hs_t = t[df["heel_strike"].to_numpy(bool)]
    bump = np.zeros(len(t))
    for h in hs_t[hs_t > 3.0]:
        bump += 26.0 * np.exp(-0.5 * ((t - h - 0.45) / 0.04) ** 2)
    df["thigh_deg"] = df["thigh_deg"].to_numpy() + bump
    tr = Trial(data=df, subject="S", trial="bump")
    plain = ThighSegmenter().detect(tr)
    seg = ThighSegmenter(stance_bump_swing_deg=30.0)
    got = seg.detect(tr)
    assert seg.report_["n_rejected_bump"] > 0
    assert len(plain) > len(hs_t) and len(got) == len(hs_t)
    assert np.abs(t[got][:, None] - hs_t[None, :]).min(axis=1).max() < 0.1  # every kept one at a heel strike
    assert streamed(ThighSegmenter(stance_bump_swing_deg=30.0), tr)[0] == got.tolist()


def test_stance_bump_needs_the_causal_twin():
    with pytest.raises(ValueError, match="stance_bump_swing_deg"):
        ThighSegmenter(stance_bump_swing_deg=20.0, causal=False)
    with pytest.raises(ValueError, match="delay_max_s"):
        ThighSegmenter(delay_max_s=0.3, causal=False)


def test_delay_cap_reports_small_swings_earlier():
    """``delay_max_s`` caps the swing-dependent delay (retraction-end report off): the same maxima are
    reported, none later than without the cap and some earlier."""
    tr = synthetic_trials()[1]
    base = ThighSegmenter(turn_deg=0.0, ref_swing_deg=90.0)  # long delays: (90 - swing) x 0.01 s
    capped = ThighSegmenter(turn_deg=0.0, ref_swing_deg=90.0, delay_max_s=0.15)
    a, b = base.detect(tr), capped.detect(tr)
    assert len(a) == len(b) and (b <= a).all() and (b < a).any()
    assert streamed(ThighSegmenter(turn_deg=0.0, ref_swing_deg=90.0, delay_max_s=0.15), tr)[0] == b.tolist()
