"""controller=virtual_constraint_pd: spline evaluator, PD law, streaming step, config."""
import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from gaitexp.control.pd import OnlinePD, ScalarSpline, VirtualConstraintPD, pd_current
from gaitexp.trials.profiles import ModeProfile

PHASE = np.linspace(0.0, 1.0, 101)


def profiles(knee_fn=None, ankle_fn=None, duration_s=1.0):
    knee_fn = knee_fn or (lambda s: 30.0 - 25.0 * np.cos(2 * np.pi * s))
    ankle_fn = ankle_fn or (lambda s: 10.0 * np.sin(2 * np.pi * s))
    curves = {
        "thigh_deg": (20.0 * np.cos(2 * np.pi * PHASE))[None, :],
        "knee_deg": knee_fn(PHASE)[None, :],
        "ankle_deg": ankle_fn(PHASE)[None, :],
    }
    p = ModeProfile(mode="*", phase=PHASE, curves=curves, duration_s=np.array([duration_s]))
    lw = ModeProfile(mode="LW", phase=PHASE, curves={k: v + 5.0 for k, v in curves.items()}, duration_s=np.array([duration_s]))
    return {"*": p, "LW": lw}


@pytest.mark.parametrize("bc", ["periodic", "not-a-knot"])
@pytest.mark.parametrize("uniform", [True, False])
def test_scalar_spline_matches_scipy(bc, uniform):
    rng = np.random.default_rng(1)
    x = PHASE if uniform else np.sort(np.r_[0.0, rng.uniform(0, 1, 30), 1.0])
    y = np.sin(2 * np.pi * x) * 20 + (0 if bc == "periodic" else 3 * x)
    if bc == "periodic":
        y[-1] = y[0]
    sp = CubicSpline(x, y, bc_type=bc)
    fast = ScalarSpline(sp)
    assert fast.uniform == uniform
    for s in np.r_[rng.uniform(0, 1, 500), x, 0.0, 1.0]:
        v, d = fast.value_and_slope(float(s))
        assert v == pytest.approx(float(sp(s)), abs=1e-9)
        assert d == pytest.approx(float(sp(s, 1)), abs=1e-7)
    # outside [0, 1] the phase is clipped, like VirtualConstraints
    assert fast.value_and_slope(1.7)[0] == pytest.approx(float(sp(1.0)), abs=1e-9)
    assert fast.value_and_slope(-0.2)[0] == pytest.approx(float(sp(0.0)), abs=1e-9)


def test_desired_and_rate_follow_virtual_constraints():
    ctl = VirtualConstraintPD().fit(profiles())
    s = np.linspace(0, 1, 57)
    labels = np.array(["LW", "RA"] * 28 + ["LW"], dtype=object)
    d = ctl.desired("knee_deg", s, labels)
    spline_lw, spline_glob = ctl.constraints.spline("knee_deg", "LW"), ctl.constraints.spline("knee_deg", "*")
    exp = np.where(labels == "LW", spline_lw(s), spline_glob(s))  # RA has no model: global fallback
    assert np.allclose(d, exp)
    rate = np.full_like(s, 0.9)
    assert np.allclose(ctl.desired_rate("knee_deg", s, rate, labels), np.where(labels == "LW", spline_lw(s, 1), spline_glob(s, 1)) * 0.9)


def test_pd_law_and_saturation():
    assert pd_current(0.5, 0.01, 10.0, 20.0, 100.0, 10.0, 50.0) == pytest.approx(0.5 * 10 + 0.01 * 50)
    assert pd_current(0.5, 0.01, 3.0, 20.0, 100.0, 10.0, 50.0) == pytest.approx(3.0)
    assert pd_current(0.5, 0.01, 3.0, -20.0, 0.0, 10.0, 0.0) == pytest.approx(-3.0)


def test_online_step_is_the_pd_law_on_the_spline():
    gains = {"kp_a_per_deg": 0.4, "kd_a_s_per_deg": 0.02, "current_limit_a": 50.0}
    ctl = VirtualConstraintPD(velocity_cutoff_hz=0.0, knee=gains, ankle=gains).fit(profiles())
    on = ctl.online()
    s, rate = 0.3, 0.9
    i_k, i_a = on.step(0.0, s, rate, 10.0, -2.0, "LW")
    sp = ctl.constraints.spline("knee_deg", "LW")
    assert i_k == pytest.approx(0.4 * (float(sp(s)) - 10.0) + 0.02 * (float(sp(s, 1)) * rate - 0.0))
    # second tick: velocity = raw encoder difference (filter off)
    i_k, _ = on.step(0.03, s, rate, 11.5, -2.0, "LW")
    assert on.velocity[0] == pytest.approx(1.5 / 0.03)
    assert i_k == pytest.approx(0.4 * (float(sp(s)) - 11.5) + 0.02 * (float(sp(s, 1)) * rate - 50.0))
    # a drive-reported velocity is used as given
    on.step(0.06, s, rate, 11.5, -2.0, "LW", knee_rate_deg_s=7.0, ankle_rate_deg_s=1.0)
    assert on.velocity == [7.0, 1.0]


def test_velocity_filter_converges_to_the_ramp_rate():
    ctl = VirtualConstraintPD(velocity_cutoff_hz=20.0).fit(profiles())
    on = ctl.online()
    for k in range(400):
        on.step(k * 0.001, 0.5, 1.0, 30.0 * k * 0.001, 0.0, "LW")
    assert on.velocity[0] == pytest.approx(30.0, rel=1e-6)
    assert 0 < ctl.velocity_alpha(0.001) < ctl.velocity_alpha(0.03) < 1


def test_nan_phase_holds_desired_and_missing_joint_gets_no_current():
    prof = profiles()
    for p in prof.values():
        p.curves["ankle_deg"] = np.full_like(p.curves["ankle_deg"], np.nan)
    ctl = VirtualConstraintPD().fit(prof)
    assert not ctl.has("ankle_deg")
    on = ctl.online()
    on.step(0.0, 0.4, 1.0, 0.0, 0.0, "LW")
    held = on.desired_deg[0]
    i_k, i_a = on.step(0.03, math.nan, math.nan, 0.0, 0.0, "LW")
    assert on.desired_deg[0] == held and math.isfinite(i_k)
    assert i_a == 0.0 and math.isnan(on.desired_deg[1])


def test_bad_period_rejected():
    with pytest.raises(ValueError, match="control_period_s"):
        VirtualConstraintPD(control_period_s=0.0)


def test_config_entry_composes_and_instantiates():
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    from gaitexp.entry.app import conf_dir
    from gaitexp.schemas import register_all

    register_all()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["controller=virtual_constraint_pd", "plant=prosthesis", "controller.control_period_s=0.001"])
    ctl = instantiate(cfg.controller)
    assert isinstance(ctl, VirtualConstraintPD) and ctl.control_period_s == 0.001
    assert ctl.gains["knee"].kp_a_per_deg == cfg.controller.knee.kp_a_per_deg
    plant = instantiate(cfg.plant)
    assert plant.closed_loop and plant.knee.gear_ratio == cfg.plant.knee.gear_ratio
    assert isinstance(OnlinePD(ctl.fit(profiles())), OnlinePD)


@pytest.mark.parametrize("model_by", ["mode", "global"])
def test_whole_stream_evaluation_is_scipys_per_sample(model_by):
    """desired / desired_rate of a stream (one compiled pass) equal SciPy's spline of each
    sample's label at its clipped phase, bit for bit: labels as objects, as a categorical
    (with a missing label: NaN) or none; phases outside 0..1, at both ends and NaN."""
    import pandas as pd

    import gaitexp.control.virtual_constraints as vc

    rng = np.random.default_rng(3)
    s = rng.uniform(-0.1, 1.1, 1000)
    s[rng.integers(0, 1000, 50)] = np.nan
    s[:4] = [0.0, 1.0, -0.0, 1.0 - 1e-17]
    raw = np.array(["LW", "RA", "SA"], dtype=object)[np.repeat(rng.integers(0, 3, 40), 25)]  # labels in runs
    ctl = vc.VirtualConstraints(model_by=model_by).fit(profiles())
    rate = rng.uniform(0.5, 1.5, s.shape)
    cat = pd.Categorical(raw)
    missing = pd.Categorical(np.where(np.arange(1000) % 97 == 0, None, raw))  # code -1: no label
    for labels in (None, raw, cat, missing):
        glob = labels is None or model_by == "global"
        lab = [None] * len(s) if labels is None else list(np.asarray(labels, dtype=object))
        for joint in ("knee_deg", "ankle_deg"):
            ref = np.array([
                np.nan if not np.isfinite(x) or (not glob and labels is missing and not isinstance(m, str))
                else float(ctl.spline(joint, "*" if glob else m)(min(max(x, 0.0), 1.0), nu))
                for x, m in zip(s, lab) for nu in (0, 1)
            ]).reshape(-1, 2)  # fmt: skip
            np.testing.assert_array_equal(ctl.desired(joint, s, labels), ref[:, 0])
            np.testing.assert_array_equal(ctl.desired_rate(joint, s, rate, labels), ref[:, 1] * rate)


def test_spline_kernel_is_scipys_arithmetic():
    """spline_values on periodic, not-a-knot and non-extrapolating splines of different
    lengths and breakpoints (some inside 0..1, so clipped phases extrapolate) equals SciPy."""
    from scipy.interpolate import CubicSpline

    from gaitexp.control.spline_kernel import pack_splines, spline_values

    rng = np.random.default_rng(11)
    x1 = np.linspace(0.0, 1.0, 101)
    x2 = np.sort(rng.uniform(0.1, 0.9, 17))
    y1 = np.sin(2 * np.pi * x1) * 30 + 5
    y1[-1] = y1[0]
    splines = [CubicSpline(x1, y1, bc_type="periodic"), CubicSpline(x1, np.cos(3 * x1) * 20),
               CubicSpline(x2, rng.normal(size=17)), CubicSpline(x2, rng.normal(size=17), extrapolate=False)]  # fmt: skip
    s = np.concatenate([rng.uniform(-0.2, 1.2, 4000), x1, x2, [0.0, 1.0, np.nan]])
    codes = rng.integers(-1, len(splines), len(s)).astype(np.int16)
    for nu in (0, 1):
        out = np.empty(len(s))
        spline_values(s, codes, *pack_splines(splines), nu, out)
        ref = np.array([np.nan if k < 0 or not np.isfinite(x) else float(splines[k](min(max(x, 0.0), 1.0), nu))
                        for x, k in zip(s, codes)])  # fmt: skip
        assert np.isnan(ref).sum() > len(s) // 10  # missing codes, NaN phases, the non-extrapolating spline outside
        np.testing.assert_array_equal(out, ref)