"""C text of ``estimator=phase_hmm``: the forward filter over phase bins x cadence levels.

``phase_hmm_kernel.hmm_step`` (with ``_predict`` and ``_velocity``) and ``OnlinePhaseHmm.update``
written out with the same operation order: the thigh history ring for the velocity, the
prediction (rate levels mixed, each level's distribution shifted and blurred by a Gaussian
kernel of its cadence x dt), the tempered (thigh, velocity) likelihood per bin, the uniform
leak and the circular mean. Timestamps and the velocity's interpolation weight are doubles in
both builds, the distributions ``gaitexp_real``. The kernel keeps the shift kernels while dt and
the model stay and arranges its loops for vectorising; here they are plain loops, computed every
sample: the same numbers.
"""
from __future__ import annotations

import math


def _arr(values) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def state_fields(est: dict) -> str:
    r, k, ring, taps = len(est["levels"]), est["n_bins"], est["ring"], est["max_taps"]
    return f"""    gaitexp_real post[{r}][{k}], prior[{r}][{k}]; /* the posterior over cadence level x phase bin, work space */
    gaitexp_real work[{k + 2 * taps}];      /* one level's wrapped distribution / the log-likelihood; one shift kernel */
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

static void hmm_predict(gaitexp_estimator_state *e, gaitexp_real dt, int m) {{
    gaitexp_real *work = e->work, *tap = e->work + {k + taps};
    gaitexp_real eps = GX_C({switch}) * dt, sd = GX_SQRT(GX_C({diff}) * dt) * GX_C({k}.0);
    int r, j, i, kk;
    if (eps > GX_C(0.5)) eps = GX_C(0.5);
    if (sd < GX_C(0.3)) sd = GX_C(0.3);
    for (r = 0; r < {r}; ++r) {{
        gaitexp_real shift = GX.hmm_rate_hz[m] * GX.hmm_levels[r] * dt * GX_C({k}.0), tot = GX_C(0.0);
        int lo = (int)GX_FLOOR(shift - GX_C(4.0) * sd), n_t, r_lo, r_hi, base;
        n_t = (int)GX_CEIL(shift + GX_C(4.0) * sd) - lo + 1;
        if (n_t > {taps}) n_t = {taps};
        for (j = 0; j < n_t; ++j) {{
            gaitexp_real z = ((gaitexp_real)(lo + j) - shift) / sd, w = GX_EXP(GX_C(-0.5) * z * z);
            tap[j] = w;
            tot += w;
        }}
        for (j = 0; j < n_t; ++j) tap[j] /= tot;
        r_lo = r > 0 ? r - 1 : r;
        r_hi = r < {r - 1} ? r + 1 : r;
        base = ((-lo - (n_t - 1)) % {k} + {k}) % {k};
        kk = base;
        for (i = 0; i < {k} + n_t - 1; ++i) {{
            work[i] = (GX_C(1.0) - eps) * e->post[r][kk] + GX_C(0.5) * eps * (e->post[r_lo][kk] + e->post[r_hi][kk]);
            if (++kk == {k}) kk = 0;
        }}
        for (i = 0; i < {k}; ++i) {{
            gaitexp_real acc = GX_C(0.0);
            for (j = 0; j < n_t; ++j) acc += tap[j] * work[i + n_t - 1 - j];
            e->prior[r][i] = acc;
        }}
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
