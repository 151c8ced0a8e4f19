"""`estimator=atan2_int` (phi & int phi) and `estimator=atan2_dot` (phi & dphi/dt): the paper's baselines.

Paper Sec. III-B (equations from the works it cites), parameters per mode from the mean thigh
profile Phi:

    atan2_int:  theta = atan2((I + Gamma) z, phi + gamma),    I = int (phi - c) dt
                z = |Phi_max - Phi_min| / |I_max - I_min|,
                gamma = -(Phi_max + Phi_min) / 2,  Gamma = -(I_max + I_min) / 2
    atan2_dot:  theta = atan2((D + Lambda) k, phi + lambda),  D = dphi/dt
                k = |Phi_max - Phi_min| / |D_max - D_min|,
                lambda = -(Phi_max + Phi_min) / 2,  Lambda = -(D_max + D_min) / 2
    s_hat = direction (theta - theta_hs) / 2 pi,  continuous within the cycle

What the paper leaves open follows the authors' code (github.com/cxxacxx/MPV_modified,
``Utils/Algo.py``):

* integrand phi - c, c the cycle mean of Phi: ``calc_angle_integration(offset_type=
  'gait_mean')`` and ``calc_phase_based_on_q_int_q`` subtract the mean thigh angle before
  integrating (``integral_center=mean``, the default). ``integral_center=none`` integrates
  the raw angle, which is *not* the authors' procedure: with a thigh level whose cycle mean
  is not 0 the integral drifts by c T per cycle and the portrait does not close.
* integral: left-rectangle sum from 0 at heel strike, I_i = I_(i-1) + (phi_(i-1) - c) dt_i
  (``calc_angle_integration_vec``, the loop of ``calc_phase_based_on_q_int_q``).
* derivative: backward difference (phi_i - phi_(i-1)) / dt_i (``calc_limit_cycle``,
  ``calc_phase_based_on_q_dq``). The authors negate it so the portrait turns counter-clockwise;
  gaitexp keeps its sign and stores the turning direction of the mean profile
  (``direction`` = +1/-1), which gives the same phase.
* c, max and min from Phi on s in [0, 1), i.e. the first 100 of the 101 profile samples
  (``thigh_angle_vec[0:100]`` in ``calc_phase_based_on_q_int_q`` / ``_q_dq``); D's extremes
  over the backward differences inside those samples.
* anchor: theta_hs is the angle at the cycle's heel-strike sample (``calc_phase_variable``:
  ``gait_phase - gait_phase[:, [0]]``), so s_hat = 0 at heel strike; each later sample takes
  the 2 pi branch nearest to the previous one (``correct_measurement``, the loops of
  ``calc_phase_based_on_q_*``); s_hat is clipped into [0, max_phase] (their clip to [0, 100]).

Where gaitexp deliberately differs (it must stay causal and streamable, sample by sample):

* c, max and min: the authors' offline evaluation (``calc_angle_integration`` +
  ``calc_phase_variable``) takes them from each test cycle itself, known only once the cycle
  has ended. gaitexp takes them once, at fit time, from the mode's training mean profile Phi,
  as the authors' real-time functions ``calc_phase_based_on_q_*`` do with the profile they
  are given (the test's own stride never enters them).
* heel strike: those real-time functions reset at the sample within 0.01 deg of the
  recording's thigh maximum (needs the whole recording) and leave theta_hs out (the phase
  jumps from 0 at heel strike to theta / 2 pi on the next sample). gaitexp resets at the
  heel strikes it is given and anchors as ``calc_phase_variable`` does.
* time: the authors step the integral by 0.01 and difference per sample (seconds at their
  100 Hz, phase percent on a profile); gaitexp integrates and differentiates over time, on
  the stream and on the profile (t = s T, T the mode's mean stride duration), so the
  estimate does not depend on the sampling rate. At 100 Hz with T = 1 s the two coincide
  (tests/test_atan2_authors_procedure.py checks this to rounding).
* derivative filter: the difference is low-passed by a causal first-order filter
  (``cutoff_hz``; ``estimator.cutoff_hz=inf`` is the authors' raw difference), continuous
  across heel strikes and restarted only where the recording breaks. The profile's D is
  not filtered.
* NaN samples are bridged by holding the last finite angle. ``anchor=profile`` replaces
  theta_hs by the mean profile's angle at s = 0 (``theta0``); it is also the fallback when a
  cycle's first angle is not finite.

Without ``unwrap``, s_hat = (direction (theta - theta_hs) / 2 pi) mod 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..trials.cycle_blocks import cycle_blocks
from ..trials.profiles import ModeProfile
from ..schemas import stage
from .base import EstimateResult, PhaseEstimator
from .time_based import starts_with_breaks, stream_breaks

TWO_PI = 2.0 * math.pi
PARTNERS = ("integral", "derivative")
#: integrand of atan2_int: the angle minus the profile's cycle mean (authors' code) or the raw angle
CENTERS = ("mean", "none")
#: angle at s_hat = 0: the cycle's own heel-strike sample (authors' code) or the mean profile's
ANCHORS = ("heel_strike", "profile")


@dataclass(frozen=True)
class Atan2Model:
    """Fitted per-mode parameters: theta = atan2(scale (partner + partner_offset), phi + phi_offset)."""

    scale: float  # z or k
    phi_offset_deg: float  # gamma or lambda
    partner_offset: float  # Gamma (deg s) or Lambda (deg/s)
    theta0: float  # angle of the mean profile at s = 0 (rad)
    direction: float  # +1 counter-clockwise portrait, -1 clockwise
    mean_duration_s: float
    integrand_offset_deg: float = 0.0  # -c, added to phi inside the integral (integral_center=mean)


def wrap_pi(x):
    """Angle wrapped into [-pi, pi)."""
    return (x + math.pi) % TWO_PI - math.pi


def wrap_pi_scalar(x: float) -> float:
    return (x + math.pi) % TWO_PI - math.pi


def lowpass_alpha(dt_s, cutoff_hz: float):
    """Smoothing factor of the causal first-order low-pass y += alpha (x - y)."""
    tau = 1.0 / (TWO_PI * cutoff_hz)
    return dt_s / (tau + dt_s)


def linear_recursion(a: np.ndarray, b: np.ndarray, chunk: int = 256) -> np.ndarray:
    """v[i] = a[i] v[i-1] + b[i] (v[-1] = 0), vectorised over chunks then a carry pass."""
    n = len(a)
    if n == 0:
        return np.zeros(0)
    nb = -(-n // chunk)
    A = np.ones(nb * chunk)
    B = np.zeros(nb * chunk)
    A[:n], B[:n] = a, b
    A, B = A.reshape(nb, chunk), B.reshape(nb, chunk)
    v = np.empty_like(B)
    P = np.empty_like(A)
    v[:, 0], P[:, 0] = B[:, 0], A[:, 0]
    for j in range(1, chunk):
        v[:, j] = A[:, j] * v[:, j - 1] + B[:, j]
        P[:, j] = A[:, j] * P[:, j - 1]
    carry = np.zeros(nb)
    c = 0.0
    for i in range(1, nb):
        c = v[i - 1, -1] + P[i - 1, -1] * c
        carry[i] = c
    return (v + P * carry[:, None]).ravel()[:n]


def filtered_derivative(time_s, thigh_deg, cutoff_hz: float, max_gap_s: float) -> np.ndarray:
    """Causal low-passed finite difference (deg/s); 0 at a recording's first finite sample, held over NaN."""
    t = np.asarray(time_s, dtype=float)
    phi = np.asarray(thigh_deg, dtype=float)
    n = len(phi)
    brk = stream_breaks(t, max_gap_s)
    rec = np.cumsum(brk)
    ok = np.isfinite(phi)
    idx = np.where(ok, np.arange(n), -1)
    last = np.maximum.accumulate(idx)  # last finite sample at or before i
    prev = np.full(n, -1)
    prev[1:] = last[:-1]
    has_prev = ok & (prev >= 0)
    has_prev[has_prev] &= rec[prev[has_prev]] == rec[has_prev]
    p = np.where(has_prev, prev, 0)
    dt = np.where(has_prev, t - t[p], 1.0)
    d = np.where(has_prev, (phi - phi[p]) / dt, 0.0)
    alpha = lowpass_alpha(dt, cutoff_hz)
    a = np.where(has_prev, 1.0 - alpha, np.where(ok, 0.0, 1.0))
    b = np.where(has_prev, alpha * d, 0.0)
    a[brk & ~ok] = 0.0  # a break always restarts the filter
    return linear_recursion(a, b)


def hold_last_finite(time_s, thigh_deg, max_gap_s: float) -> np.ndarray:
    """Thigh angle with NaN samples replaced by the last finite one of the same recording."""
    phi = np.asarray(thigh_deg, dtype=float)
    n = len(phi)
    rec = np.cumsum(stream_breaks(time_s, max_gap_s))
    last = np.maximum.accumulate(np.where(np.isfinite(phi), np.arange(n), -1))
    valid = last >= 0
    valid[valid] &= rec[last[valid]] == rec[valid]
    return np.where(valid, phi[np.maximum(last, 0)], np.nan)


@stage("estimator", "atan2_dot", preset={"partner": "derivative"})  # phi & filtered phi-dot
@stage("estimator", "atan2_int")
class Atan2Estimator(PhaseEstimator):
    """Phase-portrait estimator; ``partner`` picks the integral or the derivative of the thigh angle."""

    name = "atan2"

    def __init__(self, partner: str = "integral", cutoff_hz: float = 10.0, unwrap: bool = True,
                 max_phase: float = 0.999, max_gap_s: float = 0.5, integral_center: str = "mean",
                 anchor: str = "heel_strike", model_by: str = "mode"):
        super().__init__(model_by=model_by)
        if partner not in PARTNERS:
            raise ValueError(f"estimator.partner={partner!r}: expected one of {PARTNERS}")
        if integral_center not in CENTERS:
            raise ValueError(f"estimator.integral_center={integral_center!r}: expected one of {CENTERS}")
        if anchor not in ANCHORS:
            raise ValueError(f"estimator.anchor={anchor!r}: expected one of {ANCHORS}")
        self.integral_center = integral_center
        self.anchor = anchor
        self.partner = partner
        self.cutoff_hz = cutoff_hz
        self.unwrap = unwrap
        self.max_phase = max_phase
        self.max_gap_s = max_gap_s

    # fit ------------------------------------------------------------------------
    def integrand_offset(self, phi_cycle: np.ndarray) -> float:
        """-c, the cycle mean of the profile on s in [0, 1), for integral_center=mean; else 0."""
        if self.partner == "integral" and self.integral_center == "mean":
            return -float(np.mean(phi_cycle))
        return 0.0

    def portrait_profile(self, profile: ModeProfile):
        """(phi, partner, partner samples for the extremes) of the mean profile on s in [0, 1)."""
        phi_all = profile.mean("thigh_deg")
        t_all = profile.phase * profile.mean_duration_s
        cyc = profile.phase < 1.0
        phi, t = phi_all[cyc], t_all[cyc]
        if self.partner == "integral":
            f = phi + self.integrand_offset(phi)
            q = np.concatenate([[0.0], np.cumsum(f[:-1] * np.diff(t))])  # left rectangles
            return phi, q, q
        q = np.empty(len(phi))
        q[1:] = np.diff(phi) / np.diff(t)  # backward differences inside the cycle
        # at s = 0 the closing difference, from the last sample before s = 1 to s = 1 (= s = 0)
        end_deg, end_s = (phi_all[-1], t_all[-1]) if not cyc[-1] else (phi[0], profile.mean_duration_s)
        q[0] = (end_deg - phi[-1]) / (end_s - t[-1])
        return phi, q, q[1:]

    def fit_mode(self, profile: ModeProfile) -> Atan2Model:
        phi, q, q_ext = self.portrait_profile(profile)
        scale = abs(phi.max() - phi.min()) / max(abs(q_ext.max() - q_ext.min()), 1e-12)
        off_phi = -(phi.max() + phi.min()) / 2.0
        off_q = -(q_ext.max() + q_ext.min()) / 2.0
        theta = np.arctan2(scale * (q + off_q), phi + off_phi)
        net = float(np.sum(wrap_pi(np.diff(theta))))
        return Atan2Model(scale=float(scale), phi_offset_deg=float(off_phi), partner_offset=float(off_q),
                          theta0=float(theta[0]), direction=1.0 if net >= 0 else -1.0,
                          mean_duration_s=profile.mean_duration_s,
                          integrand_offset_deg=self.integrand_offset(phi))

    # batch ------------------------------------------------------------------------
    def partner_signal(self, t, phi, ff, starts, offset) -> np.ndarray:
        n = len(phi)
        if self.partner == "derivative":
            return filtered_derivative(t, phi, self.cutoff_hz, self.max_gap_s)
        # left-rectangle increments of the held thigh angle, summed within each cycle
        inc = np.zeros(n)
        inc[1:] = (ff[:-1] + offset[1:]) * np.diff(t)
        inc[~np.isfinite(inc)] = 0.0
        out = np.empty(n)
        for block in cycle_blocks(n, starts):
            g = block.gather(inc, fill=0.0)
            g[:, 0] = 0.0  # reset at heel strike
            block.scatter(out, np.cumsum(g, axis=1))
        return out

    def estimate(self, time_s, thigh_deg, reset_idx, mode_labels=None) -> EstimateResult:
        t = np.asarray(time_s, dtype=float)
        phi = np.asarray(thigh_deg, dtype=float)
        n = len(phi)
        starts = starts_with_breaks(t, reset_idx, self.max_gap_s)
        keys = self.segment_models(mode_labels, starts)
        models = [self.models_[k] for k in keys]
        seg = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, n)))
        par = np.array([[m.scale, m.phi_offset_deg, m.partner_offset, m.theta0, m.direction,
                         m.integrand_offset_deg] for m in models])[seg]
        ff = hold_last_finite(t, phi, self.max_gap_s)  # hold the angle over NaN samples
        q = self.partner_signal(t, phi, ff, starts, par[:, 5])
        theta = np.arctan2(par[:, 0] * (q + par[:, 2]), ff + par[:, 1])
        anchor = par[:, 3]
        if self.anchor == "heel_strike":
            th_hs = theta[starts]
            anchor = np.where(np.isfinite(th_hs), th_hs, anchor[starts])[seg]
        u_rel = par[:, 4] * (theta - anchor)
        if self.unwrap:
            inc = np.zeros(n)
            inc[1:] = wrap_pi(par[1:, 4] * (theta[1:] - theta[:-1]))
            inc[starts] = wrap_pi(u_rel[starts])
            inc[~np.isfinite(inc)] = 0.0
            u = np.empty(n)
            for block in cycle_blocks(n, starts):
                block.scatter(u, np.cumsum(block.gather(inc, fill=0.0), axis=1))
            s = np.clip(u / TWO_PI, 0.0, self.max_phase)
        else:
            s = (u_rel / TWO_PI) % 1.0
        s[~np.isfinite(phi)] = np.nan
        return EstimateResult(s_hat=s, extra={"partner": q, "segment_models": keys})

    def online(self, mode=None) -> "OnlineAtan2":
        return OnlineAtan2(self, mode)


class OnlineAtan2:
    """Streaming twin of ``Atan2Estimator.estimate``: O(1) per sample."""

    def __init__(self, estimator: Atan2Estimator, mode=None):
        self.est = estimator
        self.mode = mode
        self.model = estimator.model_for(mode)
        self.prev_t = math.nan
        self.last_phi, self.last_t = math.nan, math.nan  # last finite sample of this recording
        self.v = 0.0
        self.q_int = 0.0
        self.theta_prev = math.nan
        self.theta_anchor = math.nan
        self.u = 0.0

    def update(self, t_s: float, thigh_deg: float, heel_strike: bool = False, mode=None) -> tuple[float, int]:
        """Feed one sample; returns (s_hat, stage) with stage always 0."""
        est = self.est
        x = float(thigh_deg)
        ok = x == x
        brk = not (self.prev_t == self.prev_t) or t_s <= self.prev_t or t_s - self.prev_t > est.max_gap_s
        new_seg = brk or heel_strike
        prev_t = self.prev_t
        self.prev_t = t_s
        if mode is not None:
            self.mode = mode
        if new_seg:
            self.model = est.model_for(self.mode)
        if brk:
            self.last_phi, self.last_t = math.nan, math.nan
        # partner signal
        if est.partner == "derivative":
            if ok and self.last_t == self.last_t:
                dt = t_s - self.last_t
                alpha = lowpass_alpha(dt, est.cutoff_hz)
                self.v = (1.0 - alpha) * self.v + alpha * ((x - self.last_phi) / dt)
            elif ok or brk:
                self.v = 0.0
            q = self.v
        else:
            if new_seg:
                self.q_int = 0.0
            elif self.last_phi == self.last_phi:  # left rectangle: the previous (held) angle
                self.q_int += (self.last_phi + self.model.integrand_offset_deg) * (t_s - prev_t)
            q = self.q_int
        if ok:
            self.last_phi, self.last_t = x, t_s
        ff = self.last_phi
        m = self.model
        theta = math.atan2(m.scale * (q + m.partner_offset), ff + m.phi_offset_deg)
        if new_seg:
            self.theta_anchor = theta if est.anchor == "heel_strike" and theta == theta else m.theta0
        u_rel = m.direction * (theta - self.theta_anchor)
        if est.unwrap:
            if new_seg:
                inc = wrap_pi_scalar(u_rel)
            else:
                inc = wrap_pi_scalar(m.direction * (theta - self.theta_prev))
            if inc == inc:
                self.u = (0.0 if new_seg else self.u) + inc
            elif new_seg:
                self.u = 0.0
            s = min(max(self.u / TWO_PI, 0.0), est.max_phase)
        else:
            s = (u_rel / TWO_PI) % 1.0
        self.theta_prev = theta
        return (s if ok else math.nan), 0
