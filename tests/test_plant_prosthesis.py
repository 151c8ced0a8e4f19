"""plant=prosthesis: anthropometry, passive pendulum physics, closed-loop tracking, ZOH, saturation."""
import math

import numpy as np
import pytest

from gaitexp.control.pd import VirtualConstraintPD
from gaitexp.plant import anthropometry as anth
from gaitexp.plant.prosthesis import ProsthesisPlant, quantise, trial_slices

from .test_control_pd import profiles

ZERO = {"kp_a_per_deg": 0.0, "kd_a_s_per_deg": 0.0, "current_limit_a": 10.0}


def block_for(t, thigh, s, rate, mode="LW", **extra):
    n = len(t)
    b = {
        "time_s": t, "thigh_deg": thigh, "s_tilde": s, "phase_rate_per_s": rate,
        "mode": np.full(n, mode, dtype=object), "subject": np.full(n, "S1", dtype=object),
        "trial": np.full(n, "T1", dtype=object), "side": np.full(n, "R", dtype=object),
    }
    b.update(extra)
    return b


def test_anthropometry_scales_with_mass_and_height():
    a = anth.shank_foot(70.0, 1.70)
    assert a.mass_kg == pytest.approx(0.061 * 70.0)
    b = anth.shank_foot(140.0, 1.70)
    c = anth.shank_foot(70.0, 3.40)
    assert b.inertia_kgm2 == pytest.approx(2 * a.inertia_kgm2)
    assert c.inertia_kgm2 == pytest.approx(4 * a.inertia_kgm2)
    assert c.com_m == pytest.approx(2 * a.com_m)
    # plausible magnitudes: shank+foot about the knee ~0.3-0.6 kg m^2, foot about the ankle ~0.01 kg m^2
    assert 0.2 < anth.shank_foot(75, 1.75).inertia_kgm2 < 0.7
    assert 0.003 < anth.foot(75, 1.75).inertia_kgm2 < 0.03
    assert anth.foot(75, 1.75, mass_scale=0.5).mass_kg == pytest.approx(0.5 * anth.foot(75, 1.75).mass_kg)


def test_quantise_and_trial_slices():
    assert quantise(1.234, 0.5) == 1.0 and quantise(1.3, 0.5) == 1.5 and quantise(1.3, 0.0) == 1.3
    t = np.r_[np.arange(5) * 0.1, np.arange(3) * 0.1]
    b = {"time_s": t, "trial": np.array(["a"] * 5 + ["b"] * 3, dtype=object)}
    assert [(s.start, s.stop) for s in trial_slices(b)] == [(0, 5), (5, 8)]


def _passive(thigh_deg, knee0_deg, duration_s=6.0, **plant_kw):
    """Knee released at knee0 with zero gains on a fixed thigh; returns (t, knee_sim_deg)."""
    ctl = VirtualConstraintPD(control_period_s=0.001, knee=ZERO, ankle=ZERO).fit(
        profiles(knee_fn=lambda s: np.full_like(s, knee0_deg))
    )
    t = np.arange(0.0, duration_s, 0.002)
    n = len(t)
    # s_tilde = 0 with the '*' model: desired (= initial state) is knee0
    b = block_for(t, np.full(n, thigh_deg), np.zeros(n), np.zeros(n), mode="*")
    out = ProsthesisPlant(**plant_kw).simulate(b, ctl)
    return t, out["knee_sim_deg"], out


def test_passive_knee_swings_like_a_pendulum_to_the_vertical_shank():
    plant = ProsthesisPlant()
    kw = {"knee": {**plant.knee.__dict__, "viscous_nms_per_rad": 0.0, "coulomb_nm": 0.0}}
    t, knee, _ = _passive(0.0, 5.0, **kw)
    assert knee[0] == pytest.approx(5.0, abs=0.05)
    # small-angle period 2 pi sqrt(I_total / (m g d)) (rotor inertia included)
    i_tot = plant.shank.inertia_kgm2 + plant.knee.reflected_inertia_kgm2
    period = 2 * math.pi * math.sqrt(i_tot / plant.shank.gravity_nm)
    up = np.flatnonzero((knee[:-1] < 0) & (knee[1:] >= 0))
    assert np.median(np.diff(t[up])) == pytest.approx(period, rel=0.02)
    assert np.max(np.abs(knee)) == pytest.approx(5.0, abs=0.1)  # undamped: amplitude kept
    # with friction it settles where the shank hangs vertically: knee = thigh (here 30 deg)
    t, knee, _ = _passive(30.0, 60.0, duration_s=10.0)
    assert abs(knee[-1] - 30.0) < 3.0
    assert np.std(knee[-500:]) < 0.2


def test_closed_loop_tracks_a_smooth_constraint_at_both_periods():
    t = np.arange(0.0, 8.0, 0.01)
    s = (t / 1.0) % 1.0
    thigh = 20.0 * np.cos(2 * np.pi * s)
    for period in (0.03, 0.001):
        ctl = VirtualConstraintPD(control_period_s=period).fit(profiles())
        b = block_for(t, thigh, s, np.ones_like(t), mode="*")
        out = ProsthesisPlant().simulate(b, ctl)
        for joint in ("knee", "ankle"):
            e = (out[f"{joint}_sim_deg"] - ctl.desired(f"{joint}_deg", s, None))[t > 1.0]
            assert np.all(np.isfinite(e))
            assert np.sqrt(np.mean(e**2)) < 3.0, (period, joint)
        assert np.max(np.abs(out["knee_current_a"])) <= ctl.gains["knee"].current_limit_a + 1e-12


def test_static_gravity_sag_matches_the_torque_balance():
    """Constant desired knee, thigh vertical, no friction: K (alpha_d - alpha) = m g d sin(alpha)."""
    gains = {"kp_a_per_deg": 0.3, "kd_a_s_per_deg": 0.03, "current_limit_a": 100.0}
    ctl = VirtualConstraintPD(control_period_s=0.001, knee=gains, ankle=gains).fit(
        profiles(knee_fn=lambda s: np.full_like(s, 40.0))
    )
    base = ProsthesisPlant()
    plant = ProsthesisPlant(knee={**base.knee.__dict__, "viscous_nms_per_rad": 0.0, "coulomb_nm": 0.0})
    t = np.arange(0.0, 4.0, 0.01)
    n = len(t)
    out = plant.simulate(block_for(t, np.zeros(n), np.zeros(n), np.zeros(n), mode="*"), ctl)
    alpha = out["knee_sim_deg"][-1]
    k_nm_per_deg = 0.3 * plant.knee.torque_per_a
    lhs = k_nm_per_deg * (40.0 - alpha)
    rhs = plant.shank.gravity_nm * math.sin(math.radians(alpha))
    assert 0.5 < 40.0 - alpha < 10.0  # gravity extends the knee (pulls the shank to vertical)
    assert lhs == pytest.approx(rhs, rel=0.01)


def test_zero_order_hold_and_driver_saturation():
    t = np.arange(0.0, 2.0, 0.005)
    s = t % 1.0
    ctl = VirtualConstraintPD(control_period_s=0.03).fit(profiles())
    plant = ProsthesisPlant(knee={**ProsthesisPlant().knee.__dict__, "max_current_a": 2.0})
    out = plant.simulate(block_for(t, 20 * np.cos(2 * np.pi * s), s, np.ones_like(t)), ctl)
    cur = out["knee_current_a"]
    assert np.max(np.abs(cur)) <= 2.0 + 1e-12 and np.max(np.abs(cur)) == pytest.approx(2.0)
    tick = np.floor(t / 0.03 + 1e-9).astype(int)
    for k in np.unique(tick)[:20]:  # one command per tick
        assert np.ptp(cur[tick == k]) == 0.0
    assert len(np.unique(cur)) > 3


def test_missing_joint_is_not_simulated():
    prof = profiles()
    for p in prof.values():
        p.curves["ankle_deg"] = np.full_like(p.curves["ankle_deg"], np.nan)
    ctl = VirtualConstraintPD().fit(prof)
    t = np.arange(0.0, 1.0, 0.01)
    out = ProsthesisPlant().simulate(block_for(t, np.zeros_like(t), t % 1.0, np.ones_like(t)), ctl)
    assert np.all(np.isnan(out["ankle_sim_deg"])) and np.all(out["ankle_current_a"] == 0.0)
    assert np.all(np.isfinite(out["knee_sim_deg"]))


def test_stream_phase_source_reproduces_the_batch_phase_with_the_same_heel_strikes():
    from gaitexp.segmentation import FootAccSegmenter
    from gaitexp.estimators.piecewise_sigmoid import PiecewiseSigmoidEstimator
    from gaitexp.smoothers.kalman import KalmanSmoother

    prof = profiles()
    t = np.arange(0.0, 6.0, 0.01)
    s_true = t % 1.0
    thigh = 20.0 * np.cos(2 * np.pi * s_true) + np.random.default_rng(0).normal(0, 0.3, len(t))
    resets = np.flatnonzero(np.r_[True, np.diff(s_true) < 0])
    est = PiecewiseSigmoidEstimator().fit(prof)
    sm = KalmanSmoother().fit(prof)
    e = est.estimate(t, thigh, resets)
    smo = sm.smooth(t, e.s_hat, resets)
    hs = np.zeros(len(t), dtype=bool)
    hs[resets] = True
    b = block_for(t, thigh, smo.s_tilde, smo.rate_per_s, mode="*", s_hat=e.s_hat, heel_strike_detected=hs)
    ctl = VirtualConstraintPD(control_period_s=0.03).fit(prof)
    out = ProsthesisPlant(phase_source="stream", heel_strike_from="segmentation").simulate(b, ctl, est, sm)  # the fold's fitted stages
    assert np.allclose(out["s_tilde"], smo.s_tilde, atol=1e-9) and np.allclose(out["s_hat"], e.s_hat, atol=1e-9)
    assert np.array_equal(np.flatnonzero(out["heel_strike_rt"]), resets)
    # the device's desired angle is the one of its last tick: a staircase over the samples
    assert np.all(np.isfinite(out["knee_desired_deg"]))
    with pytest.raises(ValueError, match="foot_acc_up_mps2"):
        ProsthesisPlant(phase_source="stream", heel_strike_from="trigger").simulate(b, ctl, est, sm,
                                                                                   segmenter=FootAccSegmenter())
    with pytest.raises(ValueError, match="segmenter"):
        ProsthesisPlant(phase_source="stream", heel_strike_from="trigger").simulate(b, ctl, est, sm)
    with pytest.raises(ValueError, match="fitted estimator and smoother"):
        ProsthesisPlant(phase_source="stream", heel_strike_from="segmentation").simulate(b, ctl)


def test_realtime_experiment_composes():
    from hydra import compose, initialize_config_dir

    from gaitexp.app import conf_dir
    from gaitexp.schemas import register_all

    register_all()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose("config", overrides=["+experiment=realtime", "controller.control_period_s=0.001"])
    assert cfg.plant._target_.endswith("ProsthesisPlant") and cfg.plant.phase_source == "stream"
    assert cfg.plant.heel_strike_from == "trigger" and cfg.controller.control_period_s == 0.001
    assert cfg.segmentation._target_.endswith("FootAccSegmenter") and cfg.smoother.wrap and cfg.smoother.reset_lag
    for name, cls in (("thigh", "ThighSegmenter"), ("events", "EventSegmenter")):  # the thigh-only device, the oracle
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            cfg = compose("config", overrides=["+experiment=realtime", f"segmentation={name}"])
        assert cfg.segmentation._target_.endswith(cls) and cfg.plant.heel_strike_from == "trigger"
    with pytest.raises(ValueError, match="phase_source"):
        ProsthesisPlant(phase_source="later")
