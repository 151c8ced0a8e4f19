"""Compiled sample loop of ``estimator=piecewise_sigmoid`` (batch path): stage switching + inverse.

The same per-sample arithmetic as ``OnlinePiecewiseSigmoid.update`` (the streaming twin),
run over a whole trial in Numba-compiled loops (``cache=True``: compiled once per machine,
later processes load them from ``__pycache__``): per segment the sequential stage switching
(a scan finding the at most two switch samples), then the inverse's log argument per stage
run (constants, a SIMD loop); the log itself vectorised by NumPy over the stream (the
scalar log was about half the loop's time), then the phase and its clip per stage run.
O(n) with a small constant and no per-cycle Python work; equal to the streaming twin to
within the last bit of a log (NumPy's SIMD log vs ``math.log``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _arg_run(phi, lo_i, hi_i, st, h, b, eps, arg_out, stage_out):
    """Samples lo_i..hi_i-1, all in stage ``st`` (sigmoid height h, bias b): the stage and the
    inverse's log argument ``h / (phi_c - b) - 1`` (NaN for NaN/inf input); constants, a SIMD loop."""
    lo = b + eps * h
    hi = b + h - eps * h
    for i in range(lo_i, hi_i):
        x = phi[i]
        xc = lo if x < lo else hi if x > hi else x
        arg_out[i] = h / (xc - b) - 1.0 if math.isfinite(x) else math.nan
        stage_out[i] = st


@njit(cache=True, nogil=True)
def stage_loop(phi, starts, seg_model, par, gate_sw, gate_re, has_re, hyst, eps, arg_out, stage_out, runs):
    """Per segment j (``starts[j]`` to the next start) with model m = ``seg_model[j]``: restart
    in stance and switch stages (the sequential part); writes each sample's stage and the
    argument ``h / (phi_c - b) - 1`` of the stage's inverse-sigmoid log (``phi_c`` = phi
    clamped into the sigmoid's open range), and ``runs[j]`` = (start, first swing sample,
    first retraction sample, end) (a stage never reached: its start = the next one's).
    ``par[m, stage]`` = (h, k, s0, b). NaN/inf input holds the stage and gives NaN.

    The switching scan runs first (a short min/max recursion per sample), then each stage's
    samples get their argument in a loop of constants: the same values as one per-sample
    loop, without its per-sample parameter lookups and branches.
    """
    n = phi.shape[0]
    n_seg = starts.shape[0]
    for j in range(n_seg):
        a = starts[j]
        e = starts[j + 1] if j + 1 < n_seg else n
        m = seg_model[j]
        g_sw, g_re, h_re = gate_sw[m], gate_re[m], has_re[m]
        run_min = math.inf
        i = a
        while i < e:  # stance until x rises hyst above its running minimum (below the swing gate)
            x = phi[i]
            if math.isfinite(x):
                if x < run_min:
                    run_min = x
                if x > run_min + hyst and x < g_sw:
                    break
            i += 1
        sw = i
        if sw < e:  # swing from sample sw (run_max = its x) until x falls hyst below the maximum
            run_max = phi[sw]
            i = sw + 1
            if h_re:
                while i < e:
                    x = phi[i]
                    if math.isfinite(x):
                        if x > run_max:
                            run_max = x
                        if x < run_max - hyst and x > g_re:
                            break
                    i += 1
            else:
                i = e
        re = i
        runs[j, 0], runs[j, 1], runs[j, 2], runs[j, 3] = a, sw, re, e
        _arg_run(phi, a, sw, 0, par[m, 0, 0], par[m, 0, 3], eps, arg_out, stage_out)
        _arg_run(phi, sw, re, 1, par[m, 1, 0], par[m, 1, 3], eps, arg_out, stage_out)
        _arg_run(phi, re, e, 2, par[m, 2, 0], par[m, 2, 3], eps, arg_out, stage_out)


@njit(cache=True, nogil=True)
def phase_from_log(seg_model, par, bnd, runs, log_arg, s_out):
    """s = s0 - log_arg / k of each sample's stage, clipped into the stage's phase interval
    ``bnd[m, stage]``, per stage run ``runs[j]`` of ``stage_loop`` (``log_arg`` = log of its
    argument; ``s_out`` may be it): constants, a SIMD loop per run."""
    for j in range(runs.shape[0]):
        m = seg_model[j]
        for st in range(3):
            s0, k, lo_s, hi_s = par[m, st, 2], par[m, st, 1], bnd[m, st, 0], bnd[m, st, 1]
            for i in range(runs[j, st], runs[j, st + 1]):
                s = s0 - log_arg[i] / k
                s_out[i] = lo_s if s < lo_s else hi_s if s > hi_s else s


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
    runs = np.empty((len(starts), 4), dtype=np.int64)
    stage_loop(np.ascontiguousarray(phi, dtype=float), starts, seg_model, par, gate_sw, gate_re, has_re,
               float(hyst), float(eps), s, stage, runs)
    np.log(s, out=s)  # vectorised (SIMD) log of the whole stream, outside the sequential loop
    phase_from_log(seg_model, par, bnd, runs, s, s)
    return s, stage
