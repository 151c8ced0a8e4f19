"""Build an exported C tracker with the system compiler and replay sample streams through it."""
from __future__ import annotations

import io
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd

CFLAGS = ("-std=c99", "-O2", "-Wall", "-Werror")


def find_cc() -> str | None:
    return shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")


def compile_replay(src_dir, exe=None, float32: bool = False, extra_sources=(), cc: str | None = None) -> Path:
    """``cc -std=c99 -O2 -Wall -Werror [-DGAITEXP_FLOAT32] DIR/*.c -lm``; returns the executable."""
    src_dir = Path(src_dir)
    cc = cc or find_cc()
    if cc is None:
        raise RuntimeError("no C compiler (cc, gcc or clang) on PATH")
    exe = Path(exe) if exe else src_dir / ("replay32" if float32 else "replay")
    sources = sorted(str(p) for p in src_dir.glob("*.c")) + [str(p) for p in extra_sources]
    cmd = [cc, *CFLAGS, *(["-DGAITEXP_FLOAT32"] if float32 else []), f"-I{src_dir}", *sources, "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    return exe


def stream_csv(time_s, thigh_deg, heel_strike=None, mode=None, knee_deg=None, ankle_deg=None, foot_acc_up_mps2=None) -> str:
    """The replay program's input: a header and one row per sample (columns found by name)."""
    cols = {"time_s": time_s, "thigh_deg": thigh_deg}
    if foot_acc_up_mps2 is not None:
        cols["foot_acc_up_mps2"] = foot_acc_up_mps2
    if heel_strike is not None:
        cols["heel_strike"] = np.asarray(heel_strike).astype(int)
    if mode is not None:
        cols["mode"] = mode
    if knee_deg is not None:
        cols.update(knee_deg=knee_deg, ankle_deg=ankle_deg)
    return pd.DataFrame(cols).to_csv(index=False, float_format="%.17g")


def replay(exe, time_s, thigh_deg, heel_strike=None, mode=None, knee_deg=None, ankle_deg=None, foot_acc_up_mps2=None) -> pd.DataFrame:
    """Run the replay program on one stream (a fresh tracker); its output rows as a DataFrame."""
    csv = stream_csv(time_s, thigh_deg, heel_strike, mode, knee_deg, ankle_deg, foot_acc_up_mps2)
    proc = subprocess.run([str(exe)], input=csv, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{exe}: exit {proc.returncode}: {proc.stderr.strip()}")
    return pd.read_csv(io.StringIO(proc.stdout))


def replay_frame(exe, frame: pd.DataFrame) -> pd.DataFrame:
    """Run the replay program on a table of named input columns (booleans as 0/1)."""
    frame = frame.copy()
    for col in frame.columns:
        if frame[col].dtype == bool:
            frame[col] = frame[col].astype(int)
    csv = frame.to_csv(index=False, float_format="%.17g")
    proc = subprocess.run([str(exe)], input=csv, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{exe}: exit {proc.returncode}: {proc.stderr.strip()}")
    return pd.read_csv(io.StringIO(proc.stdout))


#: replay input column -> the trace column that holds it (the heel strikes the job reset on)
TRACE_SOURCE = {"heel_strike": "heel_strike_detected"}


def device_frame(rows: pd.DataFrame, columns) -> pd.DataFrame:
    """One trial's replay input from a job's traces: the named columns (``heel_strike`` = ``heel_strike_detected``)."""
    return pd.DataFrame({c: rows[TRACE_SOURCE.get(c, c)].to_numpy() for c in columns})


def trial_groups(traces: pd.DataFrame):
    """(key, rows) of each trial stream of a job's traces (one fresh tracker each, as the engine runs them)."""
    return traces.groupby(["fold", "subject", "trial", "side"], sort=False)


def max_abs_diff(a, b) -> float:
    """max |a - b| where NaN == NaN (NaN against a number counts as inf)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    err = np.where(np.isnan(a) & np.isnan(b), 0.0, np.abs(a - b))
    return float(np.nan_to_num(err, nan=np.inf).max()) if err.size else 0.0


def max_circular_diff(a, b) -> float:
    """max over samples of the phase distance on the cycle, min(|a - b|, 1 - |a - b|) (NaN == NaN):
    a wrapped phase (smoother wrap) near 1 and near 0 are close."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = np.abs(a - b) % 1.0
    err = np.where(np.isnan(a) & np.isnan(b), 0.0, np.minimum(d, 1.0 - d))
    return float(np.nan_to_num(err, nan=np.inf).max()) if err.size else 0.0
