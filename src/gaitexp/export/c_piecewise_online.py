"""C text of ``estimator=piecewise_online``: the stride calibrator and the stage machine.

``OnlinePiecewiseOnline.update`` and ``StrideCalibrator.push`` (estimators/piecewise_online.py)
written out with the same operation order: the stride's samples in a fixed buffer, resampled
on the phase grid at a heel strike (``np.interp``'s interval rule), its features pushed into
a ring of the last strides, the next stride's row their decay-weighted mean shrunk towards
the prior. The weight sums of every ring fill are the Python doubles (tables); the weighted
sum of the ring is summed in age order (NumPy's ``w @ ring`` may round its last bit
differently, far below the 1e-9 the replay is checked to).
"""
from __future__ import annotations

import math

# feature layout of estimators/piecewise_online.py (F_*)
F_PHI0, F_PHIMIN, F_SMIN, F_PHIMAX, F_SMAX, F_PHIEND, F_DUR = range(7)
MIN_STAGE_SPAN_DEG = 1.0  # piecewise_online.MIN_STAGE_SPAN_DEG
Y_EPS = 1e-6  # piecewise_online.Y_EPS


def _lit(v: float) -> str:
    v = float(v)
    if math.isinf(v):
        return "GX_INF" if v > 0 else "(-GX_INF)"
    return f"GX_C({v!r})"


def _arr(values) -> str:
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def state_fields(est: dict) -> str:
    n, cap, g = est["n_strides"], est["capacity"], len(est["grid"])
    return f"""    /* StrideCalibrator: ring of the last accepted strides' features, the current row */
    gaitexp_real ring[{n}][7];
    int count, head, n_bad;
    gaitexp_real row[7];
    int row_has_re;
    /* the current segment */
    gaitexp_time prev_t, t0;
    gaitexp_real sw_t, re_t, sw_amp, re_amp;
    gaitexp_real par[3][9]; /* a, b, p, q, k, u0, g0, g1 - g0, b - a per stage */
    int has_re, stage, from_hs, n_buf, overflow, all_finite;
    gaitexp_real x0, run_min, run_max, a_sw, a_re;
    gaitexp_time buf_t[{cap}]; /* the stride's samples (max_stride_samples) */
    gaitexp_real buf_x[{cap}];
    gaitexp_real curve[{g}];   /* a finished stride on the phase grid */
"""


def tables(est: dict) -> tuple[list[str], list[str]]:
    fields = [f"    gaitexp_real pwo_weight[{est['n_strides']}];   /* decay**age */",
              f"    gaitexp_real pwo_den[{est['n_strides']}];      /* weight sum (+ prior_weight) of a ring with 1.. strides */",
              "    gaitexp_real pwo_prior[7];",
              "    gaitexp_real pwo_shape[3][4];    /* k, u0, g0, g1 per stage */",
              f"    gaitexp_real pwo_grid[{len(est['grid'])}];"]
    init = ["    " + _arr(est["weights"]), "    " + _arr(est["dens"]), "    " + _arr(est["prior_features"]),
            "    {" + ", ".join(_arr(s) for s in est["shapes"]) + "}", "    " + _arr(est["grid"])]
    return fields, init


def code(est: dict) -> tuple[str, str, str]:
    """(static functions, init statement, update call)."""
    n, cap, g = est["n_strides"], est["capacity"], len(est["grid"])
    pw = est["prior_weight"]
    shrink = f"            num += {_lit(pw)} * GX.pwo_prior[j];\n" if pw > 0 else ""
    on_bad = "1" if est["prior_on_implausible"] else "e->count == 0"
    session = "        pwo_reset(e);\n" if est["session_reset"] else ""
    ef = est["end_follow"]
    follow = f"            if ({_lit(ef)} != GX_C(0.0)) q = q + {_lit(ef)} * (anchor - p);\n" if ef else ""
    anchor = f"""    if ({int(est['live_anchor'])}) {{
        gaitexp_real anchor = e->stage == 0 ? e->x0 : e->stage == 1 ? e->a_sw : e->a_re;
        if (anchor == anchor) {{
{follow}            p = anchor;
        }}
    }}
""" if est["live_anchor"] else ""
    fn = f"""
/* StrideCalibrator + OnlinePiecewiseOnline (estimators/piecewise_online.py) */
static void pwo_set_row(gaitexp_estimator_state *e, const gaitexp_real *f) {{ /* stride_row */
    int j;
    for (j = 0; j < 7; ++j) e->row[j] = f[j];
    e->row_has_re = (f[{F_PHIMAX}] - f[{F_PHIEND}] >= {_lit(est['min_retraction_deg'])}) && f[{F_SMAX}] <= {_lit(est['max_s_max'])};
}}

static void pwo_reset(gaitexp_estimator_state *e) {{
    e->count = e->head = e->n_bad = 0;
    pwo_set_row(e, GX.pwo_prior);
}}

static int pwo_plausible(const gaitexp_real *f) {{
    gaitexp_real rng = f[{F_PHIMAX}] - f[{F_PHIMIN}];
    int j;
    for (j = 0; j < 7; ++j)
        if (!(f[j] - f[j] == GX_C(0.0))) return 0; /* not finite */
    return {_lit(est['min_stride_s'])} <= f[{F_DUR}] && f[{F_DUR}] <= {_lit(est['max_stride_s'])}
        && {_lit(est['min_range_deg'])} <= rng && rng <= {_lit(est['max_range_deg'])};
}}

/* offer a finished stride (NULL: incomplete, not learned) */
static void pwo_push(gaitexp_estimator_state *e, const gaitexp_real *f) {{
    gaitexp_real mean[7];
    int j, a;
    if (!f || !pwo_plausible(f)) {{
        e->n_bad++;
        if (e->n_bad >= {est['clear_after']}) e->count = e->head = 0;
        if ({on_bad}) pwo_set_row(e, GX.pwo_prior);
        return;
    }}
    e->n_bad = 0;
    for (j = 0; j < 7; ++j) e->ring[e->head][j] = f[j];
    e->head = (e->head + 1) % {n};
    if (e->count < {n}) e->count++;
    for (j = 0; j < 7; ++j) {{
        gaitexp_real num = GX_C(0.0);
        for (a = 0; a < e->count; ++a) num += GX.pwo_weight[a] * e->ring[(e->head - 1 - a + {n}) % {n}][j];
{shrink}        mean[j] = num / GX.pwo_den[e->count - 1];
    }}
    pwo_set_row(e, mean);
}}

static void pwo_start_segment(gaitexp_estimator_state *e, gaitexp_time t_s) {{
    const gaitexp_real *r = e->row;
    gaitexp_real T = r[{F_DUR}], s_min = r[{F_SMIN}], s_max;
    gaitexp_real ends[3][4];
    int j;
    e->t0 = t_s;
    e->sw_t = {_lit(est['swing_min_frac'])} * T;
    e->re_t = {_lit(est['retraction_min_frac'])} * T;
    e->sw_amp = {_lit(est['swing_gate'])} * (r[{F_PHI0}] - r[{F_PHIMIN}]);
    e->re_amp = {_lit(est['retraction_gate'])} * (r[{F_PHIMAX}] - r[{F_PHIMIN}]);
    e->has_re = e->row_has_re;
    s_max = e->has_re ? r[{F_SMAX}] : GX_C(1.0);
    ends[0][0] = GX_C(0.0); ends[0][1] = s_min; ends[0][2] = r[{F_PHI0}]; ends[0][3] = r[{F_PHIMIN}];
    ends[1][0] = s_min; ends[1][1] = s_max; ends[1][2] = r[{F_PHIMIN}]; ends[1][3] = r[{F_PHIMAX}];
    ends[2][0] = s_max; ends[2][1] = GX_C(1.0); ends[2][2] = r[{F_PHIMAX}]; ends[2][3] = r[{F_PHIEND}];
    for (j = 0; j < 3; ++j) {{
        gaitexp_real *p = e->par[j];
        p[0] = ends[j][0]; p[1] = ends[j][1]; p[2] = ends[j][2]; p[3] = ends[j][3];
        p[4] = GX.pwo_shape[j][0]; p[5] = GX.pwo_shape[j][1]; p[6] = GX.pwo_shape[j][2];
        p[7] = GX.pwo_shape[j][3] - GX.pwo_shape[j][2];
        p[8] = ends[j][1] - ends[j][0];
    }}
    e->stage = 0;
    e->x0 = GX_NAN;
    e->run_min = GX_INF;
    e->run_max = -GX_INF;
    e->a_sw = e->a_re = GX_NAN;
    e->n_buf = e->overflow = 0;
    e->all_finite = 1;
}}

/* resample_stride + stride_features of the buffered stride (n samples, both heel strikes) */
static void pwo_learn(gaitexp_estimator_state *e, int n) {{
    gaitexp_real f[7];
    gaitexp_time t_first = e->buf_t[0];
    gaitexp_real span = (gaitexp_real)(e->buf_t[n - 1] - t_first);
    int i, j = 0, i_min, i_max;
    for (i = 0; i < {g}; ++i) {{ /* np.interp(grid, s, x): j = last sample with s[j] <= grid[i] */
        gaitexp_real x = GX.pwo_grid[i], sj, sj1, slope, y;
        while (j + 1 < n && (gaitexp_real)(e->buf_t[j + 1] - t_first) / span <= x) ++j;
        sj = (gaitexp_real)(e->buf_t[j] - t_first) / span;
        if (j == n - 1 || sj == x) {{
            e->curve[i] = e->buf_x[j];
            continue;
        }}
        sj1 = (gaitexp_real)(e->buf_t[j + 1] - t_first) / span;
        slope = (e->buf_x[j + 1] - e->buf_x[j]) / (sj1 - sj);
        y = slope * (x - sj) + e->buf_x[j];
        if (y != y) {{
            y = slope * (x - sj1) + e->buf_x[j + 1];
            if (y != y && e->buf_x[j] == e->buf_x[j + 1]) y = e->buf_x[j];
        }}
        e->curve[i] = y;
    }}
    i_min = {est['i_lo']};
    for (i = {est['i_lo']} + 1; i <= {est['i_hi']}; ++i)
        if (e->curve[i] < e->curve[i_min]) i_min = i; /* argmin: first of equal minima */
    i_max = i_min;
    for (i = i_min + 1; i < {g}; ++i)
        if (e->curve[i] > e->curve[i_max]) i_max = i;
    f[{F_PHI0}] = e->curve[0];
    f[{F_PHIMIN}] = e->curve[i_min];
    f[{F_SMIN}] = GX.pwo_grid[i_min];
    f[{F_PHIMAX}] = e->curve[i_max];
    f[{F_SMAX}] = GX.pwo_grid[i_max];
    f[{F_PHIEND}] = e->curve[{g} - 1];
    f[{F_DUR}] = span;
    pwo_push(e, f);
}}

/* a heel strike closed a stride: learn it (if complete) before the next segment starts */
static void pwo_finish_stride(gaitexp_estimator_state *e, gaitexp_time t_s, gaitexp_real x) {{
    int n = e->n_buf;
    if (!e->from_hs) return;
    if (e->overflow || n + 1 > {cap} || !(e->all_finite && x == x)) {{
        pwo_push(e, 0);
        return;
    }}
    e->buf_t[n] = t_s;
    e->buf_x[n] = x;
    pwo_learn(e, n + 1);
}}

static void est_init(gaitexp_estimator_state *e) {{
    pwo_reset(e);
    e->n_buf = e->overflow = 0;
    e->prev_t = GX_TNAN;
    e->from_hs = 0;
    e->all_finite = 1;
    pwo_start_segment(e, GX_TNAN);
}}

static gaitexp_real est_update(gaitexp_estimator_state *e, gaitexp_time t_s, gaitexp_real x, int heel_strike, int *stage) {{
    const gaitexp_real *par;
    gaitexp_real p, q, d, y, g, s, el;
    int brk = !(t_s > e->prev_t && t_s - e->prev_t <= {est['max_gap_s']!r}); /* recording.is_break */
    e->prev_t = t_s;
    if (brk) {{
{session}        e->from_hs = 0;
        pwo_start_segment(e, t_s);
    }} else if (heel_strike) {{
        pwo_finish_stride(e, t_s, x);
        e->from_hs = 1;
        pwo_start_segment(e, t_s);
    }}
    if (e->n_buf < {cap}) {{
        e->buf_t[e->n_buf] = t_s;
        e->buf_x[e->n_buf] = x;
        e->n_buf++;
    }} else {{
        e->overflow = 1;
    }}
    if (x != x) {{
        e->all_finite = 0;
        *stage = e->stage;
        return GX_NAN;
    }}
    if (e->x0 != e->x0) e->x0 = x;
    el = (gaitexp_real)(t_s - e->t0);
    if (e->stage == 0) {{
        if (x < e->run_min) e->run_min = x;
        if (x > e->run_min + {_lit(est['hysteresis_deg'])} && el >= e->sw_t && e->x0 - e->run_min >= e->sw_amp) {{
            e->stage = 1;
            e->run_max = x;
            e->a_sw = e->run_min;
        }}
    }} else if (e->stage == 1) {{
        if (x > e->run_max) e->run_max = x;
        if (e->has_re && x < e->run_max - {_lit(est['hysteresis_deg'])} && el >= e->re_t && e->run_max - e->a_sw >= e->re_amp) {{
            e->stage = 2;
            e->a_re = e->run_max;
        }}
    }}
    *stage = e->stage;
    par = e->par[e->stage];
    p = par[2];
    q = par[3];
{anchor}    if (e->stage == 1) {{
        d = q - p;
        y = x - p;
    }} else {{
        d = p - q;
        y = p - x;
    }}
    y = y / (d > {_lit(MIN_STAGE_SPAN_DEG)} ? d : {_lit(MIN_STAGE_SPAN_DEG)});
    y = y < {_lit(Y_EPS)} ? {_lit(Y_EPS)} : y > {_lit(1.0 - Y_EPS)} ? {_lit(1.0 - Y_EPS)} : y;
    g = par[6] + y * par[7];
    s = par[0] + (par[5] + GX_LOG(g / (GX_C(1.0) - g)) / par[4]) * par[8];
    return s < par[0] ? par[0] : s > par[1] ? par[1] : s;
}}
"""
    return fn, "est_init(&tr->est);", "s_hat = est_update(&tr->est, t_s, thigh_deg, heel_strike, &stage);"
