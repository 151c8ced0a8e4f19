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
from dataclasses import dataclass, field

import numpy as np

from ..schemas import schema
from . import anthropometry as anth

SIM_COLUMNS = ("knee_sim_deg", "ankle_sim_deg", "knee_current_a", "ankle_current_a")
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


class ProsthesisPlant:
    """Closed-loop knee/ankle simulation; ``simulate(block, controller, cfg)`` -> extra trace columns."""

    name = "prosthesis"
    closed_loop = True

    def __init__(
        self,
        body_mass_kg: float = 75.0,
        height_m: float = 1.75,
        mass_scale: float = 1.0,
        internal_step_s: float = 0.0005,
        thigh_lowpass_hz: float = 10.0,
        coulomb_velocity_eps_rad_s: float = 0.02,
        velocity_from: str = "encoder",
        knee: dict | None = None,
        ankle: dict | None = None,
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
        self.knee = Drive(**dict(knee or KneeDriveConf().__dict__))
        self.ankle = Drive(**dict(ankle or AnkleDriveConf().__dict__))
        self.shank = anth.shank_foot(self.body_mass_kg, self.height_m, self.mass_scale)
        self.foot = anth.foot(self.body_mass_kg, self.height_m, self.mass_scale)

    def describe(self) -> dict:
        """Physical parameters actually simulated (for the summary / docs)."""
        return {
            "shank_foot": self.shank.__dict__,
            "foot": self.foot.__dict__,
            "knee_total_inertia_kgm2": self.shank.inertia_kgm2 + self.knee.reflected_inertia_kgm2,
            "ankle_total_inertia_kgm2": self.foot.inertia_kgm2 + self.ankle.reflected_inertia_kgm2,
            "knee_torque_per_a": self.knee.torque_per_a,
            "ankle_torque_per_a": self.ankle.torque_per_a,
        }

    def simulate(self, block: dict, controller, cfg=None, **_) -> dict[str, np.ndarray]:
        n = len(block["time_s"])
        out = {c: np.full(n, np.nan) for c in SIM_COLUMNS}
        for sl in trial_slices(block):
            res = self.simulate_trial(
                np.asarray(block["time_s"][sl], dtype=float),
                np.asarray(block["thigh_deg"][sl], dtype=float),
                np.asarray(block["s_tilde"][sl], dtype=float),
                np.asarray(block["phase_rate_per_s"][sl], dtype=float),
                np.asarray(block["mode"][sl], dtype=object),
                controller,
            )
            for c in SIM_COLUMNS:
                out[c][sl] = res[c]
        return out

    def simulate_trial(self, time_s, thigh_deg, s_tilde, rate_per_s, mode, controller) -> dict[str, np.ndarray]:
        """Run one trial's loop; the phase stream (s_tilde, rate) is sample-and-held at the ticks."""
        period = controller.control_period_s
        n_sub = max(1, int(round(period / self.internal_step_s)))
        h = period / n_sub
        t0, t_end = float(time_s[0]), float(time_s[-1])
        n_ticks = int(math.floor((t_end - t0) / period)) + 1
        n_steps = n_ticks * n_sub
        t_grid = t0 + h * np.arange(n_steps + 1)
        th_s, thdd_s = thigh_kinematics(time_s, thigh_deg, self.thigh_lowpass_hz)
        th_g = np.interp(t_grid, time_s, th_s).tolist()
        thdd_g = np.interp(t_grid, time_s, thdd_s).tolist()
        # latest sample at or before each tick (sensor sample-and-hold)
        tick_t = t0 + period * np.arange(n_ticks)
        idx = np.clip(np.searchsorted(time_s, tick_t + 1e-12, side="right") - 1, 0, len(time_s) - 1)
        s_tick, r_tick, m_tick = s_tilde[idx].tolist(), rate_per_s[idx].tolist(), mode[idx].tolist()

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
        # initial state: at rest on the first desired angles
        first = next((k for k, s in enumerate(s_tick) if s == s), None)
        a0 = b0 = 0.0
        if first is not None:
            spk = online._spline(online._joints[0][0], m_tick[first]) if has_knee else None
            spa = online._spline(online._joints[1][0], m_tick[first]) if has_ankle else None
            a0 = spk.value_and_slope(s_tick[first])[0] * DEG if spk else 0.0
            b0 = spa.value_and_slope(s_tick[first])[0] * DEG if spa else 0.0
        alpha, dalpha, beta, dbeta = a0, 0.0, b0, 0.0
        sim_t = np.empty(n_steps + 1)
        sim_a = np.empty(n_steps + 1)
        sim_b = np.empty(n_steps + 1)
        cur_k = np.empty(n_ticks)
        cur_a = np.empty(n_ticks)
        sim_t[0], sim_a[0], sim_b[0] = t0, alpha, beta
        step = 0
        for k in range(n_ticks):
            enc_k = quantise(alpha / DEG, qk)
            enc_a = quantise(beta / DEG, qa)
            if drive_rate:
                i_k, i_a = online.step(
                    t0 + k * period, s_tick[k], r_tick[k], enc_k, enc_a, m_tick[k], dalpha / DEG, dbeta / DEG
                )
            else:
                i_k, i_a = online.step(t0 + k * period, s_tick[k], r_tick[k], enc_k, enc_a, m_tick[k])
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
            "knee_sim_deg": np.interp(time_s, sim_t, sim_a) / DEG,
            "ankle_sim_deg": np.interp(time_s, sim_t, sim_b) / DEG,
            "knee_current_a": cur_k[tick_of_sample],
            "ankle_current_a": cur_a[tick_of_sample],
        }
        if not has_knee:
            res["knee_sim_deg"][:] = np.nan
        if not has_ankle:
            res["ankle_sim_deg"][:] = np.nan
        return res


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


@schema("plant", "prosthesis")
@dataclass
class ProsthesisConf:
    _target_: str = "gaitexp.plant.prosthesis.ProsthesisPlant"
    body_mass_kg: float = 75.0
    height_m: float = 1.75
    mass_scale: float = 1.0  # scales the anatomical segment masses (a prosthesis is lighter)
    internal_step_s: float = 0.0005  # integration step (the control period is a multiple of it)
    thigh_lowpass_hz: float = 10.0  # zero-phase low-pass of the recorded thigh before differentiation
    coulomb_velocity_eps_rad_s: float = 0.02  # Coulomb friction ramps linearly below this speed
    velocity_from: str = "encoder"  # encoder: controller differentiates the encoder | drive: the drive reports it
    knee: KneeDriveConf = field(default_factory=KneeDriveConf)
    ankle: AnkleDriveConf = field(default_factory=AnkleDriveConf)
