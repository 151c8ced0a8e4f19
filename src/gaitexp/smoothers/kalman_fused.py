"""`smoother=kalman_fused`: thigh-based phase and time since heel strike fused in one Kalman filter.

State [s_tilde, rate] and ``kf_predict``/``kf_update`` as ``smoother=kalman``; restart at
each heel strike at [0, 1 / T_pred] (T_pred: moving average of the previous strides,
``StrideHistory`` as in ``estimator=time_based``). Every sample brings three measurements:

* the estimator's phase s_hat with standard deviation sigma_thigh(mode, s),
* the stride-time phase s_T = (t - t_hs) / T_pred with sigma_time(mode, s_T),
* the phase rate d s_hat / dt (finite difference) with sigma_rate(mode, s).

The two phase measurements are merged by inverse-variance weighting (one 2x2 update).
The variances are *learned in* ``fit(profiles)`` from the training cycles only, per mode
(the global entry ``*`` for labels without a profile):

* sigma_thigh(mode, s): RMS error, per phase bin, of ``thigh_estimator`` (the estimator of
  the job, e.g. ``thigh_estimator: ${estimator}``, fitted on the same profiles) run over
  every training cycle; without a ``thigh_estimator`` the first-order propagation
  std_cycles(thigh)(s) / |d mean thigh / ds| of the profile. Smoothed over
  ``smooth_bins`` bins, scaled by ``thigh_noise_scale`` and clipped into
  [sigma_thigh_min, sigma_thigh_max]. It is large where the thigh model is uninformative
  (flat thigh, stage switches, stair descent), so the filter leans on timing there.
* sigma_time(mode, s_T) = sigma_time0 + time_noise_scale * cv(mode) * s_T, with cv the
  coefficient of variation of the training stride durations of the mode: a stride-duration
  error of cv makes the time-based phase wrong by cv * s at phase s.
* sigma_rate(mode, s) = max(sigma_d2, rate_noise_scale * RMS rate error of
  ``thigh_estimator`` on the training cycles) (the finite difference on the profile grid,
  hence the scale); ``rate_noise_scale: 0`` (or no ``thigh_estimator``) uses sigma_d2.

Fusion weights per mode: ``mode_scales: {mode: {thigh_noise_scale: x, time_noise_scale: y}}``
replaces the two scalars for that mode's noise row (``+experiment=best`` carries values chosen
by nested subject-wise CV, :mod:`gaitexp.tuning.nested_cv`); ``with_scales`` gives a fitted copy
with other scales without refitting. ``history_cv_prior_strides`` > 0 takes cv per stride from
the walker's own recent strides (the stride history's spread, ``blended_cv``) with the training
cv counting as that many strides, so a regular walker's stride time is trusted more.
``thigh_history_prior_strides`` > 0 scales sigma_thigh by the walker's own finished strides'
thigh-phase error over the training one; with ``thigh_history_bins`` > 1 that ratio is kept per
bin of the stride-time phase (t - t_hs) / T_pred, so a walker whose thigh model is off late in
the stride (another lab's sensor, a thigh maximum at another phase) is trusted less there only.

The thigh phase innovation is Huber-gated (``gate`` x its sigma), the rate innovation with
``rate_gate`` x sigma_d2; ``monotone`` keeps the running maximum within a cycle.
Batch (``kalman_kernel.adaptive_loop``, one compiled pass over the stream) and streaming (``online``) run the
same per-sample arithmetic.
"""
from __future__ import annotations

import copy
import math
from collections import deque
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from ..estimators.base import GLOBAL
from ..estimators.time_based import OnlineStrideClock, StrideHistory, predicted_durations, starts_with_breaks
from ..schemas import stage
from .base import MaxLabel, SmoothResult
from .kalman import KalmanSmoother
from .kalman_adaptive import AdaptiveKalmanSmoother, OnlineAdaptiveKalman
from .kalman_kernel import adaptive_loop
from .mid_stride_anchor import MID_STRIDE_ANCHORS, WalkerAnchor, crossing_phase, thigh_min_phase

SCALE_KEYS = ("thigh_noise_scale", "time_noise_scale")
MIN_RATIO_SAMPLES = 10  # a stride with fewer finite thigh phases gives no reliability ratio
#: settings the learned tables depend on (changing them needs fit() again)
FIT_SETTINGS = ("thigh_estimator", "smooth_bins", "model_by")


def cycle_stream(profile, signal: str = "thigh_deg"):
    """The training cycles of a profile laid end to end: (time_s, signal, phase, reset_idx).

    Each cycle is its grid without the closing point (phase 1 = the next cycle's 0), at
    times phase x duration; every cycle start is a reset.
    """
    curves = profile.curves[signal][:, :-1]
    phase = profile.phase[:-1]
    m, g = curves.shape
    dur = profile.duration_s
    t0 = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    time_s = (t0[:, None] + phase[None, :] * dur[:, None]).ravel()
    return time_s, curves.ravel(), np.tile(phase, m), np.arange(m) * g


def estimator_error_rms(estimator, profile, key) -> tuple[np.ndarray, np.ndarray]:
    """RMS phase error and RMS rate error (1/s, finite difference) per grid point of
    ``estimator`` over the profile's training cycles. A walker calibration of the estimator
    (``walker_calibration_strides``) is off here: the cycles of many walkers laid end to end
    are no one walker's strides, and they are on the training range by construction."""
    if getattr(estimator, "walker_calibration_strides", 0) > 0:
        estimator = copy.copy(estimator)
        estimator.walker_calibration_strides = 0
    t, x, phase, resets = cycle_stream(profile)
    labels = np.empty(len(t), dtype=object)
    labels.fill(key)
    s_hat = np.asarray(estimator.estimate(t, x, resets, labels).s_hat, dtype=float)
    g = len(profile.phase) - 1
    s_hat = s_hat.reshape(-1, g)
    err = s_hat - phase.reshape(-1, g)
    step_s = (profile.phase[1] - profile.phase[0]) * profile.duration_s[:, None]
    rate_err = np.diff(s_hat, axis=1) / step_s - 1.0 / profile.duration_s[:, None]
    with np.errstate(invalid="ignore"):
        rms = np.sqrt(np.nanmean(err * err, axis=0))
        rate_rms = np.sqrt(np.nanmean(rate_err * rate_err, axis=0))
    rate_rms = np.concatenate([[rate_rms[0]], rate_rms, [rate_rms[-1]]])  # grid point k: diff k-1 -> k
    return np.append(rms, rms[0]), rate_rms  # phase 1 closes the cycle like phase 0


def slope_error(profile) -> np.ndarray:
    """First-order phase error of a thigh reading: std_cycles / |d mean / ds| per grid point."""
    mean = profile.mean("thigh_deg")
    spread = profile.std("thigh_deg") if profile.n_cycles > 1 else np.zeros(len(mean))
    slope = np.abs(np.gradient(mean, profile.phase))
    with np.errstate(divide="ignore", invalid="ignore"):
        return spread / slope


def blended_cv(cv_train: float, recent: list, prior_strides: float) -> float:
    """sqrt of the stride-duration variance ratio pooled from the training cv (weight
    ``prior_strides``) and the cv of the ``recent`` strides (weight: their count - 1)."""
    m = len(recent)
    if m < 2:
        return cv_train
    mean = math.fsum(recent) / m
    var = math.fsum((x - mean) * (x - mean) for x in recent) / (m - 1)
    cv2 = var / (mean * mean)
    return math.sqrt(((m - 1) * cv2 + prior_strides * cv_train * cv_train) / (m - 1 + prior_strides))


class ThighReliability:
    """The walker's recent strides' thigh-error ratios (last ``n_strides``), per phase bin
    (``n_bins`` equal bins of the stride-time phase; 1: the whole stride); ``factor`` per bin =
    sqrt((sum of ratios + prior_strides) / (count + prior_strides)): 1 without strides, the
    training error counting as ``prior_strides`` strides of ratio 1. ``prior_strides`` 0: off."""

    def __init__(self, prior_strides: float, n_strides: int, n_bins: int = 1):
        self.prior = float(prior_strides)
        self.on = self.prior > 0
        self.n_bins = max(int(n_bins), 1)
        self.bufs: list = [deque(maxlen=max(int(n_strides), 1)) for _ in range(self.n_bins)]
        self.buf = self.bufs[0]

    def clear(self) -> None:
        for b in self.bufs:
            b.clear()

    def push(self, ratio) -> None:
        """One finished stride's ratio (a float with one bin, else one per bin); NaN: not measured."""
        for b, r in zip(self.bufs, [ratio] if self.n_bins == 1 else ratio):
            if r == r:
                b.append(r)

    def factor(self):
        """The factor (one bin), else the list of the bins' factors."""
        if self.n_bins == 1:
            return self._factor(self.buf)
        return [self._factor(b) for b in self.bufs]

    def _factor(self, buf) -> float:
        if not self.on or not buf:
            return 1.0
        return math.sqrt((math.fsum(buf) + self.prior) / (len(buf) + self.prior))


def phase_bin(phase: float, n_bins: int) -> int:
    """The bin (0 .. n_bins - 1) of a phase in ``n_bins`` equal bins of [0, 1) (clamped)."""
    b = int(phase * n_bins) if phase > 0.0 else 0
    return b if b < n_bins else n_bins - 1


@stage("smoother", "kalman_fused")
class FusedKalmanSmoother(KalmanSmoother):
    name = "kalman_fused"
    segment_local = False  # its stride history spans the resets of a trial

    def __init__(
        self,
        thigh_estimator: Any = None,  # e.g. ${estimator}: whose training-cycle error gives sigma_thigh
        sigma_b: float = 0.2,
        sigma_d2: float = 10.0,
        thigh_noise_scale: float = 2.0,
        sigma_thigh_min: float = 0.02,
        sigma_thigh_max: float = 1.0,
        smooth_bins: int = 5,
        time_noise_scale: float = 1.5,
        sigma_time0: float = 0.01,
        rate_noise_scale: float = 0.0,
        p0_phase: float = 0.02,
        p0_rate: float = 0.2,
        gate: float = 1.0,
        rate_gate: float = 1e9,
        n_strides: int = 8,
        normalise_by_mode: bool = True,
        min_ratio: float = 0.6,
        max_ratio: float = 1.67,
        max_gap_s: float = 0.5,
        monotone: bool = True,
        max_phase: float = 0.999,
        model_by: str = "mode",
        wrap: bool = False,
        reset_lag: bool = False,
        reset_anchor: str = "trigger",
        # per-mode fusion weights: {mode: {thigh_noise_scale: x, time_noise_scale: y}} (other modes: the scalars)
        mode_scales: Mapping[str, Mapping[str, float]] = MappingProxyType({}),
        # stride-time noise from this walker's own recent strides: cv blended with the training cv,
        # which counts as this many strides (0: the training cv alone)
        history_cv_prior_strides: float = 0.0,
        # thigh noise from this walker's recent strides: sigma_thigh x sqrt(mean ratio of the strides'
        # thigh-phase error to the training one), the training ratio 1 counting as this many strides (0: off)
        thigh_history_prior_strides: float = 0.0,
        # thigh_history_prior_strides > 0: the walker's thigh-error ratio kept per phase bin (this many
        # equal bins of the stride-time phase), sigma_thigh rescaled per bin; 1: one ratio per stride
        thigh_history_bins: int = 1,
        # a second timing correction per stride at the thigh minimum (mid_stride_anchor.py): thigh_min or none
        mid_stride_anchor: str = "none",
        mid_stride_anchor_gain: float = 1.0,  # fraction of the phase difference corrected there (0..1)
        mid_stride_anchor_gate: float = 0.15,  # larger differences (fraction of the cycle) are ignored
        mid_stride_anchor_every_stride: bool = False,  # in every stride, not only those restarted from a thigh maximum
        mid_stride_anchor_kalman: bool = False,  # Kalman gain from the anchor's training variance instead of the gain
        # > 0: the anchor's phase and variance from the walker's own finished strides too (prior: the training values)
        mid_stride_anchor_walker_prior_strides: float = 0.0,
    ):
        super().__init__(sigma_b=sigma_b, sigma_d1=sigma_thigh_min, sigma_d2=sigma_d2, p0_phase=p0_phase,
                         p0_rate=p0_rate, model_by=model_by, wrap=wrap, reset_lag=reset_lag, reset_anchor=reset_anchor)
        if sigma_thigh_min <= 0 or sigma_thigh_max < sigma_thigh_min:
            raise ValueError(f"smoother: need 0 < sigma_thigh_min <= sigma_thigh_max, got {sigma_thigh_min}, {sigma_thigh_max}")
        if not sigma_time0 > 0:
            raise ValueError(f"smoother.sigma_time0={sigma_time0}: must be > 0 (the stride-time phase is never exact)")
        self.thigh_estimator = thigh_estimator
        self.thigh_noise_scale = thigh_noise_scale
        self.sigma_thigh_min = sigma_thigh_min
        self.sigma_thigh_max = sigma_thigh_max
        self.smooth_bins = int(smooth_bins)
        self.time_noise_scale = time_noise_scale
        self.sigma_time0 = sigma_time0
        self.rate_noise_scale = rate_noise_scale
        self.gate = gate
        self.rate_gate = rate_gate
        self.n_strides = n_strides
        self.normalise_by_mode = normalise_by_mode
        self.min_ratio = min_ratio
        self.max_ratio = max_ratio
        self.max_gap_s = max_gap_s
        self.monotone = monotone
        self.max_phase = max_phase
        self.mode_scales = {str(k): dict(v) for k, v in dict(mode_scales or {}).items()}
        if history_cv_prior_strides < 0:
            raise ValueError(f"smoother.history_cv_prior_strides={history_cv_prior_strides}: must be >= 0 (0 = off)")
        self.history_cv_prior_strides = float(history_cv_prior_strides)
        if thigh_history_prior_strides < 0:
            raise ValueError(f"smoother.thigh_history_prior_strides={thigh_history_prior_strides}: must be >= 0 (0 = off)")
        self.thigh_history_prior_strides = float(thigh_history_prior_strides)
        if int(thigh_history_bins) < 1:
            raise ValueError(f"smoother.thigh_history_bins={thigh_history_bins}: must be >= 1")
        self.thigh_history_bins = int(thigh_history_bins)
        for mode, scales in self.mode_scales.items():
            bad = sorted(set(scales) - set(SCALE_KEYS))
            if bad:
                raise ValueError(f"smoother.mode_scales.{mode}: unknown key(s) {bad}; expected {list(SCALE_KEYS)}")
        if mid_stride_anchor not in MID_STRIDE_ANCHORS:
            raise ValueError(f"smoother.mid_stride_anchor={mid_stride_anchor!r}: expected one of {MID_STRIDE_ANCHORS}")
        if not 0.0 <= mid_stride_anchor_gain <= 1.0:
            raise ValueError(f"smoother.mid_stride_anchor_gain={mid_stride_anchor_gain}: must be in [0, 1]")
        if not 0.0 <= mid_stride_anchor_gate <= 0.5:
            raise ValueError(f"smoother.mid_stride_anchor_gate={mid_stride_anchor_gate}: must be in [0, 0.5] (cycle fraction)")
        self.mid_stride_anchor = mid_stride_anchor
        self.mid_stride_anchor_gain = float(mid_stride_anchor_gain)
        self.mid_stride_anchor_gate = float(mid_stride_anchor_gate)
        if mid_stride_anchor_walker_prior_strides < 0:
            raise ValueError(f"smoother.mid_stride_anchor_walker_prior_strides={mid_stride_anchor_walker_prior_strides}: "
                             "must be >= 0 (0 = off)")
        self.mid_stride_anchor_every_stride = bool(mid_stride_anchor_every_stride)
        self.mid_stride_anchor_kalman = bool(mid_stride_anchor_kalman)
        self.mid_stride_anchor_walker_prior_strides = float(mid_stride_anchor_walker_prior_strides)
        self.mid_anchor_var_ = np.full(1, np.nan)  # per noise key: the spread of the training strides' crossing phase
        self.mid_cross_phase_ = np.full(1, np.nan)  # per noise key: the thigh-minimum phase s_hat must pass (NaN: none)
        self.mid_anchor_phase_ = np.full(1, np.nan)  # per noise key: the training strides' phase at that moment
        self.noise_keys_: list[str] = []
        self.thigh_raw_ = np.full((1, 2), np.inf)  # per key: the smoothed thigh error before scale and clip
        self.thigh_sigma_ = np.full((1, 2), sigma_thigh_max)
        self.rate_raw_ = None  # per key: the smoothed rate error of thigh_estimator (None: not learned)
        self.rate_sigma_ = np.full((1, 2), sigma_d2)
        self.duration_cv_ = np.zeros(1)
        self.time_slope_ = np.zeros(1)

    # fitting ------------------------------------------------------------------
    def fit(self, profiles) -> "FusedKalmanSmoother":
        super().fit(profiles)
        est = self.thigh_estimator
        if est is not None:
            if isinstance(est, dict) or hasattr(est, "keys"):
                from hydra.utils import instantiate

                est = instantiate(est)
            est = est.fit(profiles)
        keys, raw, rsig, cv, cross, anchor, avar = [], [], [], [], [], [], []
        for key, prof in profiles.items():
            if not prof.n_cycles:
                continue
            keys.append(key)
            a, b = self.noise_profiles(prof, key, est)
            raw.append(a)
            rsig.append(b)
            d = prof.duration_s
            cv.append(float(np.std(d) / np.mean(d)) if len(d) > 1 else 0.0)
            c, p, v = self.mid_anchor_of(prof, key, est)
            cross.append(c)
            anchor.append(p)
            avar.append(v)
        if keys:
            self.noise_keys_, self.duration_cv_ = keys, np.asarray(cv)
            self.thigh_raw_, self.rate_raw_ = np.vstack(raw), np.vstack(rsig)
            self.mid_cross_phase_, self.mid_anchor_phase_ = np.asarray(cross, dtype=float), np.asarray(anchor, dtype=float)
            self.mid_anchor_var_ = np.asarray(avar, dtype=float)
        return self.apply_scales()

    def mid_anchor_of(self, prof, key, estimator) -> tuple[float, float, float]:
        """(crossing phase, anchor phase, anchor variance) of one noise key (``mid_stride_anchor.py``;
        NaN: none)."""
        if self.mid_stride_anchor == "none" or not prof.has("thigh_deg"):
            return math.nan, math.nan, math.nan
        cross = thigh_min_phase(prof)
        if cross != cross or estimator is None:
            return cross, cross, math.nan
        anchor, var = crossing_phase(estimator, prof, key, cross, cycle_stream(prof))
        return (cross, anchor, var) if anchor == anchor else (math.nan, math.nan, math.nan)

    def mid_anchor_rows(self):
        """(crossing phases, anchor phases) per noise row as Python lists, or None when the
        mid-stride anchor is off. It is per mode: with ``model_by: global`` it is off (one anchor
        for all modes would mix their thigh-minimum phases, 0.15-0.62 of the cycle)."""
        if self.mid_stride_anchor == "none" or self.model_by == "global":
            return None
        return self.mid_cross_phase_.tolist(), self.mid_anchor_phase_.tolist()

    def mid_anchor_var_rows(self):
        """The anchor variance per noise row (a list) with ``mid_stride_anchor_kalman``, else None."""
        if self.mid_anchor_rows() is None or not self.mid_stride_anchor_kalman:
            return None
        return np.asarray(self.mid_anchor_var_, dtype=float).tolist()

    def mid_anchor_segments(self, starts, mode_labels, reset_since_max_s, t=None, y=None, pred=None):
        """The kernel's ``mid_cross`` / ``mid_phase`` / ``mid_var`` per segment (None: off): the
        segment's mode row where the anchor is due, NaN elsewhere (as the streaming twin's
        restart). Due in every stride with ``mid_stride_anchor_every_stride``, else where the
        segment was restarted from a thigh maximum (``reset_lag`` and a finite
        ``reset_since_max_s`` at its start). ``mid_var`` is None without ``mid_stride_anchor_kalman``.
        With ``mid_stride_anchor_walker_prior_strides`` the phase and variance also come from the
        walker's finished strides (``t``, ``y``: the samples; ``pred``: each segment's predicted
        stride duration)."""
        mid = self.mid_anchor_rows()
        if mid is None:
            return None, None, None
        rows = np.array([self.noise_row(None if mode_labels is None else mode_labels[i]) for i in starts], dtype=np.int64)
        cross, phase = np.asarray(mid[0], dtype=float)[rows], np.asarray(mid[1], dtype=float)[rows]
        var_rows = self.mid_anchor_var_rows()
        var = None if var_rows is None else np.asarray(var_rows, dtype=float)[rows]
        if self.mid_stride_anchor_walker_prior_strides > 0:
            phase, var = self.walker_anchor_segments(t, y, starts, cross, phase, var, pred)
        if not self.mid_stride_anchor_every_stride:
            since = (np.full(len(starts), np.nan) if reset_since_max_s is None or not self.reset_lag
                     else np.asarray(reset_since_max_s, dtype=float)[starts])
            off = ~np.isfinite(since)
            cross[off] = np.nan
            phase[off] = np.nan
        return (np.ascontiguousarray(cross), np.ascontiguousarray(phase),
                None if var is None else np.ascontiguousarray(var))

    def walker_anchor_segments(self, t, y, starts, cross, phase, var, pred):
        """Per segment the anchor (phase, variance: None stays None) from the walker's strides before
        it (:class:`WalkerAnchor`; the streaming twin's restart does the same): a stride the stride
        history accepted (duration within min_ratio..max_ratio of its prediction, no recording
        break) whose thigh-estimator phase passed ``cross`` adds its crossing phase (time since
        its start / its duration) minus the training anchor phase of its mode."""
        from ..trials.recording import stream_breaks

        walker = WalkerAnchor(self.mid_stride_anchor_walker_prior_strides, self.n_strides)
        history = self.history()  # its acceptance rule only
        brk = stream_breaks(t, self.max_gap_s)
        n, n_seg = len(t), len(starts)
        out_phase = phase.copy()
        out_var = None if var is None else var.copy()
        prev = None  # (start time, predicted duration, crossing time, training anchor phase) of a stride from a heel strike
        for j, a in enumerate(starts):
            if brk[a]:
                walker.clear()
            elif prev is not None:
                t0, p, tc, a_phase = prev
                dur = t[a] - t0
                if tc == tc and history.accepts(dur, p):
                    walker.push((tc - t0) / dur - a_phase)
            ph, v = walker.anchor(float(phase[j]), math.nan if var is None else float(var[j]))
            out_phase[j] = ph
            if out_var is not None:
                out_var[j] = v
            e = starts[j + 1] if j + 1 < n_seg else n
            c = cross[j]
            k = np.flatnonzero(y[a:e] > c) if c == c else ()
            prev = None if brk[a] else (t[a], float(pred[j]), float(t[a + k[0]]) if len(k) else math.nan, float(phase[j]))
        return out_phase, out_var

    def scale_of(self, key: str, name: str) -> float:
        """``name`` (thigh_noise_scale | time_noise_scale) for noise key ``key``: its
        ``mode_scales`` entry, else the scalar setting."""
        return float(self.mode_scales.get(key, {}).get(name, getattr(self, name)))

    def apply_scales(self) -> "FusedKalmanSmoother":
        """The filter's tables from the learned ones and the scales (no refit): sigma_thigh =
        clip(scale(mode) x raw error) and the stride-time slope scale(mode) x cv(mode)."""
        keys = self.noise_keys_ or [GLOBAL]
        thigh = np.array([self.scale_of(k, "thigh_noise_scale") for k in keys])[:, None]
        with np.errstate(invalid="ignore"):
            sig = np.where(np.isfinite(self.thigh_raw_), thigh * self.thigh_raw_, self.sigma_thigh_max)
        self.thigh_sigma_ = np.clip(sig, self.sigma_thigh_min, self.sigma_thigh_max)
        self.thigh_scale_ = thigh[:, 0]
        with np.errstate(invalid="ignore"):
            raw2 = np.where(np.isfinite(self.thigh_raw_), self.thigh_raw_ * self.thigh_raw_, np.nan)
            self.thigh_ref_ = np.array([np.nanmean(r) if np.isfinite(r).any() else np.nan for r in raw2])
            nb = self.thigh_history_bins = int(self.thigh_history_bins)  # a tuner's grid gives floats
            if nb < 1:
                raise ValueError(f"smoother.thigh_history_bins={nb}: must be >= 1")
            gbin = self.grid_bins(raw2.shape[1])
            self.thigh_ref_bins_ = (self.thigh_ref_[:, None] if nb == 1 else np.array(
                [[np.nanmean(r[gbin == b]) if np.isfinite(r[gbin == b]).any() else np.nan for b in range(nb)] for r in raw2]))
        self.time_slope_ = np.array([self.scale_of(k, "time_noise_scale") for k in keys]) * self.duration_cv_
        if self.rate_raw_ is None or self.rate_noise_scale <= 0:
            self.rate_sigma_ = np.full(self.thigh_sigma_.shape, float(self.sigma_d2))
        else:
            self.rate_sigma_ = np.maximum(self.sigma_d2, self.rate_noise_scale * self.rate_raw_)
        return self

    def with_scales(self, **settings) -> "FusedKalmanSmoother":
        """A fitted copy with other scale settings (``thigh_noise_scale``, ``time_noise_scale``,
        ``gate``, ``mode_scales``, ``sigma_thigh_min/max``), its learned tables reused: what a
        tuner's grid needs without refitting the thigh estimator for every point."""
        out = copy.copy(self)
        for k, v in settings.items():
            if not hasattr(self, k) or k.endswith("_") or k in FIT_SETTINGS:
                raise ValueError(f"smoother.{k}: not a kalman_fused setting that applies without a refit")
            setattr(out, k, {str(m): dict(x) for m, x in dict(v).items()} if k == "mode_scales" else v)
        return out.apply_scales()

    def _circular_mean(self, raw: np.ndarray) -> np.ndarray:
        w = max(self.smooth_bins, 1)
        if w == 1:
            return raw
        pad = np.concatenate([raw[-w:], raw, raw[:w]])  # the cycle wraps
        return np.convolve(pad, np.ones(w) / w, mode="same")[w:-w]

    def noise_profiles(self, prof, key, estimator) -> tuple[np.ndarray, np.ndarray]:
        """The thigh error (smoothed, before scale and clip: inf where unknown) and sigma_rate on
        the profile's phase grid (learned from its cycles)."""
        n = len(prof.phase)
        rate = np.zeros(n)  # no learned rate error: sigma_d2 everywhere
        if not prof.has("thigh_deg"):
            return np.full(n, np.inf), rate
        if estimator is not None:
            raw, raw_rate = estimator_error_rms(estimator, prof, key)
            rate = self._circular_mean(np.nan_to_num(raw_rate, nan=0.0, posinf=0.0))
        else:
            raw = slope_error(prof)
        raw = self._circular_mean(np.nan_to_num(raw, nan=self.sigma_thigh_max, posinf=self.sigma_thigh_max))
        return raw, rate

    def noise_row(self, label) -> int:
        if self.model_by == "global" or label not in self.noise_keys_:
            label = GLOBAL
        return self.noise_keys_.index(label) if label in self.noise_keys_ else 0

    def sigma_time(self, row, s_t):
        return self.sigma_time0 + self.time_slope_[row] * s_t

    # stride-time prior ----------------------------------------------------------
    def history(self) -> StrideHistory:
        priors = {k: 1.0 / r for k, r in self.prior_rate_per_s_.items()}
        return StrideHistory(priors, self.n_strides, self.normalise_by_mode and self.model_by == "mode",
                             self.min_ratio, self.max_ratio)

    def _labels(self, mode_labels):
        return None if self.model_by == "global" else mode_labels

    def segment_slope(self, row: int, history: StrideHistory) -> float:
        """The stride-time noise slope of a segment starting now: scale(mode) x cv, the cv the
        training cv of the mode or (``history_cv_prior_strides`` > 0) blended with the cv of
        the walker's recent strides in ``history`` (the same call in batch and streaming)."""
        if self.history_cv_prior_strides <= 0:
            return float(self.time_slope_[row])
        cv = blended_cv(float(self.duration_cv_[row]), list(history.buf), self.history_cv_prior_strides)
        key = self.noise_keys_[row] if row < len(self.noise_keys_) else GLOBAL
        return self.scale_of(key, "time_noise_scale") * cv

    def grid_bins(self, n_grid: int) -> np.ndarray:
        """The phase bin (``thigh_history_bins``) of each point of an ``n_grid``-point phase grid."""
        g_last = max(n_grid - 1, 1)
        return np.array([phase_bin(g / g_last, self.thigh_history_bins) for g in range(n_grid)], dtype=np.int64)

    def thigh_rows(self, rows, factors) -> np.ndarray:
        """sigma_thigh rows for noise rows ``rows`` scaled by ``factors`` (the walker's thigh
        reliability; per row one factor, or one per phase bin): clip(scale(mode) x factor x raw),
        as ``apply_scales`` with factor 1."""
        raw = self.thigh_raw_[rows]
        f = np.asarray(factors, dtype=float)
        if f.ndim == 2:  # per phase bin: each grid point its bin's factor
            f = f[:, self.grid_bins(raw.shape[1])]
            k = self.thigh_scale_[rows][:, None] * f
        else:
            k = (self.thigh_scale_[rows] * f)[:, None]
        with np.errstate(invalid="ignore"):
            sig = np.where(np.isfinite(raw), k * raw, self.sigma_thigh_max)
        return np.clip(sig, self.sigma_thigh_min, self.sigma_thigh_max)

    def stride_ratio(self, sums, duration_s: float, row: int) -> float:
        """A finished stride's mean squared thigh-phase error (true phase: time since its heel
        strike / its duration) over the training error of its mode; NaN if not measurable.
        ``sums``: count, sum s_hat^2, sum s_hat tau, sum tau^2 (tau: time since the heel strike)."""
        n, s2, st, t2 = sums
        ref = float(self.thigh_ref_[row]) if row < len(self.thigh_ref_) else math.nan
        if n < MIN_RATIO_SAMPLES or not ref > 0 or not duration_s > 0:
            return math.nan
        e2 = (s2 - 2.0 * st / duration_s + t2 / (duration_s * duration_s)) / n
        return max(e2, 0.0) / ref

    def bin_sums(self, ys, tau, pred_s: float) -> list:
        """Per phase bin (of the stride-time phase tau / pred_s, ``phase_bin``): count, sum s_hat^2,
        sum s_hat tau, sum tau^2, each summed in time order (``np.bincount``), as the streaming twin does."""
        nb = self.thigh_history_bins
        ph = tau * (1.0 / pred_s)
        b = np.where(ph > 0.0, np.minimum(np.floor(ph * nb), nb - 1), 0).astype(np.int64)
        cols = [np.bincount(b, weights=w, minlength=nb) for w in (ys * ys, ys * tau, tau * tau)]
        n = np.bincount(b, minlength=nb)
        return [[int(n[k]), float(cols[0][k]), float(cols[1][k]), float(cols[2][k])] for k in range(nb)]

    def stride_ratios(self, bin_sums, duration_s: float, row: int) -> list:
        """``stride_ratio`` per phase bin (``bin_sums``: each bin's sums; the bin's training error)."""
        refs = self.thigh_ref_bins_[row] if row < len(self.thigh_ref_bins_) else [math.nan] * len(bin_sums)
        out = []
        for sums, ref in zip(bin_sums, refs):
            n, s2, st, t2 = sums
            ref = float(ref)
            if n < MIN_RATIO_SAMPLES or not ref > 0 or not duration_s > 0:
                out.append(math.nan)
                continue
            e2 = (s2 - 2.0 * st / duration_s + t2 / (duration_s * duration_s)) / n
            out.append(max(e2, 0.0) / ref)
        return out

    def history_segments(self, t, y, starts, mode_labels, rows):
        """Per segment: the predicted stride duration, the stride-time noise slope and the thigh
        reliability factor (``predicted_durations``' loop; history and factor read after each
        prediction, as the streaming twin has them)."""
        from ..trials.recording import stream_breaks

        history = self.history()
        nb = self.thigh_history_bins
        rel = ThighReliability(self.thigh_history_prior_strides, self.n_strides, nb)
        labels = None if mode_labels is None else np.asarray(mode_labels, dtype=object)
        brk = stream_breaks(t, self.max_gap_s)
        pred, slope = np.empty(len(starts)), np.empty(len(starts))
        factor = np.ones(len(starts)) if nb == 1 else np.ones((len(starts), nb))
        prev = None
        for j, a in enumerate(starts):
            mode = None if labels is None else labels[a]
            if brk[a]:
                history.clear()
                rel.clear()
            elif prev is not None:
                if history.push(t[a] - prev[0], prev[1], prev[2]) and rel.on:
                    a0 = starts[j - 1]
                    ys = y[a0:a]
                    ok = ys == ys
                    ys, tau = ys[ok], t[a0:a][ok] - t[a0]
                    if nb == 1:
                        rel.push(self.stride_ratio((int(ok.sum()), float(np.dot(ys, ys)), float(np.dot(ys, tau)),
                                                    float(np.dot(tau, tau))), t[a] - prev[0], int(prev[3])))
                    else:
                        rel.push(self.stride_ratios(self.bin_sums(ys, tau, prev[2]), t[a] - prev[0], int(prev[3])))
            pred[j] = history.predict(mode)
            slope[j] = self.segment_slope(int(rows[j]), history)
            factor[j] = rel.factor()
            prev = None if brk[a] else (t[a], mode, pred[j], rows[j])
        return pred, slope, factor

    # batch --------------------------------------------------------------------
    def smooth(self, time_s, s_hat, reset_idx, mode_labels=None, reset_lag_s=None, reset_since_max_s=None) -> SmoothResult:
        t = np.ascontiguousarray(time_s, dtype=float)
        y = np.ascontiguousarray(s_hat, dtype=float)
        n = len(y)
        starts = starts_with_breaks(t, reset_idx, self.max_gap_s)
        rows = np.array([self.noise_row(None if mode_labels is None else mode_labels[i]) for i in starts], dtype=np.int64)
        table, rtable, slopes = self.thigh_sigma_, self.rate_sigma_, np.ascontiguousarray(self.time_slope_, dtype=float)
        if self.history_cv_prior_strides > 0 or self.thigh_history_prior_strides > 0:
            # noise from the walker's own strides: each segment its own row of the tables
            pred, slopes, factors = self.history_segments(t, y, starts, self._labels(mode_labels), rows)
            table = np.ascontiguousarray(self.thigh_rows(rows, factors))
            rtable = np.ascontiguousarray(rtable[rows])
            rows = np.arange(len(starts), dtype=np.int64)
        else:
            pred = predicted_durations(t, starts, self._labels(mode_labels), self.history(), self.max_gap_s)[1]
        s_out = np.empty(n)
        rate_out = np.empty(n)
        mid_cross, mid_phase, mid_var = self.mid_anchor_segments(starts, mode_labels, reset_since_max_s, t, y, pred)
        adaptive_loop(t, y, starts.astype(np.int64), pred.astype(float), rows, table, rtable, slopes, self.sigma_time0,
                      self.p0_phase**2, self.p0_rate**2, self.sigma_b**2, self.gate, self.rate_gate, self.max_phase,
                      self.monotone, s_out, rate_out,
                      AdaptiveKalmanSmoother.segment_lags(self, starts, reset_lag_s, reset_since_max_s, mode_labels, pred, t),
                      self.wrap, mid_cross, mid_phase, self.mid_stride_anchor_gain, self.mid_stride_anchor_gate, mid_var)
        return SmoothResult(s_tilde=s_out, rate_per_s=rate_out)

    def online(self, mode=None) -> "OnlineFusedKalman":
        return OnlineFusedKalman(self, mode)


class OnlineFusedKalman(OnlineAdaptiveKalman):
    """Streaming twin of ``FusedKalmanSmoother.smooth``: O(1) per sample. The recursion is the
    adaptive smoother's; the stride-time noise and the rate noise come from the learned tables."""

    def __init__(self, smoother: FusedKalmanSmoother, mode=None):
        self.sm = smoother
        self.q = smoother.sigma_b**2
        self.table, self.rtable = smoother.thigh_sigma_, smoother.rate_sigma_
        self.g_last = self.table.shape[1] - 1
        self.row = smoother.noise_row(mode)
        self.clock = OnlineStrideClock(smoother.history(), smoother.max_gap_s, smoother._labels(mode))
        self.max_label = MaxLabel(mode)
        self.by_label = smoother.model_by != "global"
        self.time_sd0, self.time_sd_slope = float(smoother.sigma_time0), float(smoother.time_slope_[self.row])
        self.n_bins = smoother.thigh_history_bins
        self.rel = ThighReliability(smoother.thigh_history_prior_strides, smoother.n_strides, self.n_bins)
        if self.rel.on:
            self.table = smoother.thigh_sigma_.copy()  # the running row rescaled at every restart
        self.sums = [0, 0.0, 0.0, 0.0]
        self.bin_sums = [[0, 0.0, 0.0, 0.0] for _ in range(self.n_bins)]
        self._prev = (math.nan, math.nan, False, self.row)
        self.thigh_rows, self.rate_rows = smoother.thigh_sigma_.tolist(), self.rtable.tolist()  # converted once
        self.rate_var_rows = [[v * v for v in row] for row in self.rate_rows]
        self.set_noise_rows()
        self.init_mid_anchor()

    def set_noise_rows(self) -> None:
        # the thigh row is rescaled at each restart when the walker's thigh error counts; else fixed per mode
        self.thigh_sd = self.table[self.row].tolist() if self.rel.on else self.thigh_rows[self.row]
        self.rate_sd, self.rate_var = self.rate_rows[self.row], self.rate_var_rows[self.row]

    def update(self, t_s: float, s_hat: float, heel_strike: bool = False, mode=None, lag_s: float = 0.0,
               since_max_s: float = math.nan) -> tuple[float, float]:
        if not self.rel.on:
            return super().update(t_s, s_hat, heel_strike, mode, lag_s, since_max_s)
        c = self.clock
        self._prev = (c.t_start, c.pred_s, c.from_heel_strike, self.row)  # the running stride, for restart
        out = super().update(t_s, s_hat, heel_strike, mode, lag_s, since_max_s)
        if s_hat == s_hat:
            tau = t_s - c.t_start
            nb = self.n_bins
            if nb > 1:  # phase_bin of the stride-time phase, inline
                ph = tau * (1.0 / c.pred_s)
                b = int(ph * nb) if ph > 0.0 else 0
                sums = self.bin_sums[b if b < nb else nb - 1]
            else:
                sums = self.sums
            sums[0] += 1
            sums[1] += s_hat * s_hat
            sums[2] += s_hat * tau
            sums[3] += tau * tau
        return out

    def restart(self, t_s: float, lag_s: float = 0.0) -> None:
        super().restart(t_s, lag_s)
        self.time_sd_slope = self.sm.segment_slope(self.row, self.clock.history)
        if self.rel.on:
            t0, pred, from_hs, row = self._prev
            hist = self.clock.history
            if not self.clock.from_heel_strike:  # a recording break: the history was cleared
                self.rel.clear()
            elif from_hs:
                dur = t_s - t0
                if hist.accepts(dur, pred):  # the stride the history accepted
                    if self.n_bins > 1:
                        self.rel.push(self.sm.stride_ratios(self.bin_sums, dur, row))
                    else:
                        self.rel.push(self.sm.stride_ratio(self.sums, dur, row))
            self.sums = [0, 0.0, 0.0, 0.0]
            self.bin_sums = [[0, 0.0, 0.0, 0.0] for _ in range(self.n_bins)]
            self.table[self.row] = self.sm.thigh_rows(np.array([self.row]), [self.rel.factor()])[0]
