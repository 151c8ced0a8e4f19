"""`estimator=adaptive_oscillator`: a Ronsse (2011) / Righetti-style adaptive frequency oscillator pool.

Thigh angle theta in, phase out. With N oscillators (harmonics) and F = theta - theta_hat,

    theta_hat = a_0 + sum_i a_i sin(phi_i)
    dphi_i/dt = i omega + nu_phi (F / sum_i a_i) cos(phi_i)
    domega/dt = nu_omega (F / sum_i a_i) cos(phi_1)
    da_i/dt   = eta F sin(phi_i),      da_0/dt = eta F

integrated with explicit Euler at the sample times. The pool runs continuously over a
recording (heel strikes are not needed; it restarts only where the recording breaks,
see ``gaitexp.trials.recording``) from the initial state of the first segment's mode:
omega = 2 pi / T (mean training stride), a_i and the harmonic phases from the Fourier
series of the mean thigh profile.

Mapping to gait phase (0 = heel strike): ``fit`` runs the same pool on the mode's mean
profile repeated ``fit_cycles`` times and stores the circular mean of phi_1 at the heel
strikes of the last half (``offset``); it absorbs the pool's steady-state lag. The
estimate is u = (phi_1 - offset) / 2 pi; with ``unwrap`` (default) u is anchored per
cycle (first sample of the cycle taken in [-0.5, 0.5), then phi_1's own progress) and
clipped into [0, max_phase], else s_hat = u mod 1. Heel strikes only choose the offset
(mode) and the anchoring; they never reset the oscillator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..trials.profiles import ModeProfile
from ..schemas import stage
from .base import EstimateResult, PhaseEstimator
from ..trials.recording import is_break, stream_breaks
from .time_based import starts_with_breaks

TWO_PI = 2.0 * math.pi
MIN_AMPLITUDE_SUM = 1e-3


@dataclass(frozen=True)
class OscillatorModel:
    omega0: float  # rad/s
    a0: float  # deg
    amplitudes: tuple  # a_1..a_N (deg)
    phases0: tuple  # phi_i at heel strike of the mean profile (rad), harmonic i
    offset: float  # phi_1 at heel strike in steady state (rad, in [-pi, pi))
    mean_duration_s: float


def fourier_init(phi: np.ndarray, s: np.ndarray, n_harmonics: int):
    """a_0, a_i and phi_i(s=0) so that a_0 + sum a_i sin(2 pi i s + phi_i0) fits the profile."""
    x = phi[:-1] if np.isclose(s[-1], 1.0) else phi
    ss = s[: len(x)]
    a0 = float(np.mean(x))
    amps, ph = [], []
    for i in range(1, n_harmonics + 1):
        c = 2.0 * np.mean(x * np.cos(TWO_PI * i * ss))
        d = 2.0 * np.mean(x * np.sin(TWO_PI * i * ss))
        # c cos + d sin = A sin(. + psi), A = hypot, psi = atan2(c, d)
        amps.append(float(max(math.hypot(c, d), 1e-3)))
        ph.append(float(math.atan2(c, d)))
    return a0, tuple(amps), tuple(ph)


def oscillator_step(theta, dt, ph, om, a0, amps, nu_phi, nu_omega, eta, ok):
    """One Euler step of the pool; works on floats (streaming) and arrays (batch) alike.

    ``ph`` and ``amps`` are lists (one entry per harmonic); ``ok`` false -> no learning.
    """
    n = len(ph)
    est = a0
    asum = 0.0
    for i in range(n):
        est = est + amps[i] * _sin(ph[i])
        asum = asum + amps[i]
    f = _where(ok, theta - est, 0.0)
    g = f / _maximum(asum, MIN_AMPLITUDE_SUM)
    new_ph = [ph[i] + dt * ((i + 1) * om + nu_phi * g * _cos(ph[i])) for i in range(n)]
    new_om = om + dt * nu_omega * g * _cos(ph[0])
    new_amps = [amps[i] + dt * eta * f * _sin(ph[i]) for i in range(n)]
    new_a0 = a0 + dt * eta * f
    return new_ph, new_om, new_a0, new_amps


def run_pool(dt_s, theta_deg, rec_starts, models, est) -> tuple[np.ndarray, np.ndarray]:
    """(phi_1, omega) after every sample: the pool restarted at each ``rec_starts`` from its model (compiled)."""
    from .adaptive_oscillator_kernel import oscillator_pool

    n_h = est.n_harmonics
    phi1, omega = np.empty(len(theta_deg)), np.empty(len(theta_deg))
    oscillator_pool(
        np.asarray(dt_s, dtype=float), np.asarray(theta_deg, dtype=float), np.asarray(rec_starts, dtype=np.int64),
        np.array([m.phases0[:n_h] for m in models], dtype=float).reshape(-1, n_h),
        np.array([m.omega0 for m in models], dtype=float), np.array([m.a0 for m in models], dtype=float),
        np.array([m.amplitudes[:n_h] for m in models], dtype=float).reshape(-1, n_h),
        float(est.nu_phi), float(est.nu_omega), float(est.eta), MIN_AMPLITUDE_SUM, phi1, omega,
    )
    return phi1, omega


def _sin(x):
    return np.sin(x) if isinstance(x, np.ndarray) else math.sin(x)


def _cos(x):
    return np.cos(x) if isinstance(x, np.ndarray) else math.cos(x)


def _where(c, a, b):
    if isinstance(c, np.ndarray):
        return np.where(c, a, b)
    return a if c else b


def _maximum(a, b):
    return np.maximum(a, b) if isinstance(a, np.ndarray) else (a if a > b else b)


def wrap_half(u):
    """Wrapped into [-0.5, 0.5) cycles."""
    return (u + 0.5) % 1.0 - 0.5


@stage("estimator", "adaptive_oscillator")
class AdaptiveOscillatorEstimator(PhaseEstimator):
    name = "adaptive_oscillator"

    def __init__(self, n_harmonics: int = 3, nu_phi: float = 5.0, nu_omega: float = 2.0, eta: float = 2.0,
                 unwrap: bool = True, max_phase: float = 0.999, max_gap_s: float = 0.5,
                 fit_cycles: int = 30, fit_rate_hz: float = 200.0, model_by: str = "mode"):
        super().__init__(model_by=model_by)
        self.n_harmonics = int(n_harmonics)
        self.nu_phi = nu_phi
        self.nu_omega = nu_omega
        self.eta = eta
        self.unwrap = unwrap
        self.max_phase = max_phase
        self.max_gap_s = max_gap_s
        self.fit_cycles = int(fit_cycles)
        self.fit_rate_hz = fit_rate_hz

    def fit_mode(self, profile: ModeProfile) -> OscillatorModel:
        phi = profile.mean("thigh_deg")
        s = profile.phase
        T = profile.mean_duration_s
        a0, amps, ph0 = fourier_init(phi, s, self.n_harmonics)
        # steady-state phase at heel strike: run the pool on the repeated mean profile
        dt = 1.0 / self.fit_rate_hz
        t = np.arange(0.0, self.fit_cycles * T, dt)
        theta = np.interp((t / T) % 1.0, s, phi)
        phi1, omega = run_pool(np.full(len(t), dt), theta, np.zeros(1, dtype=np.int64), [OscillatorModel(
            omega0=TWO_PI / T, a0=a0, amplitudes=amps, phases0=ph0, offset=0.0, mean_duration_s=T)], self)
        # heel strikes of the last half: first sample of each new cycle, phi_1 interpolated back to t = cyc T
        cyc = (t // T).astype(np.int64)
        hs = np.flatnonzero(cyc != np.r_[0, cyc[:-1]])
        hs = hs[cyc[hs] >= self.fit_cycles // 2]
        hs_phase = phi1[hs] - (t[hs] - cyc[hs] * T) * omega[hs]
        if len(hs_phase):
            z = np.mean(np.exp(1j * hs_phase))
            offset = float(np.angle(z))
        else:
            offset = ph0[0]
        return OscillatorModel(omega0=TWO_PI / T, a0=a0, amplitudes=amps, phases0=ph0,
                               offset=float((offset + math.pi) % TWO_PI - math.pi), mean_duration_s=T)

    # batch ------------------------------------------------------------------------
    def estimate(self, time_s, thigh_deg, reset_idx, mode_labels=None) -> EstimateResult:
        t = np.asarray(time_s, dtype=float)
        theta = np.asarray(thigh_deg, dtype=float)
        n = len(t)
        starts = starts_with_breaks(t, reset_idx, self.max_gap_s)
        keys = self.segment_models(mode_labels, starts)
        models = [self.models_[k] for k in keys]
        seg = np.repeat(np.arange(len(starts)), np.diff(np.append(starts, n)))
        rec_starts = np.flatnonzero(stream_breaks(t, self.max_gap_s))
        dt = np.zeros(n)
        np.subtract(t[1:], t[:-1], out=dt[1:])
        phi1 = run_pool(dt, theta, rec_starts, [models[seg[i]] for i in rec_starts], self)[0]
        off = np.array([m.offset for m in models])[seg]
        if self.unwrap:
            p_start = phi1[starts][seg]
            anchor = wrap_half((p_start - off) / TWO_PI)
            s = np.clip(anchor + (phi1 - p_start) / TWO_PI, 0.0, self.max_phase)
        else:
            s = ((phi1 - off) / TWO_PI) % 1.0
        s[~np.isfinite(theta)] = np.nan
        return EstimateResult(s_hat=s, extra={"phi1_rad": phi1, "segment_models": keys})

    def online(self, mode=None) -> "OnlineAdaptiveOscillator":
        return OnlineAdaptiveOscillator(self, mode)


class OnlineAdaptiveOscillator:
    """Streaming twin of ``AdaptiveOscillatorEstimator.estimate``."""

    def __init__(self, estimator: AdaptiveOscillatorEstimator, mode=None):
        self.est = estimator
        self.mode = mode
        self.prev_t = math.nan
        self.model = estimator.model_for(mode)

    def update(self, t_s: float, thigh_deg: float, heel_strike: bool = False, mode=None) -> tuple[float, int]:
        """Feed one sample; returns (s_hat, stage) with stage always 0."""
        est = self.est
        x = float(thigh_deg)
        ok = x == x
        brk = is_break(self.prev_t, t_s, est.max_gap_s)
        if mode is not None:
            self.mode = mode
        if brk or heel_strike:
            self.model = est.model_for(self.mode)
        if brk:
            m = self.model
            self.state = (list(m.phases0), m.omega0, m.a0, list(m.amplitudes))
        else:
            self.state = oscillator_step(x if ok else 0.0, t_s - self.prev_t, *self.state,
                                         est.nu_phi, est.nu_omega, est.eta, ok)
        self.prev_t = t_s
        p = self.state[0][0]
        if brk or heel_strike:
            self.p_start = p
            self.anchor = wrap_half((p - self.model.offset) / TWO_PI)
        if est.unwrap:
            s = self.anchor + (p - self.p_start) / TWO_PI
            s = min(max(s, 0.0), est.max_phase)
        else:
            s = ((p - self.model.offset) / TWO_PI) % 1.0
        return (s if ok else math.nan), 0
