"""Job figures drawn on a figure kept from an earlier job are the same PNG as on a new one."""
import numpy as np
import pandas as pd
import pytest

from gaitexp.tracking import job_figures as figures
from gaitexp.evaluation.phase_bins import phase_bin_errors
from gaitexp.tracking.job_figures import phase_bin_figure


def _traces(seed: int, modes: list[str], n_trials: int = 2, closed_loop: bool = False, amplitude_deg: float = 30.0) -> pd.DataFrame:
    """Per-sample table of a job: cycles of ~1.1 s at 100 Hz, a phase estimate with noise, NaN outside cycles."""
    rng = np.random.default_rng(seed)
    parts = []
    for k in range(n_trials):
        t = np.arange(0.0, 9.0, 0.01)
        s = (t % 1.1) / 1.1
        s[:37] = np.nan  # before the first heel strike
        part = pd.DataFrame({
            "time_s": t, "subject": f"AB{seed:02d}", "trial": f"trial{k}", "mode": modes[k % len(modes)],
            "s_true": s, "s_hat": np.clip(s + rng.normal(0, 0.02, len(t)), 0, 1),
            "s_tilde": np.clip(s + rng.normal(0, 0.01, len(t)), 0, 1),
            "thigh_deg": amplitude_deg * np.sin(2 * np.pi * t / 1.1) + rng.normal(0, 1, len(t)),
        })  # fmt: skip
        if closed_loop:
            for j in ("knee", "ankle"):
                part[f"{j}_desired_deg"] = 20 * np.sin(2 * np.pi * t / 1.1 + 1)
                part[f"{j}_sim_deg"] = part[f"{j}_desired_deg"] + rng.normal(0, 2, len(t))
                part[f"{j}_deg"] = part[f"{j}_desired_deg"] + rng.normal(0, 3, len(t))
        parts.append(part)
    out = pd.concat(parts, ignore_index=True)
    out["mode"] = out["mode"].astype("category")
    return out


def _draw_all(traces: pd.DataFrame, folder, closed_loop: bool) -> dict[str, bytes]:
    paths = [figures.phase_vs_truth(traces, folder / "phase_vs_truth.png")]
    bins = phase_bin_errors(traces)
    paths.append(phase_bin_figure(bins, folder / "phase_bin_error.png"))
    paths.append(phase_bin_figure(bins[bins["signal"] == "s_hat"], folder / "phase_bin_s_hat.png"))
    if closed_loop:
        paths.append(figures.realtime_tracking(traces, folder / "realtime_tracking.png"))
    return {p.name: p.read_bytes() for p in paths}


@pytest.mark.parametrize("order", ["as_listed", "reversed"])
def test_a_kept_figure_draws_the_same_png_as_a_new_one(tmp_path, order):
    jobs = [
        (_traces(1, ["LW", "RA"]), False),
        (_traces(2, ["LW", "RA", "RD", "SA", "SD"], n_trials=5, amplitude_deg=60.0), True),
        (_traces(3, ["SD"], n_trials=1, amplitude_deg=5.0), False),
        (_traces(4, ["LW", "SA"], closed_loop=True), True),
    ]
    if order == "reversed":
        jobs = jobs[::-1]
    figures._KEPT.__dict__.clear()
    kept = [_draw_all(traces, tmp_path, closed) for traces, closed in jobs]  # one figure per layout, drawn again
    assert len(figures._KEPT.figures) == 5  # phase vs truth, phase bins (2 and 1 panels), closed loop (0 and 2 joints)
    for i, ((traces, closed), got) in enumerate(zip(jobs, kept)):
        figures._KEPT.__dict__.clear()
        new = _draw_all(traces, tmp_path, closed)
        assert new.keys() == got.keys()
        for name in new:
            assert new[name] == got[name], f"job {i}: {name} differs from a new figure's"
    figures._KEPT.__dict__.clear()


def test_figures_are_kept_per_thread(tmp_path):
    import threading

    traces = _traces(5, ["LW"])
    figures._KEPT.__dict__.clear()
    figures.phase_vs_truth(traces, tmp_path / "main.png")
    mine = dict(figures._KEPT.figures)
    theirs = {}

    def draw():
        figures.phase_vs_truth(traces, tmp_path / "thread.png")
        theirs.update(figures._KEPT.figures)

    th = threading.Thread(target=draw)
    th.start()
    th.join()
    assert mine.keys() == theirs.keys() and all(mine[k][0] is not theirs[k][0] for k in mine)
    assert (tmp_path / "main.png").read_bytes() == (tmp_path / "thread.png").read_bytes()
    figures._KEPT.__dict__.clear()
