"""Choice rules for ``kalman_fused``'s per-mode fusion scales from a table of LOSO errors.

A table holds, per grid point p and mode m, the sum of squared s̃ errors ``sse[p, m]`` (%²) and
the sample count ``n[p, m]`` pooled over some leave-one-subject-out folds. A rule maps a table
to one grid point per mode (a mode's strides are filtered with its own noise row, so the modes'
choices do not interact):

* ``per_mode``: each mode's lowest-error point (the choice ``nested_cv --per-mode`` makes);
* ``pooled``: one point for all modes, the lowest pooled over the modes;
* ``shrink:L``: each mode's error shrunk toward the all-mode error with ``L`` pseudo-samples,
  (sse[p, m] + L mse_all[p]) / (n[p, m] + L); a mode with few samples follows the pool;
* ``min_samples:K``: the mode's own choice where it has >= ``K`` samples, else the pooled point;
* ``thigh_only`` / ``time_only``: ``per_mode`` among the points that switch the stride-time /
  the thigh measurement off (scale >= ``OFF``), i.e. the fused filter run on one input.

With a grid of several global settings (``gate``, ...) a rule is applied within each global
setting and the setting whose choice pools lowest is kept (as ``nested_cv``).
"""
from __future__ import annotations

import numpy as np

PER_MODE_KEYS = ("thigh_noise_scale", "time_noise_scale")
OFF = 1000.0  # a scale this large switches its measurement off for the mode


def pooled_mse(sse: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Per point: the error pooled over the modes (NaN where there are no samples)."""
    tot = n.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(tot > 0, sse.sum(axis=1) / tot, np.nan)


def _argmin_per_mode(score: np.ndarray, idx: np.ndarray) -> np.ndarray:
    sub = np.where(np.isfinite(score[idx]), score[idx], np.inf)
    return idx[np.argmin(sub, axis=0)]


def rule_choice(rule: str, sse: np.ndarray, n: np.ndarray, idx: np.ndarray, points: list[dict]) -> np.ndarray:
    """One grid point (index into ``points``) per mode among the points ``idx``, by ``rule``."""
    name, _, arg = rule.partition(":")
    with np.errstate(invalid="ignore", divide="ignore"):
        mse = np.where(n > 0, sse / np.maximum(n, 1), np.nan)
    all_mse = pooled_mse(sse, n)
    p_pool = idx[int(np.nanargmin(all_mse[idx]))]
    if name == "per_mode":
        return _argmin_per_mode(mse, idx)
    if name == "pooled":
        return np.full(sse.shape[1], p_pool)
    if name == "shrink":
        lam = float(arg)
        with np.errstate(invalid="ignore", divide="ignore"):
            score = (sse + lam * all_mse[:, None]) / (n + lam)
        return _argmin_per_mode(score, idx)
    if name == "min_samples":
        own = _argmin_per_mode(mse, idx)
        return np.where(n[p_pool] >= float(arg), own, p_pool)
    if name in ("thigh_only", "time_only"):
        off_key = "time_noise_scale" if name == "thigh_only" else "thigh_noise_scale"
        sub = np.array([i for i in idx if points[i][off_key] >= OFF], dtype=int)
        if not len(sub):
            raise ValueError(f"rule {rule!r}: the grid has no point with {off_key} >= {OFF:g}")
        return _argmin_per_mode(mse, sub)
    raise ValueError(f"unknown scale rule {rule!r}: expected per_mode, pooled, shrink:L, min_samples:K, thigh_only or time_only")


def global_groups(points: list[dict]) -> list[np.ndarray]:
    """Indices of the points sharing each combination of the non-per-mode settings."""
    glob = [k for k in points[0] if k not in PER_MODE_KEYS]
    keys = [tuple(p[k] for k in glob) for p in points]
    return [np.array([i for i, k in enumerate(keys) if k == g], dtype=int) for g in sorted(set(keys))]


def choose(rule: str, sse: np.ndarray, n: np.ndarray, points: list[dict]) -> np.ndarray:
    """Per mode, the grid point ``rule`` picks, the global settings the ones pooling lowest."""
    best = None
    modes = np.arange(sse.shape[1])
    for idx in global_groups(points):
        c = rule_choice(rule, sse, n, idx, points)
        tot = n[c, modes].sum()
        score = sse[c, modes].sum() / tot if tot else np.inf
        if best is None or score < best[0]:
            best = (score, c)
    return best[1]


def settings_of(choice: np.ndarray, points: list[dict], modes: list[str], n: np.ndarray | None = None) -> dict:
    """``with_scales`` settings of a per-mode choice (modes without samples in ``n`` left out)."""
    glob = {k: v for k, v in points[int(choice[0])].items() if k not in PER_MODE_KEYS}
    ms = {}
    for j, m in enumerate(modes):
        if n is not None and not n[int(choice[j]), j] > 0:
            continue
        ms[m] = {k: points[int(choice[j])][k] for k in PER_MODE_KEYS}
    return {**glob, "mode_scales": ms}
