"""`smoother=kalman`: the paper's 2-state Kalman smoother (Sec. II-B), reset at each heel strike.

State x = [s_tilde, rate]; A = [[1, dt], [0, 1]]; C = I; measurements y = [s_hat,
d s_hat / dt] (finite difference inside the cycle; the first sample of a cycle has no
rate measurement). Q = diag(0, sigma_b^2 dt) (sigma_b in 1/s per sqrt(s), so the setting
carries across sampling rates), R = diag(sigma_d1^2, sigma_d2^2). At every detected heel
strike the state restarts at [0, rate0] with covariance diag(p0_phase^2, p0_rate^2), rate0 =
1 / mean training stride time of the cycle's mode (the paper's re-initialisation; the
adaptive smoother replaces rate0 by a moving average of the previous strides).

Defaults (sigma_b 0.15, sigma_d1 2.0, sigma_d2 7.0; the first version had 0.5 / 0.05 / 2.0)
were tuned subject-wise for a fair baseline: coordinate descent on the pooled s_tilde RMSE
of AB01-AB03 of ../shared/data/real (in-sample, piecewise_sigmoid), checked on AB04-AB06
+ xsens (docs/results/estimators_by_smoother.md). The tuned filter barely trusts the phase measurement
and lives on the rate measurement (the finite difference of s_hat).

``kf_predict`` / ``kf_update`` are plain float arithmetic: the streaming path calls them per
sample, the batch path runs them compiled over a whole trial (``kalman_kernel``), the very
same maths.
"""
from __future__ import annotations

import math

import numpy as np

from ..batch import segment_starts
from ..recording import per_label, segment_labels
from ..schemas import stage
from .base import RESET_ANCHORS, PhaseSmoother, SmoothResult


def kf_predict(x0, x1, p00, p01, p11, dt, q):
    return x0 + dt * x1, x1, p00 + 2.0 * dt * p01 + dt * dt * p11, p01 + dt * p11, p11 + q * dt


def kf_update(x0, x1, p00, p01, p11, y0, y1, r0, r1):
    s00, s01, s11 = p00 + r0, p01, p11 + r1
    inv_det = 1.0 / (s00 * s11 - s01 * s01)  # one division, four products: shorter chain
    k00 = (p00 * s11 - p01 * s01) * inv_det
    k01 = (p01 * s00 - p00 * s01) * inv_det
    k10 = (p01 * s11 - p11 * s01) * inv_det
    k11 = (p11 * s00 - p01 * s01) * inv_det
    e0, e1 = y0 - x0, y1 - x1
    return (
        x0 + k00 * e0 + k01 * e1,
        x1 + k10 * e0 + k11 * e1,
        (1.0 - k00) * p00 - k01 * p01,
        (1.0 - k00) * p01 - k01 * p11,
        (1.0 - k11) * p11 - k10 * p01,
    )


def wrap_phase(x0):
    """Output of a smoother that keeps integrating past s = 1 until the next heel strike: the
    state modulo 1 (1.03 -> 0.03: a late heel strike does not hold the phase at 1 while the
    true one has restarted; -0.02 -> 0.98: a heel strike reported before it is estimated to
    have happened leaves the phase at the end of the cycle until then)."""
    return x0 - math.floor(x0)


#: variance standing in for "no rate measurement" on the first sample of a cycle
NO_RATE_VAR = 1e12


@stage("smoother", "kalman")
class KalmanSmoother(PhaseSmoother):
    name = "kalman"
    segment_local = True  # state [0, prior rate] and covariance restart at every reset

    def __init__(
        self,
        sigma_b: float = 0.15,
        sigma_d1: float = 2.0,
        sigma_d2: float = 7.0,
        p0_phase: float = 0.02,
        p0_rate: float = 0.2,
        model_by: str = "mode",
        wrap: bool = False,
        reset_lag: bool = False,
        reset_anchor: str = "trigger",
    ):
        super().__init__(model_by=model_by)
        self.sigma_b = sigma_b
        self.sigma_d1 = sigma_d1
        self.sigma_d2 = sigma_d2
        self.p0_phase = p0_phase
        self.p0_rate = p0_rate
        self.wrap = bool(wrap)  # keep integrating past s = 1 until the next heel strike (output wrapped)
        self.reset_lag = bool(reset_lag)  # restart at the trigger's latency x restart rate, not at 0
        if reset_anchor not in RESET_ANCHORS:
            raise ValueError(f"smoother.reset_anchor={reset_anchor!r}: use one of {RESET_ANCHORS}")
        self.reset_anchor = reset_anchor  # thigh_max: the lag from the thigh maximum and the mode's time to heel strike

    # the restart rate of every cycle; the adaptive smoother overrides this
    def initial_rates(self, time_s: np.ndarray, starts: np.ndarray, mode_labels) -> np.ndarray:
        return per_label(segment_labels(mode_labels, starts), len(starts), self.prior_rate, dtype=float)

    def smooth(self, time_s, s_hat, reset_idx, mode_labels=None, reset_lag_s=None, reset_since_max_s=None) -> SmoothResult:
        """One compiled pass over the samples (``kalman_kernel.kalman_loop``), the streaming twin's arithmetic.

        ``reset_lag_s``, ``reset_since_max_s`` (per sample, read at the resets; with
        ``reset_lag``): the trigger's latency and time since the thigh maximum of each heel
        strike, the cycle restarts at ``restart_lag x restart rate``."""
        from .kalman_kernel import kalman_loop

        t = np.ascontiguousarray(time_s, dtype=float)
        y = np.ascontiguousarray(s_hat, dtype=float)
        n = len(y)
        starts = segment_starts(n, reset_idx)
        rate0 = np.asarray(self.initial_rates(t, starts, mode_labels), dtype=float)
        phase0 = None
        if self.reset_lag and reset_lag_s is not None and len(starts):
            labels = None if mode_labels is None else np.asarray(mode_labels, dtype=object)
            phase0 = np.ascontiguousarray(self.restart_lags(starts, reset_lag_s, reset_since_max_s, labels, 1.0 / rate0)
                                          * rate0)
        s_out, rate_out = np.empty(n), np.empty(n)
        kalman_loop(t, y, starts, rate0, self.p0_phase**2, self.p0_rate**2, self.sigma_b**2, self.sigma_d1**2,
                    self.sigma_d2**2, s_out, rate_out, phase0, self.wrap)
        return SmoothResult(s_tilde=s_out, rate_per_s=rate_out)

    def online(self, mode=None) -> "OnlineKalman":
        return OnlineKalman(self, mode)


class OnlineKalman:
    """Streaming twin of ``KalmanSmoother.smooth``: O(1) per sample."""

    def __init__(self, smoother: KalmanSmoother, mode=None):
        self.sm = smoother
        self.mode = mode
        self.q, self.r0, self.r1 = smoother.sigma_b**2, smoother.sigma_d1**2, smoother.sigma_d2**2
        self.started = False

    def restart_rate(self, t_s: float, mode) -> float:
        return self.sm.prior_rate(mode)

    def _reset(self, t_s: float, mode, lag_s: float = 0.0, since_max_s: float = math.nan) -> None:
        if mode is not None:
            self.mode = mode
        self.x1 = float(self.restart_rate(t_s, self.mode))
        self.x0 = self.sm.restart_lag(lag_s, since_max_s, self.mode, 1.0 / self.x1) * self.x1 if self.sm.reset_lag else 0.0

        self.p00, self.p01, self.p11 = self.sm.p0_phase**2, 0.0, self.sm.p0_rate**2
        self.prev_t, self.prev_y, self.prev_yt = t_s, math.nan, math.nan
        self.started = True

    def update(self, t_s: float, s_hat: float, heel_strike: bool = False, mode=None, lag_s: float = 0.0,
               since_max_s: float = math.nan) -> tuple[float, float]:
        """Feed one estimated phase (``lag_s``, ``since_max_s``: the trigger's latency and time since
        the thigh maximum at this heel strike); returns (s_tilde, rate_per_s)."""
        if heel_strike or not self.started:
            self._reset(t_s, mode, lag_s if heel_strike else 0.0, since_max_s if heel_strike else math.nan)
        else:
            dt = t_s - self.prev_t
            self.x0, self.x1, self.p00, self.p01, self.p11 = kf_predict(
                self.x0, self.x1, self.p00, self.p01, self.p11, dt, self.q
            )
        if s_hat == s_hat:  # finite measurement
            if self.prev_y == self.prev_y and t_s > self.prev_yt:  # a repeated stamp gives no rate
                y1, r1 = (s_hat - self.prev_y) / (t_s - self.prev_yt), self.r1
            else:
                y1, r1 = self.x1, NO_RATE_VAR
            self.x0, self.x1, self.p00, self.p01, self.p11 = kf_update(
                self.x0, self.x1, self.p00, self.p01, self.p11, s_hat, y1, self.r0, r1
            )
            self.prev_y, self.prev_yt = s_hat, t_s
        self.prev_t = t_s
        s = self.x0
        if self.sm.wrap:
            return wrap_phase(s), self.x1
        return (0.0 if s < 0.0 else 1.0 if s > 1.0 else s), self.x1
