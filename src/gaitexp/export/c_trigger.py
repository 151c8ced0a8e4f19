"""The heel-strike trigger of a realtime job, as the C tracker runs it.

``trigger_spec(cfg)`` reads the job's ``config.yaml`` and says where the device's heel strikes
come from: ``None`` (not a streamed job: heel strikes from outside, as before), an
``external`` trigger (the streamed job replayed given heel strikes: the ``heel_strike``
column is an input), or an online trigger whose settings are copied here and whose
recursion ``code(spec)`` writes in C, with the Python twin's operation order.

Online triggers: ``foot_impact`` (:class:`gaitexp.streaming.FootImpactTrigger`, the one
``plant.heel_strike_from=trigger`` runs; reads ``foot_acc_up_mps2``).
"""
from __future__ import annotations

import math

from .c_spec import ExportError

PROSTHESIS = "gaitexp.plant.prosthesis.ProsthesisPlant"
#: FootImpactTrigger's constructor defaults (plant.prosthesis.TriggerConf)
FOOT_IMPACT_DEFAULTS = {"threshold_mps2": 18.0, "refractory_s": 0.4, "gate_frac": 0.3, "min_jerk_mps3": 300.0}


def _lit(v: float) -> str:
    v = float(v)
    if math.isinf(v):
        return "GX_INF" if v > 0 else "(-GX_INF)"
    return f"GX_C({v!r})"


def trigger_spec(cfg: dict) -> dict | None:
    """Where a job's streamed heel strikes come from (None: the job did not stream)."""
    plant = cfg.get("plant") or {}
    if plant.get("_target_") != PROSTHESIS or plant.get("phase_source") != "stream":
        return None
    ctl = cfg.get("controller") or {}
    period = float(ctl.get("control_period_s") or 0.0)
    if plant.get("heel_strike_from", "trigger") == "segmentation":
        return {"kind": "external", "inputs": ("heel_strike",), "control_period_s": period}
    settings = dict(FOOT_IMPACT_DEFAULTS)
    unknown = set(plant.get("trigger") or {}) - set(settings)
    if unknown:
        raise ExportError(f"config.yaml plant.trigger: unknown setting(s) {', '.join(sorted(unknown))} for the foot-impact trigger")
    settings.update({k: float(v) for k, v in (plant.get("trigger") or {}).items()})
    return {"kind": "foot_impact", "inputs": ("foot_acc_up_mps2",), "control_period_s": period, **settings}


def online(spec: dict | None) -> bool:
    """Whether the tracker runs its own trigger (an update_online entry point)."""
    return spec is not None and spec["kind"] != "external"


def state_fields(spec: dict) -> str:
    if spec["kind"] == "foot_impact":
        return """    gaitexp_time last_t, prev_t;
    gaitexp_real prev_a, lo, hi, cur_lo, cur_hi;
    int above;
    unsigned long n_events;
"""
    raise ValueError(spec["kind"])


def code(spec: dict) -> str:
    """Static ``trigger_init`` / ``trigger_update`` of the trigger."""
    if spec["kind"] == "foot_impact":
        return f"""
/* FootImpactTrigger (streaming.py): foot vertical acceleration crossing, impact slope, refractory, thigh gate */
static void trigger_init(gaitexp_trigger_state *g) {{
    g->last_t = -(gaitexp_time)INFINITY;
    g->above = 0;
    g->prev_a = GX_NAN;
    g->prev_t = GX_TNAN;
    g->lo = g->hi = GX_NAN;
    g->cur_lo = GX_INF;
    g->cur_hi = -GX_INF;
    g->n_events = 0;
}}

static int trigger_update(gaitexp_trigger_state *g, gaitexp_time t_s, gaitexp_real x, gaitexp_real a) {{
    gaitexp_real pa, lo, hi;
    gaitexp_time pt;
    int over, rising;
    if (x == x) {{
        if (x < g->cur_lo) g->cur_lo = x;
        if (x > g->cur_hi) g->cur_hi = x;
    }}
    over = a == a && a >= {_lit(spec['threshold_mps2'])};
    rising = over && !g->above;
    g->above = over;
    pa = g->prev_a;
    pt = g->prev_t;
    g->prev_a = a;
    g->prev_t = t_s;
    if (!rising || t_s - g->last_t < {spec['refractory_s']!r}) return 0;
    if (pa == pa && t_s > pt && (a - pa) / (gaitexp_real)(t_s - pt) < {_lit(spec['min_jerk_mps3'])}) return 0;
    if (g->lo == g->lo) {{
        lo = g->lo;
        hi = g->hi;
    }} else {{
        lo = g->cur_lo;
        hi = g->cur_hi;
    }}
    if (!(x == x && hi > lo && x >= lo + {_lit(spec['gate_frac'])} * (hi - lo))) return 0;
    g->last_t = t_s;
    g->lo = g->cur_lo;
    g->hi = g->cur_hi;
    g->cur_lo = g->cur_hi = x;
    g->n_events++;
    return 1;
}}
"""
    raise ValueError(spec["kind"])
