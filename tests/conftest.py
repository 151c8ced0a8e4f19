"""Shared test helpers: where the shared real data lives, and how to run the real CLI."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

PROJECT = Path(__file__).resolve().parents[1]
SHARED_DATA = PROJECT.parent / "shared" / "data"
GAITEXP = Path(sys.executable).parent / "gaitexp"


def require_shared_data() -> Path:
    if not (SHARED_DATA / "real").is_dir():
        pytest.skip(f"shared data not found at {SHARED_DATA} (real-recording tests skipped)")
    return SHARED_DATA


def tracked_phase(estimator, smoother, t, x, resets, labels):
    """s_tilde and rate of ``PhaseTracker(estimator, smoother)`` fed the samples one at a time,
    heel strikes at ``resets`` (the streaming side of a batch == streaming check): an (n, 2) array."""
    import numpy as np

    from gaitexp.streaming import PhaseTracker

    tracker = PhaseTracker(estimator, smoother)
    hs = np.zeros(len(t), dtype=bool)
    hs[resets] = True
    return np.array([tuple(tracker.update(float(t[i]), float(x[i]), heel_strike=bool(hs[i]), mode=labels[i]))[1:3]
                     for i in range(len(t))])


def run_cli(args: list[str], cwd: Path, timeout: float = 300, check: bool = True, exe: Path = GAITEXP):
    """Run the installed console script in ``cwd``; returns the CompletedProcess."""
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "HYDRA_FULL_ERROR": "0"}
    proc = subprocess.run([str(exe), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"{exe.name} {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return proc
