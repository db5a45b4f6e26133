"""Velocity tracker of paper §3.1 (Lee et al. 2013): PID on the velocity error in H with the
integral computed by integrating the error, gravity compensation, and the desired acceleration
turned into thrust, roll and pitch set-points for the low-level controller.

In H (NED, yaw of Q; ``a_z`` positive down), with ``e = v_des - v̂`` [m/s]:

    a   = k_p ⊙ e + k_i ⊙ ∫e dt + k_d ⊙ ė                        (desired acceleration)
    f   = m ‖(a_x, a_y, a_z - g)‖ = m (g - a_z) / (cos φ cos θ)      (thrust [N])
    φ   = asin(m a_y / f)                                             (roll)
    θ   = -asin(m a_x / (f cos φ))                                    (pitch: north = nose down)

These follow from ``m a = R_QH (0, 0, -f) + m g e_z`` with ``R_QH = Ry(θ) Rx(φ)``
(:mod:`drone_link.frames`). Limits, in this order: the vertical acceleration is kept in
``[-a_up_max, g - f_min/m]`` (the motors cannot pull down), the horizontal acceleration is
scaled down to the tilt limit ``|a_xy| ≤ (g - a_z) tan(max_tilt)``, and the thrust is clipped
to ``[f_min, f_max]``. Anti-windup: the integral is clamped to ``±integral_limit`` and is not
advanced on an axis whose output is saturated in the direction of the error (conditional
integration). Defaults are the lab's gains (docs/references.md [R-TRACKER-LAB]).

Lead over the estimate's age (optional, ``lead_s`` of :meth:`VelocityTracker.update`; not in the
lab's tracker): a visual velocity estimate describes the vehicle ``lead_s`` seconds ago (camera,
odometry, differencing, 1€ lag). The tracker then flies on

    v̂_now = v̂ + Σ (a − k_i ⊙ ∫e dt)·Δt  over [t − L − lead_s, t − L],

the velocity its own commands added since, without the integral part (which holds a constant
disturbance, drag or a tilt offset, and adds no velocity), each command counted ``L`` =
``response_lag_s`` after it was given (the attitude loop's and the set-point link's lag,
:func:`response_lag_s`): a Smith predictor (Smith 1957) on an integrating plant with a dead
time, derivative-free, which removes the estimate's age from the loop's phase
(docs/estimation.md, "The smallest change that flies"; docs/references.md [R-SMITH]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drone_link.control.attitude_controller import AttitudeGains, AttitudeSetpoint
from drone_link.vehicle.airframe import VehicleParams

Vec3 = tuple[float, float, float]

LEAD_MAX_S = 0.5
"""Longest lead [s] the tracker keeps increments for (a longer age is cut to it)."""


@dataclass(frozen=True)
class TrackerGains:
    """Gains and limits of :class:`VelocityTracker` (axes x, y, z of H). No defaults: they
    belong to the vehicle (``gains.tracker`` of its description, docs/vehicles.md; the
    MK-Quadro's are the lab's, docs/references.md [R-TRACKER-LAB])."""

    k_p: Vec3
    """Proportional gain [1/s] (the paper's K_v)."""
    k_i: Vec3
    """Integral gain [1/s²] on ∫e dt."""
    k_d: Vec3
    """Derivative gain [-] on ė."""
    integral_limit: Vec3
    """Clamp of ∫e dt [m], i.e. an integral acceleration of at most k_i · limit."""
    max_tilt_rad: float
    """Tilt limit [rad]."""
    max_climb_accel: float
    """Largest upward acceleration asked [m/s²]."""
    max_yaw_rate: float
    """Yaw-rate set-point clamp [rad/s]."""
    thrust_min_fraction: float
    """Lowest thrust set-point in flight, as a fraction of the weight (keeps control authority)."""


def response_lag_s(attitude: AttitudeGains, motor_time_constant_s: float, link_s: float) -> Vec3:
    """Lag [s] per axis of H from a desired acceleration to the vehicle's: horizontally the
    attitude loop's low-frequency group delay k_ω/k_R (θ̈ = k_R (θ_d − θ) − k_ω θ̇), vertically
    the motors' time constant, each plus ``link_s`` (the set-point's way to the board)."""
    lag_x = attitude.k_rate[0] / attitude.k_angle[0] + link_s
    lag_y = attitude.k_rate[1] / attitude.k_angle[1] + link_s
    return (lag_x, lag_y, motor_time_constant_s + link_s)


class VelocityTracker:
    """PID velocity tracker with gravity compensation (paper §3.1). Holds the integral, the
    previous error and the velocity increments of its last :data:`LEAD_MAX_S` seconds (for the
    lead); call :meth:`reset` when velocity control (re)starts."""

    def __init__(
        self,
        params: VehicleParams,
        gains: TrackerGains,
        response_lag_s: Vec3 = (0.0, 0.0, 0.0),
    ) -> None:
        self.gains = gains
        self.response_lag_s = response_lag_s
        """``L`` per axis [s] of the lead (module docstring; unused without a lead)."""
        self.mass_kg = params.mass_kg
        self.gravity = params.gravity
        self.thrust_min_N = self.gains.thrust_min_fraction * params.weight_N
        self.thrust_max_N = 0.9 * params.thrust_max_N
        self._k_p = np.array(self.gains.k_p, dtype=float)
        self._k_i = np.array(self.gains.k_i, dtype=float)
        self._k_d = np.array(self.gains.k_d, dtype=float)
        self._i_lim = np.array(self.gains.integral_limit, dtype=float)
        self.integral = np.zeros(3)
        self.v_flown_H = np.zeros(3)
        """The velocity [m/s] in H the last :meth:`update` flew on: the estimate plus the lead."""
        self._e_prev: np.ndarray | None = None
        self._dv: np.ndarray | None = None
        self._dv_head = 0

    def reset(self) -> None:
        """Zero the integral and forget the previous error and the lead's increments."""
        self.integral[:] = 0.0
        self._e_prev = None
        if self._dv is not None:
            self._dv[:] = 0.0

    def _lead(self, lead_s: float, dt: float) -> np.ndarray:
        """Σ of the velocity increments [m/s] of ``lead_s`` [s] ending ``response_lag_s`` ago
        (together at most :data:`LEAD_MAX_S`), each one control step of ``dt`` [s]."""
        if self._dv is None:
            self._dv = np.zeros((math.ceil(LEAD_MAX_S / dt), 3))
        size = len(self._dv)
        out = np.zeros(3)
        for axis in range(3):
            lag = min(round(self.response_lag_s[axis] / dt), size)
            n = min(round(lead_s / dt), size - lag)
            rows = (self._dv_head - 1 - lag - np.arange(n)) % size
            out[axis] = self._dv[rows, axis].sum()
        return out

    def update(
        self,
        v_des_H: np.ndarray,
        v_H: np.ndarray,
        yaw_rate_cmd: float,
        dt: float,
        lead_s: float = 0.0,
    ) -> AttitudeSetpoint:
        """Set-point for desired velocity ``v_des_H`` (= v*_des + v_obs) and the velocity
        estimate ``v_H`` [m/s] (3,) in H, yaw-rate command [rad/s], time step ``dt`` [s];
        ``lead_s`` [s]: the estimate's age, over which the tracker adds its own increments
        (module docstring; 0: the lab's tracker)."""
        g = self.gravity
        v = np.asarray(v_H, dtype=float)
        if lead_s > 0.0:
            v = v + self._lead(lead_s, dt)
        self.v_flown_H = v
        e = np.asarray(v_des_H, dtype=float) - v
        e_dot = np.zeros(3) if self._e_prev is None else (e - self._e_prev) * (1.0 / dt)
        self._e_prev = e
        a_raw = self._k_p * e + self._k_i * self.integral + self._k_d * e_dot
        a = self._limit(a_raw)
        saturated = (a != a_raw) & (np.sign(e) == np.sign(a_raw - a))
        if self._dv is not None:
            self._dv[self._dv_head] = (a - self._k_i * self.integral) * dt
            self._dv_head = (self._dv_head + 1) % len(self._dv)
        self.integral = np.where(
            saturated, self.integral, np.clip(self.integral + e * dt, -self._i_lim, self._i_lim)
        )
        m = self.mass_kg
        f_raw = m * math.sqrt(a[0] * a[0] + a[1] * a[1] + (g - a[2]) ** 2)
        f = min(max(f_raw, self.thrust_min_N), self.thrust_max_N)
        roll = math.asin(max(-1.0, min(1.0, m * a[1] / f_raw)))
        pitch = -math.asin(max(-1.0, min(1.0, m * a[0] / (f_raw * math.cos(roll)))))
        r_max = self.gains.max_yaw_rate
        return AttitudeSetpoint(
            thrust_N=f, roll=roll, pitch=pitch, yaw_rate=min(max(yaw_rate_cmd, -r_max), r_max)
        )

    def _limit(self, a: np.ndarray) -> np.ndarray:
        """Vertical then tilt limits on the desired acceleration in H [m/s²] (a new array)."""
        g = self.gravity
        a_z = min(max(a[2], -self.gains.max_climb_accel), g - self.thrust_min_N / self.mass_kg)
        a_xy_max = (g - a_z) * math.tan(self.gains.max_tilt_rad)
        a_xy = math.hypot(a[0], a[1])
        s = 1.0 if a_xy <= a_xy_max else a_xy_max / a_xy
        return np.array([a[0] * s, a[1] * s, a_z])
