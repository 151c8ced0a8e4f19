"""`segmentation=thigh`: heel strikes from the thigh angle alone (no foot sensor).

The thigh reaches its maximum flexion in late swing (about 80-90 % of the cycle in level
walking, at contact in stair ascent, Bovi et al. 2011) and then retracts; the heel strike
follows during that retraction. On the real recordings the labelled heel strike comes
0.03-0.06 s (ramp/stair ascent) to 0.18-0.25 s (level walking, descents) after the thigh
maximum, so a thigh-only detector has a mode-dependent lag of about +-0.1 s; this is what
the benchmark ``benchmarks/segmentation_accuracy.py`` measures.

Detector (a causal state machine, one pass over the samples)

1. *armed* once the thigh has risen ``min_swing_deg`` above its lowest value since the
   last event (swing flexion; this also rejects small bumps in stance);
2. while armed, track the running maximum (sample ``i_max``);
3. the maximum is *confirmed* when the thigh has fallen ``drop_deg`` below it;
4. the heel strike is placed ``delay`` after the maximum, ``delay = max(0, delay_s -
   delay_s_per_deg * (swing - ref_swing_deg))`` with swing = maximum - the minimum before it
   (known at confirmation): small swings (descents, 25-30 deg; their labelled heel strike
   comes 0.2-0.35 s after the maximum) get 0.35-0.4 s, large ones (ascents, 60-65 deg) 0. With ``turn_deg > 0`` it comes earlier
   where the thigh, after the confirmation, has risen ``turn_deg`` above its running minimum
   (the retraction ended: in stair descent the foot lands and the thigh bounces back). With
   ``causal: true`` (default) it is never placed before the confirmation sample, so the
   detector needs **no look-ahead**: a device knows the event at the sample it is reported
   (the retraction-end test reads samples only up to the one it marks). With ``causal:
   false`` the event may lie before its confirmation (offline use);
   ``lookahead_s_["lookahead_s_max"]`` says by how much. ``report_`` holds counts only (the
   job sums them over trials). ``delay_s_per_deg: 0, turn_deg: 0, delay_s: 0.14`` is the
   earlier fixed-delay detector.
5. events closer than ``refractory_s`` to the previous one are dropped.

Optional ``lowpass_hz`` applies a causal 2nd-order Butterworth first (adds its group delay).

Defaults (delay_s 0.2, delay_s_per_deg 0.01, ref_swing_deg 45, turn_deg 1) were chosen on
AB01-AB03 only. Measured on all of ``shared/data/real`` (``benchmarks/segmentation_accuracy.py``,
hit window +-0.2 s, lag = detection - label, median [IQR] ms; fixed-delay detector in
brackets): HipExo LW 97.7 % hits, -5 [-45, 40] (98.5 %, -45); RA 96.5 %, +40 [0, 85] (95.2 %,
+105); RD 99.1 %, +10 [-25, 45] (99.3 %, -75); SA 100 %, +30 [-5, 60] (100 %, +85); SD 95.9 %,
+80 [10, 120] (88.1 %, -95); Xsens LW 99.1 %, -72 [-122, -51] (99.1 %, -82). The median lags
are closer to 0 in every mode but the level-walking lag spreads more (IQR 85 vs 35 ms) and
there are more mid-stride detections (3.4 vs 2.6 per 100 steady strides); see
docs/results/thigh_segmentation.md.
"""
from __future__ import annotations

import numpy as np

from ..schemas import stage
from ..trials.trial import Trial
from .base import Segmenter


def causal_lowpass(x: np.ndarray, rate_hz: float, cutoff_hz: float | None) -> np.ndarray:
    """Causal 2nd-order Butterworth low-pass (NaN-tolerant: NaN samples are held)."""
    if not cutoff_hz or cutoff_hz <= 0 or cutoff_hz >= rate_hz / 2:
        return np.asarray(x, dtype=float)
    from scipy.signal import butter, lfilter, lfilter_zi

    b, a = butter(2, cutoff_hz / (rate_hz / 2))
    xf = np.asarray(x, dtype=float).copy()
    bad = ~np.isfinite(xf)
    if bad.all():
        return xf
    if bad.any():  # hold the last finite value through NaN for the filter only
        idx = np.where(~bad, np.arange(len(xf)), 0)
        np.maximum.accumulate(idx, out=idx)
        first = int(np.argmax(~bad))
        idx[:first] = first
        xf = xf[idx]
    y, _ = lfilter(b, a, xf, zi=lfilter_zi(b, a) * xf[0])
    y[bad] = np.nan
    return y


def retraction_end(x: np.ndarray, start: int, stop: int, turn_deg: float) -> int:
    """First sample in [start, stop) where x has risen ``turn_deg`` above its running minimum
    since ``start`` (the retraction is over); ``stop`` when it never does. Reads no sample
    after the one it returns."""
    lo = np.inf
    for j in range(start, min(stop, len(x))):
        v = x[j]
        if not np.isfinite(v):
            continue
        if v < lo:
            lo = v
        elif v - lo >= turn_deg:
            return j
    return stop


def thigh_events(
    t: np.ndarray,
    x: np.ndarray,
    *,
    min_swing_deg: float,
    drop_deg: float,
    delay_s: float,
    refractory_s: float,
    causal: bool,
    max_nan_s: float = 0.1,
    delay_s_per_deg: float = 0.0,
    ref_swing_deg: float = 45.0,
    turn_deg: float = 0.0,
) -> tuple[np.ndarray, dict]:
    """Run the state machine; returns (event indices, counts)."""
    n = len(x)
    events: list[int] = []
    lookahead: list[float] = []
    n_confirmed = n_refractory = n_resets = 0
    armed = False
    run_min = np.inf
    run_max = -np.inf
    i_max = 0
    swing_min = np.inf
    last_t = -np.inf
    last_finite_t = t[0] if n else 0.0
    for i in range(n):
        xi = x[i]
        if not np.isfinite(xi):
            continue
        if t[i] - last_finite_t > max_nan_s and (armed or np.isfinite(run_min)):  # long hole: start over
            armed, run_min, n_resets = False, np.inf, n_resets + 1
        last_finite_t = t[i]
        if not armed:
            if xi < run_min:
                run_min = xi
            if xi - run_min >= min_swing_deg:
                armed, run_max, i_max, swing_min = True, xi, i, run_min
            continue
        if xi > run_max:
            run_max, i_max = xi, i
            continue
        if run_max - xi >= drop_deg:
            n_confirmed += 1
            # the swing (maximum - preceding minimum) is known here: small swings (descents)
            # strike later after their maximum than large ones (ascents)
            delay = max(0.0, delay_s - delay_s_per_deg * (run_max - swing_min - ref_swing_deg))
            t_event = t[i_max] + delay
            if causal:
                t_event = max(t_event, t[i])
            k = int(np.searchsorted(t, t_event - 1e-9))
            if turn_deg > 0 and k > i:  # end of retraction (thigh turning up again) before that
                k = min(k, retraction_end(x, i, k, turn_deg))
            if k >= n:  # the event would fall after the end of the recording
                armed, run_min = False, xi
                continue
            if t[k] - last_t >= refractory_s:
                events.append(k)
                lookahead.append(float(t[i] - t[k]))
                last_t = t[k]
            else:
                n_refractory += 1
            armed, run_min = False, xi
    info = {
        "n_confirmed_maxima": n_confirmed,
        "n_rejected_refractory": n_refractory,
        "n_resets_at_nan": n_resets,
        "lookahead_s_max": float(max(lookahead)) if lookahead else 0.0,
        "lookahead_s_median": float(np.median(lookahead)) if lookahead else 0.0,
    }
    return np.asarray(events, dtype=int), info


@stage("segmentation", "thigh")
class ThighSegmenter(Segmenter):
    """Heel strike = thigh swing maximum + ``delay_s`` (causal: not before its confirmation)."""

    name = "thigh"

    def __init__(
        self,
        min_swing_deg: float = 15.0,  # rise above the last minimum that arms the detector (swing)
        drop_deg: float = 2.0,  # fall below the running maximum that confirms it
        delay_s: float = 0.2,  # heel strike = thigh maximum + delay_s (for a swing of ref_swing_deg)
        refractory_s: float = 0.4,  # minimum time between two heel strikes of one leg
        causal: bool = True,  # never place an event before its confirmation (no look-ahead)
        lowpass_hz: float | None = None,  # causal 2nd-order Butterworth before detection
        delay_s_per_deg: float = 0.01,  # delay shortened by this per deg of swing above ref_swing_deg
        ref_swing_deg: float = 45.0,  # swing (maximum - preceding minimum) at which the delay is delay_s
        turn_deg: float = 1.0,  # earlier event where the thigh rises this much after its maximum (0: off)
    ) -> None:
        super().__init__()
        self.min_swing_deg = float(min_swing_deg)
        self.drop_deg = float(drop_deg)
        self.delay_s = float(delay_s)
        self.refractory_s = float(refractory_s)
        self.causal = bool(causal)
        self.lowpass_hz = lowpass_hz
        self.delay_s_per_deg = float(delay_s_per_deg)
        self.ref_swing_deg = float(ref_swing_deg)
        self.turn_deg = float(turn_deg)

    def detect(self, trial: Trial) -> np.ndarray:
        t = trial.time_s
        x = causal_lowpass(trial.thigh_deg, trial.rate_hz, self.lowpass_hz)
        idx, info = thigh_events(
            t,
            x,
            min_swing_deg=self.min_swing_deg,
            drop_deg=self.drop_deg,
            delay_s=self.delay_s,
            refractory_s=self.refractory_s,
            causal=self.causal,
            delay_s_per_deg=self.delay_s_per_deg,
            ref_swing_deg=self.ref_swing_deg,
            turn_deg=self.turn_deg,
        )
        self.lookahead_s_ = {k: info.pop(k) for k in ("lookahead_s_max", "lookahead_s_median")}
        self.report_ = {"n_detected": int(len(idx)), "n_recorded": int(len(trial.heel_strike_idx)), **info}
        return idx
