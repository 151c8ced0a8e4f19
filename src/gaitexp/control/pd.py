"""`controller=virtual_constraint_pd`: virtual constraints tracked by the paper's PD law.

Paper Eq. (controller), per joint i in {knee, ankle}:

    i_cmd = Kp (alpha_d - alpha) + Kd (alpha_d_dot - alpha_dot),   |i_cmd| <= current_limit_a

``alpha_d = g(s_tilde)`` is the cubic-spline virtual constraint of the mode
(:class:`~gaitexp.control.virtual_constraints.VirtualConstraints`), ``alpha_d_dot =
g'(s_tilde) x phase rate``. As in the paper the output is the *motor current* (A), so
``kp_a_per_deg`` is in A/deg and ``kd_a_s_per_deg`` in A s/deg. ``alpha`` is the encoder
angle read at each control tick and ``alpha_dot`` its backward difference over the tick,
low-passed by a first-order filter (``velocity_cutoff_hz``; 0 = raw difference). The
command is held for ``control_period_s`` (zero-order hold; the plant applies it).

Batch use (the job): ``fit(profiles)``, ``desired(joint, s, labels)``,
``desired_rate(joint, s, rate, labels)``. Streaming use: ``online(mode).step(...)`` with
plain floats and a precomputed piecewise-polynomial table per mode (O(1) per tick).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ..estimators.base import GLOBAL
from ..schemas import as_dict, stage
from .virtual_constraints import PERIODIC_TOL_DEG, VirtualConstraints

JOINT_NAMES = ("knee", "ankle")


@dataclass(frozen=True)
class JointGains:
    kp_a_per_deg: float
    kd_a_s_per_deg: float
    current_limit_a: float


class ScalarSpline:
    """Float-only evaluator of a fitted ``scipy`` CubicSpline (value and derivative).

    Same piecewise polynomial as scipy (coefficients copied), so the result agrees with
    ``spline(s)`` to rounding; uniform knots are located in O(1), others by bisection.
    """

    __slots__ = ("x", "c", "x0", "x_end", "inv_h", "n_int", "uniform")

    def __init__(self, spline):
        x = np.asarray(spline.x, dtype=float)
        c = np.asarray(spline.c, dtype=float)
        self.x = [float(v) for v in x]
        self.c = [tuple(float(c[m, i]) for m in range(4)) for i in range(c.shape[1])]
        self.x0 = self.x[0]
        self.x_end = self.x[-1]
        self.n_int = len(self.c)
        h = np.diff(x)
        self.uniform = bool(np.allclose(h, h[0], rtol=1e-12, atol=0.0))
        self.inv_h = 1.0 / float(h[0])

    def _interval(self, s: float) -> int:
        if self.uniform:
            i = int((s - self.x0) * self.inv_h)
        else:
            i = bisect.bisect_right(self.x, s) - 1
        return 0 if i < 0 else self.n_int - 1 if i >= self.n_int else i

    def value_and_slope(self, s: float) -> tuple[float, float]:
        """(g(s), g'(s)) with s clipped into the knot range."""
        s = self.x0 if s < self.x0 else self.x_end if s > self.x_end else s
        i = self._interval(s)
        a, b, c, d = self.c[i]
        u = s - self.x[i]
        return ((a * u + b) * u + c) * u + d, (3.0 * a * u + 2.0 * b) * u + c


def pd_current(kp, kd, limit, alpha_d, alpha_d_dot, alpha, alpha_dot):
    """Paper Eq. (controller) with saturation; floats or numpy arrays."""
    i = kp * (alpha_d - alpha) + kd * (alpha_d_dot - alpha_dot)
    return np.clip(i, -limit, limit)


@dataclass
class KneeGainsConf:
    kp_a_per_deg: float = 1.0
    kd_a_s_per_deg: float = 0.07
    current_limit_a: float = 15.0


@dataclass
class AnkleGainsConf:
    kp_a_per_deg: float = 0.12
    kd_a_s_per_deg: float = 0.008
    current_limit_a: float = 15.0


@stage("controller", "virtual_constraint_pd")
class VirtualConstraintPD:
    """Virtual constraints + PD current law; ``fit``/``desired``/``desired_rate`` as VirtualConstraints."""

    name = "virtual_constraint_pd"

    def __init__(
        self,
        periodic_tol_deg: float = PERIODIC_TOL_DEG,
        model_by: str = "mode",
        control_period_s: float = 0.03,  # the paper's real-time experiment: current command every 0.03 s
        velocity_cutoff_hz: float = 50.0,  # first-order low-pass on the encoder velocity (0 = off)
        knee: KneeGainsConf = KneeGainsConf(),  # read only (copied), so one shared default is safe
        ankle: AnkleGainsConf = AnkleGainsConf(),
    ):
        if control_period_s <= 0:
            raise ValueError(f"controller.control_period_s={control_period_s}: must be > 0")
        self.constraints = VirtualConstraints(periodic_tol_deg=periodic_tol_deg, model_by=model_by)
        self.model_by = model_by
        self.control_period_s = float(control_period_s)
        self.velocity_cutoff_hz = float(velocity_cutoff_hz)
        self.gains = {
            "knee": JointGains(**as_dict(knee)),
            "ankle": JointGains(**as_dict(ankle)),
        }
        self.tables_: dict[str, dict[str, ScalarSpline]] = {}

    # batch ---------------------------------------------------------------------
    def fit(self, profiles) -> "VirtualConstraintPD":
        self.constraints.fit(profiles)
        self.tables_ = {
            joint: {mode: ScalarSpline(sp) for mode, sp in self.constraints.splines_.get(f"{joint}_deg", {}).items()}
            for joint in JOINT_NAMES
        }
        return self

    def has(self, joint: str) -> bool:
        return self.constraints.has(joint)

    def desired(self, joint: str, s, labels=None) -> np.ndarray:
        return self.constraints.desired(joint, s, labels)

    def desired_rate(self, joint: str, s, rate_per_s, labels=None) -> np.ndarray:
        return self.constraints.desired_rate(joint, s, rate_per_s, labels)

    def velocity_alpha(self, dt_s: float) -> float:
        """Weight of the new difference in the first-order velocity filter for a tick of dt_s."""
        if self.velocity_cutoff_hz <= 0:
            return 1.0
        tau = 1.0 / (2.0 * math.pi * self.velocity_cutoff_hz)
        return dt_s / (dt_s + tau)

    # streaming -----------------------------------------------------------------
    def online(self, mode=None) -> "OnlinePD":
        return OnlinePD(self, mode)


class OnlinePD:
    """One control tick at a time: ``step(t_s, s_tilde, rate, knee_deg, ankle_deg, mode)``.

    Holds only the previous encoder angles, filtered velocities and desired angles (O(1)).
    A joint without a virtual constraint gets NaN desired angle and zero current. The hot
    path is plain float arithmetic (no numpy, no allocation but the returned tuple).
    """

    def __init__(self, controller: VirtualConstraintPD, mode=None):
        self.ctl = controller
        self.mode = mode
        gk, ga = controller.gains["knee"], controller.gains["ankle"]
        self._gains = (gk.kp_a_per_deg, gk.kd_a_s_per_deg, gk.current_limit_a,
                       ga.kp_a_per_deg, ga.kd_a_s_per_deg, ga.current_limit_a)
        self._tables = (controller.tables_.get("knee", {}), controller.tables_.get("ankle", {}))
        self._by_mode: dict = {}  # mode -> (knee spline | None, ankle spline | None)
        self._dt_w = (math.nan, 1.0)  # (dt, filter weight) of the last tick, reused while dt is constant
        self.reset()

    def reset(self) -> None:
        self.prev_t = math.nan
        self.prev_angle = [math.nan, math.nan]
        self.velocity = [0.0, 0.0]
        self.desired_deg = [math.nan, math.nan]
        self.desired_rate = [0.0, 0.0]
        self.current_a = (0.0, 0.0)

    def _spline(self, table: dict, mode) -> ScalarSpline | None:
        if self.ctl.model_by == "global":
            return table.get(GLOBAL)
        sp = table.get(mode)
        return sp if sp is not None else table.get(GLOBAL)

    def splines(self, mode) -> tuple:
        pair = self._by_mode.get(mode)
        if pair is None:
            pair = self._by_mode[mode] = tuple(self._spline(tab, mode) if tab else None for tab in self._tables)
        return pair

    def step(
        self, t_s: float, s_tilde: float, rate_per_s: float, knee_deg: float, ankle_deg: float, mode=None,
        knee_rate_deg_s: float | None = None, ankle_rate_deg_s: float | None = None,
    ):
        """Read the encoders, return (knee_current_a, ankle_current_a) to hold until the next tick.

        Joint velocities come from the encoder difference (filtered), unless the drive
        reports them (``*_rate_deg_s``, used as given).
        """
        if mode is None:
            mode = self.mode
        pair = self._by_mode.get(mode) or self.splines(mode)
        dt = t_s - self.prev_t
        first = not dt > 0.0  # also True for the NaN of the very first tick
        if first:
            w = 1.0
        elif dt == self._dt_w[0]:
            w = self._dt_w[1]
        else:
            w = self.ctl.velocity_alpha(dt)
            self._dt_w = (dt, w)
        self.prev_t = t_s
        des, des_rate, vel, prev = self.desired_deg, self.desired_rate, self.velocity, self.prev_angle
        g = self._gains
        out0 = out1 = 0.0
        for j in (0, 1):
            angle = knee_deg if j == 0 else ankle_deg
            sp = pair[j]
            if sp is None:
                des[j] = math.nan
                continue
            if s_tilde == s_tilde:  # finite phase: new desired; else hold the last one
                s = sp.x0 if s_tilde < sp.x0 else sp.x_end if s_tilde > sp.x_end else s_tilde
                if sp.uniform:
                    i = int((s - sp.x0) * sp.inv_h)
                    if i >= sp.n_int:
                        i = sp.n_int - 1
                else:
                    i = sp._interval(s)
                a, b, c, d = sp.c[i]
                u = s - sp.x[i]
                des[j] = ((a * u + b) * u + c) * u + d
                des_rate[j] = ((3.0 * a * u + 2.0 * b) * u + c) * rate_per_s
            rate = knee_rate_deg_s if j == 0 else ankle_rate_deg_s
            if rate is not None:
                vel[j] = rate
            elif not first and prev[j] == prev[j]:
                vel[j] += w * ((angle - prev[j]) / dt - vel[j])
            prev[j] = angle
            a_d = des[j]
            if a_d != a_d:
                continue
            kp, kd, lim = g[3 * j], g[3 * j + 1], g[3 * j + 2]
            i_cmd = kp * (a_d - angle) + kd * (des_rate[j] - vel[j])
            i_cmd = lim if i_cmd > lim else -lim if i_cmd < -lim else i_cmd
            if j == 0:
                out0 = i_cmd
            else:
                out1 = i_cmd
        self.current_a = out = (out0, out1)
        return out
