"""Vectorised synthetic gait generator (see ``SyntheticDataset`` for the user-facing entry).

Model, per simulated subject (a stable "person") and per stride:

* person: for each steady mode a personal mean pattern = population mean (``patterns``) +
  a smooth random periodic deviation scaled by the normative between-subject SD (half shared
  across modes, half mode-specific), a personal timing warp (peaks earlier/later), a personal
  retraction depth, cadence and toe-off timing.
* stride k: duration from an AR(1) process (stride times are serially correlated;
  Hausdorff JM et al. (1995) J Appl Physiol 78:349-358; CV ~2 % in healthy adults), a slow
  within-trial tempo drift (speeding up / slowing down) and fatigue (ROM shrinking), its own
  timing warp w_k(s) (w(0)=0, w(1)=1, so peaks move by ~1 % of cycle), amplitude, and a
  smooth shape perturbation (cubic spline through random knots every 1/6 cycle of the
  *continuous* phase, so strides join without jumps) scaled by a fraction of the normative SD.
* transition stride (e.g. LW-SA, the stride landing on the new terrain): the old mode's
  pattern blended into the new one with a smoothstep over a per-transition phase window, so
  stance belongs (mostly) to the old terrain and the swing lands on the new one; windows and
  stride times per transition in ``patterns.TRANSITIONS``.
* sensors: see ``sensors``; ground truth heel strikes / toe-offs at the nearest sample.
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import patterns as P
from . import sensors as S

LW_PRESETS = {"LW_slow": 0.8, "LW_fast": 1.2}  # paper Table III treadmill speeds
CIRCUITS = {
    # hip-exo style laps (shared/data README): CCW = LW, RA, LW, SD, LW; CW = LW, SA, LW, RD, LW
    "CCW": ("LW-RA", "RA", "RA-LW", "LW", "LW-SD", "SD", "SD-LW", "LW"),
    "CW": ("LW-SA", "SA", "SA-LW", "LW", "LW-RD", "RD", "RD-LW", "LW"),
}


@dataclass
class GenConfig:
    """Generator settings; their defaults are ``SyntheticDataset``'s parameters."""

    rate_hz: float
    speed_mps: float
    ramp_incline_deg: float
    retraction_depth: float
    subject_scale: float
    stride_scale: float
    stride_time_cv: float
    tempo_drift: float
    fatigue: float
    noise_deg: float
    acc_noise_mps2: float
    bias_drift_deg_per_sqrt_s: float
    quantization_deg: float
    acc_quantization_mps2: float
    dropout_rate_hz: float
    dropout_duration_s: float
    dropout_fill: str
    spike_rate_hz: float
    spike_deg: float
    impact_acc_mps2: float
    impact_delay_s: float
    toe_off_acc_mps2: float


def stable_hash(*parts) -> int:
    return zlib.crc32("/".join(str(p) for p in parts).encode("utf-8"))


def rng_for(seed: int, *parts) -> np.random.Generator:
    """Generator seeded from the seed and a platform-independent hash of ``parts``."""
    return np.random.default_rng([int(seed) % (2**32), stable_hash(*parts)])


def _random_periodic(rng, n_funcs: int, n_harm: int = 4) -> np.ndarray:
    """``n_funcs`` smooth random periodic functions on the grid, ~unit rms (1/(1+h)^2 spectrum:
    personal deviations are mostly offset, amplitude and timing, little fine shape)."""
    out = np.zeros((n_funcs, P.GRID))
    norm = 1.0
    for h in range(0, n_harm + 1):
        amp = 1.0 / (1 + h) ** 2
        if h == 0:
            out += amp * rng.standard_normal((n_funcs, 1))
        else:
            norm += amp**2
            w = 2 * np.pi * h * P.S_GRID
            a, b = rng.standard_normal((2, n_funcs, 1)) * amp
            out += a * np.cos(w) + b * np.sin(w)
    return out / np.sqrt(norm)


def _warp(s, c) -> np.ndarray:
    """Monotone phase warp s + sum_j c_j sin(2 pi j s) / (2 pi j); c has shape (..., 3)."""
    out = np.array(s, dtype=float, copy=True)
    for j in range(c.shape[-1]):
        out = out + c[..., j] * np.sin(2 * np.pi * (j + 1) * s) / (2 * np.pi * (j + 1))
    return out


def _clip_warp(c: np.ndarray) -> np.ndarray:
    tot = np.abs(c).sum(axis=-1, keepdims=True)
    return c * np.minimum(1.0, 0.8 / np.maximum(tot, 1e-12))


def _bspline_noise(rng, n_ch: int, x: np.ndarray, per_cycle: int, n_cycles: int) -> np.ndarray:
    """Smooth unit-variance-ish noise: uniform cubic B-spline of iid N(0,1) coefficients,
    ``per_cycle`` knots per unit of ``x`` (C2-continuous, so strides join smoothly)."""
    coef = rng.standard_normal((n_ch, per_cycle * n_cycles + 4))
    # exact spline on a fine grid (8 points per knot interval), then linear interpolation
    xg = np.arange(per_cycle * n_cycles * 8 + 1) / (per_cycle * 8)
    u = xg * per_cycle
    i = np.clip(u.astype(np.int64), 0, per_cycle * n_cycles - 1)
    f = u - i
    b0 = (1 - f) ** 3 / 6
    b1 = (3 * f**3 - 6 * f**2 + 4) / 6
    b2 = (-3 * f**3 + 3 * f**2 + 3 * f + 1) / 6
    b3 = f**3 / 6
    yg = coef[:, i] * b0 + coef[:, i + 1] * b1 + coef[:, i + 2] * b2 + coef[:, i + 3] * b3
    out = np.stack([np.interp(x, xg, yg[c]) for c in range(n_ch)])
    return out / 0.69  # rms of the B-spline weights of iid unit coefficients ~0.69


@dataclass
class Person:
    """One simulated subject's stable personal patterns at one LW speed."""

    name: str
    mean: np.ndarray  # (5 modes, 3 joints, GRID)
    sd: np.ndarray  # (5, 3, GRID), within-subject stride-to-stride SD
    mu: np.ndarray  # (5, 3), cycle means
    stride_time: np.ndarray  # (5,) s
    toe_off: np.ndarray  # (5,)


def make_person(seed: int, subject: str, speed: float, cfg: GenConfig) -> Person:
    rng = rng_for(seed, subject, "person")  # independent of speed: same person at every speed
    pop = P.mode_templates(speed, cfg.ramp_incline_deg)
    nm, nj = len(P.STEADY), len(P.JOINTS)
    g_common = _random_periodic(rng, nj)
    g_mode = _random_periodic(rng, nm * nj).reshape(nm, nj, P.GRID)
    c_common = rng.normal(0, 0.08, 3)
    c_mode = rng.normal(0, 0.05, (nm, 3))
    cad_common = rng.normal(0, 0.07)
    cad_mode = rng.normal(0, 0.03, nm)
    retr = np.exp(rng.normal(0, 0.25, nm))  # personal retraction depth
    to_shift = rng.normal(0, 0.01, nm)
    ss = cfg.subject_scale
    mean = np.zeros((nm, nj, P.GRID))
    sd = np.zeros((nm, nj, P.GRID))
    st = np.zeros(nm)
    to = np.zeros(nm)
    t_lw = P.lw_stride_time(speed)
    for i, m in enumerate(P.STEADY):
        c = _clip_warp(ss * (c_common + c_mode[i]))
        w = _warp(P.S_GRID, c)
        for j, jn in enumerate(P.JOINTS):
            pm, psd = pop[m][jn]
            g = np.sqrt(0.5) * g_common[j] + np.sqrt(0.5) * g_mode[i, j]
            dev = ss * 0.95 * psd * g  # + warps -> between-subject SD ~ Bovi SD
            cur = np.interp(w, P.S_GRID, pm + dev)
            if jn == "thigh":  # personal retraction depth; depth 0 stays strictly off
                cur = P.set_retraction(cur, m, cfg.retraction_depth * (retr[i] if ss > 0 else 1.0))
            mean[i, j] = cur
            sd[i, j] = cfg.stride_scale * 0.55 * np.interp(w, P.S_GRID, psd)
        st[i] = t_lw * P.STRIDE_RATIO[m] * np.exp(ss * (cad_common + cad_mode[i]))
        base_to = P.lw_toe_off(speed) if m == "LW" else P.TOE_OFF[m]
        to[i] = base_to + ss * to_shift[i]
    mu = mean[..., :-1].mean(axis=-1)
    return Person(subject, mean, sd, mu, st, to)


def _split(mode: str) -> tuple[str, str]:
    base = "LW" if mode in LW_PRESETS else mode
    if "-" in base:
        a, b = base.split("-")
        return a, b
    return base, base


def generate_trial(person: Person, seq: list[str], rng: np.random.Generator, cfg: GenConfig,
                   speed: float) -> tuple[pd.DataFrame, dict]:
    """One trial of the stride-mode sequence ``seq`` (first and last strides are cut partially).

    Returns the sample table and a dict of per-stride ground truth (heel-strike times etc.).
    """
    idx = {m: i for i, m in enumerate(P.STEADY)}
    n = len(seq)
    splits = [_split(m) for m in seq]
    ia = np.array([idx[a] for a, _ in splits])
    ib = np.array([idx[b] for _, b in splits])
    trans = (ia != ib).astype(float)
    base_mode = [a for a, _ in splits]
    # transition blend window (phase) and stride time: patterns.TRANSITIONS
    tr_par = [P.TRANSITIONS.get(f"{a}-{b}", (1.0, 0.3, 0.9)) for a, b in splits]
    b_on = np.array([p[1] for p in tr_par])
    b_off = np.array([p[2] for p in tr_par])

    # ---- stride durations: AR(1) + tempo drift ---------------------------------------------
    # steady: the person's mode stride time; transition: the person's LW stride time x ratio
    i_lw = P.STEADY.index("LW")
    t_nom = np.where(ia == ib, person.stride_time[ia],
                     person.stride_time[i_lw] * np.array([p[0] for p in tr_par]))
    cv = cfg.stride_time_cv * np.array([P.CV_FACTOR[m] for m in base_mode])
    phi = 0.5
    e = rng.standard_normal(n)
    ar = np.empty(n)
    ar[0] = e[0]
    for i in range(1, n):
        ar[i] = phi * ar[i - 1] + np.sqrt(1 - phi**2) * e[i]
    prog = np.linspace(-0.5, 0.5, n)
    drift = 1.0 + rng.uniform(-1, 1) * cfg.tempo_drift * prog
    T = t_nom * np.maximum(1.0 + cv * ar, 0.5) * drift
    hs = np.concatenate([[0.0], np.cumsum(T)])  # hs[k] = start of stride k; hs[n] = end

    # ---- per-stride shape parameters --------------------------------------------------------
    c = _clip_warp(rng.normal(0, 0.06 * cfg.stride_scale, (n, 3)))
    fat = 1.0 - rng.uniform(0, 1) * cfg.fatigue * (prog + 0.5)
    amp = (1.0 + rng.normal(0, 0.03 * cfg.stride_scale, n)) * fat
    # slow per-stride offset wander (posture / trunk lean; AR(1), 0.8 deg): hip-exo LW trials
    # show a per-stride mean-angle SD of ~1.2 deg within a trial beside ~1.9 deg of shape SD
    off = np.empty(n)
    e_off = rng.standard_normal(n)
    off[0] = e_off[0]
    for i in range(1, n):
        off[i] = 0.8 * off[i - 1] + 0.6 * e_off[i]
    off *= 0.8 * cfg.stride_scale
    to_phase = person.toe_off[ia] + rng.normal(0, 0.008 * cfg.stride_scale, n)
    # toe-off moves with the stride's timing warp: solve w(s) = s_to (one Newton step)
    s_to = to_phase - (_warp(to_phase, c) - to_phase)
    imp = cfg.impact_acc_mps2 * np.array([P.IMPACT_FACTOR[b] for _, b in splits]) * np.exp(rng.normal(0, 0.15, n))
    swing_acc = np.array([0.5 * (P.FOOT_SWING_ACC[a] + P.FOOT_SWING_ACC[b]) for a, b in splits])
    swing_acc = swing_acc * np.exp(rng.normal(0, 0.1, n))
    rise = np.array([0.5 * (P.FOOT_RISE[a] + P.FOOT_RISE[b]) for a, b in splits])  # transitions: 1 step

    # ---- sample grid ------------------------------------------------------------------------
    rate = float(cfg.rate_hz)
    t0 = hs[0] + rng.uniform(0.2, 0.8) * T[0]
    t1 = hs[n - 1] + rng.uniform(0.2, 0.8) * T[n - 1]
    t = t0 + np.arange(int(np.floor((t1 - t0) * rate)) + 1) / rate
    k = np.clip(np.searchsorted(hs, t, side="right") - 1, 0, n - 1)
    s = (t - hs[k]) / T[k]
    phase_g = k + s
    sw = _warp(s, c[k])
    beta = trans[k] * P.smoothstep((s - b_on[k]) / (b_off[k] - b_on[k]))

    x = np.clip(sw, 0.0, 1.0) * (P.GRID - 1)
    i0 = np.minimum(x.astype(np.int64), P.GRID - 2)
    f = x - i0
    a_k = np.interp(phase_g, np.arange(n) + 0.5, amp)
    o_k = np.interp(phase_g, np.arange(n) + 0.5, off)
    nj = len(P.JOINTS)
    shape_noise = _bspline_noise(rng, nj, phase_g, per_cycle=6, n_cycles=n)
    out = {}
    flat_m = person.mean.ravel()  # (mode, joint, GRID) flattened: 1-D takes are fastest
    flat_s = person.sd.ravel()
    tm = np.flatnonzero(beta > 0)  # samples of transition strides (blend of two patterns)
    bt = beta[tm]
    base = ia[k] * (nj * P.GRID) + i0
    f1 = 1 - f
    for j, jn in enumerate(P.JOINTS):
        q = base + j * P.GRID
        v = flat_m.take(q) * f1 + flat_m.take(q + 1) * f
        sd = flat_s.take(q) * f1 + flat_s.take(q + 1) * f
        mu = person.mu[ia[k], j]
        if len(tm):
            qb = ib[k[tm]] * (nj * P.GRID) + j * P.GRID + i0[tm]
            ft = f[tm]
            vb = flat_m.take(qb) * (1 - ft) + flat_m.take(qb + 1) * ft
            sb = flat_s.take(qb) * (1 - ft) + flat_s.take(qb + 1) * ft
            v[tm] = (1 - bt) * v[tm] + bt * vb
            sd[tm] = (1 - bt) * sd[tm] + bt * sb
            mu[tm] = (1 - bt) * mu[tm] + bt * person.mu[ib[k[tm]], j]
        out[jn] = mu + a_k * (v - mu) + sd * shape_noise[j] + (o_k if jn == "thigh" else 0.0)

    # ---- foot vertical acceleration ---------------------------------------------------------
    s0 = s_to[k] - 0.08  # the foot sensor starts rising shortly before toe-off
    dur = (0.98 - s0) * T[k]
    # foot off the ground from heel rise to contact: lift bump + (stairs) net rise/descent
    lift = swing_acc[k] * dur**2 / S.LIFT_PEAK_ACC  # height giving that peak acceleration
    acc = S.swing_acc((s - s0) / (0.98 - s0), lift, rise[k], dur)
    acc += cfg.toe_off_acc_mps2 * np.exp(-0.5 * ((s - s_to[k]) * T[k] / 0.02) ** 2)
    # heel-strike transients, only near the contacts; averaged over one sample period (boxcar,
    # the sensor's anti-alias averaging) with sub-samples every <= 4 ms
    n_sub = int(np.ceil((1.0 / rate) / 0.004)) + 1
    offs = ((np.arange(n_sub) + 0.5) / n_sub - 0.5) / rate
    win = np.arange(-2, int(np.ceil(0.15 * rate)) + 2)
    first = np.ceil((hs[1:n] - t0) * rate).astype(np.int64)
    rows = first[:, None] + win[None, :]
    ok_rows = (rows >= 0) & (rows < len(t))
    rows_c = np.clip(rows, 0, len(t) - 1)
    tau = (t0 + rows_c / rate - hs[1:n, None])[..., None] + offs
    pulse = S.impact_pulse(tau, cfg.impact_delay_s).mean(axis=-1) * imp[1:n, None]
    np.add.at(acc, rows_c[ok_rows], pulse[ok_rows])
    acc = S.G + acc

    # ---- sensors ----------------------------------------------------------------------------
    n_s = len(t)
    drop = S.dropout_mask(n_s, cfg.dropout_rate_hz, rate, cfg.dropout_duration_s, rng)
    cols = {}
    for jn in P.JOINTS:
        y = S.angle_sensor(out[jn], rate, rng, cfg.noise_deg, cfg.bias_drift_deg_per_sqrt_s,
                           cfg.quantization_deg, cfg.spike_rate_hz, cfg.spike_deg)
        cols[jn] = S.apply_dropouts(y, drop, cfg.dropout_fill)
    acc = acc + cfg.acc_noise_mps2 * rng.standard_normal(n_s)
    if cfg.acc_quantization_mps2 > 0:
        acc = np.round(acc / cfg.acc_quantization_mps2) * cfg.acc_quantization_mps2
    acc = S.apply_dropouts(acc, drop, cfg.dropout_fill)

    # ---- ground truth -----------------------------------------------------------------------
    hs_in = hs[1:n]  # heel strikes inside the recording: starts of strides 1..n-1
    hs_idx = np.round((hs_in - t0) * rate).astype(np.int64)
    ok = (hs_idx >= 0) & (hs_idx < n_s)
    heel = np.zeros(n_s, dtype=bool)
    heel[hs_idx[ok]] = True
    to_t = hs[:n] + s_to * T
    to_idx = np.round((to_t - t0) * rate).astype(np.int64)
    toe = np.zeros(n_s, dtype=bool)
    toe[to_idx[(to_idx >= 0) & (to_idx < n_s)]] = True
    # labels change exactly at the flagged heel-strike samples (mode constant within a stride)
    k_lab = np.searchsorted(hs_idx, np.arange(n_s), side="right")  # stride 0 before the first flag
    labels = np.array(seq, dtype=object)[k_lab]
    v_stride = np.array([_stride_speed(m, speed, T_k, Tn) for m, T_k, Tn in zip(seq, T, t_nom)])
    df = pd.DataFrame({
        "time_s": t - t0,
        "thigh_deg": cols["thigh"],
        "knee_deg": cols["knee"],
        "ankle_deg": cols["ankle"],
        "foot_acc_up_mps2": acc,
        "heel_strike": heel,
        "toe_off": toe,
        "mode": labels,  # object array of str -> pandas str dtype without a numpy-unicode detour
        "speed_mps": v_stride[k_lab],
    })
    truth = {"hs_time_s": hs_in - t0, "stride_time_s": T[1 : n - 1], "stride_mode": list(seq[1 : n - 1]),
             "toe_off_time_s": to_t - t0}
    return df, truth


def _stride_speed(mode: str, speed: float, T: float, t_nom: float) -> float:
    a, b = _split(mode)

    def one(m):
        if m in ("SA", "SD"):
            return 2 * P.STAIR_TREAD_M / T  # two treads per stride
        return speed * t_nom / T  # constant stride length: speed follows cadence

    return 0.5 * (one(a) + one(b))
