"""Compiled closed loop of ``plant=prosthesis`` (one Numba pass per trial).

The phase, rate and mode the controller reads at every tick are known before the loop
runs (``phase_source: batch``: the job's, held; ``stream``: the tracker is fed the recorded
signals only, so it runs over the trial first), so the whole trial (controller tick +
semi-implicit Euler substeps) runs in one compiled loop. The tick is
:meth:`gaitexp.control.pd.OnlinePD.step` line by line (same operations in the same order,
no fast-math), the substeps are :meth:`ProsthesisPlant.simulate_trial`'s: the traces equal
the Python loop's bit for bit (``tests/test_prosthesis_kernel.py``). ``cache=True``:
compiled once per machine. OnlinePD stays the device API (one tick at a time).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..trials.label_columns import run_starts

DEG = math.pi / 180.0


def pack_splines(splines) -> tuple:
    """Flatten ScalarSplines into (knots, coef, knot_start, coef_start, n_int, uniform, inv_h) arrays."""
    knots = np.concatenate([np.asarray(sp.x, dtype=float) for sp in splines]) if splines else np.zeros(1)
    coef = np.concatenate([np.asarray(sp.c, dtype=float).reshape(-1, 4) for sp in splines]) if splines else np.zeros((1, 4))
    n_int = np.array([sp.n_int for sp in splines], dtype=np.int64)
    knot_start = np.concatenate(([0], np.cumsum(n_int + 1)[:-1])).astype(np.int64) if splines else np.zeros(0, np.int64)
    coef_start = np.concatenate(([0], np.cumsum(n_int)[:-1])).astype(np.int64) if splines else np.zeros(0, np.int64)
    uniform = np.array([sp.uniform for sp in splines], dtype=np.bool_)
    inv_h = np.array([sp.inv_h for sp in splines], dtype=float)
    return knots, coef, knot_start, coef_start, n_int, uniform, inv_h


def tick_splines(online, mode_tick) -> tuple[np.ndarray, tuple]:
    """Per tick (knee, ankle) spline index into :func:`pack_splines` (-1: no constraint), from the ticks' modes."""
    m = np.asarray(mode_tick, dtype=object)
    run_start = run_starts(m)
    index: dict = {}
    splines: list = []
    ids = np.empty((len(run_start), 2), dtype=np.int64)
    for r, k in enumerate(run_start):
        for j, sp in enumerate(online.splines(m[k])):
            if sp is None:
                ids[r, j] = -1
                continue
            i = index.get(id(sp))
            if i is None:
                i = index[id(sp)] = len(splines)
                splines.append(sp)
            ids[r, j] = i
    spl_tick = np.repeat(ids, np.diff(np.append(run_start, len(m))), axis=0)
    return spl_tick, pack_splines(splines)


@njit(cache=True, nogil=True)
def _spline_eval(s, rate, j, knots, coef, knot_start, coef_start, n_int, uniform, inv_h):
    """(g(s), g'(s) rate) of spline j: ScalarSpline's clamp and interval rule."""
    k0 = knot_start[j]
    n = n_int[j]
    x0 = knots[k0]
    x_end = knots[k0 + n]
    s = x0 if s < x0 else x_end if s > x_end else s
    if uniform[j]:
        i = int((s - x0) * inv_h[j])
        if i >= n:
            i = n - 1
    else:  # bisect_right(x, s) - 1
        lo, hi = 0, n + 1
        while lo < hi:
            mid = (lo + hi) // 2
            if s < knots[k0 + mid]:
                hi = mid
            else:
                lo = mid + 1
        i = lo - 1
        i = 0 if i < 0 else n - 1 if i >= n else i
    r = coef_start[j] + i
    a, b, c, d = coef[r, 0], coef[r, 1], coef[r, 2], coef[r, 3]
    u = s - knots[k0 + i]
    return ((a * u + b) * u + c) * u + d, ((3.0 * a * u + 2.0 * b) * u + c) * rate


@njit(cache=True, nogil=True)
def closed_loop_batch(
    tick_t, s_tick, rate_tick, spl_tick, knots, coef, knot_start, coef_start, n_int, uniform, inv_h,
    gains, filter_tau_s, drive_rate, max_current_k_a, max_current_a_a,
    th_g, thdd_g, n_sub, h, alpha0, beta0,
    mk_inv, ma_inv, ik, i_f, gk, gf, ck, ca, bk, ba, fk, fa, inv_eps, qk, qa,
    sim_a, sim_b, cur_k, cur_a, des_k, des_a,
):
    """One trial: per tick OnlinePD.step on the quantised encoders, driver clip, n_sub Euler substeps.

    ``filter_tau_s`` < 0: velocity filter off (weight 1). Fills sim_a/sim_b (rad, per substep,
    [0] = initial), cur_* (A, per tick) and des_* (deg, desired after each tick)."""
    n_ticks = tick_t.shape[0]
    alpha, dalpha, beta, dbeta = alpha0, 0.0, beta0, 0.0
    sim_a[0], sim_b[0] = alpha, beta
    prev_t = math.nan
    prev = np.array([math.nan, math.nan])
    vel = np.zeros(2)
    des = np.array([math.nan, math.nan])
    des_rate = np.zeros(2)
    out = np.zeros(2)
    step = 0
    for k in range(n_ticks):
        t_s = tick_t[k]
        s_tilde = s_tick[k]
        rate_per_s = rate_tick[k]
        # encoders: Python round (half to even) == np.rint
        enc_k = np.rint((alpha / DEG) / qk) * qk if qk > 0 else alpha / DEG
        enc_a = np.rint((beta / DEG) / qa) * qa if qa > 0 else beta / DEG
        # --- OnlinePD.step ---
        dt = t_s - prev_t
        first = not dt > 0.0
        if first:
            w = 1.0
        elif filter_tau_s < 0.0:
            w = 1.0
        else:
            w = dt / (dt + filter_tau_s)
        prev_t = t_s
        out[0] = 0.0
        out[1] = 0.0
        for j in range(2):
            angle = enc_k if j == 0 else enc_a
            sp = spl_tick[k, j]
            if sp < 0:
                des[j] = math.nan
                continue
            if s_tilde == s_tilde:
                des[j], des_rate[j] = _spline_eval(s_tilde, rate_per_s, sp, knots, coef, knot_start, coef_start,
                                                   n_int, uniform, inv_h)
            if drive_rate:
                vel[j] = (dalpha if j == 0 else dbeta) / DEG
            elif not first and prev[j] == prev[j]:
                vel[j] += w * ((angle - prev[j]) / dt - vel[j])
            prev[j] = angle
            a_d = des[j]
            if a_d != a_d:
                continue
            kp, kd, lim = gains[3 * j], gains[3 * j + 1], gains[3 * j + 2]
            i_cmd = kp * (a_d - angle) + kd * (des_rate[j] - vel[j])
            i_cmd = lim if i_cmd > lim else -lim if i_cmd < -lim else i_cmd
            out[j] = i_cmd
        des_k[k], des_a[k] = des[0], des[1]
        # --- driver clip, zero-order hold, semi-implicit Euler ---
        i_k, i_a = out[0], out[1]
        i_k = max_current_k_a if i_k > max_current_k_a else -max_current_k_a if i_k < -max_current_k_a else i_k
        i_a = max_current_a_a if i_a > max_current_a_a else -max_current_a_a if i_a < -max_current_a_a else i_a
        cur_k[k], cur_a[k] = i_k, i_a
        tau_k, tau_a = ck * i_k, ca * i_a
        for _ in range(n_sub):
            th, thdd = th_g[step], thdd_g[step]
            zk = dalpha * inv_eps
            zk = 1.0 if zk > 1.0 else -1.0 if zk < -1.0 else zk
            acc_k = mk_inv * (tau_k + ik * thdd + gk * math.sin(th - alpha) - bk * dalpha - fk * zk)
            psi = th - alpha
            za = dbeta * inv_eps
            za = 1.0 if za > 1.0 else -1.0 if za < -1.0 else za
            acc_a = ma_inv * (tau_a - i_f * (thdd - acc_k) - gf * math.cos(psi + beta) - ba * dbeta - fa * za)
            dalpha += h * acc_k
            alpha += h * dalpha
            dbeta += h * acc_a
            beta += h * dbeta
            step += 1
            sim_a[step], sim_b[step] = alpha, beta
