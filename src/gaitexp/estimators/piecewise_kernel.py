"""Compiled sample loop of ``estimator=piecewise_sigmoid`` (batch path): stage switching + inverse.

The same per-sample arithmetic as ``OnlinePiecewiseSigmoid.update`` (the streaming twin),
run over a whole trial in Numba-compiled loops (``cache=True``: compiled once per machine,
later processes load them from ``__pycache__``): the sequential stage switching and the
inverse's log argument in one pass, the log itself vectorised by NumPy over the stream (the
scalar log was about half the loop's time), then the phase and its clip in a second pass.
O(n) with a small constant and no per-cycle Python work; equal to the streaming twin to
within the last bit of a log (NumPy's SIMD log vs ``math.log``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def stage_loop(phi, starts, seg_model, par, gate_sw, gate_re, has_re, hyst, eps, arg_out, stage_out):
    """Per segment j (``starts[j]`` to the next start) with model m = ``seg_model[j]``: restart
    in stance and switch stages (the sequential part); writes each sample's stage and the
    argument ``h / (phi_c - b) - 1`` of the stage's inverse-sigmoid log (``phi_c`` = phi
    clamped into the sigmoid's open range). ``par[m, stage]`` = (h, k, s0, b). NaN/inf input
    holds the stage and gives NaN.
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
                arg_out[i] = math.nan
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
            h, b = par[m, st, 0], par[m, st, 3]
            lo = b + eps * h
            hi = b + h - eps * h
            xc = lo if x < lo else hi if x > hi else x
            arg_out[i] = h / (xc - b) - 1.0


@njit(cache=True, nogil=True)
def phase_from_log(starts, seg_model, par, bnd, stage, log_arg, s_out):
    """s = s0 - log_arg / k of each sample's stage, clipped into the stage's phase interval
    ``bnd[m, stage]`` (``log_arg`` = log of ``stage_loop``'s argument; ``s_out`` may be it)."""
    n = s_out.shape[0]
    n_seg = starts.shape[0]
    for j in range(n_seg):
        e = starts[j + 1] if j + 1 < n_seg else n
        m = seg_model[j]
        a = starts[j]
        while a < e:  # a run of one stage (at most three per segment): constants, a SIMD loop
            st = stage[a]
            r = a + 1
            while r < e and stage[r] == st:
                r += 1
            s0, k, lo_s, hi_s = par[m, st, 2], par[m, st, 1], bnd[m, st, 0], bnd[m, st, 1]
            for i in range(a, r):
                s = s0 - log_arg[i] / k
                s_out[i] = lo_s if s < lo_s else hi_s if s > hi_s else s
            a = r


def run_piecewise(phi: np.ndarray, starts: np.ndarray, seg_model: np.ndarray, models: list, hyst: float, eps: float):
    """(s_hat, stage) of a stream whose segment j starts at ``starts[j]`` and uses ``models[seg_model[j]]``."""
    par = np.array([[(sg.h, sg.k, sg.s0, sg.b) for sg in m.sigmoids()] for m in models], dtype=float).reshape(-1, 3, 4)
    bnd = np.array([m.bounds() for m in models], dtype=float).reshape(-1, 3, 2)
    gate_sw = np.array([m.swing_gate_deg for m in models], dtype=float)
    gate_re = np.array([m.retraction_gate_deg for m in models], dtype=float)
    has_re = np.array([m.has_retraction for m in models], dtype=np.bool_)
    starts = np.asarray(starts, dtype=np.int64)
    seg_model = np.asarray(seg_model, dtype=np.int64)
    s = np.empty(len(phi))
    stage = np.empty(len(phi), dtype=np.int8)
    stage_loop(np.ascontiguousarray(phi, dtype=float), starts, seg_model, par, gate_sw, gate_re, has_re,
               float(hyst), float(eps), s, stage)
    np.log(s, out=s)  # vectorised (SIMD) log of the whole stream, outside the sequential loop
    phase_from_log(starts, seg_model, par, bnd, stage, s, s)
    return s, stage
