"""`segmentation=foot_acc`: heel strike = impact peak of the foot (or shank) vertical acceleration.

Chen et al. 2022: "the beginning of the gait cycles is characterized by a large vertical
acceleration measured by the foot IMU". The trial column is ``foot_acc_up_mps2`` (+9.8 at
rest). A second peak of similar height comes at toe-off / swing onset (about 60 % of the
cycle on the real Xsens recordings), so candidates are gated by the thigh:

``gate: thigh_peak`` (default, causal)
    accept an impact only within ``after_s`` after the late-swing thigh maximum has been
    confirmed (the thigh rose ``min_swing_deg`` and then fell ``gate_drop_deg`` below its
    running maximum, the state machine of :mod:`gaitexp.segmentation.thigh`), or while the
    thigh is in the top ``1 - top_frac`` of its range over the past ``gate_window_s``
    (stair ascent lands at the thigh maximum). No look-ahead.
``gate: thigh_level`` (causal, looser)
    accept an impact only while the thigh is in the upper ``1 - gate_frac`` part of its
    range over the past ``gate_window_s`` (late swing / contact, the thigh is flexed;
    at toe-off it is near its minimum).
``gate: thigh_max`` (offline)
    accept an impact only within ``[thigh max - before_s, thigh max + after_s]`` of a
    late-swing thigh maximum found with ``scipy.signal.find_peaks`` over the whole trial
    (needs the future: not for a device).
``gate: none``
    threshold and refractory period only.

A candidate is a crossing of ``threshold_mps2`` outside the refractory period
(``refractory_s`` after the last heel strike). ``mark: peak`` places the heel strike on
the largest sample within ``peak_window_s`` after the crossing (a look-ahead of
``peak_window_s``, 30 ms by default); ``mark: crossing`` places it on the crossing itself
(no look-ahead; a sample or two earlier than the peak). The impact peak lags a
kinematic (shank-gyro) heel strike by 20-30 ms on the Xsens data.

Measured with the defaults on the Xsens recordings of ``shared/data/real``: 99.1 % of 222
steady strides hit within +-0.2 s, no false detection, lag +30 [20, 32] ms (median [IQR])
with ``mark: peak``, +10 [10, 21] ms with ``mark: crossing``.

A trial without the column raises :class:`gaitexp.trials.trial.TrialError`, unless
``fallback: thigh`` runs :class:`gaitexp.segmentation.thigh.ThighSegmenter` instead
(counted in ``report_["n_fallback_thigh"]``).
"""
from __future__ import annotations

import numpy as np

from ..schemas import stage
from ..trials.trial import Trial, TrialError
from .base import Segmenter
from .thigh import ThighSegmenter, thigh_events


def _running_extremes(t: np.ndarray, x: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Causal running min and max of ``x`` over the past ``window_s`` (NaN ignored)."""
    import pandas as pd

    s = pd.Series(x, index=pd.to_timedelta(t, unit="s"))
    r = s.rolling(pd.Timedelta(seconds=window_s), min_periods=1)
    return r.min().to_numpy(), r.max().to_numpy()


@stage("segmentation", "foot_acc")
class FootAccSegmenter(Segmenter):
    name = "foot_acc"

    def __init__(
        self,
        column: str = "foot_acc_up_mps2",
        threshold_mps2: float = 13.5,  # impact: vertical acceleration above this (+9.8 at rest)
        refractory_s: float = 0.4,  # ignore crossings this soon after a heel strike
        mark: str = "peak",  # peak (look-ahead peak_window_s) | crossing (no look-ahead)
        peak_window_s: float = 0.03,
        gate: str = "thigh_peak",  # thigh_peak (causal) | thigh_level (causal) | thigh_max (offline) | none
        gate_frac: float = 0.5,  # thigh_level: thigh above lo + gate_frac * (hi - lo) of the past window
        gate_window_s: float = 1.5,
        before_s: float = 0.05,  # thigh_max: window [max - before_s, max + after_s]
        after_s: float = 0.4,  # thigh_peak / thigh_max: gate open this long after the thigh maximum
        min_swing_deg: float = 15.0,  # thigh_peak: swing rise that arms the thigh-maximum detector
        gate_drop_deg: float = 1.0,  # thigh_peak: fall below the maximum that confirms it
        top_frac: float = 0.9,  # thigh_peak: also open while the thigh is in the top 10 % of its range
        fallback: str | None = None,  # None: error without the column | thigh
    ) -> None:
        super().__init__()
        if mark not in ("peak", "crossing"):
            raise ValueError(f"segmentation.mark={mark!r}: use peak or crossing")
        if gate not in ("thigh_peak", "thigh_level", "thigh_max", "none"):
            raise ValueError(f"segmentation.gate={gate!r}: use thigh_peak, thigh_level, thigh_max or none")
        if fallback not in (None, "thigh"):
            raise ValueError(f"segmentation.fallback={fallback!r}: use null or thigh")
        self.column = column
        self.threshold_mps2 = float(threshold_mps2)
        self.refractory_s = float(refractory_s)
        self.mark = mark
        self.peak_window_s = float(peak_window_s)
        self.gate = gate
        self.gate_frac = float(gate_frac)
        self.gate_window_s = float(gate_window_s)
        self.before_s = float(before_s)
        self.after_s = float(after_s)
        self.min_swing_deg = float(min_swing_deg)
        self.gate_drop_deg = float(gate_drop_deg)
        self.top_frac = float(top_frac)
        self.fallback = fallback

    def _gate_mask(self, trial: Trial) -> np.ndarray:
        t, th = trial.time_s, trial.thigh_deg
        if self.gate == "none":
            return np.ones(len(t), dtype=bool)
        if self.gate == "thigh_level":
            lo, hi = _running_extremes(t, th, self.gate_window_s)
            with np.errstate(invalid="ignore"):
                return th >= lo + self.gate_frac * (hi - lo)
        if self.gate == "thigh_peak":
            conf, _ = thigh_events(
                t, th, min_swing_deg=self.min_swing_deg, drop_deg=self.gate_drop_deg, delay_s=0.0,
                refractory_s=0.0, causal=True,
            )
            lo, hi = _running_extremes(t, th, self.gate_window_s)
            with np.errstate(invalid="ignore"):
                mask = th >= lo + self.top_frac * (hi - lo)
            for c in conf:
                mask[(t >= t[c]) & (t <= t[c] + self.after_s)] = True
            return mask
        from scipy.signal import find_peaks

        dt = float(np.median(np.diff(t)))
        finite = np.where(np.isfinite(th), th, np.nanmin(th) if np.isfinite(th).any() else 0.0)
        rom = float(np.nanpercentile(th, 95) - np.nanpercentile(th, 5)) if np.isfinite(th).any() else 0.0
        peaks, _ = find_peaks(finite, prominence=max(0.3 * rom, 5.0), distance=max(1, int(0.4 / dt)))
        mask = np.zeros(len(t), dtype=bool)
        for p in peaks:
            mask[(t >= t[p] - self.before_s) & (t <= t[p] + self.after_s)] = True
        return mask

    def detect(self, trial: Trial) -> np.ndarray:
        acc = trial.column(self.column)
        if acc is None or not np.isfinite(acc).any():
            if self.fallback == "thigh":
                seg = ThighSegmenter()
                idx = seg.detect(trial)
                self.report_ = {**seg.report_, "n_fallback_thigh": 1}
                self.lookahead_s_ = dict(seg.lookahead_s_)
                return idx
            raise TrialError(
                f"{trial.path or trial.key}: column {self.column}: missing, needed by segmentation=foot_acc "
                "(set segmentation.fallback=thigh to use the thigh angle instead)"
            )
        t = trial.time_s
        n = len(t)
        gate = self._gate_mask(trial)
        with np.errstate(invalid="ignore"):
            above = acc >= self.threshold_mps2
        crossings = np.flatnonzero(above & ~np.concatenate([[False], above[:-1]]))
        events: list[int] = []
        n_gate = n_refr = 0
        last_t = -np.inf
        for c in crossings:
            if t[c] - last_t < self.refractory_s:
                n_refr += 1
                continue
            if not gate[c]:
                n_gate += 1
                continue
            k = c
            if self.mark == "peak":
                j = int(np.searchsorted(t, t[c] + self.peak_window_s, side="right"))
                seg = acc[c:max(j, c + 1)]
                k = c + int(np.nanargmax(seg))
            events.append(int(min(k, n - 1)))
            last_t = t[k]
        self.report_ = {
            "n_detected": len(events),
            "n_recorded": int(len(trial.heel_strike_idx)),
            "n_candidates": int(len(crossings)),
            "n_rejected_gate": n_gate,
            "n_rejected_refractory": n_refr,
        }
        self.lookahead_s_ = {"lookahead_s_max": self.peak_window_s if self.mark == "peak" else 0.0}
        return np.asarray(events, dtype=int)
