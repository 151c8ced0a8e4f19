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


@pytest.mark.parametrize("heel_strike_from", ["segmentation", "trigger"])
@pytest.mark.parametrize("period_s", [0.03, 0.001])
def test_compiled_loop_equals_python_loop_on_the_streamed_phase(heel_strike_from, period_s):
    from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
    from gaitexp.plant.prosthesis import STREAM_COLUMNS, StreamedPhase
    from gaitexp.smoothers.kalman import KalmanSmoother

    prof = profiles()
    t, thigh, _, _, mode = _trial(seed=4)
    s_true = (t / 1.1) % 1.0
    thigh = 20.0 * np.cos(2 * np.pi * s_true) + np.random.default_rng(0).normal(0, 0.3, len(t))
    hs = np.r_[True, np.diff(s_true) < 0]
    acc = np.where(hs, 30.0, 9.8)  # foot impact at every heel strike (the trigger's threshold is 18)
    est, sm = PiecewiseSigmoidEstimator().fit(prof), KalmanSmoother().fit(prof)
    b = block_for(t, thigh, s_true, np.ones_like(t), heel_strike_detected=hs, foot_acc_up_mps2=acc)
    b["mode"] = mode
    ctl = VirtualConstraintPD(control_period_s=period_s).fit(prof)
    plant = ProsthesisPlant(phase_source="stream", heel_strike_from=heel_strike_from)
    tick_t = t[0] + period_s * np.arange(int(math.floor((t[-1] - t[0]) / period_s)) + 1)
    from gaitexp.segmentation import FootAccSegmenter

    seg = FootAccSegmenter(gate="none")
    py, nb = (plant.simulate_trial(t, thigh, ctl, StreamedPhase(plant, b, slice(0, len(t)), tick_t, est, sm, ctl, seg),
                                   tick_t, compiled=c) for c in (False, True))
    for c in COLUMNS + STREAM_COLUMNS:
        assert np.array_equal(py[c], nb[c], equal_nan=True), c
    assert np.isfinite(nb["s_tilde"]).mean() > 0.5 and nb["heel_strike_rt"].sum() > 3


def test_simulate_uses_the_compiled_loop_by_default():
    t, thigh, s, rate, mode = _trial(seed=2, duration_s=3.0)
    ctl = VirtualConstraintPD(control_period_s=0.03).fit(profiles())
    b = block_for(t, thigh, s, rate)
    b["mode"] = mode
    out = ProsthesisPlant().simulate(b, ctl)
    py, _ = _both(ProsthesisPlant(), ctl, t, thigh, s, rate, mode)
    for c in COLUMNS:
        assert np.array_equal(out[c], py[c], equal_nan=True), c
