"""`plant=prosthesis`: a simulated powered knee and ankle on the recorded thigh.

The socket follows the recorded thigh angle theta(t) of the trial (a kinematic input,
zero-phase low-passed at ``thigh_lowpass_hz`` before differentiation). Each joint is a
motor behind a gearbox driving one rigid segment (mass, COM and inertia from Winter's
anthropometric table, :mod:`gaitexp.plant.anthropometry`). Angles in rad below, flexion /
dorsiflexion positive; psi = theta - alpha is the shank angle from vertical (knee = thigh -
shank):

    knee   (I_k + J_k N_k^2) alpha'' = eta_k N_k Kt_k i_k + I_k theta'' + m_k g d_k sin(theta - alpha)
                                       - b_k alpha' - c_k sat(alpha' / v_eps)
    ankle  (I_f + J_a N_a^2) beta''  = eta_a N_a Kt_a i_a - I_f psi'' - m_f g d_f cos(psi + beta)
                                       - b_a beta' - c_a sat(beta' / v_eps)

(shank + foot about the knee, foot about the ankle; the foot is horizontal at beta = 0; the
reaction of the foot on the shank, the hip's linear acceleration and ground contact are
not modelled: the prosthesis swings in the air on the moving socket, as in a bench test).

The loop: every ``controller.control_period_s`` the controller reads the quantised
encoders (``encoder_counts_per_rev`` per joint revolution) and the latest phase sample
(s_tilde and rate at or before the tick, sample-and-hold of the sensor stream), computes
the current (paper Eq. controller, :class:`gaitexp.control.pd.OnlinePD`), the driver
clips it to ``max_current_a`` and holds it (zero-order hold) while the dynamics are
integrated with semi-implicit Euler at ``internal_step_s``. Every test trial starts at rest
at its first desired angle. The simulated angles are reported at the recorded samples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..schemas import as_dict, stage
from . import anthropometry as anth
from .base import Plant

SIM_COLUMNS = ("knee_sim_deg", "ankle_sim_deg", "knee_current_a", "ankle_current_a")
#: phase_source=stream: what the device computed, held from its last tick (replace the batch columns)
STREAM_COLUMNS = ("s_hat", "s_tilde", "phase_rate_per_s", "stage", "knee_desired_deg", "ankle_desired_deg", "heel_strike_rt")
PHASE_SOURCES = ("batch", "stream")
HEEL_STRIKE_FROM = ("trigger", "segmentation", "phase")
DEG = math.pi / 180.0


@dataclass(frozen=True)
class Drive:
    """Motor + gearbox + joint friction + encoder of one joint (joint-side units)."""

    kt_nm_per_a: float
    gear_ratio: float
    efficiency: float
    rotor_inertia_kgm2: float
    max_current_a: float
    viscous_nms_per_rad: float
    coulomb_nm: float
    encoder_counts_per_rev: int

    @property
    def torque_per_a(self) -> float:
        return self.efficiency * self.gear_ratio * self.kt_nm_per_a

    @property
    def reflected_inertia_kgm2(self) -> float:
        return self.rotor_inertia_kgm2 * self.gear_ratio**2

    @property
    def encoder_step_deg(self) -> float:
        return 360.0 / self.encoder_counts_per_rev if self.encoder_counts_per_rev > 0 else 0.0


def quantise(angle_deg: float, step_deg: float) -> float:
    return round(angle_deg / step_deg) * step_deg if step_deg > 0 else angle_deg


def trial_slices(block: dict) -> list[slice]:
    """Contiguous runs of one (subject, trial, side) with increasing time."""
    t = np.asarray(block["time_s"], dtype=float)
    n = len(t)
    cut = np.zeros(n, dtype=bool)
    cut[0] = True
    cut[1:] = np.diff(t) <= 0
    for key in ("subject", "trial", "side"):
        if key in block:
            v = np.asarray(block[key], dtype=object)
            cut[1:] |= v[1:] != v[:-1]
    starts = np.flatnonzero(cut)
    ends = np.append(starts[1:], n)
    return [slice(int(a), int(b)) for a, b in zip(starts, ends)]


def thigh_kinematics(time_s: np.ndarray, thigh_deg: np.ndarray, lowpass_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(theta_rad, theta_ddot_rad_s2) at the samples: NaN bridged, zero-phase low-passed."""
    x = np.asarray(thigh_deg, dtype=float).copy()
    ok = np.isfinite(x)
    if not ok.any():
        x[:] = 0.0
    elif not ok.all():
        x = np.interp(time_s, time_s[ok], x[ok])
    rate_hz = 1.0 / float(np.median(np.diff(time_s))) if len(time_s) > 1 else 1.0
    if lowpass_hz and 0 < lowpass_hz < rate_hz / 2 and len(x) > 12:
        from scipy.signal import butter, filtfilt

        b, a = butter(2, lowpass_hz / (rate_hz / 2))
        x = filtfilt(b, a, x)
    th = x * DEG
    if len(time_s) < 3:
        return th, np.zeros_like(th)
    vel = np.gradient(th, time_s)
    acc = np.gradient(vel, time_s)
    return th, acc


class HeldPhase:
    """Phase source of ``phase_source: batch``: the job's s_tilde / rate, latest sample at or before each tick."""

    streamed = False

    def __init__(self, time_s, s_tilde, rate_per_s, mode, tick_t):
        idx = np.clip(np.searchsorted(time_s, tick_t + 1e-12, side="right") - 1, 0, len(time_s) - 1)
        self.s_tick = np.asarray(s_tilde, dtype=float)[idx]
        self.rate_tick = np.asarray(rate_per_s, dtype=float)[idx]
        self.mode_tick = np.asarray(mode, dtype=object)[idx]

    def phase(self, k: int, t_s: float):
        return float(self.s_tick[k]), float(self.rate_tick[k]), self.mode_tick[k]

    def tick_phase(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s_tilde, rate, mode) of every tick, for the compiled loop."""
        return self.s_tick, self.rate_tick, self.mode_tick

    def outputs(self, tick_of_sample) -> dict:
        return {}


class StreamedPhase:
    """Phase source of ``phase_source: stream``: a :class:`gaitexp.streaming.PhaseTracker` on the device.

    The tracker runs at the sensor rate (every recorded sample, fed as soon as its time
    has come), the controller at its own period reads the tracker's latest output, as on
    a device whose IMU loop is faster than its command loop. Heel strikes come from the
    streaming twin of the job's segmentation (``heel_strike_from: trigger``: ``segmenter.online()``
    fed sample by sample; the ``events`` twin replays the recorded ones), from the job's
    batch detections (``segmentation``) or, for an estimator that keeps its own phase
    (``phase_hmm``), where that phase wraps (``phase``: :class:`gaitexp.streaming.PhaseWrap`,
    no trigger, no heel-strike input). A causal segmenter's batch ``detect`` is its twin,
    so both give the same heel strikes and the streamed phase equals the batch one. The
    label is the oracle mode of the sample, as in the paper's protocol.
    """

    streamed = True

    def __init__(self, plant, block, sl, tick_t, estimator, smoother, controller, segmenter=None):
        from ..streaming import PhaseTracker

        self.t = np.asarray(block["time_s"][sl], dtype=float).tolist()
        self.thigh = np.asarray(block["thigh_deg"][sl], dtype=float).tolist()
        self.mode = np.asarray(block["mode"][sl], dtype=object).tolist()
        n = len(self.t)
        self.hs = np.asarray(block["heel_strike_detected"][sl], dtype=bool).tolist()
        self.lag = np.asarray(block.get("reset_lag_s", np.zeros(len(block["time_s"])))[sl], dtype=float).tolist()
        self.since = np.asarray(block.get("reset_since_max_s", np.full(len(block["time_s"]), np.nan))[sl],
                                dtype=float).tolist()
        trigger = None
        acc = block.get("foot_acc_up_mps2")
        self.acc = [math.nan] * n if acc is None else np.asarray(acc[sl], dtype=float).tolist()
        if plant.heel_strike_from == "trigger":
            if segmenter is None:
                raise ValueError("plant.heel_strike_from=trigger needs the job's segmenter (its streaming twin)")
            column = getattr(segmenter, "column", "foot_acc_up_mps2")
            if column != "foot_acc_up_mps2" and column in block:
                self.acc = np.asarray(block[column][sl], dtype=float).tolist()
            if getattr(segmenter, "name", "") == "foot_acc" and not any(a == a for a in self.acc):
                raise ValueError(f"plant.heel_strike_from=trigger: the trial has no {column} column, needed by the "
                                 "foot_acc trigger (use segmentation=thigh or plant.heel_strike_from=segmentation)")
            dt = np.diff(np.asarray(self.t))
            trigger = segmenter.online(float(1.0 / np.median(dt)) if len(dt) else None)
            # the events twin replays the recorded heel strikes (= the events segmentation's detections)
        elif plant.heel_strike_from == "phase" and not getattr(estimator, "keeps_own_phase", False):
            raise ValueError(f"plant.heel_strike_from=phase: estimator={estimator.name} restarts its phase at heel strikes, "
                             "so its phase cannot place them (use estimator=phase_hmm)")
        self.trigger = trigger
        self.tracker = PhaseTracker(estimator, smoother, None, trigger=trigger,
                                    heel_strikes_from_phase=plant.heel_strike_from == "phase")
        self.rec = np.full((n, 5), np.nan)
        self.j = 0  # next sample to feed
        self.tick_t = np.asarray(tick_t, dtype=float)

    def _feed_until(self, t_s: float) -> None:
        j, n, tr = self.j, len(self.t), self.tracker
        while j < n and self.t[j] <= t_s + 1e-12:
            ph = tr.update(self.t[j], self.thigh[j], self.hs[j], self.mode[j], self.acc[j], self.lag[j], self.since[j])
            self.rec[j] = (ph.s_hat, ph.s_tilde, ph.rate_per_s, ph.stage, ph.heel_strike)
            j += 1
        self.j = j

    def phase(self, k: int, t_s: float):
        self._feed_until(t_s)
        last = self.tracker.last
        return last.s_tilde, last.rate_per_s, self.mode[max(self.j - 1, 0)]

    def tick_phase(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s_tilde, rate, mode) the controller reads at every tick, for the compiled loop.

        The tracker is fed the recorded signals only (never the simulated joints), so its
        outputs do not depend on the loop: run it over the whole trial first, then hold its
        latest output at each tick (the same samples :meth:`phase` would have fed by then)."""
        self._feed_until(math.inf)
        idx = np.clip(np.searchsorted(np.asarray(self.t), self.tick_t + 1e-12, side="right") - 1, 0, len(self.t) - 1)
        return self.rec[idx, 1], self.rec[idx, 2], np.asarray(self.mode, dtype=object)[idx]

    def outputs(self, tick_of_sample) -> dict:
        self._feed_until(math.inf)  # samples after the last tick
        r = self.rec
        return {
            "s_hat": r[:, 0], "s_tilde": r[:, 1], "phase_rate_per_s": r[:, 2], "stage": r[:, 3],
            "heel_strike_rt": r[:, 4] > 0,
        }


@dataclass
class KneeDriveConf:
    kt_nm_per_a: float = 0.04  # motor torque constant (brushless DC, ~200 W class)
    gear_ratio: float = 150.0
    efficiency: float = 0.8
    rotor_inertia_kgm2: float = 3.0e-6  # reflected: x gear_ratio^2 = 0.068 kg m^2
    max_current_a: float = 20.0  # driver saturation
    viscous_nms_per_rad: float = 0.5  # joint-side viscous friction
    coulomb_nm: float = 1.0  # joint-side Coulomb friction
    encoder_counts_per_rev: int = 16384  # 14-bit joint encoder: 0.022 deg


@dataclass
class AnkleDriveConf:
    kt_nm_per_a: float = 0.04
    gear_ratio: float = 120.0
    efficiency: float = 0.8
    rotor_inertia_kgm2: float = 3.0e-6
    max_current_a: float = 20.0
    viscous_nms_per_rad: float = 0.3
    coulomb_nm: float = 0.5
    encoder_counts_per_rev: int = 16384


@stage("plant", "prosthesis")
class ProsthesisPlant(Plant):
    """Closed-loop knee/ankle simulation; ``simulate(block, controller, estimator, smoother)`` -> extra trace columns."""

    name = "prosthesis"
    closed_loop = True

    def __init__(
        self,
        body_mass_kg: float = 75.0,
        height_m: float = 1.75,
        mass_scale: float = 1.0,  # scales the anatomical segment masses (a prosthesis is lighter)
        internal_step_s: float = 0.0005,  # integration step (the control period is a multiple of it)
        thigh_lowpass_hz: float = 10.0,  # zero-phase low-pass of the recorded thigh before differentiation
        coulomb_velocity_eps_rad_s: float = 0.02,  # Coulomb friction ramps linearly below this speed
        velocity_from: str = "encoder",  # encoder: controller differentiates the encoder | drive: the drive reports it
        phase_source: str = "batch",  # batch: the job's s_tilde, held at the ticks | stream: PhaseTracker once per tick
        heel_strike_from: str = "trigger",  # stream only: trigger (the segmentation's streaming twin) | segmentation (its batch detections) | phase (where a self-timed estimator's phase wraps)
        knee: KneeDriveConf = KneeDriveConf(),
        ankle: AnkleDriveConf = AnkleDriveConf(),
    ):
        self.body_mass_kg = float(body_mass_kg)
        self.height_m = float(height_m)
        self.mass_scale = float(mass_scale)
        self.internal_step_s = float(internal_step_s)
        self.thigh_lowpass_hz = float(thigh_lowpass_hz or 0.0)
        self.v_eps = float(coulomb_velocity_eps_rad_s)
        if velocity_from not in ("encoder", "drive"):
            raise ValueError(f"plant.velocity_from={velocity_from!r}: use encoder or drive")
        self.velocity_from = velocity_from
        if phase_source not in PHASE_SOURCES:
            raise ValueError(f"plant.phase_source={phase_source!r}: use one of {PHASE_SOURCES}")
        if heel_strike_from not in HEEL_STRIKE_FROM:
            raise ValueError(f"plant.heel_strike_from={heel_strike_from!r}: use one of {HEEL_STRIKE_FROM}")
        self.phase_source = phase_source
        self.heel_strike_from = heel_strike_from
        self.knee = Drive(**as_dict(knee))
        self.ankle = Drive(**as_dict(ankle))
        self.shank = anth.shank_foot(self.body_mass_kg, self.height_m, self.mass_scale)
        self.foot = anth.foot(self.body_mass_kg, self.height_m, self.mass_scale)

    def check_controller(self, controller) -> None:
        """The closed loop needs a PD impedance controller: its control period and joint gains."""
        if not hasattr(controller, "control_period_s"):
            name = getattr(controller, "name", type(controller).__name__)
            raise ValueError(
                f"plant=prosthesis needs a PD impedance controller (controller=virtual_constraint_pd): "
                f"controller {name!r} has no control period or gains"
            )

    def simulate(self, block: dict, controller, estimator=None, smoother=None, segmenter=None) -> dict[str, np.ndarray]:
        """Closed loop over every test trial of the block; returns the columns to merge into the traces.

        With ``phase_source=stream`` the fold's fitted ``estimator`` and ``smoother`` run as
        streaming twins inside the loop."""
        n = len(block["time_s"])
        stream = self.phase_source == "stream"
        cols = SIM_COLUMNS + (STREAM_COLUMNS if stream else ())
        out = {c: np.full(n, np.nan) for c in cols}
        if stream:
            out["heel_strike_rt"] = np.zeros(n, dtype=bool)
            if estimator is None or smoother is None:
                raise ValueError("plant.phase_source=stream needs the fold's fitted estimator and smoother")
            est, sm = estimator, smoother
        for sl in trial_slices(block):
            t = np.asarray(block["time_s"][sl], dtype=float)
            thigh = np.asarray(block["thigh_deg"][sl], dtype=float)
            mode = np.asarray(block["mode"][sl], dtype=object)
            tick_t = t[0] + controller.control_period_s * np.arange(int(math.floor((t[-1] - t[0]) / controller.control_period_s)) + 1)
            if stream:
                source = StreamedPhase(self, block, sl, tick_t, est, sm, controller, segmenter)
            else:
                source = HeldPhase(t, block["s_tilde"][sl], block["phase_rate_per_s"][sl], mode, tick_t)
            res = self.simulate_trial(t, thigh, controller, source, tick_t)
            for c in cols:
                out[c][sl] = res[c]
        if stream:
            out["s_tilde_batch"] = np.asarray(block["s_tilde"], dtype=float)
            out["s_hat_batch"] = np.asarray(block["s_hat"], dtype=float)
        return out

    def simulate_trial(self, time_s, thigh_deg, controller, source, tick_t, compiled: bool = True) -> dict[str, np.ndarray]:
        """Run one trial's loop; ``source.phase(k)`` gives (s_tilde, rate, mode) at tick k.

        ``compiled`` (default) runs the loop in one Numba pass on the phase of every tick
        (``source.tick_phase()``; :mod:`gaitexp.plant.prosthesis_kernel`, same traces bit for
        bit), else in Python, calling ``source.phase`` tick by tick."""
        period = controller.control_period_s
        n_sub = max(1, int(round(period / self.internal_step_s)))
        h = period / n_sub
        t0 = float(time_s[0])
        n_ticks = len(tick_t)
        n_steps = n_ticks * n_sub
        t_grid = t0 + h * np.arange(n_steps + 1)
        th_s, thdd_s = thigh_kinematics(time_s, thigh_deg, self.thigh_lowpass_hz)
        th_g = np.interp(t_grid, time_s, th_s)
        thdd_g = np.interp(t_grid, time_s, thdd_s)

        online = controller.online()
        has_knee = controller.has("knee_deg")
        has_ankle = controller.has("ankle_deg")
        kd, ad = self.knee, self.ankle
        ik = self.shank.inertia_kgm2
        i_f = self.foot.inertia_kgm2
        mk_inv = 1.0 / (ik + kd.reflected_inertia_kgm2)
        ma_inv = 1.0 / (i_f + ad.reflected_inertia_kgm2)
        gk, gf = self.shank.gravity_nm, self.foot.gravity_nm
        ck, ca = kd.torque_per_a, ad.torque_per_a
        bk, ba = kd.viscous_nms_per_rad, ad.viscous_nms_per_rad
        fk, fa = kd.coulomb_nm, ad.coulomb_nm
        inv_eps = 1.0 / self.v_eps
        qk, qa = kd.encoder_step_deg, ad.encoder_step_deg
        drive_rate = self.velocity_from == "drive"
        # initial state: at rest on the first tick's desired angles
        s0, r0, m0 = source.phase(0, t0)
        spk, spa = online.splines(m0)
        a0 = spk.value_and_slope(s0)[0] * DEG if spk is not None and s0 == s0 else 0.0
        b0 = spa.value_and_slope(s0)[0] * DEG if spa is not None and s0 == s0 else 0.0
        alpha, dalpha, beta, dbeta = a0, 0.0, b0, 0.0
        sim_t = np.empty(n_steps + 1)
        sim_a = np.empty(n_steps + 1)
        sim_b = np.empty(n_steps + 1)
        cur_k = np.empty(n_ticks)
        cur_a = np.empty(n_ticks)
        sim_t[0], sim_a[0], sim_b[0] = t0, alpha, beta
        step = 0
        des_k = np.empty(n_ticks)
        des_a = np.empty(n_ticks)
        if compiled:
            from .prosthesis_kernel import closed_loop_batch, tick_splines

            s_tick, rate_tick, mode_tick = source.tick_phase()
            spl_tick, table = tick_splines(online, mode_tick)
            tau = 1.0 / (2.0 * math.pi * controller.velocity_cutoff_hz) if controller.velocity_cutoff_hz > 0 else -1.0
            closed_loop_batch(
                np.asarray(tick_t, dtype=float), s_tick, rate_tick, spl_tick, *table,
                np.array([getattr(controller.gains[j], g) for j in ("knee", "ankle")
                          for g in ("kp_a_per_deg", "kd_a_s_per_deg", "current_limit_a")], dtype=float),
                float(tau), bool(drive_rate), float(kd.max_current_a), float(ad.max_current_a),
                th_g, thdd_g, int(n_sub), float(h), float(alpha), float(beta),
                *(float(v) for v in (mk_inv, ma_inv, ik, i_f, gk, gf, ck, ca, bk, ba, fk, fa, inv_eps, qk, qa)),
                sim_a, sim_b, cur_k, cur_a, des_k, des_a,  # one signature whatever the config's number types
            )
        else:
            th_g, thdd_g = th_g.tolist(), thdd_g.tolist()
            for k in range(n_ticks):
                t_k = float(tick_t[k])
                s_k, r_k, m_k = source.phase(k, t_k) if k else (s0, r0, m0)
                enc_k = quantise(alpha / DEG, qk)
                enc_a = quantise(beta / DEG, qa)
                if drive_rate:
                    i_k, i_a = online.step(t_k, s_k, r_k, enc_k, enc_a, m_k, dalpha / DEG, dbeta / DEG)
                else:
                    i_k, i_a = online.step(t_k, s_k, r_k, enc_k, enc_a, m_k)
                des_k[k], des_a[k] = online.desired_deg
                i_k = kd.max_current_a if i_k > kd.max_current_a else -kd.max_current_a if i_k < -kd.max_current_a else i_k
                i_a = ad.max_current_a if i_a > ad.max_current_a else -ad.max_current_a if i_a < -ad.max_current_a else i_a
                cur_k[k], cur_a[k] = i_k, i_a
                tau_k, tau_a = ck * i_k, ca * i_a
                for _ in range(n_sub):
                    th, thdd = th_g[step], thdd_g[step]
                    zk = dalpha * inv_eps
                    zk = 1.0 if zk > 1.0 else -1.0 if zk < -1.0 else zk
                    acc_k = mk_inv * (tau_k + ik * thdd + gk * math.sin(th - alpha) - bk * dalpha - fk * zk)
                    psi = th - alpha
                    za = dbeta * inv_eps
                    za = 1.0 if za > 1.0 else -1.0 if za < -1.0 else za
                    acc_a = ma_inv * (tau_a - i_f * (thdd - acc_k) - gf * math.cos(psi + beta) - ba * dbeta - fa * za)
                    dalpha += h * acc_k
                    alpha += h * dalpha
                    dbeta += h * acc_a
                    beta += h * dbeta
                    step += 1
                    sim_a[step], sim_b[step] = alpha, beta
        sim_t[:] = t_grid
        tick_of_sample = np.clip(np.searchsorted(tick_t, time_s + 1e-12, side="right") - 1, 0, n_ticks - 1)
        res = {
            **source.outputs(tick_of_sample),
            "knee_sim_deg": np.interp(time_s, sim_t, sim_a) / DEG,
            "ankle_sim_deg": np.interp(time_s, sim_t, sim_b) / DEG,
            "knee_current_a": cur_k[tick_of_sample],
            "ankle_current_a": cur_a[tick_of_sample],
        }
        if source.streamed:  # what the device commanded, held from its last tick
            res["knee_desired_deg"] = des_k[tick_of_sample]
            res["ankle_desired_deg"] = des_a[tick_of_sample]
        if not has_knee:
            res["knee_sim_deg"][:] = np.nan
        if not has_ankle:
            res["ankle_sim_deg"][:] = np.nan
        return res
