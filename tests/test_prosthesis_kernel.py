"""plant=prosthesis, phase_source=batch: the compiled loop equals the Python loop (OnlinePD.step) bit for bit."""
import math

import numpy as np
import pytest

from gaitexp.control.pd import VirtualConstraintPD
from gaitexp.plant.prosthesis import HeldPhase, ProsthesisPlant

from .test_control_pd import profiles
from .test_plant_prosthesis import block_for

COLUMNS = ("knee_sim_deg", "ankle_sim_deg", "knee_current_a", "ankle_current_a")


def _both(plant, ctl, t, thigh, s, rate, mode):
    tick_t = t[0] + ctl.control_period_s * np.arange(int(math.floor((t[-1] - t[0]) / ctl.control_period_s)) + 1)
    runs = []
    for compiled in (False, True):
        src = HeldPhase(t, s, rate, mode, tick_t)
        runs.append(plant.simulate_trial(t, thigh, ctl, src, tick_t, compiled=compiled))
    return runs


def _trial(seed=0, duration_s=6.0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 0.01)
    s = (t / 1.1) % 1.0 + rng.normal(0.0, 0.02, len(t))  # slightly outside [0, 1] at times: clamped
    s[rng.random(len(t)) < 0.05] = np.nan  # NaN phase: desired held
    rate = 1.0 / 1.1 + rng.normal(0.0, 0.05, len(t))
    thigh = 20.0 * np.cos(2 * np.pi * s) + rng.normal(0.0, 0.5, len(t))
    thigh[np.isnan(thigh)] = 0.0
    mode = np.where((t // 1.5) % 3 == 0, "LW", np.where((t // 1.5) % 3 == 1, "*", "XX")).astype(object)
    return t, thigh, s, rate, mode


@pytest.mark.parametrize("period_s", [0.03, 0.001])
@pytest.mark.parametrize(
    "ctl_kw, plant_kw",
    [
        ({}, {}),
        ({"velocity_cutoff_hz": 0.0}, {"velocity_from": "drive"}),
        ({"model_by": "global"}, {"knee": {**ProsthesisPlant().knee.__dict__, "max_current_a": 2.0,
                                           "encoder_counts_per_rev": 0}}),
    ],
)
def test_compiled_loop_equals_python_loop(period_s, ctl_kw, plant_kw):
    t, thigh, s, rate, mode = _trial()
    ctl = VirtualConstraintPD(control_period_s=period_s, **ctl_kw).fit(profiles())
    py, nb = _both(ProsthesisPlant(**plant_kw), ctl, t, thigh, s, rate, mode)
    for c in COLUMNS:
        assert np.array_equal(py[c], nb[c], equal_nan=True), c


def test_compiled_loop_non_uniform_knots_and_missing_joint():
    prof = profiles()
    grid = np.r_[0.0, np.sort(np.random.default_rng(3).uniform(0.02, 0.98, 40)), 1.0]
    for p in prof.values():
        p.curves = {k: np.stack([np.interp(grid, p.phase, row) for row in v]) for k, v in p.curves.items()}
        p.phase = grid
        p.curves["ankle_deg"][:] = np.nan  # no ankle constraint: NaN desired, zero current
    ctl = VirtualConstraintPD(control_period_s=0.001).fit(prof)
    assert not ctl.tables_["knee"]["*"].uniform and not ctl.has("ankle_deg")
    t, thigh, s, rate, mode = _trial(seed=1)
    py, nb = _both(ProsthesisPlant(), ctl, t, thigh, s, rate, mode)
    for c in COLUMNS:
        assert np.array_equal(py[c], nb[c], equal_nan=True), c
    assert np.all(nb["ankle_current_a"] == 0.0)


def test_compiled_loop_rejects_a_streamed_source():
    class Streamed:
        streamed = True

    ctl = VirtualConstraintPD().fit(profiles())
    t = np.arange(0.0, 1.0, 0.01)
    with pytest.raises(ValueError, match="batch phase source"):
        ProsthesisPlant().simulate_trial(t, np.zeros_like(t), ctl, Streamed(), t[:3], compiled=True)


def test_simulate_uses_the_compiled_loop_by_default():
    t, thigh, s, rate, mode = _trial(seed=2, duration_s=3.0)
    ctl = VirtualConstraintPD(control_period_s=0.03).fit(profiles())
    b = block_for(t, thigh, s, rate)
    b["mode"] = mode
    out = ProsthesisPlant().simulate(b, ctl)
    py, _ = _both(ProsthesisPlant(), ctl, t, thigh, s, rate, mode)
    for c in COLUMNS:
        assert np.array_equal(out[c], py[c], equal_nan=True), c
