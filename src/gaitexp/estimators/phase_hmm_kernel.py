"""Compiled forward filter of ``estimator=phase_hmm`` (batch path and streaming twin alike).

One sample is :func:`hmm_step`: predict (mix the rate levels, shift every rate level's phase
distribution by its rate x dt and blur it by the phase diffusion), weigh by the thigh
likelihood and read the phase as the circular mean. The batch path, :func:`hmm_run`, calls
the same step for every sample of a recording, so both give the same numbers to the bit
(no fast-math). ``cache=True``: compiled once per machine, loaded from ``__pycache__``.

Three arrays, so that a streaming call stays cheap (numba's dispatch costs ~50 ns an array):

* ``tab`` (models x N_TABLES x bins): per model and phase bin the thigh mean (deg), velocity
  mean (deg/s), the inverse covariance's three entries, its log-determinant, the thigh
  variance, the cos and sin of the bin's phase angle; row ``RATE``: the model's mean cadence
  (Hz) in every bin;
* ``par``: likelihood weight, phase diffusion (cycles^2/s), rate switches per s, leak per s,
  velocity window (s), longest time step within a recording (s), then the rate levels
  (cadence ratios);
* ``state`` (:func:`new_state`, owned by the caller), one flat array: the posterior and the
  prior (levels x bins each, level by level), work space (bins + MAX_TAPS: one level's wrapped
  distribution; the likelihood, then the phase marginal, per bin), the shift kernels (levels x
  MAX_TAPS weights, then each level's first offset and width), N_SCALARS scalars (``KER_DT`` ...),
  then the ring (times, then values: the last finite thigh samples, for the velocity). All
  NaN when new.

A sample is a break (a new recording: uniform phase and rate, empty ring) when its time is not
after the previous one's or more than the longest step later (``recording.is_break``'s test),
so always at a stream's first sample. The shift kernels depend on dt and the model only: they
are kept from the previous sample and computed again (the same arithmetic) when either changes.

Every number is computed as in the C export (``export/c_phase_hmm.py``), operation for
operation; only the loops are arranged for LLVM to vectorise them without reordering a sum:
the mixing runs over consecutive bins, and the shift kernel's sum takes four taps at a time
over all bins, each bin's terms still added in tap order.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

MAX_TAPS = 64  # one shift kernel: shift +- 4 standard deviations of the phase diffusion, in bins
N_TABLES = 10  # rows of ``tab`` per model
MU_X, MU_V, IA, IB, IC, LDET, VAR_X, COS, SIN, RATE = range(N_TABLES)
N_PAR = 6  # settings in ``par`` before the rate levels
WEIGHT, DIFFUSION, SWITCH, LEAK, WINDOW, MAX_GAP = range(N_PAR)
# the scalars of ``state``: the shift kernels' dt and model, the previous sample's time, the ring's next slot and count
N_SCALARS = 5
KER_DT, KER_M, PREV_T, RING_NEXT, RING_COUNT = range(N_SCALARS)


def state_size(n_levels: int, n_bins: int, ring_size: int) -> int:
    """Length of :func:`hmm_step`'s ``state`` (the layout in the module docstring)."""
    return 2 * n_levels * n_bins + n_bins + MAX_TAPS + n_levels * (MAX_TAPS + 2) + N_SCALARS + 2 * ring_size


def new_state(n_levels: int, n_bins: int, ring_size: int) -> np.ndarray:
    """A fresh ``state`` of :func:`hmm_step` (all NaN)."""
    return np.full(state_size(n_levels, n_bins, ring_size), np.nan)


@njit(cache=True, inline="always")
def _velocity(t_s, x, sc, hist_t, hist_x, window_s):
    """(x - x(t - window_s)) / window_s, x(t - window_s) interpolated between the two ring samples
    around it; NaN when the ring does not reach that far back. Then x joins the ring."""
    n_ring = hist_t.shape[0]
    nxt = int(sc[RING_NEXT])
    count = int(sc[RING_COUNT])
    vel = math.nan
    t_back = t_s - window_s
    newer_t = t_s
    newer_x = x
    for j in range(count):
        i = (nxt - 1 - j) % n_ring
        if hist_t[i] <= t_back:
            w = (t_back - hist_t[i]) / (newer_t - hist_t[i])
            x_back = hist_x[i] + w * (newer_x - hist_x[i])
            vel = (x - x_back) / window_s
            break
        newer_t = hist_t[i]
        newer_x = hist_x[i]
    hist_t[nxt] = t_s
    hist_x[nxt] = x
    sc[RING_NEXT] = (nxt + 1) % n_ring
    if count < n_ring:
        sc[RING_COUNT] = count + 1
    return vel


@njit(cache=True, inline="always")
def _shift_kernels(dt, rate, n_k, levels, sd, ker):
    """Per rate level r the normalised Gaussian weights of its shift (rate x level x dt, in bins)
    into ``ker[r * MAX_TAPS:][:n_t]``, its first offset ``lo`` and width ``n_t`` after all the weights."""
    n_r = levels.shape[0]
    for r in range(n_r):
        shift = rate * levels[r] * dt * n_k
        lo = int(math.floor(shift - 4.0 * sd))
        n_t = int(math.ceil(shift + 4.0 * sd)) - lo + 1
        if n_t > MAX_TAPS:
            n_t = MAX_TAPS
        w_r = ker[r * MAX_TAPS:(r + 1) * MAX_TAPS]
        tot = 0.0
        for j in range(n_t):
            z = (lo + j - shift) / sd
            w = math.exp(-0.5 * z * z)
            w_r[j] = w
            tot += w
        for j in range(n_t):
            w_r[j] /= tot
        ker[n_r * MAX_TAPS + r] = lo
        ker[n_r * MAX_TAPS + n_r + r] = n_t


@njit(cache=True, inline="always")
def _predict(dt, m, n_k, post, prior, ext, ker, sc, tab, par):
    """prior = the posterior one step ``dt`` on: rate levels mixed, each level's phase shifted and blurred.

    Level r's mixed distribution, wrapped, goes into ``ext[:n_k + n_t - 1]`` so that the shift
    kernel's sum prior[k] = sum_j w_j mixed[(k - lo - j) mod n_k] = sum_j w_j ext[k + n_t - 1 - j]
    runs without a modulo, four taps a pass over all k (vectorised; each k's terms still added in tap order)."""
    levels = par[N_PAR:]
    n_r = levels.shape[0]
    eps = par[SWITCH] * dt
    if eps > 0.5:
        eps = 0.5
    sd = math.sqrt(par[DIFFUSION] * dt) * n_k
    if sd < 0.3:
        sd = 0.3
    if dt != sc[KER_DT] or m != sc[KER_M]:
        _shift_kernels(dt, tab[m, RATE, 0], n_k, levels, sd, ker)
        sc[KER_DT] = dt
        sc[KER_M] = m
    for r in range(n_r):
        lo = int(ker[n_r * MAX_TAPS + r])
        n_t = int(ker[n_r * MAX_TAPS + n_r + r])
        w_r = ker[r * MAX_TAPS:(r + 1) * MAX_TAPS]
        r_lo = r - 1 if r > 0 else r
        r_hi = r + 1 if r < n_r - 1 else r
        p_r = post[r * n_k:(r + 1) * n_k]
        p_lo = post[r_lo * n_k:(r_lo + 1) * n_k]
        p_hi = post[r_hi * n_k:(r_hi + 1) * n_k]
        n_ext = n_k + n_t - 1
        i = 0
        k0 = (-lo - (n_t - 1)) % n_k
        while i < n_ext:  # ext[i]: bin (k0 + i) mod n_k, in runs of consecutive bins
            run = min(n_ext - i, n_k - k0)
            dst = ext[i:i + run]
            a = p_r[k0:k0 + run]
            b = p_lo[k0:k0 + run]
            c = p_hi[k0:k0 + run]
            for q in range(run):
                dst[q] = (1.0 - eps) * a[q] + 0.5 * eps * (b[q] + c[q])
            i += run
            k0 = 0
        pr = prior[r * n_k:(r + 1) * n_k]
        for k in range(n_k):
            pr[k] = 0.0
        j = 0
        while j + 4 <= n_t:
            w0 = w_r[j]
            w1 = w_r[j + 1]
            w2 = w_r[j + 2]
            w3 = w_r[j + 3]
            e0 = ext[n_t - 1 - j:n_t - 1 - j + n_k]
            e1 = ext[n_t - 2 - j:n_t - 2 - j + n_k]
            e2 = ext[n_t - 3 - j:n_t - 3 - j + n_k]
            e3 = ext[n_t - 4 - j:n_t - 4 - j + n_k]
            for k in range(n_k):
                pr[k] = (((pr[k] + w0 * e0[k]) + w1 * e1[k]) + w2 * e2[k]) + w3 * e3[k]
            j += 4
        while j < n_t:
            w = w_r[j]
            e = ext[n_t - 1 - j:n_t - 1 - j + n_k]
            for k in range(n_k):
                pr[k] += w * e[k]
            j += 1


@njit(cache=True)
def hmm_step(t_s, x, m, state, tab, par):
    """One sample ``x`` (thigh, deg) at ``t_s`` with model ``m``. Returns the phase in [0, 1), NaN
    for NaN input."""
    n_k = tab.shape[2]
    n_r = par.shape[0] - N_PAR
    n_p = n_r * n_k  # post[r * n_k + k]: level r, bin k (prior alike)
    post = state[:n_p]
    prior = state[n_p:2 * n_p]
    o = 2 * n_p
    work = state[o:o + n_k + MAX_TAPS]
    o += n_k + MAX_TAPS
    ker = state[o:o + n_r * (MAX_TAPS + 2)]
    o += n_r * (MAX_TAPS + 2)
    sc = state[o:o + N_SCALARS]
    o += N_SCALARS
    n_ring = (state.shape[0] - o) // 2
    hist_t = state[o:o + n_ring]
    hist_x = state[o + n_ring:o + 2 * n_ring]
    prev_t = sc[PREV_T]
    dt = 0.0
    if not (t_s > prev_t and t_s - prev_t <= par[MAX_GAP]):  # a break (recording.is_break)
        u = 1.0 / (n_r * n_k)
        for i in range(n_p):
            prior[i] = u
        sc[RING_NEXT] = 0.0
        sc[RING_COUNT] = 0.0
        sc[KER_DT] = math.nan
    else:
        dt = t_s - prev_t
        _predict(dt, m, n_k, post, prior, work, ker, sc, tab, par)
    sc[PREV_T] = t_s
    if not math.isfinite(x):
        tot = 0.0
        for i in range(n_p):
            tot += prior[i]
        for i in range(n_p):
            post[i] = prior[i] / tot
        return math.nan
    v = _velocity(t_s, x, sc, hist_t, hist_x, par[WINDOW])
    has_v = math.isfinite(v)
    weight = par[WEIGHT]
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
            p = prior[r * n_k + k] * work[k]
            post[r * n_k + k] = p
            tot += p
    leak = par[LEAK] * dt
    if leak > 1.0:
        leak = 1.0
    floor = leak / (n_r * n_k)
    keep = (1.0 - leak) / tot
    for k in range(n_k):
        work[k] = 0.0
    for r in range(n_r):
        p_r = post[r * n_k:(r + 1) * n_k]
        for k in range(n_k):
            p = p_r[k] * keep + floor
            p_r[k] = p
            work[k] += p
    zc = 0.0
    zs = 0.0
    for k in range(n_k):
        zc += work[k] * tm[COS, k]
        zs += work[k] * tm[SIN, k]
    s = math.atan2(zs, zc) / (2.0 * math.pi)
    return s + 1.0 if s < 0.0 else s


@njit(cache=True, nogil=True)
def hmm_run(time_s, x, model, state, tab, par, out):
    """:func:`hmm_step` over every sample (``state`` fresh: its first sample is a break)."""
    for i in range(time_s.shape[0]):
        out[i] = hmm_step(time_s[i], x[i], model[i], state, tab, par)
