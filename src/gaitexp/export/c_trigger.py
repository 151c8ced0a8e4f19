"""The heel-strike trigger of a realtime job, as the C tracker runs it.

``trigger_spec(cfg)`` reads the job's ``config.yaml`` and says where the device's heel strikes
come from: ``None`` (not a streamed job: heel strikes from outside, as before), an
``external`` trigger (the streamed job replayed given heel strikes: the ``heel_strike``
column is an input), or an online trigger whose settings are copied here and whose
recursion ``code(spec)`` writes in C, with the Python twin's operation order.

Online triggers, the streaming twins of the job's ``segmentation`` (``segmenter.online()``):
``foot_acc`` (:class:`gaitexp.segmentation.foot_acc.OnlineFootAcc`, reads the foot vertical
acceleration) and ``thigh`` (:class:`gaitexp.segmentation.thigh.OnlineThigh`, the thigh
angle alone), both with their :class:`StridePrior` and :class:`ThighMaxima`; ``events``
replays recorded heel strikes, so it is an ``external`` trigger (the ``heel_strike``
column). ``plant.heel_strike_from=phase`` (an estimator that keeps its own phase) is the
``phase_wrap`` trigger (:class:`gaitexp.streaming.PhaseWrap`): it reads the estimator's phase,
so the tracker runs it between the estimator and the smoother, and reads no sensor of its own.
"""
from __future__ import annotations

import math

from ..segmentation.thigh import PEAK_FALL_DEG, PEAK_RING, PEAK_RISE5_DEG, PEAK_RISE_DEG
from ..streaming.phase_wrap import ARM_HI, ARM_LO, WRAP_DROP
from ..trials.recording import MAX_GAP_S
from .c_spec import ExportError

PROSTHESIS = "gaitexp.plant.prosthesis.ProsthesisPlant"


def _lit(v: float) -> str:
    v = float(v)
    if math.isinf(v):
        return "GX_INF" if v > 0 else "(-GX_INF)"
    return f"GX_C({v!r})"


FOOT_ACC = "gaitexp.segmentation.foot_acc.FootAccSegmenter"
THIGH = "gaitexp.segmentation.thigh.ThighSegmenter"
EVENTS = "gaitexp.segmentation.events.EventSegmenter"
PHASE_HMM = "gaitexp.estimators.phase_hmm.PhaseHmmEstimator"
FOOT_ACC_KEYS = ("column", "threshold_mps2", "refractory_s", "mark", "gate", "gate_frac", "after_s", "min_swing_deg",
                 "gate_drop_deg", "top_frac", "min_jerk_mps3", "min_stride_phase", "stride_gain", "latency_s")
THIGH_KEYS = ("min_swing_deg", "drop_deg", "delay_s", "refractory_s", "causal", "lowpass_hz", "delay_s_per_deg",
              "ref_swing_deg", "turn_deg", "min_stride_phase", "stride_gain")
#: the thigh trigger's peak-shape settings (PeakShape); a job written before them ran with all 0
THIGH_PEAK_KEYS = ("peak_offset_s", "peak_fall_gain", "peak_rise_gain", "peak_rise5_gain")
#: the thigh trigger's stance-bump test (OnlineThigh.stance_bump); absent or stance_bump_swing_deg 0: off
THIGH_BUMP_KEYS = ("stance_bump_swing_deg", "stance_bump_phase")
#: the cap on the thigh trigger's swing-dependent delay; absent or 0: no cap
THIGH_CAP_KEYS = ("delay_max_s",)
#: ThighMaxima's hole length that starts the maximum search over (segmentation/thigh.py)
THIGH_MAX_NAN_S = 0.1


def _settings(node: dict, keys: tuple[str, ...], what: str) -> dict:
    missing = [k for k in keys if k not in node]
    if missing:
        raise ExportError(f"config.yaml segmentation ({what}): no setting(s) {', '.join(missing)} "
                          "(job written by an older gaitexp? re-run it)")
    return {k: node[k] for k in keys}


def _segmentation_trigger(seg: dict) -> dict:
    """The streaming twin of the job's segmentation (``segmenter.online()``), as the C tracker runs it."""
    target = seg.get("_target_")
    if target == EVENTS:
        return {"kind": "external", "inputs": ("heel_strike",)}
    if target == FOOT_ACC:
        st = _settings(seg, FOOT_ACC_KEYS, "foot_acc")
        if st["mark"] != "crossing":
            raise ExportError(f"segmentation.mark={st['mark']}: the peak is known only after the crossing (look-ahead); "
                              "a device trigger needs mark=crossing")
        if st["gate"] not in ("thigh_peak", "thigh_level", "none"):
            raise ExportError(f"segmentation.gate={st['gate']}: not a causal gate (use thigh_peak, thigh_level or none)")
        return {"kind": "foot_acc", "inputs": (str(st["column"]),), **st}
    if target == THIGH:
        st = _settings(seg, THIGH_KEYS, "thigh")
        st.update({k: float(seg.get(k) or 0.0) for k in THIGH_PEAK_KEYS})
        st.update({k: float(seg.get(k) or 0.0) for k in THIGH_BUMP_KEYS})
        st.update({k: float(seg.get(k) or 0.0) for k in THIGH_CAP_KEYS})
        if not st["causal"]:
            raise ExportError("segmentation.causal=false places heel strikes before they are confirmed (look-ahead): "
                              "a device trigger needs causal=true")
        if st["lowpass_hz"]:
            raise ExportError(f"segmentation.lowpass_hz={st['lowpass_hz']}: the thigh trigger's low-pass is designed for "
                              "each trial's sample rate, which the C tracker does not know: export a job with lowpass_hz=null")
        return {"kind": "thigh", "inputs": (), **st}
    raise ExportError(f"segmentation {target!r} has no streaming twin the C tracker can run (supported: foot_acc, thigh, events; "
                      "or plant.heel_strike_from=phase with estimator=phase_hmm)")


def trigger_spec(cfg: dict) -> dict | None:
    """Where a job's streamed heel strikes come from (None: the job did not stream)."""
    plant = cfg.get("plant") or {}
    if plant.get("_target_") != PROSTHESIS or plant.get("phase_source") != "stream":
        return None
    ctl = cfg.get("controller") or {}
    period = float(ctl.get("control_period_s") or 0.0)
    smoother = cfg.get("smoother") or {}
    if plant.get("heel_strike_from", "trigger") == "segmentation":
        if smoother.get("reset_lag") and (cfg.get("segmentation") or {}).get("_target_") != EVENTS:
            raise ExportError("plant.heel_strike_from=segmentation with smoother.reset_lag=true: the batch detections' "
                              "latencies are not a device input; export a job with heel_strike_from=trigger")
        return {"kind": "external", "inputs": ("heel_strike",), "control_period_s": period}
    if plant.get("heel_strike_from") == "phase":
        est = cfg.get("estimator") or {}
        if est.get("_target_") != PHASE_HMM:
            raise ExportError(f"plant.heel_strike_from=phase: estimator {est.get('_target_')!r} restarts at heel strikes; "
                              "only estimator=phase_hmm places them where its phase wraps")
        return {"kind": "phase_wrap", "inputs": (), "max_gap_s": float(est.get("max_gap_s", MAX_GAP_S)),
                "control_period_s": period}
    if "trigger" in plant:
        raise ExportError("config.yaml plant.trigger: a realtime job written before the segmentation's streaming twins "
                          "(its FootImpactTrigger is gone): re-run the job to export it")
    return {**_segmentation_trigger(cfg.get("segmentation") or {}), "control_period_s": period}


def online(spec: dict | None) -> bool:
    """Whether the tracker runs its own trigger (an update_online entry point)."""
    return spec is not None and spec["kind"] != "external"


def on_phase(spec: dict | None) -> bool:
    """Whether the trigger reads the estimator's phase (runs between estimator and smoother)."""
    return spec is not None and spec["kind"] == "phase_wrap"


PRIOR_FIELDS = """    gaitexp_time prior_last_t;   /* StridePrior */
    gaitexp_real prior_stride_s;
"""
MAXIMA_FIELDS = """    int mx_armed;                /* ThighMaxima */
    gaitexp_real mx_run_min, mx_run_max, mx_swing_min, mx_swing_deg;
    gaitexp_time mx_t_max, mx_last_finite_t;
"""


PEAK_FIELDS = f"""    gaitexp_real pk_ring_t[{PEAK_RING}], pk_ring_x[{PEAK_RING}]; /* PeakShape: the last finite samples */
    unsigned long pk_n;          /* finite samples fed */
    long pk_n_max;               /* index of the running maximum's first sample (-1: none) */
    gaitexp_time pk_t_fall;
"""


def _peak_shape(spec: dict) -> bool:
    return any(spec.get(k, 0.0) for k in THIGH_PEAK_KEYS)


def _peak_code() -> str:
    """PeakShape (segmentation/thigh.py): the ring of the last finite thigh samples and the peak's shape."""
    return f"""
static void peak_init(gaitexp_trigger_state *g) {{
    int j;
    for (j = 0; j < {PEAK_RING}; j++) g->pk_ring_t[j] = g->pk_ring_x[j] = GX_NAN;
    g->pk_n = 0;
    g->pk_n_max = -1;
    g->pk_t_fall = GX_TNAN;
}}

/* every finite sample, before maxima_update (armed, run_max: its state before it) */
static void peak_feed(gaitexp_trigger_state *g, gaitexp_time t_s, gaitexp_real x, int armed, gaitexp_real run_max) {{
    unsigned long j = g->pk_n % {PEAK_RING}UL;
    g->pk_ring_t[j] = (gaitexp_real)t_s;
    g->pk_ring_x[j] = x;
    if (!armed || x > run_max) {{
        g->pk_n_max = (long)g->pk_n;
        g->pk_t_fall = GX_TNAN;
    }} else if (g->pk_t_fall != g->pk_t_fall && run_max - x > {_lit(PEAK_FALL_DEG)}) {{
        g->pk_t_fall = t_s;
    }}
    g->pk_n++;
}}

/* time of the last sample before the maximum below level (the oldest kept sample if none is) */
static gaitexp_time peak_rise_time(const gaitexp_trigger_state *g, gaitexp_real level, gaitexp_time t_max) {{
    long lo = (long)g->pk_n - {PEAK_RING}L, k = g->pk_n_max - 1;
    if (lo < 0) lo = 0;
    for (; k >= lo; k--) {{
        if (g->pk_ring_x[k % {PEAK_RING}L] < level) return (gaitexp_time)g->pk_ring_t[k % {PEAK_RING}L];
    }}
    return g->pk_n_max > lo ? (gaitexp_time)g->pk_ring_t[lo % {PEAK_RING}L] : t_max;
}}
"""


def in_double(text: str) -> str:
    """C text computed in double in both builds (like the timestamps): the trigger and the
    stride clock, whose comparisons (a threshold crossing, a stride accepted into the history)
    then do not depend on -DGAITEXP_FLOAT32, so the float32 build reports the heel strikes and
    the stride predictions of the double build (and Python); a few scalar operations per sample."""
    return (text.replace("gaitexp_real", "gaitexp_time").replace("GX_C(", "GX_D(")
            .replace("GX_NAN", "GX_TNAN").replace("GX_INF", "GX_TINF").replace("GX_FABS(", "fabs("))


def state_fields(spec: dict) -> str:
    return in_double(_state_fields(spec))


def _state_fields(spec: dict) -> str:
    if spec["kind"] == "foot_acc":
        return PRIOR_FIELDS + MAXIMA_FIELDS + """    gaitexp_time prev_t, open_until;
    gaitexp_real prev_a, lo, hi, cur_lo, cur_hi;
    int above;
    unsigned long n_events;
"""
    if spec["kind"] == "phase_wrap":
        return """    int armed;                   /* PhaseWrap */
    gaitexp_real prev_s;
    gaitexp_time prev_t;
"""
    if spec["kind"] == "thigh":
        shape = PEAK_FIELDS if _peak_shape(spec) else ""
        return PRIOR_FIELDS + MAXIMA_FIELDS + shape + """    int pending;
    gaitexp_time pend_t, pend_est_t, pend_t_max;
    gaitexp_real pend_lo;
    unsigned long n_events;
"""
    raise ValueError(spec["kind"])


def _prior_code(spec: dict) -> str:
    """StridePrior (segmentation/base.py): refractory period + the running stride time."""
    return f"""
static void prior_init(gaitexp_trigger_state *g) {{
    g->prior_last_t = -(gaitexp_time)INFINITY;
    g->prior_stride_s = GX_NAN;
}}

static int prior_due(const gaitexp_trigger_state *g, gaitexp_time t_s) {{
    gaitexp_real d = (gaitexp_real)(t_s - g->prior_last_t);
    if (d < {_lit(spec['refractory_s'])}) return 0;
    return !({_lit(spec['min_stride_phase'])} > GX_C(0.0) && d < {_lit(spec['min_stride_phase'])} * g->prior_stride_s);
}}

static void prior_accept(gaitexp_trigger_state *g, gaitexp_time t_s) {{
    gaitexp_real d = (gaitexp_real)(t_s - g->prior_last_t), T = g->prior_stride_s;
    if (T != T) {{
        if (d < GX_C(2.5)) g->prior_stride_s = d;
    }} else if (GX_C(0.5) * T <= d && d <= GX_C(1.5) * T) {{
        g->prior_stride_s = T + {_lit(spec['stride_gain'])} * (d - T);
    }}
    g->prior_last_t = t_s;
}}
"""


def _maxima_code(min_swing_deg: float, drop_deg: float) -> str:
    """ThighMaxima (segmentation/thigh.py): arm on a swing rise, track the maximum, confirm it by a drop."""
    return f"""
static void maxima_init(gaitexp_trigger_state *g) {{
    g->mx_armed = 0;
    g->mx_run_min = GX_INF;
    g->mx_run_max = -GX_INF;
    g->mx_t_max = GX_TNAN;
    g->mx_swing_min = g->mx_swing_deg = GX_NAN;
    g->mx_last_finite_t = GX_TNAN;
}}

/* one finite thigh sample; 1 at a confirmed maximum */
static int maxima_update(gaitexp_trigger_state *g, gaitexp_time t_s, gaitexp_real x) {{
    if (t_s - g->mx_last_finite_t > {THIGH_MAX_NAN_S!r} && (g->mx_armed || g->mx_run_min != GX_INF)) {{ /* long hole */
        g->mx_armed = 0;
        g->mx_run_min = GX_INF;
    }}
    g->mx_last_finite_t = t_s;
    if (!g->mx_armed) {{
        if (x < g->mx_run_min) g->mx_run_min = x;
        if (x - g->mx_run_min >= {_lit(min_swing_deg)}) {{
            g->mx_armed = 1;
            g->mx_run_max = x;
            g->mx_t_max = t_s;
            g->mx_swing_min = g->mx_run_min;
        }}
        return 0;
    }}
    if (x > g->mx_run_max) {{
        g->mx_run_max = x;
        g->mx_t_max = t_s;
        return 0;
    }}
    if (g->mx_run_max - x >= {_lit(drop_deg)}) {{
        g->mx_swing_deg = g->mx_run_max - g->mx_swing_min;
        g->mx_armed = 0;
        g->mx_run_min = x;
        return 1;
    }}
    return 0;
}}
"""


def code(spec: dict) -> str:
    """Static ``trigger_init`` / ``trigger_update`` of the trigger, computed in double."""
    return in_double(_code(spec))


def _code(spec: dict) -> str:
    if spec["kind"] == "phase_wrap":
        return f"""
/* PhaseWrap (streaming/phase_wrap.py): a heel strike where the estimator's phase drops by more than
 * {WRAP_DROP!r} cycle from one sample to the next, armed once the phase was in [{ARM_LO!r}, {ARM_HI!r}]; a recording break
 * (the estimator's max_gap_s) or a NaN phase disarms it */
static void trigger_init(gaitexp_trigger_state *g) {{
    g->armed = 0;
    g->prev_s = GX_NAN;
    g->prev_t = GX_NAN;
}}

static int trigger_update(gaitexp_trigger_state *g, gaitexp_time t_s, gaitexp_real s_hat) {{
    int fired;
    if (!(t_s > g->prev_t && t_s - g->prev_t <= {_lit(spec['max_gap_s'])})) {{
        g->armed = 0;
        g->prev_s = GX_NAN;
    }}
    g->prev_t = t_s;
    fired = g->armed && g->prev_s - s_hat > {_lit(WRAP_DROP)};
    if (fired) g->armed = 0;
    if ({_lit(ARM_LO)} <= s_hat && s_hat <= {_lit(ARM_HI)}) g->armed = 1;
    else if (s_hat != s_hat) g->armed = 0;
    g->prev_s = s_hat;
    return fired;
}}
"""
    if spec["kind"] == "foot_acc":
        gate = spec["gate"]
        if gate == "none":
            gate_code = "    (void)g;\n    (void)x;\n    return 1;\n"
        else:
            frac = spec["gate_frac"] if gate == "thigh_level" else spec["top_frac"]
            peak = "    if (t_s <= g->open_until) return 1;\n" if gate == "thigh_peak" else ""
            gate_code = f"""{peak}    if (g->lo == g->lo) {{
        lo = g->lo;
        hi = g->hi;
    }} else {{
        lo = g->cur_lo;
        hi = g->cur_hi;
    }}
    return x == x && hi > lo && x >= lo + {_lit(frac)} * (hi - lo);
"""
        decl = "    gaitexp_real lo, hi;\n" if gate != "none" else ""
        unused_t = "    (void)t_s;\n" if gate in ("none", "thigh_level") else ""
        jerk = (f"    if ({_lit(spec['min_jerk_mps3'])} > GX_C(0.0) && pa == pa && (a - pa) < {_lit(spec['min_jerk_mps3'])} * (gaitexp_real)(t_s - pt)) return 0;\n"
                if spec["min_jerk_mps3"] > 0 else "    (void)pa;\n    (void)pt;\n")
        return _prior_code(spec) + _maxima_code(spec["min_swing_deg"], spec["gate_drop_deg"]) + f"""
/* OnlineFootAcc (segmentation/foot_acc.py): rising crossing of threshold_mps2, impact slope, StridePrior, {gate} gate */
static void trigger_init(gaitexp_trigger_state *g) {{
    prior_init(g);
    maxima_init(g);
    g->above = 0;
    g->prev_a = GX_NAN;
    g->prev_t = GX_TNAN;
    g->lo = g->hi = GX_NAN;
    g->cur_lo = GX_INF;
    g->cur_hi = -GX_INF;
    g->open_until = -(gaitexp_time)INFINITY;
    g->n_events = 0;
}}

static int trigger_gate(const gaitexp_trigger_state *g, gaitexp_time t_s, gaitexp_real x) {{
{decl}{unused_t}{gate_code}}}

/* 1 at a reported heel strike; *lag_s: its latency (latency_s); no thigh maximum (*since_max_s NaN) */
static int trigger_update(gaitexp_trigger_state *g, gaitexp_time t_s, gaitexp_real x, gaitexp_real a, gaitexp_real *lag_s,
                          gaitexp_real *since_max_s) {{
    gaitexp_real pa;
    gaitexp_time pt;
    int over, rising;
    *lag_s = {_lit(spec['latency_s'])};
    *since_max_s = GX_NAN;
    if (x == x) {{
        if (x < g->cur_lo) g->cur_lo = x;
        if (x > g->cur_hi) g->cur_hi = x;
        if (maxima_update(g, t_s, x)) g->open_until = t_s + {float(spec['after_s'])!r};
    }}
    over = a >= {_lit(spec['threshold_mps2'])}; /* 0 for NaN */
    rising = over && !g->above;
    g->above = over;
    pa = g->prev_a;
    pt = g->prev_t;
    g->prev_a = a;
    g->prev_t = t_s;
    if (!rising) return 0;
    if (!prior_due(g, t_s)) return 0;
{jerk}    if (!trigger_gate(g, t_s, x)) return 0;
    prior_accept(g, t_s);
    g->lo = g->cur_lo;
    g->hi = g->cur_hi;
    if (x == x) {{
        g->cur_lo = g->cur_hi = x;
    }} else {{
        g->cur_lo = GX_INF;
        g->cur_hi = -GX_INF;
    }}
    g->n_events++;
    return 1;
}}
"""
    if spec["kind"] == "thigh":
        turn = spec["turn_deg"]
        shape = _peak_shape(spec)
        feed = "    if (x == x) peak_feed(g, t_s, x, g->mx_armed, g->mx_run_max);\n" if shape else ""
        peak_t = f"""        {{
            gaitexp_time t_fall = g->pk_t_fall == g->pk_t_fall ? g->pk_t_fall : t_s;
            gaitexp_real f = (gaitexp_real)(t_fall - g->mx_t_max);
            gaitexp_real r1 = (gaitexp_real)(g->mx_t_max - peak_rise_time(g, g->mx_run_max - {_lit(PEAK_RISE_DEG)}, g->mx_t_max));
            gaitexp_real r5 = (gaitexp_real)(g->mx_t_max - peak_rise_time(g, g->mx_run_max - {_lit(PEAK_RISE5_DEG)}, g->mx_t_max));
            g->pend_t_max = g->mx_t_max + (gaitexp_time)({_lit(spec['peak_offset_s'])} + {_lit(spec['peak_fall_gain'])} * f
                                                          + {_lit(spec['peak_rise_gain'])} * r1 + {_lit(spec['peak_rise5_gain'])} * r5);
        }}
""" if shape else ""
        turn_code = f"""        }} else if (x == x) {{
            if (x < g->pend_lo) g->pend_lo = x;
            else if (x - g->pend_lo >= {_lit(turn)}) fire = 1;
""" if turn > 0 else ""
        bump_deg = float(spec.get("stance_bump_swing_deg") or 0.0)
        # OnlineThigh.stance_bump: a small swing whose maximum comes early in the running stride is ignored
        bump = (f"\n        && !(g->mx_swing_deg < {_lit(bump_deg)} && g->mx_t_max - g->prior_last_t < "
                f"{_lit(float(spec['stance_bump_phase']))} * g->prior_stride_s)") if bump_deg > 0 else ""
        cap_s = float(spec.get("delay_max_s") or 0.0)
        cap = (f"        if (delay > {_lit(cap_s)}) delay = {_lit(cap_s)}; /* delay_max_s */\n") if cap_s > 0 else ""
        return _prior_code(spec) + _maxima_code(spec["min_swing_deg"], spec["drop_deg"]) + (_peak_code() if shape else "") + f"""
/* OnlineThigh (segmentation/thigh.py): confirmed thigh maximum + swing-dependent delay (or the
 * retraction's end), StridePrior; no low-pass (lowpass_hz=null){"; the peak time shifted by its shape (PeakShape)" if shape else ""} */
static void trigger_init(gaitexp_trigger_state *g) {{
    prior_init(g);
    maxima_init(g);{chr(10) + "    peak_init(g);" if shape else ""}
    g->pending = 0;
    g->pend_t = g->pend_est_t = g->pend_t_max = GX_TNAN;
    g->pend_lo = GX_NAN;
    g->n_events = 0;
}}

/* 1 at a reported heel strike; *lag_s: time from the estimated heel strike to this sample,
 * *since_max_s: from the confirmed thigh maximum */
static int trigger_update(gaitexp_trigger_state *g, gaitexp_time t_s, gaitexp_real x, gaitexp_real a, gaitexp_real *lag_s,
                          gaitexp_real *since_max_s) {{
    int fire = 0;
    (void)a;
    *lag_s = GX_C(0.0);
    *since_max_s = GX_NAN;
    if (g->pending) {{
        if (t_s >= g->pend_t - 1e-9) {{
            fire = 1;
{turn_code}        }}
    }}
{feed}    if (x == x && maxima_update(g, t_s, x) && !g->pending && !fire{bump}) {{
        gaitexp_real delay = {_lit(spec['delay_s'])} - {_lit(spec['delay_s_per_deg'])} * (g->mx_swing_deg - {_lit(spec['ref_swing_deg'])});
        if (!(delay > GX_C(0.0))) delay = GX_C(0.0); /* max(0.0, delay) */
{cap}        g->pend_t_max = g->mx_t_max;
{peak_t}        g->pend_est_t = g->mx_t_max + (gaitexp_time)delay;
        g->pend_t = t_s > g->pend_est_t ? t_s : g->pend_est_t;
        g->pend_lo = x;
        g->pending = 1;
        fire = t_s >= g->pend_t - 1e-9;
    }}
    if (!fire) return 0;
    g->pending = 0;
    if (!prior_due(g, t_s)) return 0;
    prior_accept(g, t_s);
    *lag_s = (gaitexp_real)(t_s - g->pend_est_t);
    *since_max_s = (gaitexp_real)(t_s - g->pend_t_max);
    g->n_events++;
    return 1;
}}
"""
    raise ValueError(spec["kind"])
