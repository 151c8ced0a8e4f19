"""Fitted models of a job's folds as plain JSON (``models/fold_<name>.json``, see docs/export.md).

``write_fold_models(result, cfg, out_dir)`` writes one document per fold of
``JobResult.models``; ``read_fold_models`` / ``job_fold_models`` read them back as plain
dicts and lists (no gaitexp class needed, any JSON reader works). Floats are written
with Python's round-trip ``repr``, so a reader gets the very doubles the job fitted on;
NaN (e.g. the mean knee curve of a recording without a knee angle) is written as null.

The exportable components (estimators ``piecewise_sigmoid``, ``time_based``, ``piecewise_online`` and ``phase_hmm``,
smoothers ``kalman``, ``kalman_adaptive``, ``kalman_fused`` and ``none``, controllers
``virtual_constraint`` and ``virtual_constraint_pd``) have the documented layouts below;
any other component is written in a generic form (its settings and its fitted attributes,
dataclasses as objects, arrays as lists) marked ``"layout": "generic"``.
"""
from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path

import numpy as np

FORMAT = "gaitexp-fold-models"
VERSION = 1
MODELS_DIR = "models"
GLOBAL = "*"

CONTROLLER_NAMES = {"VirtualConstraints": "virtual_constraint", "VirtualConstraintPD": "virtual_constraint_pd"}


# plain values ---------------------------------------------------------------------
def plain(value):
    """JSON-ready copy: floats (NaN -> None), lists, dicts with str keys, dataclasses as dicts."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, np.bool_):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iub" or (value.dtype.kind == "f" and np.isfinite(value).all()):
            return value.tolist()  # Python ints / bools / finite floats, nested as the array (one C pass)
        return plain(value.tolist())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "x") and hasattr(value, "c") and hasattr(value, "axis"):  # scipy PPoly / CubicSpline
        return spline_doc(value)
    return {"repr": repr(value)}


def _settings(obj) -> dict:
    """Constructor-level settings of a component: public attributes that are plain values."""
    out = {}
    for k, v in vars(obj).items():
        if k.startswith("_") or k.endswith("_"):
            continue
        if dataclasses.is_dataclass(v) or isinstance(v, (bool, int, float, str, type(None), np.floating, np.integer)):
            out[k] = plain(v)
        elif isinstance(v, dict) and all(isinstance(x, (bool, int, float, str)) or dataclasses.is_dataclass(x) for x in v.values()):
            out[k] = plain(v)
    return out


def spline_doc(spline) -> dict:
    """A cubic piecewise polynomial: knots ``x`` and per interval [a, b, c, d],
    value = ((a u + b) u + c) u + d with u = s - x[i] (scipy's ``c[:, i]`` order)."""
    x = np.asarray(spline.x, dtype=float)
    c = np.asarray(spline.c, dtype=float)
    return {"x": plain(x), "coef": plain(c.T)}  # row i = interval i's [a, b, c, d]


def _component_name(obj) -> str:
    """The component's registry name (``name`` attribute; the two controllers by class)."""
    name = getattr(obj, "name", None)
    if name in (None, "base"):
        return CONTROLLER_NAMES.get(type(obj).__name__, type(obj).__name__)
    return name


# per component ----------------------------------------------------------------------
def estimator_doc(est) -> dict:
    name = _component_name(est)
    doc = {"name": name, "class": f"{type(est).__module__}.{type(est).__name__}", "settings": _settings(est)}
    if name == "piecewise_sigmoid":
        doc["layout"] = "piecewise_sigmoid"
        doc["models"] = {k: plain(m) for k, m in est.models_.items()}
        # per model key: the training cycles' mean thigh minimum and maximum (deg), read by the
        # walker calibration (walker_calibration_strides > 0); a key without a range is absent
        doc["thigh_range_deg"] = {k: [float(lo), float(hi)] for k, (lo, hi) in getattr(est, "thigh_range_deg_", {}).items()}
    elif name == "time_based":
        doc["layout"] = "time_based"
        doc["priors_s"] = {k: float(v) for k, v in est.priors_s_.items()}
    elif name == "phase_hmm":
        doc["layout"] = "phase_hmm"
        doc["models"] = {k: plain(m) for k, m in est.models_.items()}  # per phase bin: mu_x, mu_v, ia, ib, ic, ldet, var_x
        doc["rate_levels"] = [float(v) for v in est.rate_levels]  # cadence ratios (a tuple: not among the settings)
    elif name == "piecewise_online" and getattr(est, "prior_", None) is not None:
        doc["layout"] = "piecewise_online"
        doc["prior"] = plain(est.prior_)  # features (FEATURE_NAMES order), shapes [[k, u0] per stage], has_retraction, source
    else:
        doc["layout"] = "generic"
        doc["fitted"] = {k: plain(v) for k, v in vars(est).items() if k.endswith("_")}
    return doc


def smoother_doc(sm) -> dict:
    name = _component_name(sm)
    doc = {"name": name, "class": f"{type(sm).__module__}.{type(sm).__name__}", "settings": _settings(sm),
           "prior_rate_per_s": {k: float(v) for k, v in getattr(sm, "prior_rate_per_s_", {}).items()},
           # phase of each mode's mean thigh maximum (the reset_anchor=thigh_max restart)
           "thigh_max_phase": {k: float(v) for k, v in getattr(sm, "thigh_max_phase_", {}).items()}}
    if name in ("kalman", "none"):
        doc["layout"] = name
    elif name == "kalman_adaptive":
        doc["layout"] = name
        doc["noise_keys"] = list(sm.noise_keys_)
        doc["noise_sigma"] = plain(np.asarray(sm.noise_table_, dtype=float))
    elif name == "kalman_fused":
        doc["layout"] = name
        doc["noise_keys"] = list(sm.noise_keys_)
        doc["thigh_sigma"] = plain(np.asarray(sm.thigh_sigma_, dtype=float))  # [key][phase grid point]
        doc["rate_sigma"] = plain(np.asarray(sm.rate_sigma_, dtype=float))
        doc["duration_cv"] = plain(np.asarray(sm.duration_cv_, dtype=float))  # per key
        doc["time_slope"] = plain(np.asarray(sm.time_slope_, dtype=float))  # per key: time noise scale (per mode) x cv
        # the noise from the walker's recent strides (history_cv_prior_strides, thigh_history_prior_strides), per key:
        keys = list(sm.noise_keys_) or [GLOBAL]
        doc["time_noise_scale"] = [sm.scale_of(k, "time_noise_scale") for k in keys]
        doc["thigh_scale"] = plain(np.asarray(sm.thigh_scale_, dtype=float))  # thigh noise scale of the key
        doc["thigh_raw"] = plain(np.asarray(sm.thigh_raw_, dtype=float))  # smoothed training error before scale, null: unknown
        doc["thigh_ref"] = plain(np.asarray(sm.thigh_ref_, dtype=float))  # mean squared training error, null: unknown
        # the same per phase bin of thigh_history_bins: [key][bin]
        doc["thigh_ref_bins"] = plain(np.asarray(getattr(sm, "thigh_ref_bins_", np.asarray(sm.thigh_ref_)[:, None]), dtype=float))
        mid = sm.mid_anchor_rows()  # mid_stride_anchor: per key the crossing and anchor phases (null: none)
        if mid is not None:
            doc["mid_cross_phase"] = plain(np.asarray(mid[0], dtype=float))
            doc["mid_anchor_phase"] = plain(np.asarray(mid[1], dtype=float))
            var = sm.mid_anchor_var_rows()  # mid_stride_anchor_kalman: the anchor's variance per key
            if var is not None:
                doc["mid_anchor_var"] = plain(np.asarray(var, dtype=float))
    else:
        doc["layout"] = "generic"
        doc["fitted"] = {k: plain(v) for k, v in vars(sm).items() if k.endswith("_")}
    return doc


def controller_doc(ctl) -> dict:
    name = _component_name(ctl)
    doc = {"name": name, "class": f"{type(ctl).__module__}.{type(ctl).__name__}", "settings": _settings(ctl)}
    constraints = getattr(ctl, "constraints", ctl)  # VirtualConstraintPD wraps a VirtualConstraints
    splines = getattr(constraints, "splines_", None)
    if name in ("virtual_constraint", "virtual_constraint_pd") and splines is not None:
        doc["layout"] = name
        doc["settings"]["periodic_tol_deg"] = float(constraints.periodic_tol_deg)
        doc["constraints"] = {joint: {mode: spline_doc(sp) for mode, sp in table.items()} for joint, table in splines.items()}
    else:
        doc["layout"] = "generic"
        doc["fitted"] = {k: plain(v) for k, v in vars(ctl).items() if k.endswith("_") and k != "profiles_"}
    return doc


def profiles_doc(profiles: dict) -> dict:
    modes = {}
    phase = None
    for key, p in profiles.items():
        phase = p.phase if phase is None else phase
        modes[key] = {
            "n_cycles": int(p.n_cycles),
            "mean_duration_s": float(p.mean_duration_s) if p.n_cycles else None,
            "subjects": list(p.subjects),
            "mean": {s: (plain(p.mean(s)) if p.has(s) else None) for s in p.signals},
        }
    return {"phase": plain(phase) if phase is not None else [], "modes": modes}


def fold_doc(fold, fitted: dict) -> dict:
    doc = {"format": FORMAT, "version": VERSION, "fold": str(fold), "global_key": GLOBAL}
    if "estimator" in fitted:
        doc["estimator"] = estimator_doc(fitted["estimator"])
    if "smoother" in fitted:
        doc["smoother"] = smoother_doc(fitted["smoother"])
    if "controller" in fitted:
        doc["controller"] = controller_doc(fitted["controller"])
    if "profiles" in fitted:
        doc["profiles"] = profiles_doc(fitted["profiles"])
    return doc


def fold_file_name(fold) -> str:
    return "fold_" + re.sub(r"[^A-Za-z0-9_.-]", "_", str(fold)) + ".json"


# write / read -----------------------------------------------------------------------
def write_fold_models(result, cfg, out_dir) -> list[Path]:
    """Write ``<out_dir>/models/fold_<name>.json`` for every fold in ``result.models``."""
    models = getattr(result, "models", None) or {}
    if not models:
        return []
    folder = Path(out_dir) / MODELS_DIR
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for fold, fitted in models.items():
        path = folder / fold_file_name(fold)
        path.write_text(json.dumps(fold_doc(fold, fitted), separators=(",", ":"), allow_nan=False))  # C encoder: no indent
        paths.append(path)
    return paths


def read_fold_models(path) -> dict:
    """One fold document (plain dicts/lists); checks the format header."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: unreadable fold-model JSON ({exc})") from exc
    if doc.get("format") != FORMAT:
        raise ValueError(f"{path}: not a gaitexp fold-model file (format={doc.get('format')!r}, expected {FORMAT!r})")
    if int(doc.get("version", 0)) > VERSION:
        raise ValueError(f"{path}: fold-model version {doc.get('version')} is newer than this reader ({VERSION})")
    return doc


def job_fold_models(job_dir) -> dict[str, dict]:
    """All fold documents of a job folder, by fold name (in file-name order)."""
    folder = Path(job_dir) / MODELS_DIR
    files = sorted(folder.glob("fold_*.json")) if folder.is_dir() else []
    if not files:
        raise FileNotFoundError(f"{job_dir}: no {MODELS_DIR}/fold_*.json (job written before the portable models existed? re-run it)")
    docs = [read_fold_models(p) for p in files]
    return {d["fold"]: d for d in docs}


def as_array(values) -> np.ndarray:
    """A JSON number list as float array (null -> NaN)."""
    return np.array([np.nan if v is None else v for v in values], dtype=float)
