"""From a portable fold document to the numbers a C tracker needs (mode map, per-mode tables).

Every per-mode lookup the Python twins do at run time (``model_key``, ``prior_rate``,
``StrideHistory.prior``, ``noise_row``, ``OnlinePD._spline``) is resolved here once per
mode index, with the same fall-back rules, so the C code only indexes arrays. Derived
constants (``sigma_b**2``, ``1 / prior rate``, ...) are computed here with the very
Python expressions of the twins, so the C double build starts from identical doubles.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from ..engine.fold_models import GLOBAL

INVERSE_EPS = 1e-4  # gaitexp.estimators.sigmoid.INVERSE_EPS (the inverse's clip margin)
NO_RATE_VAR = 1e12  # gaitexp.smoothers.kalman_filter.NO_RATE_VAR
DEFAULT_DURATION_S = 1.1  # gaitexp.estimators.time_based.DEFAULT_DURATION_S

ESTIMATORS = ("piecewise_sigmoid", "time_based", "piecewise_online", "phase_hmm")
SMOOTHERS = ("kalman", "kalman_adaptive", "kalman_fused", "none")
CONTROLLERS = ("virtual_constraint", "virtual_constraint_pd")


class ExportError(ValueError):
    """A configuration or model that cannot be exported (one-line message)."""


@dataclass
class Spline:
    x: list[float]
    coef: list[list[float]]  # per interval [a, b, c, d]
    uniform: bool
    inv_h: float


@dataclass
class TrackerSpec:
    fold: str
    modes: list[str]  # index 0 is GLOBAL ("*"); labels without a model map to it
    estimator: dict
    smoother: dict
    controller: dict
    mode_idents: list[str] = field(default_factory=list)
    trigger: dict | None = None  # export.c_trigger.trigger_spec of the job (None: not a streamed job)
    needs_mode: bool = True  # some per-mode lookup differs between modes: the device passes the label

    @property
    def n_modes(self) -> int:
        return len(self.modes)

    @property
    def needs_foot_acc(self) -> bool:
        return self.trigger is not None and self.trigger["kind"] == "foot_acc"

    @property
    def acc_column(self) -> str:
        """The input column of the foot (or shank) vertical acceleration."""
        return self.trigger["inputs"][0] if self.needs_foot_acc else "foot_acc_up_mps2"

    @property
    def replay_inputs(self) -> list[str]:
        """The replay program's input columns (the signals the device reads)."""
        cols = ["time_s", "thigh_deg"] + ([self.acc_column] if self.needs_foot_acc else [])
        cols += ["mode"] if self.needs_mode else []
        online = self.trigger is not None and self.trigger["kind"] != "external"
        return cols + ([] if online else ["heel_strike"])

    @property
    def replay_period_s(self) -> float:
        """The controller period the replay ticks at (a streamed job's), 0: every sample."""
        return float(self.trigger["control_period_s"]) if self.trigger is not None else 0.0


def _component(doc: dict, kind: str, supported: tuple[str, ...], entry: str | None) -> dict:
    comp = doc.get(kind)
    if comp is None:
        raise ExportError(f"fold {doc.get('fold')!r}: no {kind} in the fold-model file")
    name = comp.get("name")
    if name not in supported or comp.get("layout") != name:
        shown = entry or name
        raise ExportError(f"{kind} {shown!r} cannot be exported to C (supported: {', '.join(supported)})")
    return comp


def mode_identifiers(modes: list[str]) -> list[str]:
    """C enum suffixes: GLOBAL for '*', else the label with non-identifier characters as '_' (unique)."""
    out, seen = [], set()
    for m in modes:
        base = "GLOBAL" if m == GLOBAL else re.sub(r"[^A-Za-z0-9_]", "_", m).upper() or "EMPTY"
        ident, k = base, 2
        while ident in seen:
            ident, k = f"{base}_{k}", k + 1
        seen.add(ident)
        out.append(ident)
    return out


def _uniform(x: list[float]) -> tuple[bool, float]:
    """``ScalarSpline``'s test: np.allclose(h, h[0], rtol=1e-12, atol=0) and inv_h = 1 / h[0]."""
    h = [b - a for a, b in zip(x[:-1], x[1:])]
    uniform = all(abs(v - h[0]) <= 1e-12 * abs(h[0]) for v in h)
    return uniform, 1.0 / float(h[0])


def _varies(values) -> bool:
    values = list(values)
    return any(v != values[0] for v in values)


def needs_mode(spec: "TrackerSpec") -> bool:
    """Whether any per-mode lookup of the resolved tables differs from the global one's."""
    est, sm, ctl = spec.estimator, spec.smoother, spec.controller
    lookups = [est.get("row_of_mode", []), sm.get("prior_rate", []), sm.get("noise_row_of_mode", []),
               *ctl["spline_of_mode"].values()]
    lookups += [comp["clock"]["prior_s"] for comp in (est, sm) if comp.get("clock")]
    if est.get("calibration"):
        lookups += [est["calibration"]["range_deg"], est["calibration"]["has_range"]]
    return any(_varies(v) for v in lookups if len(v) > 1)


def build_spec(doc: dict, entries: dict | None = None, trigger: dict | None = None) -> TrackerSpec:
    """Check the fold's components are exportable and resolve every per-mode table."""
    entries = entries or {}
    est = _component(doc, "estimator", ESTIMATORS, entries.get("estimator"))
    sm = _component(doc, "smoother", SMOOTHERS, entries.get("smoother"))
    ctl = _component(doc, "controller", CONTROLLERS, entries.get("controller"))
    labels: set[str] = set()
    if est["name"] != "piecewise_online":  # label-free: no per-mode table
        labels |= set(est.get("models", est.get("priors_s", {})))
    labels |= set(sm.get("prior_rate_per_s", {})) | set(sm.get("noise_keys", []))
    for table in ctl.get("constraints", {}).values():
        labels |= set(table)
    modes = [GLOBAL] + sorted(labels - {GLOBAL})
    spec = TrackerSpec(fold=doc.get("fold", "?"), modes=modes, estimator={}, smoother={}, controller={})
    spec.mode_idents = mode_identifiers(modes)
    spec.estimator = _estimator(est, modes)
    spec.smoother = _smoother(sm, modes)
    spec.controller = _controller(ctl, modes)
    spec.trigger = trigger
    spec.needs_mode = needs_mode(spec)
    return spec


# estimators -------------------------------------------------------------------------
def _estimator(est: dict, modes: list[str]) -> dict:
    st = est["settings"]
    by_mode = st.get("model_by", "mode") == "mode"
    if est["name"] == "piecewise_sigmoid":
        models = est["models"]
        if GLOBAL not in models:
            raise ExportError("estimator piecewise_sigmoid: the fold has no global model '*'")
        keys = list(models)
        rows = []
        for key in keys:
            m = models[key]
            has_re = m["retraction"] is not None
            sig = [m["stance"], m["swing"], m["retraction"] if has_re else m["swing"]]
            bounds = [(0.0, m["s_stance_end"]), (m["s_stance_end"], m["s_swing_end"]), (m["s_swing_end"], 1.0)]
            stages = []
            for sg, (lo_s, hi_s) in zip(sig, bounds):
                h, k, s0, b = (float(sg[n]) for n in ("h", "k", "s0", "b"))
                stages.append([h, k, s0, b, b + INVERSE_EPS * h, b + h - INVERSE_EPS * h, float(lo_s), float(hi_s)])
            rows.append({"key": key, "stages": stages, "swing_gate_deg": float(m["swing_gate_deg"]),
                         "retraction_gate_deg": float(m["retraction_gate_deg"]), "has_retraction": has_re})
        row_of = [keys.index(m if (by_mode and m in models) else GLOBAL) for m in modes]
        return {"name": "piecewise_sigmoid", "rows": rows, "row_of_mode": row_of,
                "hysteresis_deg": float(st["hysteresis_deg"]), "retraction": bool(st.get("retraction", True)),
                "calibration": _walker_calibration(est, modes, by_mode)}
    if est["name"] == "piecewise_online":
        return _piecewise_online(est)
    if est["name"] == "phase_hmm":
        return _phase_hmm(est, modes, by_mode)
    # time_based
    priors = {k: float(v) for k, v in est["priors_s"].items()}
    return {"name": "time_based", "max_phase": float(st["max_phase"]),
            "clock": _clock(priors, st, by_mode, modes)}


def _phase_hmm(est: dict, modes: list[str], by_mode: bool) -> dict:
    """The forward filter's tables (one row per model: the 7 per-bin arrays of ``phase_hmm_kernel``
    and the cadence), its settings and the model row of each mode index (``model_key``)."""
    from ..estimators.phase_hmm import RING_SIZE
    from ..estimators.phase_hmm_kernel import MAX_TAPS

    st, models = est["settings"], est["models"]
    if GLOBAL not in models:
        raise ExportError("estimator phase_hmm: the fold has no global model '*'")
    keys = list(models)
    fields = ("mu_x", "mu_v", "ia", "ib", "ic", "ldet", "var_x")
    raw = [[models[k][f] for f in fields] for k in keys]
    if any(v is None for m in raw for row in m for v in row):  # NaN / inf are written as null
        raise ExportError("estimator phase_hmm: a model table holds a non-finite number")
    tab = [[[float(v) for v in row] for row in m] for m in raw]
    n_bins = len(tab[0][0])
    return {"name": "phase_hmm", "tab": tab, "rate_hz": [float(models[k]["rate_hz"]) for k in keys],
            "levels": [float(v) for v in est["rate_levels"]], "n_bins": n_bins, "ring": RING_SIZE, "max_taps": MAX_TAPS,
            "par": [float(st[k]) for k in ("likelihood_weight", "phase_diffusion", "rate_switch_per_s", "leak_per_s",
                                           "velocity_window_s")],
            "max_gap_s": float(st["max_gap_s"]),
            "row_of_mode": [keys.index(m if (by_mode and m in models) else GLOBAL) for m in modes]}


def _walker_calibration(est: dict, modes: list[str], by_mode: bool) -> dict | None:
    """``OnlineWalkerCalibration`` settings and, per mode index, the training (lo, hi) the
    online estimator passes as ``ref`` (``thigh_range(mode)``: the model key's, None: no range)."""
    from ..estimators.thigh_calibration import MAX_GAIN, MIN_GAIN, MIN_SAMPLES

    st = est["settings"]
    n = int(st.get("walker_calibration_strides", 0))
    if n <= 0:
        return None
    ranges = est.get("thigh_range_deg")
    if ranges is None:
        raise ExportError("estimator piecewise_sigmoid: walker_calibration_strides > 0 but the fold-model file has no "
                          "thigh_range_deg (written by an older gaitexp? re-run the job)")
    models = est["models"]
    refs = [ranges.get(m if (by_mode and m in models) else GLOBAL) for m in modes]  # PhaseEstimator.model_key
    return {"n_strides": n, "prior_strides": float(st["walker_calibration_prior_strides"]),
            "max_gap_s": float(st["max_gap_s"]), "min_samples": int(MIN_SAMPLES),
            "min_gain": float(MIN_GAIN), "max_gain": float(MAX_GAIN),
            "has_range": [r is not None for r in refs],
            "range_deg": [[float(r[0]), float(r[1])] if r is not None else [0.0, 0.0] for r in refs]}


def _piecewise_online(est: dict) -> dict:
    """``StrideCalibrator`` / ``OnlinePiecewiseOnline`` constants, with the twins' own expressions."""
    import numpy as np

    st = est["settings"]
    prior = est["prior"]
    features = [float(v) for v in prior["features"]]
    if len(features) != 7 or not all(math.isfinite(v) for v in features):
        raise ExportError("estimator piecewise_online: the fold-model file has no finite prior features")
    n = max(int(st["n_strides"]), 1)
    weights = st["decay"] ** np.arange(n, dtype=float)  # StrideCalibrator.weights (age 0 = newest)
    prior_weight = float(st["prior_weight"])
    # den of StrideCalibrator.push for count = 1..n: float(w[:count].sum()) (+ prior_weight)
    dens = []
    for count in range(1, n + 1):
        den = float(weights[:count].sum())
        if prior_weight > 0:
            den += prior_weight
        dens.append(den)
    shapes = []
    for k, u0 in prior["shapes"]:  # stride_row's shape block: k, u0, sig(-k u0), sig(k (1 - u0))
        k, u0 = float(k), float(u0)
        shapes.append([k, u0, 1.0 / (1.0 + math.exp(-(-k * u0))), 1.0 / (1.0 + math.exp(-(k * (1.0 - u0))))])
    grid_points = int(st["grid_points"])
    if grid_points < 2:
        raise ExportError(f"estimator piecewise_online: grid_points={grid_points} (need >= 2)")
    grid = np.linspace(0.0, 1.0, grid_points)  # PiecewiseOnlineEstimator.phase_grid
    step = 1.0 / (grid_points - 1)
    live = bool(st["live_anchor"])
    return {
        "name": "piecewise_online", "n_strides": n, "weights": [float(w) for w in weights], "dens": dens,
        "prior_weight": prior_weight, "prior_features": features, "shapes": shapes, "grid": [float(g) for g in grid],
        "i_lo": int(0.2 * (grid_points - 1)), "i_hi": int(0.9 * (grid_points - 1)),
        "max_s_max": 1.0 - 3 * step, "min_retraction_deg": float(st["min_retraction_deg"]),
        "hysteresis_deg": float(st["hysteresis_deg"]), "live_anchor": live, "end_follow": float(st["end_follow"]) if live else 0.0,
        "swing_min_frac": float(st["swing_min_frac"]), "swing_gate": float(st["swing_gate"]),
        "retraction_min_frac": float(st["retraction_min_frac"]), "retraction_gate": float(st["retraction_gate"]),
        "min_stride_s": float(st["min_stride_s"]), "max_stride_s": float(st["max_stride_s"]),
        "min_range_deg": float(st["min_range_deg"]), "max_range_deg": float(st["max_range_deg"]),
        "prior_on_implausible": st["on_implausible"] == "prior", "clear_after": max(int(st["clear_after"]), 1),
        "max_gap_s": float(st["max_gap_s"]), "session_reset": bool(st["session_reset"]),
        "capacity": int(st["max_stride_samples"]),
    }


def _history_prior(priors: dict, label) -> float:
    """``StrideHistory.prior``."""
    p = priors.get(label)
    if p is None:
        p = priors.get(GLOBAL, DEFAULT_DURATION_S)
    return float(p)


def _clock(priors: dict, st: dict, by_mode: bool, modes: list[str]) -> dict:
    """Stride history + stride clock settings shared by time_based and kalman_adaptive."""
    return {
        "n_strides": int(st["n_strides"]),
        "capacity": max(int(st["n_strides"]), 1),
        "normalise": bool(st["normalise_by_mode"]) and by_mode,
        "min_ratio": float(st["min_ratio"]),
        "max_ratio": float(st["max_ratio"]),
        "max_gap_s": float(st["max_gap_s"]),
        # labels are hidden from the history when model_by=global (prior(None) -> '*')
        "prior_s": [_history_prior(priors, m if by_mode else None) for m in modes],
    }


# smoothers --------------------------------------------------------------------------
def _prior_rate(rates: dict, label, by_mode: bool) -> float:
    """``PhaseSmoother.prior_rate``."""
    if not by_mode or label not in rates:
        label = GLOBAL
    return float(rates.get(label, 1.0 / 1.1))


def _smoother(sm: dict, modes: list[str]) -> dict:
    st = sm["settings"]
    by_mode = st.get("model_by", "mode") == "mode"
    rates = {k: float(v) for k, v in sm["prior_rate_per_s"].items()}
    out = {"name": sm["name"], "prior_rate": [_prior_rate(rates, m, by_mode) for m in modes]}
    if sm["name"] == "none":
        return out
    out.update(q=st["sigma_b"] ** 2, r0=st["sigma_d1"] ** 2, r1=st["sigma_d2"] ** 2,
               p00=st["p0_phase"] ** 2, p11=st["p0_rate"] ** 2)
    thigh_max = {k: float(v) for k, v in (sm.get("thigh_max_phase") or {}).items()}

    def thigh_max_phase(label) -> float:  # PhaseSmoother.restart_lag's table lookup (NaN: no maximum)
        if not by_mode or label not in thigh_max:
            label = GLOBAL
        return thigh_max.get(label, math.nan)

    anchor = st.get("reset_anchor", "trigger")
    if anchor not in ("trigger", "thigh_max"):
        raise ExportError(f"smoother.reset_anchor={anchor!r}: not in the C tracker (trigger, thigh_max)")
    out.update(wrap=bool(st.get("wrap", False)), reset_lag=bool(st.get("reset_lag", False)), reset_anchor=anchor,
               thigh_max_phase=[thigh_max_phase(m) for m in modes])
    if out["reset_lag"] and anchor == "thigh_max" and "thigh_max_phase" not in sm:
        raise ExportError("smoother.reset_anchor=thigh_max: the fold-model file has no thigh_max_phase (written by an "
                          "older gaitexp? re-run the job)")
    if sm["name"] == "kalman":
        return out
    priors = {k: 1.0 / r for k, r in rates.items()}  # AdaptiveKalmanSmoother.history() / FusedKalmanSmoother.history()
    keys = list(sm["noise_keys"])
    fused = sm["name"] == "kalman_fused"
    table = [[float(v) for v in row] for row in sm["thigh_sigma" if fused else "noise_sigma"]]
    if not table or not table[0]:
        raise ExportError(f"smoother {sm['name']}: empty noise table in the fold-model file")

    def noise_row(label) -> int:
        if not by_mode or label not in keys:
            label = GLOBAL
        return keys.index(label) if label in keys else 0

    if fused:  # timing_sigma = sigma_time0 + (time noise scale of the row's mode * cv[row]) * s_T; rate_noise from its table
        walker = _walker_noise(sm, st, len(table))
        time_k = ([float(v) for v in sm["time_slope"]] if "time_slope" in sm
                  else [st["time_noise_scale"] * float(cv) for cv in sm["duration_cv"]])
        rate_table = [[float(v) for v in row] for row in sm["rate_sigma"]]
        sigma_t = float(st["sigma_time0"])
        out["mid_anchor"] = _mid_anchor(sm, st, len(table))
    else:  # sigma_t + sigma_t_per_phase * s_T; rate variance sigma_d2**2
        time_k = [float(st["sigma_t_per_phase"])] * len(table)
        rate_table = None
        sigma_t = float(st["sigma_t"])
        walker = None
    out.update(
        clock=_clock(priors, st, by_mode, modes),
        noise=table,
        noise_row_of_mode=[noise_row(m) for m in modes],
        sigma_t=sigma_t, time_k=time_k, rate_sigma=rate_table,
        sigma_d2=float(st["sigma_d2"]), gate=float(st["gate"]), rate_gate=float(st["rate_gate"]),
        monotone=bool(st["monotone"]), max_phase=float(st["max_phase"]), walker=walker,
    )
    return out


def _mid_anchor(sm: dict, st: dict, n_rows: int) -> dict | None:
    """``smoother.mid_stride_anchor`` (OnlineAdaptiveKalman.update): per noise row the crossing
    and anchor phases (NaN: none), gain and gate; None when off (also under ``model_by: global``,
    as ``FusedKalmanSmoother.mid_anchor_rows``)."""
    kind = st.get("mid_stride_anchor", "none")
    if kind == "none" or st.get("model_by", "mode") == "global":
        return None
    if kind != "thigh_min":
        raise ExportError(f"smoother.mid_stride_anchor={kind!r}: not in the C tracker (none, thigh_min)")
    if "mid_cross_phase" not in sm or "mid_anchor_phase" not in sm:
        raise ExportError("smoother.mid_stride_anchor=thigh_min: the fold-model file has no mid_cross_phase / "
                          "mid_anchor_phase (written by an older gaitexp? re-run the job)")

    def col(name):
        v = [math.nan if x is None else float(x) for x in sm[name]]
        if len(v) != n_rows:
            raise ExportError(f"smoother kalman_fused: {name} has {len(v)} rows, the noise table {n_rows}")
        return v

    kalman = bool(st.get("mid_stride_anchor_kalman", False))
    if kalman and "mid_anchor_var" not in sm:
        raise ExportError("smoother.mid_stride_anchor_kalman=true: the fold-model file has no mid_anchor_var "
                          "(written by an older gaitexp? re-run the job)")
    return {"cross": col("mid_cross_phase"), "phase": col("mid_anchor_phase"),
            "var": col("mid_anchor_var") if kalman else None,
            "gain": float(st["mid_stride_anchor_gain"]), "gate": float(st["mid_stride_anchor_gate"]),
            "every_stride": bool(st.get("mid_stride_anchor_every_stride", False)),
            "walker_prior": float(st.get("mid_stride_anchor_walker_prior_strides", 0.0)),
            "n_strides": max(int(st["n_strides"]), 1),
            "min_ratio": float(st["min_ratio"]), "max_ratio": float(st["max_ratio"])}


def _walker_noise(sm: dict, st: dict, n_rows: int) -> dict | None:
    """``FusedKalmanSmoother.segment_slope`` (cv blended with the walker's stride history) and
    ``ThighReliability`` / ``thigh_rows`` (sigma_thigh rescaled by the walker's recent thigh
    errors) constants per noise row; None when both are off."""
    from ..smoothers.kalman_fused import MIN_RATIO_SAMPLES, phase_bin

    cv_prior = float(st.get("history_cv_prior_strides") or 0.0)
    thigh_prior = float(st.get("thigh_history_prior_strides") or 0.0)
    if cv_prior <= 0 and thigh_prior <= 0:
        return None
    need = ("time_noise_scale", "thigh_scale", "thigh_raw", "thigh_ref", "duration_cv")
    if any(k not in sm for k in need):
        raise ExportError("smoother kalman_fused: history_cv_prior_strides / thigh_history_prior_strides > 0 but the "
                          "fold-model file has no walker-noise tables (written by an older gaitexp? re-run the job)")
    rows = [sm[k] for k in need]
    if any(len(r) != n_rows for r in rows):
        raise ExportError(f"smoother kalman_fused: walker-noise tables do not have {n_rows} noise rows")
    n_bins = max(int(st.get("thigh_history_bins") or 1), 1)
    ref_bins = sm.get("thigh_ref_bins") if n_bins > 1 else [[v] for v in sm["thigh_ref"]]
    if ref_bins is None or len(ref_bins) != n_rows or any(len(r) != n_bins for r in ref_bins):
        raise ExportError(f"smoother kalman_fused: thigh_history_bins={n_bins} but the fold-model file has no "
                          f"thigh_ref_bins of {n_rows} rows x {n_bins} bins (written by an older gaitexp? re-run the job)")
    n_grid = len(sm["thigh_raw"][0])
    return {
        "cv_prior": cv_prior, "thigh_prior": thigh_prior, "n_strides": max(int(st["n_strides"]), 1),
        "min_ratio_samples": int(MIN_RATIO_SAMPLES),
        "sigma_thigh_min": float(st["sigma_thigh_min"]), "sigma_thigh_max": float(st["sigma_thigh_max"]),
        "time_scale": [float(v) for v in sm["time_noise_scale"]],
        "duration_cv": [float(v) for v in sm["duration_cv"]],
        "thigh_scale": [float(v) for v in sm["thigh_scale"]],
        # unknown (inf / NaN) as -1: sigma_thigh_max there (errors are >= 0)
        "thigh_raw": [[-1.0 if v is None or not math.isfinite(v) else float(v) for v in r] for r in sm["thigh_raw"]],
        "thigh_ref": [-1.0 if v is None or not math.isfinite(v) else float(v) for v in sm["thigh_ref"]],  # -1: unknown
        # per phase bin (thigh_history_bins): the mean squared training error (-1: unknown) and each grid point's bin
        "n_bins": n_bins,
        "thigh_ref_bins": [[-1.0 if v is None or not math.isfinite(v) else float(v) for v in r] for r in ref_bins],
        "grid_bin": [phase_bin(g / max(n_grid - 1, 1), n_bins) for g in range(n_grid)],
    }


# controller -------------------------------------------------------------------------
def _controller(ctl: dict, modes: list[str]) -> dict:
    st = ctl["settings"]
    by_mode = st.get("model_by", "mode") == "mode"
    splines: list[Spline] = []
    joints = {}
    for joint in ("knee_deg", "ankle_deg"):
        table = ctl.get("constraints", {}).get(joint, {})
        keys = list(table)
        first = len(splines)
        for key in keys:
            x = [float(v) for v in table[key]["x"]]
            uniform, inv_h = _uniform(x)
            splines.append(Spline(x=x, coef=[[float(v) for v in c] for c in table[key]["coef"]], uniform=uniform, inv_h=inv_h))

        def pick(label):  # OnlinePD._spline
            if not table:
                return -1
            key = GLOBAL if not by_mode else (label if label in table else GLOBAL)
            return first + keys.index(key) if key in table else -1

        joints[joint] = [pick(m) for m in modes]
    out = {"name": ctl["name"], "splines": splines, "spline_of_mode": joints, "pd": ctl["name"] == "virtual_constraint_pd"}
    if out["pd"]:
        gains = st["gains"]
        out["gains"] = [[float(gains[j][n]) for n in ("kp_a_per_deg", "kd_a_s_per_deg", "current_limit_a")] for j in ("knee", "ankle")]
        fc = float(st["velocity_cutoff_hz"])
        out["velocity_cutoff_hz"] = fc
        out["velocity_tau_s"] = 1.0 / (2.0 * math.pi * fc) if fc > 0 else 0.0
        out["control_period_s"] = float(st["control_period_s"])
    return out
