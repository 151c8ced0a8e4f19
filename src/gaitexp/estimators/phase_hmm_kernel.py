"""Compiled forward filter of ``estimator=phase_hmm`` (batch path and streaming twin alike).

One sample is :func:`hmm_step`: predict (mix the rate levels, shift every rate level's phase
distribution by its rate x dt and blur it by the phase diffusion), weigh by the thigh
likelihood and read the phase as the circular mean. The batch path, :func:`hmm_run`, calls
the same step for every sample of a recording, so both give the same numbers to the bit
(no fast-math). ``cache=True``: compiled once per machine, loaded from ``__pycache__``.

Arrays (few, so that a streaming call stays cheap):

* ``tab`` (models x 7 x bins): per model and phase bin the thigh mean (deg), velocity mean
  (deg/s), the inverse covariance's three entries, its log-determinant, the thigh variance;
* ``rate_hz`` (models): the mean cadence; ``levels`` (rate levels): cadence ratios;
  ``trig`` (2 x bins): cos and sin of each bin's phase angle;
* ``par``: likelihood weight, phase diffusion (cycles^2/s), rate switches per s, leak per s,
  velocity window (s);
* state, owned by the caller: ``dist`` (2 x levels x bins: the posterior, then work space),
  ``work`` (bins + 2 MAX_TAPS: one level's wrapped distribution, later the log-likelihood per bin;
  one shift kernel's weights), ``hist``
  (2 x ring: the last finite thigh samples' times and values) with ``ring`` = (next slot,
  count), ``clock`` = [previous sample time]. The first sample of a stream is always a break
  (``stream_breaks`` / ``is_break``), so a fresh state needs no initialising.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

MAX_TAPS = 64  # one shift kernel: shift +- 4 standard deviations of the phase diffusion, in bins
N_TABLES = 7  # rows of ``tab`` per model
MU_X, MU_V, IA, IB, IC, LDET, VAR_X = range(N_TABLES)


@njit(cache=True, inline="always")
def _velocity(t_s, x, hist, ring, window_s):
    """(x - x(t - window_s)) / window_s, x(t - window_s) interpolated between the two ring samples
    around it; NaN when the ring does not reach that far back. Then x joins the ring."""
    n_ring = hist.shape[1]
    count = ring[1]
    vel = math.nan
    t_back = t_s - window_s
    newer_t = t_s
    newer_x = x
    for j in range(count):
        i = (ring[0] - 1 - j) % n_ring
        if hist[0, i] <= t_back:
            w = (t_back - hist[0, i]) / (newer_t - hist[0, i])
            x_back = hist[1, i] + w * (newer_x - hist[1, i])
            vel = (x - x_back) / window_s
            break
        newer_t = hist[0, i]
        newer_x = hist[1, i]
    hist[0, ring[0]] = t_s
    hist[1, ring[0]] = x
    ring[0] = (ring[0] + 1) % n_ring
    if count < n_ring:
        ring[1] = count + 1
    return vel


@njit(cache=True, inline="always")
def _predict(dt, m, post, prior, work, rate_hz, levels, par):
    """prior = the posterior one step ``dt`` on: rate levels mixed, each level's phase shifted and blurred.

    Level r's mixed distribution, wrapped, goes into ``work[:n_k + n_t - 1]`` (``ext``) so that the
    shift kernel's sum prior[k] = sum_j w_j mixed[(k - lo - j) mod n_k] = sum_j w_j ext[k + n_t - 1 - j]
    runs without a modulo; the kernel's weights sit in ``work[-MAX_TAPS:]``."""
    n_r, n_k = post.shape
    taps0 = work.shape[0] - MAX_TAPS
    eps = par[2] * dt
    if eps > 0.5:
        eps = 0.5
    sd = math.sqrt(par[1] * dt) * n_k
    if sd < 0.3:
        sd = 0.3
    for r in range(n_r):
        shift = rate_hz[m] * levels[r] * dt * n_k
        lo = int(math.floor(shift - 4.0 * sd))
        n_t = int(math.ceil(shift + 4.0 * sd)) - lo + 1
        if n_t > MAX_TAPS:
            n_t = MAX_TAPS
        tot = 0.0
        for j in range(n_t):
            z = (lo + j - shift) / sd
            w = math.exp(-0.5 * z * z)
            work[taps0 + j] = w
            tot += w
        for j in range(n_t):
            work[taps0 + j] /= tot
        r_lo = r - 1 if r > 0 else r
        r_hi = r + 1 if r < n_r - 1 else r
        base = (-lo - (n_t - 1)) % n_k
        k = base
        for i in range(n_k + n_t - 1):  # k = (base + i) mod n_k, counted
            work[i] = (1.0 - eps) * post[r, k] + 0.5 * eps * (post[r_lo, k] + post[r_hi, k])
            k += 1
            if k == n_k:
                k = 0
        for k in range(n_k):
            acc = 0.0
            for j in range(n_t):
                acc += work[taps0 + j] * work[k + n_t - 1 - j]
            prior[r, k] = acc


@njit(cache=True, nogil=True)
def hmm_step(t_s, x, m, brk, dist, work, hist, ring, clock, tab, rate_hz, levels, trig, par):
    """One sample ``x`` (thigh, deg) at ``t_s`` with model ``m``; ``brk``: a new recording starts
    here (uniform phase and rate, empty history; always so at a stream's first sample). Returns
    the phase in [0, 1), NaN for NaN input."""
    post = dist[0]
    prior = dist[1]
    n_r, n_k = post.shape
    dt = 0.0
    if brk:
        u = 1.0 / (n_r * n_k)
        for r in range(n_r):
            for k in range(n_k):
                prior[r, k] = u
        ring[0] = 0
        ring[1] = 0
    else:
        dt = t_s - clock[0]
        _predict(dt, m, post, prior, work, rate_hz, levels, par)
    clock[0] = t_s
    if not math.isfinite(x):
        tot = 0.0
        for r in range(n_r):
            for k in range(n_k):
                tot += prior[r, k]
        for r in range(n_r):
            for k in range(n_k):
                post[r, k] = prior[r, k] / tot
        return math.nan
    v = _velocity(t_s, x, hist, ring, par[4])
    has_v = math.isfinite(v)
    weight = par[0]
    ll_max = -math.inf
    tm = tab[m]
    for k in range(n_k):
        d0 = x - tm[MU_X, k]
        if has_v:
            d1 = v - tm[MU_V, k]
            ll = -0.5 * weight * (tm[IA, k] * d0 * d0 + 2.0 * tm[IB, k] * d0 * d1 + tm[IC, k] * d1 * d1 + tm[LDET, k])
        else:
            ll = -0.5 * weight * (d0 * d0 / tm[VAR_X, k] + math.log(tm[VAR_X, k]))
        work[k] = ll
        if ll > ll_max:
            ll_max = ll
    for k in range(n_k):
        work[k] = math.exp(work[k] - ll_max)
    tot = 0.0
    for r in range(n_r):
        for k in range(n_k):
            p = prior[r, k] * work[k]
            post[r, k] = p
            tot += p
    leak = par[3] * dt
    if leak > 1.0:
        leak = 1.0
    floor = leak / (n_r * n_k)
    keep = (1.0 - leak) / tot
    for k in range(n_k):
        work[k] = 0.0
    for r in range(n_r):
        for k in range(n_k):
            p = post[r, k] * keep + floor
            post[r, k] = p
            work[k] += p
    zc = 0.0
    zs = 0.0
    for k in range(n_k):
        zc += work[k] * trig[0, k]
        zs += work[k] * trig[1, k]
    s = math.atan2(zs, zc) / (2.0 * math.pi)
    return s + 1.0 if s < 0.0 else s


def new_state(n_levels: int, n_bins: int, ring_size: int):
    """Fresh state arrays of :func:`hmm_step`: (dist, work, hist, ring, clock)."""
    return (np.empty((2, n_levels, n_bins)), np.empty(n_bins + 2 * MAX_TAPS), np.empty((2, ring_size)),
            np.zeros(2, dtype=np.int64), np.zeros(1))


@njit(cache=True, nogil=True)
def hmm_run(time_s, x, model, brk, dist, work, hist, ring, clock, tab, rate_hz, levels, trig, par, out):
    """:func:`hmm_step` over every sample (``brk``: ``stream_breaks``, true at sample 0: a fresh state there)."""
    for i in range(time_s.shape[0]):
        out[i] = hmm_step(time_s[i], x[i], model[i], brk[i], dist, work, hist, ring, clock, tab, rate_hz, levels,
                          trig, par)
