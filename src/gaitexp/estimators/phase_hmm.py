"""`estimator=phase_hmm`: the gait phase as a hidden state, filtered from the thigh alone.

A discrete Bayes (forward) filter over the phase on the training profiles' grid (100 bins)
times a few rate levels (the walker's cadence relative to the mode's mean stride). Per sample:

* **predict**: each rate level's phase distribution moves on by ``rate x dt`` (the mode's mean
  cadence times the level) and blurs by the phase diffusion (``phase_diffusion`` cycles^2/s);
  the rate levels mix with their neighbours at ``rate_switch_per_s``;
* **update**: multiply by the likelihood of the thigh angle and its velocity (over the last
  ``velocity_window_s``) in each phase bin: a Gaussian with the training cycles' mean and
  covariance there (plus ``thigh_floor_deg`` / ``velocity_floor_deg_s`` squared on the
  diagonal), raised to ``likelihood_weight`` (successive samples' errors are strongly
  correlated: a full-weight likelihood would count one walker's offset hundreds of times);
  a small uniform ``leak_per_s`` lets the filter recover after it lost the stride;
* **read out**: the circular mean of the phase distribution.

No heel strike is needed, none resets it (it restarts only where the recording breaks): a
heel strike is where the phase wraps. The model follows the sample's mode label
(``model_by: mode``, the paper's oracle) or is one for all modes (``model_by: global``).
Batch and streaming run the same compiled step (``phase_hmm_kernel``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..schemas import stage
from ..trials.profiles import ModeProfile
from ..trials.recording import label_codes
from .base import GLOBAL, EstimateResult, PhaseEstimator

RING_SIZE = 64  # thigh history for the velocity: 0.32 s at 200 Hz, more than any sensible window


@dataclass(frozen=True)
class PhaseHmmModel:
    """Per phase bin k (phase k / n_bins): the thigh's mean (deg) and velocity's mean (deg/s),
    the inverse covariance (ia, ib, ic: [[ia, ib], [ib, ic]]) and its log-determinant, the
    thigh's variance alone; the mode's cadence (cycles/s)."""

    mu_x: np.ndarray
    mu_v: np.ndarray
    ia: np.ndarray
    ib: np.ndarray
    ic: np.ndarray
    ldet: np.ndarray
    var_x: np.ndarray
    rate_hz: float
    n_cycles: int


def cycle_velocity_deg_s(curves: np.ndarray, phase: np.ndarray, duration_s: np.ndarray, window_s: float) -> np.ndarray:
    """Per training cycle and phase bin: (thigh(s) - thigh(s - window_s / T)) / window_s, the
    earlier value interpolated on the cycle's own periodic curve (bins = ``phase[:-1]``)."""
    s = phase[:-1]
    out = np.full((curves.shape[0], len(s)), np.nan)
    for c in range(curves.shape[0]):
        y = curves[c, :-1]
        if not np.isfinite(y).all() or not duration_s[c] > 0:
            continue
        back = np.interp((s - window_s / duration_s[c]) % 1.0, s, y, period=1.0)
        out[c] = (y - back) / window_s
    return out


@stage("estimator", "phase_hmm")
class PhaseHmmEstimator(PhaseEstimator):
    name = "phase_hmm"
    keeps_own_phase = True  # heel strikes are ignored: plant.heel_strike_from=phase places them at its wraps

    def __init__(self, rate_levels: tuple = (0.8, 0.9, 1.0, 1.1, 1.25), rate_switch_per_s: float = 0.2,
                 phase_diffusion: float = 0.005, likelihood_weight: float = 0.01, velocity_window_s: float = 0.02,
                 thigh_floor_deg: float = 1.0, velocity_floor_deg_s: float = 10.0, leak_per_s: float = 0.2,
                 max_gap_s: float = 0.5, model_by: str = "mode"):
        super().__init__(model_by=model_by)
        levels = np.asarray(rate_levels, dtype=float)
        if levels.ndim != 1 or len(levels) == 0 or not np.all(levels > 0):
            raise ValueError(f"estimator.rate_levels={list(rate_levels)!r}: expected positive cadence ratios")
        for name, value in (("phase_diffusion", phase_diffusion), ("likelihood_weight", likelihood_weight),
                            ("velocity_window_s", velocity_window_s), ("thigh_floor_deg", thigh_floor_deg),
                            ("velocity_floor_deg_s", velocity_floor_deg_s)):
            if not value > 0:
                raise ValueError(f"estimator.{name}={value!r}: expected > 0")
        self.rate_levels = tuple(float(v) for v in levels)
        self.rate_switch_per_s = float(rate_switch_per_s)
        self.phase_diffusion = float(phase_diffusion)
        self.likelihood_weight = float(likelihood_weight)
        self.velocity_window_s = float(velocity_window_s)
        self.thigh_floor_deg = float(thigh_floor_deg)
        self.velocity_floor_deg_s = float(velocity_floor_deg_s)
        self.leak_per_s = float(leak_per_s)
        self.max_gap_s = float(max_gap_s)
        self._tables = None

    def fit_mode(self, profile: ModeProfile) -> PhaseHmmModel | None:
        """The mode's tables; None with fewer than 2 complete training cycles (no covariance)."""
        curves = np.asarray(profile.curves["thigh_deg"], dtype=float)
        dur = np.asarray(profile.duration_s, dtype=float)
        vel = cycle_velocity_deg_s(curves, profile.phase, dur, self.velocity_window_s)
        ok = np.isfinite(vel).all(axis=1)
        if ok.sum() < 2:
            return None
        x, v = curves[ok, :-1], vel[ok]
        mx, mv = x.mean(axis=0), v.mean(axis=0)
        sxx = x.var(axis=0, ddof=1) + self.thigh_floor_deg ** 2
        svv = v.var(axis=0, ddof=1) + self.velocity_floor_deg_s ** 2
        sxv = ((x - mx) * (v - mv)).sum(axis=0) / (len(x) - 1)
        det = sxx * svv - sxv * sxv
        return PhaseHmmModel(mu_x=mx, mu_v=mv, ia=svv / det, ib=-sxv / det, ic=sxx / det, ldet=np.log(det),
                             var_x=sxx, rate_hz=float(np.median(1.0 / dur[ok])), n_cycles=int(ok.sum()))

    def fit(self, profiles) -> "PhaseHmmEstimator":
        """Per-mode tables; a mode with fewer than 2 complete training cycles of thigh_deg uses the
        global model (listed in ``modes_on_global_``)."""
        super().fit(profiles)
        if self.models_.get(GLOBAL) is None:
            n = profiles[GLOBAL].n_cycles
            raise ValueError(f"estimator=phase_hmm: the training set has {n} cycle(s) but fewer than 2 with a complete "
                             "thigh_deg curve; the thigh covariance needs at least 2")
        self.modes_on_global_ = sorted(k for k, m in self.models_.items() if m is None)
        self.models_ = {k: m for k, m in self.models_.items() if m is not None}
        self._tables = None
        return self

    # model tables, stacked for the kernel -------------------------------------------------------
    def tables(self):
        """(model keys, kernel arrays ``tab, par``): one model per row of ``tab``, in ``models_`` order."""
        if self._tables is None:
            from .phase_hmm_kernel import N_TABLES, RATE

            keys = list(self.models_)
            ms = [self.models_[k] for k in keys]
            n_k = len(ms[0].mu_x)
            ang = 2.0 * np.pi * np.arange(n_k) / n_k
            tab = np.empty((len(ms), N_TABLES, n_k))
            for i, m in enumerate(ms):
                tab[i, :RATE] = [m.mu_x, m.mu_v, m.ia, m.ib, m.ic, m.ldet, m.var_x, np.cos(ang), np.sin(ang)]
                tab[i, RATE] = m.rate_hz
            par = np.array([self.likelihood_weight, self.phase_diffusion, self.rate_switch_per_s, self.leak_per_s,
                            self.velocity_window_s, self.max_gap_s, *self.rate_levels])
            self._tables = (keys, (tab, par))
        return self._tables

    def model_codes(self, mode_labels, n: int) -> np.ndarray:
        """The model row of every sample: its own label's model (or the global one)."""
        keys = self.tables()[0]
        if mode_labels is None or self.model_by == "global":
            return np.full(n, keys.index(self.model_key(None)), dtype=np.int64)
        codes, distinct = label_codes(mode_labels)
        rows = np.array([keys.index(self.model_key(m)) for m in distinct], dtype=np.int64)
        return rows[codes] if len(rows) else np.zeros(n, dtype=np.int64)

    # batch ---------------------------------------------------------------------------------------
    def estimate(self, time_s, thigh_deg, reset_idx, mode_labels=None) -> EstimateResult:
        from .phase_hmm_kernel import hmm_run, new_state

        t = np.ascontiguousarray(time_s, dtype=float)
        x = np.ascontiguousarray(thigh_deg, dtype=float)
        out = np.empty(len(t))
        tab, par = self.tables()[1]
        hmm_run(t, x, self.model_codes(mode_labels, len(t)), new_state(len(self.rate_levels), tab.shape[2], RING_SIZE),
                tab, par, out)
        return EstimateResult(s_hat=out)

    def online(self, mode=None) -> "OnlinePhaseHmm":
        return OnlinePhaseHmm(self, mode)


class OnlinePhaseHmm:
    """Streaming twin of ``PhaseHmmEstimator.estimate``: the same compiled step, one sample a call."""

    def __init__(self, estimator: PhaseHmmEstimator, mode=None):
        from .phase_hmm_kernel import hmm_step, new_state

        self.est = estimator
        self._step = hmm_step
        keys, (self._tab, self._par) = estimator.tables()
        self._rows = {k: i for i, k in enumerate(keys)}
        self._state = new_state(len(estimator.rate_levels), self._tab.shape[2], RING_SIZE)
        self.mode = mode
        self._row = self._rows[estimator.model_key(mode)]

    def update(self, t_s: float, thigh_deg: float, heel_strike: bool = False, mode=None) -> tuple[float, int]:
        """Feed one sample; returns (s_hat, stage) with stage always 0. Heel strikes are ignored."""
        if mode is not None and mode != self.mode:
            self.mode = mode
            self._row = self._rows[self.est.model_key(mode)]
        return self._step(float(t_s), float(thigh_deg), self._row, self._state, self._tab, self._par), 0
