"""The thigh trigger's peak time (``PeakShape``): the maximum shifted by its shape, computed from a
fixed ring of recent samples, equals the same features computed over the whole recording."""
from __future__ import annotations

import math

import numpy as np

from gaitexp.datasets.testing import gait_frame
from gaitexp.segmentation import ThighSegmenter
from gaitexp.segmentation.thigh import PEAK_FALL_DEG, PEAK_RING, PEAK_RISE5_DEG, PEAK_RISE_DEG, PeakShape
from gaitexp.trials.trial import Trial

OFF = dict(peak_offset_s=0.0, peak_fall_gain=0.0, peak_rise_gain=0.0, peak_rise5_gain=0.0)


def trial(seed=0, rate=200.0) -> Trial:
    df = gait_frame(duration_s=15, rate_hz=rate, stride_s=1.05, seed=seed)
    return Trial(data=df, subject="S", trial=f"t{seed}")


def reference_features(t, x, i_max):
    """Over the whole array: (fall_s, rise_s, rise5_s) of the maximum at sample i_max."""
    xm = x[i_max]
    k = i_max
    while x[k] >= xm - PEAK_FALL_DEG:
        k += 1
    out = [t[k] - t[i_max]]
    for level in (PEAK_RISE_DEG, PEAK_RISE5_DEG):
        j = i_max
        while j > 0 and x[j] >= xm - level:
            j -= 1
        out.append(t[i_max] - t[j])
    return out


def streamed(seg, tr):
    tw = seg.online(tr.rate_hz)
    t, x = tr.time_s, np.asarray(tr.thigh_deg, dtype=float)
    rows = []
    for i in range(len(t)):
        if tw.update(float(t[i]), float(x[i])):
            rows.append((i, tw.lag_s, tw.since_max_s))
    return rows


def test_peak_shape_moves_only_the_reported_peak_time():
    for seed in (0, 1):
        tr = trial(seed)
        t, x = tr.time_s, np.asarray(tr.thigh_deg, dtype=float)
        seg = ThighSegmenter(peak_offset_s=0.01, peak_fall_gain=0.8, peak_rise_gain=0.7, peak_rise5_gain=-0.9)
        shaped, plain = streamed(seg, tr), streamed(ThighSegmenter(**OFF), tr)
        assert len(shaped) >= 10
        assert [r[0] for r in shaped] == [r[0] for r in plain]  # the same heel-strike samples ...
        assert [r[1] for r in shaped] == [r[1] for r in plain]  # ... and latencies
        for (i, _, since), (_, _, since_plain) in zip(shaped, plain):
            i_max = int(np.searchsorted(t, t[i] - since_plain - 1e-9))  # without a shape: the maximum's first sample
            assert x[i_max] == x[i_max - 60:i_max + 1].max()
            f, r1, r5 = reference_features(t, x, i_max)
            shift = 0.01 + 0.8 * f + 0.7 * r1 - 0.9 * r5
            assert math.isclose(since, since_plain - shift, abs_tol=1e-12)


def test_batch_detect_reports_the_twins_peak_time():
    tr = trial(2)
    seg = ThighSegmenter()
    idx = seg.detect(tr)
    rows = streamed(ThighSegmenter(), tr)
    assert idx.tolist() == [r[0] for r in rows]
    assert np.array_equal(seg.since_max_s_, np.array([r[2] for r in rows]))


def test_rise_crossing_older_than_the_ring_is_clipped_to_its_oldest_sample():
    shape = PeakShape()
    rate = 200.0
    n_rise = PEAK_RING + 40  # a slow rise: the 5 deg crossing lies before the ring
    t = np.arange(n_rise + 20) / rate
    x = np.concatenate([np.linspace(0.0, 4.0, n_rise), 4.0 - 0.5 * np.arange(1, 21)])
    armed, run_max = False, -math.inf
    for ti, xi in zip(t, x):
        shape.feed(float(ti), float(xi), armed, run_max)
        if xi > run_max:
            run_max = xi
        armed = True
    t_max = t[n_rise - 1]
    fall, rise1, rise5 = shape.features(float(t[-1]), float(t_max), float(run_max))
    oldest = t[len(t) - PEAK_RING]
    assert math.isclose(rise5, t_max - oldest)  # no sample 5 deg below within the ring: its oldest one
    j = np.flatnonzero(x[:n_rise] < 4.0 - PEAK_RISE_DEG)[-1]
    assert math.isclose(rise1, t_max - t[j])
    assert math.isclose(fall, t[n_rise - 1 + 3] - t_max)  # 4 - 1.5 < 4 - 1: the third falling sample


def test_default_segmenter_has_the_peak_shape_and_all_zero_turns_it_off():
    assert ThighSegmenter().peak_shape
    assert not ThighSegmenter(**OFF).peak_shape
    assert ThighSegmenter(**OFF).online().shape is None
