"""C text of ``estimator=phase_hmm``: the forward filter over phase bins x cadence levels.

``phase_hmm_kernel.hmm_step`` (with ``_predict`` and ``_velocity``) and ``OnlinePhaseHmm.update``
written out with the same operation order: the thigh history ring for the velocity, the
prediction (rate levels mixed, each level's distribution shifted and blurred by a Gaussian
kernel of its cadence x dt), the tempered (thigh, velocity) likelihood per bin, the uniform
leak and the circular mean. Timestamps and the velocity's interpolation weight are doubles in
both builds, the distributions ``gaitexp_real``. As in the kernel, the shift kernels are kept in
the state and made again only when dt or the model row changes, or after a break; the mixing
runs over stretches of consecutive bins and the shift kernel's sum takes four taps a pass over
all bins (each bin's terms still added in tap order from 0), so that the compiler can vectorise
both without reordering a sum (no fast-math): the same numbers as the kernel's.
"""
from __future__ import annotations

import math


def _arr(values) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def state_fields(est: dict) -> str:
    r, k, ring, taps = len(est["levels"]), est["n_bins"], est["ring"], est["max_taps"]
    return f"""    gaitexp_real post[{r}][{k}], prior[{r}][{k}]; /* the posterior over cadence level x phase bin, work space */
    gaitexp_real work[{k + taps}];       /* one level's wrapped distribution / the likelihood, then the phase marginal */
    gaitexp_real ker_w[{r}][{taps}];     /* the shift kernels: level r's normalised weights, first offset, width */
    int ker_lo[{r}], ker_n[{r}];
    gaitexp_real ker_dt;                  /* the dt and model row they were made for; ker_m -1: none */
    int ker_m;
    gaitexp_time hist_t[{ring}];             /* the last finite thigh samples (velocity), next slot `ring_next` */
    gaitexp_real hist_x[{ring}];
    int ring_next, ring_count;
    gaitexp_time prev_t;
"""


def tables(est: dict) -> tuple[list[str], list[str]]:
    m, k, r = len(est["tab"]), est["n_bins"], len(est["levels"])
    fields = [f"    gaitexp_real hmm_tab[{m}][7][{k}]; /* mu_x, mu_v, ia, ib, ic, ldet, var_x per model and phase bin */",
              f"    gaitexp_real hmm_rate_hz[{m}];     /* the model's mean cadence */",
              f"    gaitexp_real hmm_levels[{r}];      /* cadence ratios */",
              f"    gaitexp_real hmm_trig[2][{k}];     /* cos, sin of each bin's phase angle */",
              f"    short est_row[{len(est['row_of_mode'])}];"]
    ang = [2.0 * math.pi * i / k for i in range(k)]
    init = ["    {" + ", ".join("{" + ", ".join(_arr(row) for row in mod) + "}" for mod in est["tab"]) + "}",
            "    " + _arr(est["rate_hz"]), "    " + _arr(est["levels"]),
            "    {" + _arr([math.cos(a) for a in ang]) + ", " + _arr([math.sin(a) for a in ang]) + "}",
            "    {" + ", ".join(str(int(v)) for v in est["row_of_mode"]) + "}"]
    return fields, init


def code(est: dict) -> tuple[str, str, str]:
    """(static functions, init statement, update call)."""
    r, k, ring, taps = len(est["levels"]), est["n_bins"], est["ring"], est["max_taps"]
    w_like, diff, switch, leak_s, window = (repr(float(v)) for v in est["par"])
    fn = f"""
/* OnlinePhaseHmm (estimators/phase_hmm.py; phase_hmm_kernel.hmm_step) */
static void est_init(gaitexp_estimator_state *e) {{
    e->ring_next = e->ring_count = 0;
    e->ker_m = -1; /* no shift kernels yet */
    e->ker_dt = GX_C(0.0);
    e->prev_t = GX_TNAN;
}}

static gaitexp_real hmm_velocity(gaitexp_estimator_state *e, gaitexp_time t_s, gaitexp_real x) {{
    gaitexp_time t_back = t_s - GX_D({window}), newer_t = t_s;
    gaitexp_real newer_x = x, vel = GX_NAN;
    int j, i;
    for (j = 0; j < e->ring_count; ++j) {{
        i = ((e->ring_next - 1 - j) % {ring} + {ring}) % {ring};
        if (e->hist_t[i] <= t_back) {{
            gaitexp_time w = (t_back - e->hist_t[i]) / (newer_t - e->hist_t[i]);
            gaitexp_real x_back = e->hist_x[i] + (gaitexp_real)w * (newer_x - e->hist_x[i]);
            vel = (x - x_back) / GX_C({window});
            break;
        }}
        newer_t = e->hist_t[i];
        newer_x = e->hist_x[i];
    }}
    e->hist_t[e->ring_next] = t_s;
    e->hist_x[e->ring_next] = x;
    e->ring_next = (e->ring_next + 1) % {ring};
    if (e->ring_count < {ring}) e->ring_count++;
    return vel;
}}

static void hmm_kernels(gaitexp_estimator_state *e, gaitexp_real dt, int m) {{ /* phase_hmm_kernel._shift_kernels */
    gaitexp_real sd = GX_SQRT(GX_C({diff}) * dt) * GX_C({k}.0);
    int r, j;
    if (sd < GX_C(0.3)) sd = GX_C(0.3);
    for (r = 0; r < {r}; ++r) {{
        gaitexp_real shift = GX.hmm_rate_hz[m] * GX.hmm_levels[r] * dt * GX_C({k}.0), tot = GX_C(0.0), *w_r = e->ker_w[r];
        int lo = (int)GX_FLOOR(shift - GX_C(4.0) * sd), n_t;
        n_t = (int)GX_CEIL(shift + GX_C(4.0) * sd) - lo + 1;
        if (n_t > {taps}) n_t = {taps};
        for (j = 0; j < n_t; ++j) {{
            gaitexp_real z = ((gaitexp_real)(lo + j) - shift) / sd, w = GX_EXP(GX_C(-0.5) * z * z);
            w_r[j] = w;
            tot += w;
        }}
        for (j = 0; j < n_t; ++j) w_r[j] /= tot;
        e->ker_lo[r] = lo;
        e->ker_n[r] = n_t;
    }}
    e->ker_dt = dt;
    e->ker_m = m;
}}

/* The loops of hmm_predict, with restrict arguments so that the compiler may vectorise them (no reordering:
   each element is computed by the same operations in the same order). */
static void hmm_mix(gaitexp_real *restrict dst, const gaitexp_real *restrict a, const gaitexp_real *restrict b,
                    const gaitexp_real *restrict c, int n, gaitexp_real eps) {{
    int q;
    for (q = 0; q < n; ++q) dst[q] = (GX_C(1.0) - eps) * a[q] + GX_C(0.5) * eps * (b[q] + c[q]);
}}

static void hmm_taps4(gaitexp_real *restrict pr, const gaitexp_real *restrict e0, gaitexp_real w0, gaitexp_real w1,
                      gaitexp_real w2, gaitexp_real w3) {{ /* taps j .. j + 3: e0 = ext + n_t - 1 - j */
    int i;
    for (i = 0; i < {k}; ++i) pr[i] = (((pr[i] + w0 * e0[i]) + w1 * e0[i - 1]) + w2 * e0[i - 2]) + w3 * e0[i - 3];
}}

static void hmm_tap1(gaitexp_real *restrict pr, const gaitexp_real *restrict e0, gaitexp_real w) {{
    int i;
    for (i = 0; i < {k}; ++i) pr[i] += w * e0[i];
}}

/* prior = the posterior one step dt on. Level r's mixed distribution, wrapped, goes into ext[0 .. {k} + n_t - 2]
   (in runs of consecutive bins) so that prior[k] = sum_j w_j ext[k + n_t - 1 - j] needs no modulo; the sum takes
   four taps a pass over all bins, each bin's terms still added in tap order from 0 (phase_hmm_kernel._predict). */
static void hmm_predict(gaitexp_estimator_state *e, gaitexp_real dt, int m) {{
    gaitexp_real *ext = e->work;
    gaitexp_real eps = GX_C({switch}) * dt;
    int r, j, i, run;
    if (eps > GX_C(0.5)) eps = GX_C(0.5);
    if (m != e->ker_m || dt != e->ker_dt) hmm_kernels(e, dt, m); /* the kernels depend on dt and the model only */
    for (r = 0; r < {r}; ++r) {{
        const gaitexp_real *w_r = e->ker_w[r];
        const int lo = e->ker_lo[r], n_t = e->ker_n[r], n_ext = {k} + n_t - 1;
        const int r_lo = r > 0 ? r - 1 : r, r_hi = r < {r - 1} ? r + 1 : r;
        gaitexp_real *pr = e->prior[r];
        int k0 = ((-lo - (n_t - 1)) % {k} + {k}) % {k};
        for (i = 0; i < n_ext; i += run, k0 = 0) {{ /* ext[i]: bin (k0 + i) mod {k} */
            run = n_ext - i < {k} - k0 ? n_ext - i : {k} - k0;
            hmm_mix(ext + i, e->post[r] + k0, e->post[r_lo] + k0, e->post[r_hi] + k0, run, eps);
        }}
        for (i = 0; i < {k}; ++i) pr[i] = GX_C(0.0);
        for (j = 0; j + 4 <= n_t; j += 4) hmm_taps4(pr, ext + (n_t - 1 - j), w_r[j], w_r[j + 1], w_r[j + 2], w_r[j + 3]);
        for (; j < n_t; ++j) hmm_tap1(pr, ext + (n_t - 1 - j), w_r[j]);
    }}
}}

static gaitexp_real est_update(gaitexp_estimator_state *e, gaitexp_time t_s, gaitexp_real x, int mode) {{
    const int m = GX.est_row[mode];
    const gaitexp_real (*tm)[{k}] = GX.hmm_tab[m];
    gaitexp_real dt = GX_C(0.0), v, ll, ll_max, tot, keep, floor_p, lk, zc, zs, s, *work = e->work;
    int brk = !(t_s > e->prev_t && t_s - e->prev_t <= {est['max_gap_s']!r}), r, i, has_v; /* recording.is_break */
    if (brk) {{ /* always at the first sample: prev_t is NaN */
        for (r = 0; r < {r}; ++r)
            for (i = 0; i < {k}; ++i) e->prior[r][i] = GX_C({1.0 / (r * k)!r});
        e->ring_next = e->ring_count = 0;
        e->ker_m = -1; /* the shift kernels are made again after a break */
    }} else {{
        dt = (gaitexp_real)(t_s - e->prev_t);
        hmm_predict(e, dt, m);
    }}
    e->prev_t = t_s;
    if (x != x || x - x != GX_C(0.0)) {{ /* not finite: the prediction is the posterior, no phase */
        tot = GX_C(0.0);
        for (r = 0; r < {r}; ++r)
            for (i = 0; i < {k}; ++i) tot += e->prior[r][i];
        for (r = 0; r < {r}; ++r)
            for (i = 0; i < {k}; ++i) e->post[r][i] = e->prior[r][i] / tot;
        return GX_NAN;
    }}
    v = hmm_velocity(e, t_s, x);
    has_v = v - v == GX_C(0.0);
    ll_max = -GX_INF;
    for (i = 0; i < {k}; ++i) {{
        gaitexp_real d0 = x - tm[0][i];
        if (has_v) {{
            gaitexp_real d1 = v - tm[1][i];
            ll = GX_C(-0.5) * GX_C({w_like}) * (tm[2][i] * d0 * d0 + GX_C(2.0) * tm[3][i] * d0 * d1 + tm[4][i] * d1 * d1 + tm[5][i]);
        }} else {{
            ll = GX_C(-0.5) * GX_C({w_like}) * (d0 * d0 / tm[6][i] + GX_LOG(tm[6][i]));
        }}
        work[i] = ll;
        if (ll > ll_max) ll_max = ll;
    }}
    for (i = 0; i < {k}; ++i) work[i] = GX_EXP(work[i] - ll_max);
    tot = GX_C(0.0);
    for (r = 0; r < {r}; ++r)
        for (i = 0; i < {k}; ++i) {{
            gaitexp_real p = e->prior[r][i] * work[i];
            e->post[r][i] = p;
            tot += p;
        }}
    lk = GX_C({leak_s}) * dt;
    if (lk > GX_C(1.0)) lk = GX_C(1.0);
    floor_p = lk / GX_C({float(r * k)!r});
    keep = (GX_C(1.0) - lk) / tot;
    for (i = 0; i < {k}; ++i) work[i] = GX_C(0.0);
    for (r = 0; r < {r}; ++r)
        for (i = 0; i < {k}; ++i) {{
            gaitexp_real p = e->post[r][i] * keep + floor_p;
            e->post[r][i] = p;
            work[i] += p;
        }}
    zc = zs = GX_C(0.0);
    for (i = 0; i < {k}; ++i) {{
        zc += work[i] * GX.hmm_trig[0][i];
        zs += work[i] * GX.hmm_trig[1][i];
    }}
    s = GX_ATAN2(zs, zc) / GX_C({2.0 * 3.141592653589793!r});
    return s < GX_C(0.0) ? s + GX_C(1.0) : s;
}}
"""
    return fn, "est_init(&tr->est);", "s_hat = est_update(&tr->est, t_s, thigh_deg, mode);\n    stage = 0;\n    (void)heel_strike;"
