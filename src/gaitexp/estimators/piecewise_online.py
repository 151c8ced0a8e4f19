"""`estimator=piecewise_online`: a self-calibrating piecewise-sigmoid estimator, no mode label.

The paper fits one piecewise-sigmoid model per locomotion mode and picks it by the mode
label. This estimator needs neither: it starts from a population prior (the global fit
on the training cycles, ``prior="fit"``, or the table shipped with gaitexp,
``prior="default"``) and after every heel strike re-calibrates its stages from the
user's most recent strides, using nothing but the thigh angle and the heel strikes.

Model of one stride (a *stride row*, ``ROW_*`` below). Each stage j of the paper's model
(stance falls, swing rises, retraction falls) covers the phases [a_j, b_j] and moves the
thigh from p_j to q_j; its shape is the prior's sigmoid pinned to those ends,

    y = (phi - p_j) / (q_j - p_j),   y = (sig(k_j (u - u0_j)) - g0_j) / (g1_j - g0_j),
    u = (s - a_j) / (b_j - a_j),     g0_j = sig(-k_j u0_j), g1_j = sig(k_j (1 - u0_j)),

which is again a biased sigmoid of paper Eq. (model). Re-calibration is closed-form:
the stage boundaries (phases of the thigh minimum and maximum) and the stage extrema
(thigh at heel strike, minimum, maximum, thigh at the next heel strike) of the next
stride are the decay-weighted means of the same features of the last ``n_strides``
accepted strides (a fixed-size ring buffer; each stride is resampled on a fixed phase
grid of ``grid_points`` to read them), optionally shrunk towards the prior. Live
anchoring (``live_anchor``) replaces each stage's start value by what the stride has
shown so far: the thigh at the heel strike for stance, the running minimum at the
stance -> swing switch, the running maximum at the swing -> retraction switch.

Stage switching (hysteresis as in ``piecewise_sigmoid``) is gated by time and amplitude
relative to the *predicted* stride, not by absolute angles, so a stride on a new terrain
(e.g. stair descent, where the thigh barely falls in stance) still switches.

A finished stride is learned only if it is plausible (complete, no gap, duration in
[``min_stride_s``, ``max_stride_s``], thigh range in [``min_range_deg``,
``max_range_deg``]); after an implausible one the next stride uses the prior
(``on_implausible="prior"``) or keeps the current calibration (``"hold"``), and
``clear_after`` implausible strides in a row empty the buffer. Time going backwards or
jumping by more than ``max_gap_s`` starts a new recording (a reset; with
``session_reset`` also back to the prior).

Work: O(1) per sample (a few comparisons and one log); at a heel strike O(n_samples of
the stride + n_strides x grid) once; memory fixed (ring buffer + a preallocated stride
buffer of ``max_stride_samples``). ``estimate`` (batch) runs the stride re-calibration
sequentially and the per-sample stage machine vectorised over cycles; ``online()``
(streaming) runs the same arithmetic sample by sample.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..trials.cycle_blocks import cycle_blocks, segment_id, segment_starts
from ..trials.profiles import ModeProfile
from ..schemas import stage
from .base import GLOBAL, EstimateResult, PhaseEstimator
from .piecewise_sigmoid import RETRACTION, STANCE, SWING, PiecewiseModel, fit_piecewise
from ..trials.recording import is_break, stream_breaks

DEFAULT_PRIOR_PATH = Path(__file__).with_name("piecewise_online_prior.json")

# stride features read from one resampled stride
F_PHI0, F_PHIMIN, F_SMIN, F_PHIMAX, F_SMAX, F_PHIEND, F_DUR = range(7)
N_FEATURES = 7
FEATURE_NAMES = ("phi_start_deg", "phi_min_deg", "s_min", "phi_max_deg", "s_max", "phi_end_deg", "duration_s")

# stride row: features + per-stage shape (k, u0, g0, g1) + has_retraction
ROW_SHAPE = N_FEATURES  # 3 stages x (k, u0, g0, g1) from here
ROW_HAS_RE = ROW_SHAPE + 12
N_ROW = ROW_HAS_RE + 1

#: smallest |q - p| (deg) a stage is inverted over; below it the stage is flat
MIN_STAGE_SPAN_DEG = 1.0
#: y is kept inside [Y_EPS, 1 - Y_EPS] before the logit (finite phase at the stage ends)
Y_EPS = 1e-6


def _sig(z: float) -> float:
    return 1.0 / (1.0 + math.exp(-z))


# --------------------------------------------------------------------------- features
def stride_features(curve_deg: np.ndarray, phase: np.ndarray, duration_s: float) -> np.ndarray:
    """Stage features of one stride resampled on ``phase`` (same search as ``fit_piecewise``)."""
    n = len(curve_deg)
    lo, hi = int(0.2 * (n - 1)), int(0.9 * (n - 1))
    i_min = lo + int(np.argmin(curve_deg[lo : hi + 1]))
    i_max = i_min + int(np.argmax(curve_deg[i_min:]))
    f = np.empty(N_FEATURES)
    f[F_PHI0] = curve_deg[0]
    f[F_PHIMIN] = curve_deg[i_min]
    f[F_SMIN] = phase[i_min]
    f[F_PHIMAX] = curve_deg[i_max]
    f[F_SMAX] = phase[i_max]
    f[F_PHIEND] = curve_deg[-1]
    f[F_DUR] = duration_s
    return f


def resample_stride(time_s: np.ndarray, thigh_deg: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """A stride's samples (both heel strikes included) on the phase grid."""
    s = (time_s - time_s[0]) / (time_s[-1] - time_s[0])
    return np.interp(phase, s, thigh_deg)


def shape_of(sigmoid, a: float, b: float) -> tuple[float, float]:
    """Pinned normalised shape (k, u0) of a fitted stage sigmoid on [a, b]."""
    span = max(b - a, 1e-6)
    return abs(sigmoid.k) * span, (sigmoid.s0 - a) / span


@dataclass(frozen=True)
class OnlinePrior:
    """Population prior: stride features and the three stage shapes (k, u0)."""

    features: tuple  # N_FEATURES floats, FEATURE_NAMES
    shapes: tuple  # ((k, u0) stance, swing, retraction)
    has_retraction: bool = True
    source: str = ""

    @classmethod
    def from_model(cls, model: PiecewiseModel, profile: ModeProfile, source: str = "fit") -> "OnlinePrior":
        f = stride_features(profile.mean("thigh_deg"), profile.phase, profile.mean_duration_s)
        st = shape_of(model.stance, 0.0, model.s_stance_end)
        sw = shape_of(model.swing, model.s_stance_end, model.s_swing_end)
        re = shape_of(model.retraction, model.s_swing_end, 1.0) if model.retraction is not None else (6.0, 0.5)
        return cls(tuple(float(v) for v in f), (st, sw, re), model.has_retraction, source)

    @classmethod
    def load(cls, path: str | Path = DEFAULT_PRIOR_PATH) -> "OnlinePrior":
        d = json.loads(Path(path).read_text())
        f = tuple(float(d["features"][k]) for k in FEATURE_NAMES)
        shapes = tuple((float(d["shapes"][s]["k"]), float(d["shapes"][s]["u0"])) for s in ("stance", "swing", "retraction"))
        return cls(f, shapes, bool(d["has_retraction"]), str(d.get("source", path)))

    def dump(self, path: str | Path) -> None:
        d = {
            "source": self.source,
            "features": dict(zip(FEATURE_NAMES, self.features)),
            "shapes": {s: {"k": k, "u0": u0} for s, (k, u0) in zip(("stance", "swing", "retraction"), self.shapes)},
            "has_retraction": self.has_retraction,
        }
        Path(path).write_text(json.dumps(d, indent=2) + "\n")


def stride_row(features: np.ndarray, shapes, min_retraction_deg: float, grid_step: float) -> np.ndarray:
    """The parameters one stride is estimated with (``ROW_*`` layout)."""
    row = np.empty(N_ROW)
    row[:N_FEATURES] = features
    for j, (k, u0) in enumerate(shapes):
        base = ROW_SHAPE + 4 * j
        row[base], row[base + 1] = k, u0
        row[base + 2], row[base + 3] = _sig(-k * u0), _sig(k * (1.0 - u0))
    has_re = (features[F_PHIMAX] - features[F_PHIEND] >= min_retraction_deg) and features[F_SMAX] <= 1.0 - 3 * grid_step
    row[ROW_HAS_RE] = 1.0 if has_re else 0.0
    return row


# --------------------------------------------------------------------------- adaptation
class StrideCalibrator:
    """Fixed-size ring of the last accepted strides' features -> the next stride's row.

    Shared by the batch and the streaming path, so both re-calibrate identically.
    """

    def __init__(self, est: "PiecewiseOnlineEstimator", prior: OnlinePrior):
        self.est = est
        self.prior = prior
        self.prior_f = np.asarray(prior.features, dtype=float)
        n = max(int(est.n_strides), 1)
        self.ring = np.zeros((n, N_FEATURES))
        self.weights = est.decay ** np.arange(n, dtype=float)  # age 0 = newest
        self.step = 1.0 / (est.grid_points - 1)
        self.prior_row = stride_row(self.prior_f, prior.shapes, est.min_retraction_deg, self.step)
        self.reset()

    def reset(self) -> None:
        self.count = 0  # strides in the ring (<= len(ring))
        self.head = 0  # next write position
        self.n_bad = 0
        self.row = self.prior_row.copy()

    def plausible(self, f: np.ndarray) -> bool:
        e = self.est
        rng = f[F_PHIMAX] - f[F_PHIMIN]
        return bool(
            np.all(np.isfinite(f))
            and e.min_stride_s <= f[F_DUR] <= e.max_stride_s
            and e.min_range_deg <= rng <= e.max_range_deg
        )

    def push(self, f: np.ndarray | None) -> None:
        """Offer a finished stride (``None``: implausible/incomplete, not learned)."""
        if f is None or not self.plausible(f):
            self.n_bad += 1
            if self.n_bad >= self.est.clear_after:
                self.count, self.head = 0, 0
            if self.est.on_implausible == "prior" or self.count == 0:
                self.row = self.prior_row.copy()
            return
        self.n_bad = 0
        n = len(self.ring)
        self.ring[self.head] = f
        self.head = (self.head + 1) % n
        self.count = min(self.count + 1, n)
        # ages: newest at head-1
        idx = (self.head - 1 - np.arange(self.count)) % n
        w = self.weights[: self.count]
        num = w @ self.ring[idx]
        den = float(w.sum())
        if self.est.prior_weight > 0:
            num = num + self.est.prior_weight * self.prior_f
            den += self.est.prior_weight
        self.row = stride_row(num / den, self.prior.shapes, self.est.min_retraction_deg, self.step)


# --------------------------------------------------------------------------- estimator
def invert_stage(x, stage, row, anchor, live: bool, end_follow: float = 0.0):
    """Phase of thigh angle ``x`` in the active stage of ``row`` (vectorised over samples).

    ``row`` (n, N_ROW) per sample; ``anchor`` the live start value of the active stage;
    ``end_follow`` moves the predicted end value by that fraction of (anchor - predicted start).
    """
    has_re = row[:, ROW_HAS_RE] > 0.5
    s_min, s_max = row[:, F_SMIN], np.where(has_re, row[:, F_SMAX], 1.0)
    a = np.where(stage == STANCE, 0.0, np.where(stage == SWING, s_min, s_max))
    b = np.where(stage == STANCE, s_min, np.where(stage == SWING, s_max, 1.0))
    p_pred = np.where(stage == STANCE, row[:, F_PHI0], np.where(stage == SWING, row[:, F_PHIMIN], row[:, F_PHIMAX]))
    p = np.where(np.isfinite(anchor), anchor, p_pred) if live else p_pred
    q = np.where(stage == STANCE, row[:, F_PHIMIN], np.where(stage == SWING, row[:, F_PHIMAX], row[:, F_PHIEND]))
    if end_follow:
        q = q + end_follow * (p - p_pred)
    rising = stage == SWING
    span = np.maximum(np.where(rising, q - p, p - q), MIN_STAGE_SPAN_DEG)
    y = np.where(rising, x - p, p - x) / span
    y = np.clip(y, Y_EPS, 1.0 - Y_EPS)
    base = ROW_SHAPE + 4 * stage.astype(np.int64)
    pick = lambda off: np.take_along_axis(row, (base + off)[:, None], axis=1)[:, 0]  # noqa: E731
    k, u0, g0, g1 = pick(0), pick(1), pick(2), pick(3)
    g = g0 + y * (g1 - g0)
    s = np.clip(a + (u0 + np.log(g / (1.0 - g)) / k) * (b - a), a, b)
    return np.where(np.isfinite(x), s, np.nan)


@stage("estimator", "piecewise_online")
class PiecewiseOnlineEstimator(PhaseEstimator):
    """Self-calibrating piecewise-sigmoid estimator (see module docstring); labels are ignored."""

    name = "piecewise_online"

    def __init__(
        self,
        prior: str = "fit",  # fit: global fit on the training cycles | default: the table shipped with gaitexp
        prior_path: str | None = None,  # JSON prior for prior=default (None: the shipped one)
        n_strides: int = 4,  # ring buffer: strides the calibration averages
        decay: float = 0.7,  # weight of a stride k strides old: decay**k
        prior_weight: float = 2.0,  # shrinkage towards the prior (in strides)
        live_anchor: bool = True,  # stage start values from the current stride
        end_follow: float = 0.0,  # stage end value moves by this fraction of (live start - predicted start)
        hysteresis_deg: float = 1.0,
        swing_min_frac: float = 0.25,  # stance -> swing not before this fraction of the predicted stride
        swing_gate: float = 0.0,  # ... and only after falling this fraction of the predicted stance drop
        retraction_min_frac: float = 0.55,
        retraction_gate: float = 0.3,  # swing -> retraction after rising this fraction of the predicted swing rise
        min_retraction_deg: float = 1.0,
        grid_points: int = 101,
        min_stride_s: float = 0.55,  # plausible stride: duration and thigh range bounds
        max_stride_s: float = 2.2,
        min_range_deg: float = 10.0,
        max_range_deg: float = 120.0,
        on_implausible: str = "prior",  # prior | hold
        clear_after: int = 3,
        max_gap_s: float = 0.1,  # a larger time step starts a new recording
        session_reset: bool = False,  # new recording -> back to the prior
        max_stride_samples: int = 1024,
        model_by: str = "global",
    ):
        if model_by != "global":
            raise ValueError("estimator=piecewise_online uses no mode label: model_by must be 'global'")
        if prior not in ("fit", "default"):
            raise ValueError(f"estimator.prior={prior!r}: expected 'fit' or 'default'")
        if on_implausible not in ("prior", "hold"):
            raise ValueError(f"estimator.on_implausible={on_implausible!r}: expected 'prior' or 'hold'")
        super().__init__(model_by="global")
        self.prior_mode = prior
        self.prior_path = prior_path
        self.n_strides = int(n_strides)
        self.decay = float(decay)
        self.prior_weight = float(prior_weight)
        self.live_anchor = bool(live_anchor)
        self.end_follow = float(end_follow)
        self.hysteresis_deg = float(hysteresis_deg)
        self.swing_min_frac = float(swing_min_frac)
        self.swing_gate = float(swing_gate)
        self.retraction_min_frac = float(retraction_min_frac)
        self.retraction_gate = float(retraction_gate)
        self.min_retraction_deg = float(min_retraction_deg)
        self.grid_points = int(grid_points)
        self.min_stride_s = float(min_stride_s)
        self.max_stride_s = float(max_stride_s)
        self.min_range_deg = float(min_range_deg)
        self.max_range_deg = float(max_range_deg)
        self.on_implausible = on_implausible
        self.clear_after = max(int(clear_after), 1)
        self.max_gap_s = float(max_gap_s)
        self.session_reset = bool(session_reset)
        self.max_stride_samples = int(max_stride_samples)
        self.phase_grid = np.linspace(0.0, 1.0, self.grid_points)
        self.prior_: OnlinePrior | None = None

    # fitting ------------------------------------------------------------------
    def fit(self, profiles: dict[str, ModeProfile] | None = None) -> "PiecewiseOnlineEstimator":
        if self.prior_mode == "default":
            self.prior_ = OnlinePrior.load(self.prior_path or DEFAULT_PRIOR_PATH)
            return self
        if not profiles or GLOBAL not in profiles:
            raise ValueError("piecewise_online prior=fit needs the global profile '*' (or use prior=default)")
        prof = profiles[GLOBAL]
        model = fit_piecewise(prof, min_retraction_deg=self.min_retraction_deg)
        self.models_ = {GLOBAL: model}
        self.prior_ = OnlinePrior.from_model(model, prof, source=f"global fit on {prof.n_cycles} training cycles")
        return self

    def calibrator(self) -> StrideCalibrator:
        if self.prior_ is None:
            raise RuntimeError("piecewise_online: call fit() first")
        return StrideCalibrator(self, self.prior_)

    # batch --------------------------------------------------------------------
    def stride_rows(self, t: np.ndarray, phi: np.ndarray, starts: np.ndarray, brk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sequential pass over segments: the row each segment is estimated with, and its learn flag."""
        n = len(t)
        ends = np.append(starts[1:], n)
        cal = self.calibrator()
        rows = np.empty((len(starts), N_ROW))
        learned = np.zeros(len(starts), dtype=bool)
        for i, (a, e) in enumerate(zip(starts, ends)):
            if brk[a] and self.session_reset:
                cal.reset()
            rows[i] = cal.row
            # a complete stride: starts at a heel strike (not a recording start) and ends at one
            if brk[a] or e >= n or brk[e]:
                continue
            if e - a + 1 > self.max_stride_samples or not np.all(np.isfinite(phi[a : e + 1])):
                cal.push(None)
                continue
            f = stride_features(resample_stride(t[a : e + 1], phi[a : e + 1], self.phase_grid), self.phase_grid, t[e] - t[a])
            learned[i] = cal.plausible(f)
            cal.push(f)
        return rows, learned

    def estimate(self, time_s, thigh_deg, reset_idx, mode_labels=None) -> EstimateResult:
        t = np.asarray(time_s, dtype=float)
        phi = np.asarray(thigh_deg, dtype=float)
        n = len(phi)
        brk = stream_breaks(t, self.max_gap_s)
        resets = np.union1d(np.asarray(reset_idx, dtype=np.int64), np.flatnonzero(brk))
        starts = segment_starts(n, resets)
        rows, learned = self.stride_rows(t, phi, starts, brk)
        seg = segment_id(n, resets)
        hyst = self.hysteresis_deg
        stage = np.zeros(n, dtype=np.int8)
        anchor = np.full(n, np.nan)
        t_start = t[starts]
        for block in cycle_blocks(n, resets):
            x_all = block.gather(phi)
            t_all = block.gather(t)
            r = rows[block.segments]
            elapsed = t_all - t_start[block.segments][:, None]
            T = r[:, F_DUR]
            sw_t, re_t = self.swing_min_frac * T, self.retraction_min_frac * T
            sw_amp = self.swing_gate * (r[:, F_PHI0] - r[:, F_PHIMIN])
            re_amp = self.retraction_gate * (r[:, F_PHIMAX] - r[:, F_PHIMIN])
            has_re = r[:, ROW_HAS_RE] > 0.5
            m, L = x_all.shape
            st = np.zeros(m, dtype=np.int8)
            x0 = np.full(m, np.nan)
            run_min = np.full(m, np.inf)
            run_max = np.full(m, -np.inf)
            a_sw = np.full(m, np.nan)
            a_re = np.full(m, np.nan)
            out_st = np.zeros((m, L), dtype=np.int8)
            out_an = np.full((m, L), np.nan)
            for k in range(L):
                x = x_all[:, k]
                el = elapsed[:, k]
                ok = np.isfinite(x)
                x0 = np.where(np.isnan(x0) & ok, x, x0)
                in_st = (st == STANCE) & ok
                run_min = np.where(in_st, np.minimum(run_min, x), run_min)
                go_sw = in_st & (x > run_min + hyst) & (el >= sw_t) & (x0 - run_min >= sw_amp)
                st = np.where(go_sw, SWING, st)
                run_max = np.where(go_sw, x, run_max)
                a_sw = np.where(go_sw, run_min, a_sw)
                in_sw = (st == SWING) & ok & ~go_sw
                run_max = np.where(in_sw, np.maximum(run_max, x), run_max)
                go_re = in_sw & has_re & (x < run_max - hyst) & (el >= re_t) & (run_max - a_sw >= re_amp)
                st = np.where(go_re, RETRACTION, st).astype(np.int8)
                a_re = np.where(go_re, run_max, a_re)
                out_st[:, k] = st
                out_an[:, k] = np.where(st == STANCE, x0, np.where(st == SWING, a_sw, a_re))
            block.scatter(stage, out_st)
            block.scatter(anchor, out_an)
        s_hat = invert_stage(phi, stage, rows[seg], anchor, self.live_anchor, self.end_follow)
        return EstimateResult(
            s_hat=s_hat,
            stage=stage,
            extra={"stride_rows": rows, "learned": learned, "segment_models": [GLOBAL] * len(starts)},
        )

    # streaming ----------------------------------------------------------------
    def online(self, mode=None) -> "OnlinePiecewiseOnline":
        return OnlinePiecewiseOnline(self)


class OnlinePiecewiseOnline:
    """Streaming twin of ``PiecewiseOnlineEstimator.estimate``: O(1) per sample, fixed memory."""

    def __init__(self, estimator: PiecewiseOnlineEstimator):
        e = estimator
        self.est = e
        self.cal = e.calibrator()
        self.hyst = e.hysteresis_deg
        self.live = e.live_anchor
        self.end_follow = e.end_follow if e.live_anchor else 0.0
        self.cap = e.max_stride_samples
        self.buf_t = [0.0] * self.cap  # samples of the current stride (preallocated, fixed size)
        self.buf_x = [0.0] * self.cap
        self.n_buf = 0
        self.overflow = False
        self.prev_t = math.nan
        self.from_hs = False  # the current segment started at a heel strike
        self.all_finite = True
        self._start_segment(math.nan)

    def _start_segment(self, t_s: float) -> None:
        r = self.cal.row
        self.row = r.tolist()
        self.t0 = t_s
        T = r[F_DUR]
        self.sw_t, self.re_t = self.est.swing_min_frac * T, self.est.retraction_min_frac * T
        self.sw_amp = self.est.swing_gate * (r[F_PHI0] - r[F_PHIMIN])
        self.re_amp = self.est.retraction_gate * (r[F_PHIMAX] - r[F_PHIMIN])
        self.has_re = r[ROW_HAS_RE] > 0.5
        row = self.row
        s_min, s_max = row[F_SMIN], (row[F_SMAX] if self.has_re else 1.0)
        ends = ((0.0, s_min, row[F_PHI0], row[F_PHIMIN]), (s_min, s_max, row[F_PHIMIN], row[F_PHIMAX]),
                (s_max, 1.0, row[F_PHIMAX], row[F_PHIEND]))  # fmt: skip
        self.stage_par = [
            (a, b, p, q, row[ROW_SHAPE + 4 * j], row[ROW_SHAPE + 4 * j + 1], row[ROW_SHAPE + 4 * j + 2],
             row[ROW_SHAPE + 4 * j + 3] - row[ROW_SHAPE + 4 * j + 2], b - a)
            for j, (a, b, p, q) in enumerate(ends)
        ]  # fmt: skip
        self.stage = STANCE
        self.x0 = math.nan
        self.run_min, self.run_max = math.inf, -math.inf
        self.a_sw = self.a_re = math.nan
        self.n_buf, self.overflow, self.all_finite = 0, False, True

    def _finish_stride(self, t_s: float, x: float) -> None:
        """A heel strike closed a stride: learn it (if complete) before the next segment starts."""
        if not self.from_hs:
            return
        if self.overflow or self.n_buf + 1 > self.cap or not (self.all_finite and x == x):
            self.cal.push(None)
            return
        n = self.n_buf
        self.buf_t[n], self.buf_x[n] = t_s, x
        e = self.est
        ts = np.array(self.buf_t[: n + 1])
        curve = resample_stride(ts, np.array(self.buf_x[: n + 1]), e.phase_grid)
        self.cal.push(stride_features(curve, e.phase_grid, ts[-1] - ts[0]))

    def update(self, t_s: float, thigh_deg: float, heel_strike: bool = False, mode=None) -> tuple[float, int]:
        """Feed one sample (``mode`` is ignored); returns (s_hat, stage)."""
        x = float(thigh_deg)
        t_s = float(t_s)
        dt = t_s - self.prev_t
        brk = is_break(self.prev_t, t_s, self.est.max_gap_s)  # first sample, time back, or a gap
        self.prev_t = t_s
        if brk:
            if self.est.session_reset:
                self.cal.reset()
            self.from_hs = False
            self._start_segment(t_s)
        elif heel_strike:
            self._finish_stride(t_s, x)
            self.from_hs = True
            self._start_segment(t_s)
        # remember the stride's samples (bounded)
        if self.n_buf < self.cap:
            self.buf_t[self.n_buf], self.buf_x[self.n_buf] = t_s, x
            self.n_buf += 1
        else:
            self.overflow = True
        if x != x:
            self.all_finite = False
            return math.nan, self.stage
        if self.x0 != self.x0:
            self.x0 = x
        el = t_s - self.t0
        if self.stage == STANCE:
            if x < self.run_min:
                self.run_min = x
            if x > self.run_min + self.hyst and el >= self.sw_t and self.x0 - self.run_min >= self.sw_amp:
                self.stage = SWING
                self.run_max = x
                self.a_sw = self.run_min
        elif self.stage == SWING:
            if x > self.run_max:
                self.run_max = x
            if self.has_re and x < self.run_max - self.hyst and el >= self.re_t and self.run_max - self.a_sw >= self.re_amp:
                self.stage = RETRACTION
                self.a_re = self.run_max
        stage = self.stage
        a, b, p, q, k, u0, g0, dg, ba = self.stage_par[stage]
        if self.live:
            anchor = self.x0 if stage == STANCE else self.a_sw if stage == SWING else self.a_re
            if anchor == anchor:
                if self.end_follow:
                    q = q + self.end_follow * (anchor - p)
                p = anchor
        if stage == SWING:
            d, y = q - p, x - p
        else:
            d, y = p - q, p - x
        y = y / (d if d > MIN_STAGE_SPAN_DEG else MIN_STAGE_SPAN_DEG)
        y = Y_EPS if y < Y_EPS else 1.0 - Y_EPS if y > 1.0 - Y_EPS else y
        g = g0 + y * dg
        s = a + (u0 + math.log(g / (1.0 - g)) / k) * ba
        return (a if s < a else b if s > b else s), stage

    def state_nbytes(self) -> int:
        """Memory held by the streaming state (constant: ring + stride buffer + row)."""
        return int(8 * (len(self.buf_t) + len(self.buf_x) + len(self.row)) + self.cal.ring.nbytes + self.cal.row.nbytes)


def build_default_prior(root: str | Path) -> OnlinePrior:
    """The shipped prior: global fit on every valid stride of a tidy dataset (all labels but stand)."""
    from ..trials.cycles import cycles_from_heel_strikes
    from ..datasets.tidy import TidyDataset
    from ..trials.profiles import build_profiles

    trials = TidyDataset(root=str(root), pattern="**/*").load()
    items = []
    for trial in trials:
        cyc = cycles_from_heel_strikes(trial)
        table = cyc.table.copy()
        table.loc[table["mode"] == "stand", "verdict"] = "mode_not_scored"
        items.append((trial, type(cyc)(table=table, s_true=cyc.s_true, cycle_id=cyc.cycle_id)))
    prof = build_profiles(items)[GLOBAL]
    model = fit_piecewise(prof)
    src = (
        f"gaitexp.estimators.piecewise_online.build_default_prior('{Path(root).name}'): fit_piecewise on the mean "
        f"thigh profile of {prof.n_cycles} valid strides ({len(prof.subjects)} subjects: {', '.join(prof.subjects)}), "
        "all labels except stand"
    )
    return OnlinePrior.from_model(model, prof, source=src)


if __name__ == "__main__":  # python -m gaitexp.estimators.piecewise_online ROOT  (rewrites the shipped prior)
    import sys

    build_default_prior(sys.argv[1]).dump(DEFAULT_PRIOR_PATH)
    print(DEFAULT_PRIOR_PATH.read_text())
