"""`smoother=kalman_adaptive`: the paper's Kalman smoother with the fixes its Discussion asks for.

Same state [s_tilde, rate] and ``kf_predict``/``kf_update`` as ``smoother=kalman``, plus:

1. Rate seeding: at each heel strike the rate restarts at 1 / the predicted stride
   duration, a moving average of the previous strides (``StrideHistory``, shared with
   ``estimator=time_based``; training prior of the mode when there is no history), with
   initial uncertainty ``p0_rate`` (stride-to-stride spread, 1/s).
2. Stride-time fusion: a pseudo-measurement s_T = (t - t_hs) / T_pred with standard
   deviation ``sigma_t + sigma_t_per_phase * s_T`` (a stride-duration error grows the
   time-based error along the cycle). Two independent measurements of s are merged into
   one (inverse-variance weighting), so the 2x2 update of the paper stays unchanged.
2b. Phase-dependent thigh noise (``noise_model=profile``): from the training cycles of
   each mode, sigma_s(s) = std_cycles(phi)(s) / |dPhi/ds| (the phase error a thigh
   deviation causes where the mean profile has slope dPhi/ds), scaled by
   ``profile_noise_scale`` and clipped into [sigma_d1, sigma_d1_max]; it is looked up at
   the predicted phase, so near the thigh extrema (stage switches, flat slope) the thigh
   measurement counts little. ``noise_model=constant`` uses sigma_d1 everywhere.
3. Robust measurement noise: an innovation |s_hat - s_pred| larger than ``gate`` x sigma_d1
   (a stage mis-switch or a mutation at a stage change) inflates that sample's variance by
   (|e| / (gate sigma_d1)) (Huber weighting), so one jump cannot drag the state; the rate
   measurement (finite difference of s_hat, which spikes at such a jump) gets the same
   treatment with ``rate_gate`` x sigma_d2.
4. Monotone output: s_tilde is the running maximum of the clipped state within a cycle
   (``monotone``), in [0, ``max_phase``].

Batch (one compiled pass, ``kalman_kernel``) and streaming (``online``) run the same arithmetic.
"""
from __future__ import annotations

import math

import numpy as np

from ..estimators.base import GLOBAL
from ..estimators.time_based import OnlineStrideClock, StrideHistory
from ..trials.recording import per_label, segment_labels, segments_with_breaks
from ..schemas import stage
from .base import MaxLabel, SmoothResult
from .kalman import KalmanSmoother
from .kalman_filter import NO_RATE_VAR, kf_anchor_shift, kf_predict, kf_update, wrap_phase
from .mid_stride_anchor import WalkerAnchor

NOISE_MODELS = ("constant", "profile")


def merge_phase_measurements(y_hat, r_hat, y_t, r_t):
    """Inverse-variance merge of the thigh-based and the stride-time phase measurement."""
    w_hat, w_t = 1.0 / r_hat, 1.0 / r_t
    r = 1.0 / (w_hat + w_t)
    return (y_hat * w_hat + y_t * w_t) * r, r


def huber_var(r0, e, gate, sigma):
    """Measurement variance inflated by |e| / (gate sigma) beyond the gate (1 inside it)."""
    lim = gate * sigma
    if isinstance(e, np.ndarray):
        return r0 * np.maximum(1.0, np.abs(e) / lim)
    a = abs(e)
    return r0 * (a / lim if a > lim else 1.0)


@stage("smoother", "kalman_adaptive")
class AdaptiveKalmanSmoother(KalmanSmoother):
    name = "kalman_adaptive"
    segment_local = False  # its stride history spans the resets of a trial

    def __init__(
        self,
        sigma_b: float = 0.2,
        sigma_d1: float = 2.0,
        sigma_d2: float = 10.0,
        sigma_t: float = 1000.0,
        p0_phase: float = 0.02,
        p0_rate: float = 0.2,
        gate: float = 1e9,
        n_strides: int = 8,
        normalise_by_mode: bool = True,
        min_ratio: float = 0.6,
        max_ratio: float = 1.67,
        max_gap_s: float = 0.5,
        monotone: bool = True,
        max_phase: float = 0.999,
        sigma_t_per_phase: float = 0.0,
        noise_model: str = "constant",
        profile_noise_scale: float = 1.0,
        sigma_d1_max: float = 1.0,
        rate_gate: float = 1e9,
        model_by: str = "mode",
        wrap: bool = False,
        reset_lag: bool = False,
        reset_anchor: str = "trigger",
    ):
        super().__init__(sigma_b=sigma_b, sigma_d1=sigma_d1, sigma_d2=sigma_d2, p0_phase=p0_phase,
                         p0_rate=p0_rate, model_by=model_by, wrap=wrap, reset_lag=reset_lag, reset_anchor=reset_anchor)
        self.sigma_t = sigma_t
        self.gate = gate
        self.n_strides = n_strides
        self.normalise_by_mode = normalise_by_mode
        self.min_ratio = min_ratio
        self.max_ratio = max_ratio
        self.max_gap_s = max_gap_s
        self.monotone = monotone
        self.max_phase = max_phase
        self.sigma_t_per_phase = sigma_t_per_phase
        if noise_model not in NOISE_MODELS:
            raise ValueError(f"smoother.noise_model={noise_model!r}: expected one of {NOISE_MODELS}")
        self.noise_model = noise_model
        self.profile_noise_scale = profile_noise_scale
        self.sigma_d1_max = sigma_d1_max
        self.rate_gate = rate_gate
        self.noise_keys_: list[str] = []
        self.noise_table_ = np.zeros((0, 0))

    def fit(self, profiles) -> "AdaptiveKalmanSmoother":
        super().fit(profiles)
        keys, rows = [], []
        for key, prof in profiles.items():
            if not prof.n_cycles:
                continue
            keys.append(key)
            rows.append(self.noise_profile(prof))
        self.noise_keys_ = keys
        self.noise_table_ = np.vstack(rows) if rows else np.full((1, 2), self.sigma_d1)
        return self

    def noise_profile(self, prof) -> np.ndarray:
        """sigma of the thigh-based phase measurement on the profile's phase grid."""
        n = len(prof.phase)
        if self.noise_model == "constant" or not prof.has("thigh_deg"):
            return np.full(n, self.sigma_d1)
        mean = prof.mean("thigh_deg")
        spread = prof.std("thigh_deg") if prof.n_cycles > 1 else np.zeros(n)
        slope = np.abs(np.gradient(mean, prof.phase))
        with np.errstate(divide="ignore", invalid="ignore"):
            sig = self.profile_noise_scale * spread / slope
        sig = np.convolve(np.nan_to_num(sig, nan=self.sigma_d1_max, posinf=self.sigma_d1_max),
                          np.ones(5) / 5, mode="same")
        return np.clip(sig, self.sigma_d1, self.sigma_d1_max)

    def noise_row(self, label) -> int:
        if self.model_by == "global" or label not in self.noise_keys_:
            label = GLOBAL
        return self.noise_keys_.index(label) if label in self.noise_keys_ else 0

    def sigma_t_at(self, s_t):
        return self.sigma_t + self.sigma_t_per_phase * s_t

    # stride-time prior ----------------------------------------------------------
    def history(self) -> StrideHistory:
        priors = {k: 1.0 / r for k, r in self.prior_rate_per_s_.items()}
        return StrideHistory(priors, self.n_strides, self.normalise_by_mode and self.model_by == "mode",
                             self.min_ratio, self.max_ratio)

    def _labels(self, mode_labels):
        return None if self.model_by == "global" else mode_labels

    def predicted(self, time_s, starts, mode_labels):
        """Stride duration predicted at each segment start (compiled twin of ``predicted_durations``)."""
        t = np.asarray(time_s, dtype=float)
        starts, seg_break = segments_with_breaks(t, starts, self.max_gap_s)
        return self._predicted(t, starts, seg_break, segment_labels(self._labels(mode_labels), starts))

    def _predicted(self, t, starts, seg_break, seg_labels):
        from .kalman_kernel import stride_predictions

        hist = self.history()
        seg_prior = per_label(seg_labels, len(starts), hist.prior, dtype=float)
        return stride_predictions(t[starts], seg_break, seg_prior, hist.n_strides, bool(hist.normalise_by_mode),
                                  float(hist.min_ratio), float(hist.max_ratio))

    def mid_anchor_rows(self):
        """No mid-stride anchor here (``smoother=kalman_fused`` has one): None."""
        return None

    def initial_rates(self, time_s, starts, mode_labels) -> np.ndarray:
        return 1.0 / self.predicted(time_s, starts, mode_labels)

    # batch --------------------------------------------------------------------
    def smooth(self, time_s, s_hat, reset_idx, mode_labels=None, reset_lag_s=None, reset_since_max_s=None) -> SmoothResult:
        """One compiled pass over the samples (``kalman_kernel.adaptive_loop``), the streaming twin's arithmetic
        (``reset_lag_s``, ``reset_since_max_s``: as ``smoother=kalman``'s)."""
        from .kalman_kernel import adaptive_loop

        t = np.ascontiguousarray(time_s, dtype=float)
        y = np.ascontiguousarray(s_hat, dtype=float)
        n = len(y)
        starts, seg_break = segments_with_breaks(t, reset_idx, self.max_gap_s)
        seg_labels = segment_labels(mode_labels, starts)
        pred = np.asarray(self._predicted(t, starts, seg_break, None if self._labels(mode_labels) is None else seg_labels),
                          dtype=float)
        rows = per_label(seg_labels, len(starts), self.noise_row, dtype=np.int64)
        s_out, rate_out = np.empty(n), np.empty(n)
        table = np.ascontiguousarray(self.noise_table_, dtype=float)
        adaptive_loop(t, y, starts, pred, rows, table, np.full(table.shape, float(self.sigma_d2)),
                      np.full(table.shape[0], float(self.sigma_t_per_phase)), float(self.sigma_t),
                      self.p0_phase**2, self.p0_rate**2, self.sigma_b**2, self.gate, self.rate_gate,
                      self.max_phase, bool(self.monotone), s_out, rate_out,
                      self.segment_lags(starts, reset_lag_s, reset_since_max_s, mode_labels, pred, t), self.wrap)
        return SmoothResult(s_tilde=s_out, rate_per_s=rate_out)

    def segment_lags(self, starts, reset_lag_s, reset_since_max_s, mode_labels, pred_s, time_s=None):
        """``restart_lag`` per segment (None without ``reset_lag``): the stride clock starts that long before
        (``time_s``: with ``reset_anchor: thigh_max`` the label at the thigh maximum, :class:`MaxLabel`)."""
        if not self.reset_lag or reset_lag_s is None or not len(starts):
            return None
        labels = None if mode_labels is None else np.asarray(mode_labels, dtype=object)
        return np.ascontiguousarray(self.restart_lags(starts, reset_lag_s, reset_since_max_s, labels, pred_s, time_s))

    def online(self, mode=None) -> "OnlineAdaptiveKalman":
        return OnlineAdaptiveKalman(self, mode)


class OnlineAdaptiveKalman:
    """Streaming twin of ``AdaptiveKalmanSmoother.smooth``: O(1) per sample.

    The hot path reads its noise from per-segment Python lists (``thigh_sd``, ``rate_sd``,
    ``rate_var``: the noise-table row of the running segment's mode) and the stride-time
    noise as ``time_sd0 + time_sd_slope * s_T``: the same floats as the batch kernel, with no
    numpy indexing per sample."""

    def __init__(self, smoother: AdaptiveKalmanSmoother, mode=None):
        self.sm = smoother
        self.q, self.r1 = smoother.sigma_b**2, smoother.sigma_d2**2
        self.table = smoother.noise_table_
        self.g_last = self.table.shape[1] - 1
        self.row = smoother.noise_row(mode)
        self.clock = OnlineStrideClock(smoother.history(), smoother.max_gap_s, smoother._labels(mode))
        self.max_label = MaxLabel(mode)
        self.by_label = smoother.model_by != "global"
        self.time_sd0, self.time_sd_slope = float(smoother.sigma_t), float(smoother.sigma_t_per_phase)
        self.thigh_rows = self.table.tolist()  # every mode's row, converted once
        n = self.g_last + 1
        self.rate_sd, self.rate_var = [float(smoother.sigma_d2)] * n, [self.r1] * n  # the same in every row
        self.set_noise_rows()
        self.init_mid_anchor()

    def init_mid_anchor(self) -> None:
        """The mid-stride anchor's per-row phases (``mid_anchor_rows``; None: off), variances
        (``mid_anchor_var_rows``; None: the fixed gain), gain / gate and the walker's own anchor
        (``mid_stride_anchor.WalkerAnchor``)."""
        sm = self.sm
        self.mid_rows = sm.mid_anchor_rows()
        self.mid_var_rows = sm.mid_anchor_var_rows() if self.mid_rows is not None else None
        self.mid_gain = float(getattr(sm, "mid_stride_anchor_gain", 0.0))
        self.mid_gate = float(getattr(sm, "mid_stride_anchor_gate", 0.0))
        self.mid_every = bool(getattr(sm, "mid_stride_anchor_every_stride", False))
        self.mid_due, self.mid_cross, self.mid_phase, self.mid_var = False, math.nan, math.nan, math.nan
        prior = float(getattr(sm, "mid_stride_anchor_walker_prior_strides", 0.0))
        self.walker = WalkerAnchor(prior, sm.n_strides) if self.mid_rows is not None and prior > 0 else None
        self.cross_t, self.mid_train_phase = math.nan, math.nan  # the running stride's crossing time, training anchor

    def set_noise_rows(self) -> None:
        """The running segment's noise rows (after a restart changed ``row``)."""
        self.thigh_sd = self.thigh_rows[self.row]

    def restart(self, t_s: float, lag_s: float = 0.0) -> None:
        """Heel strike ``lag_s`` ago: phase lag / T, rate from the stride history (the paper re-used the training mean)."""
        self.t_hs = t_s - lag_s
        self.x0, self.x1 = lag_s / self.clock.pred_s, 1.0 / self.clock.pred_s
        self.p00, self.p01, self.p11 = self.sm.p0_phase**2, 0.0, self.sm.p0_rate**2
        self.prev_t, self.prev_y, self.prev_yt = t_s, math.nan, math.nan
        self.top = 0.0

    def update(self, t_s: float, s_hat: float, heel_strike: bool = False, mode=None, lag_s: float = 0.0,
               since_max_s: float = math.nan) -> tuple[float, float]:
        """Feed one estimated phase (``lag_s``, ``since_max_s``: as ``smoother=kalman``'s); returns (s_tilde, rate_per_s)."""
        sm = self.sm
        if mode is not None and mode != self.max_label.mode:
            self.max_label.step(t_s, mode)
        clock = self.clock
        walker = self.walker
        if walker is not None:  # the running stride, for the walker's anchor at a restart
            t0_prev, pred_prev, from_hs_prev = clock.t_start, clock.pred_s, clock.from_heel_strike
        if clock.step(t_s, heel_strike, mode if self.by_label else None):
            self.row = sm.noise_row(clock.seg_mode)
            if sm.reset_lag and heel_strike:
                label = (self.max_label.at(t_s, since_max_s) if sm.reset_anchor == "thigh_max" else mode) \
                    if mode is not None else clock.seg_mode
                lag = sm.restart_lag(lag_s, since_max_s, label, clock.pred_s)
            else:
                lag = 0.0
            self.max_label.restarted()
            self.restart(t_s, lag)
            self.set_noise_rows()
            if self.mid_rows is not None:  # the mid-stride anchor is due once in a stride (restarted from a thigh maximum)
                self.mid_cross, self.mid_phase = self.mid_rows[0][self.row], self.mid_rows[1][self.row]
                self.mid_var = self.mid_var_rows[self.row] if self.mid_var_rows is not None else math.nan
                if walker is not None:
                    if not clock.from_heel_strike:  # a recording break
                        walker.clear()
                    elif from_hs_prev:
                        dur, tc = t_s - t0_prev, self.cross_t
                        if tc == tc and clock.history.accepts(dur, pred_prev):
                            walker.push((tc - t0_prev) / dur - self.mid_train_phase)
                    self.mid_train_phase, self.cross_t = self.mid_phase, math.nan
                    self.mid_phase, self.mid_var = walker.anchor(self.mid_phase, self.mid_var)
                self.mid_due = self.mid_cross == self.mid_cross and (
                    self.mid_every or (sm.reset_lag and heel_strike and since_max_s == since_max_s))
            x0, x1, p00, p01, p11 = self.x0, self.x1, self.p00, self.p01, self.p11
        else:
            x0, x1, p00, p01, p11 = kf_predict(self.x0, self.x1, self.p00, self.p01, self.p11, t_s - self.prev_t, self.q)
            self.prev_t = t_s
        if walker is not None and s_hat > self.mid_cross and self.cross_t != self.cross_t:
            self.cross_t = t_s  # the stride's crossing, for the walker's anchor
        if self.mid_due and s_hat > self.mid_cross:  # past the thigh minimum: phase and clock corrected once
            self.mid_due = False
            applied, d, p00, p01, p11 = kf_anchor_shift(x0, p00, p01, p11, self.mid_phase, self.mid_var, self.mid_gain,
                                                        self.mid_gate)
            if applied:
                x0 = x0 + d
                self.t_hs = self.t_hs - d * clock.pred_s
                self.top = 0.0
        y_t = (t_s - self.t_hs) / clock.pred_s
        sdt = self.time_sd0 + self.time_sd_slope * y_t
        rt = sdt * sdt
        if s_hat == s_hat:
            xc = min(max(x0, 0.0), 1.0)
            gi = int(math.floor(xc * self.g_last + 0.5))
            sd1 = self.thigh_sd[gi]
            lim, e = sm.gate * sd1, abs(s_hat - x0)  # Huber weighting (huber_var)
            r0k = sd1 * sd1 * (e / lim if e > lim else 1.0)
            w_hat, w_t = 1.0 / r0k, 1.0 / rt  # inverse-variance merge (merge_phase_measurements)
            rs = 1.0 / (w_hat + w_t)
            ys = (s_hat * w_hat + y_t * w_t) * rs
            if self.prev_y == self.prev_y:
                y1 = (s_hat - self.prev_y) / (t_s - self.prev_yt)
                sd2 = self.rate_sd[gi]
                lim, e = sm.rate_gate * sd2, abs(y1 - x1)
                r1 = self.rate_var[gi] * (e / lim if e > lim else 1.0)
            else:
                y1, r1 = x1, NO_RATE_VAR
            self.prev_y, self.prev_yt = s_hat, t_s
        else:
            ys, rs = merge_phase_measurements(0.0, math.inf, y_t, rt)
            y1, r1 = x1, NO_RATE_VAR
        x0, x1, self.p00, self.p01, self.p11 = kf_update(x0, x1, p00, p01, p11, ys, y1, rs, r1)
        self.x0, self.x1 = x0, x1
        c = min(max(x0, 0.0), sm.max_phase)
        if sm.monotone:
            if c > self.top:
                self.top = c
            c = self.top
        if sm.wrap and (x0 < 0.0 or x0 >= 1.0):  # before the heel strike / past the end of the cycle
            c = wrap_phase(x0)
        return c, x1
