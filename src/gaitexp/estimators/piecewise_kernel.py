"""Compiled sample loop of ``estimator=piecewise_sigmoid`` (batch path): stage switching + inverse.

The same per-sample arithmetic as ``OnlinePiecewiseSigmoid.update`` (the streaming twin),
run over a whole trial in one Numba-compiled loop (``cache=True``: compiled once per
machine, later processes load it from ``__pycache__``), so the batch path is O(n) with a
small constant and no per-cycle Python work.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def piecewise_loop(phi, starts, seg_model, par, bnd, gate_sw, gate_re, has_re, hyst, eps, s_out, stage_out):
    """Per segment j (``starts[j]`` to the next start) with model m = ``seg_model[j]``: restart
    in stance, switch stages, invert. ``par[m, stage]`` = (h, k, s0, b) of the stage's sigmoid,
    ``bnd[m, stage]`` its phase interval; NaN/inf input holds the stage and gives NaN.
    """
    n = phi.shape[0]
    n_seg = starts.shape[0]
    for j in range(n_seg):
        a = starts[j]
        e = starts[j + 1] if j + 1 < n_seg else n
        st = 0
        run_min = math.inf
        run_max = -math.inf
        m = seg_model[j]
        g_sw, g_re, h_re = gate_sw[m], gate_re[m], has_re[m]
        for i in range(a, e):
            x = phi[i]
            if not math.isfinite(x):
                stage_out[i] = st
                s_out[i] = math.nan
                continue
            if st == 0:
                if x < run_min:
                    run_min = x
                if x > run_min + hyst and x < g_sw:
                    st = 1
                    run_max = x
            elif st == 1:
                if x > run_max:
                    run_max = x
                if h_re and x < run_max - hyst and x > g_re:
                    st = 2
            stage_out[i] = st
            h, k, s0, b = par[m, st, 0], par[m, st, 1], par[m, st, 2], par[m, st, 3]
            lo = b + eps * h
            hi = b + h - eps * h
            xc = lo if x < lo else hi if x > hi else x
            s = s0 - math.log(h / (xc - b) - 1.0) / k
            lo_s, hi_s = bnd[m, st, 0], bnd[m, st, 1]
            s_out[i] = lo_s if s < lo_s else hi_s if s > hi_s else s


def run_piecewise(phi: np.ndarray, starts: np.ndarray, seg_model: np.ndarray, models: list, hyst: float, eps: float):
    """(s_hat, stage) of a stream whose segment j starts at ``starts[j]`` and uses ``models[seg_model[j]]``."""
    par = np.array([[(sg.h, sg.k, sg.s0, sg.b) for sg in m.sigmoids()] for m in models], dtype=float).reshape(-1, 3, 4)
    bnd = np.array([m.bounds() for m in models], dtype=float).reshape(-1, 3, 2)
    gate_sw = np.array([m.swing_gate_deg for m in models], dtype=float)
    gate_re = np.array([m.retraction_gate_deg for m in models], dtype=float)
    has_re = np.array([m.has_retraction for m in models], dtype=np.bool_)
    s = np.empty(len(phi))
    stage = np.empty(len(phi), dtype=np.int8)
    piecewise_loop(np.ascontiguousarray(phi, dtype=float), np.asarray(starts, dtype=np.int64),
                   np.asarray(seg_model, dtype=np.int64), par, bnd, gate_sw, gate_re, has_re, float(hyst), float(eps), s, stage)
    return s, stage
