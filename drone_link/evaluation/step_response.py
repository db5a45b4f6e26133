"""Closed-loop velocity step of the simulated vehicle with the true state fed back (oracle
velocity and attitude): the check and the figures of docs/simulator.md.

The vehicle hovers at 1 m with heading ``yaw``; at ``t_step`` the desired velocity along
``x_H`` jumps from 0 to ``step_m_s``. :func:`fly_velocity_step` returns the sampled response.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drone_link.control.attitude_controller import AttitudeController, AttitudeGains
from drone_link.control.velocity_tracker import TrackerGains, VelocityTracker
from drone_link.frames import R_QW_from_euler, quat_from_matrix
from drone_link.sim.dynamics import STATE_SIZE, VehicleState, step
from drone_link.vehicle.airframe import VehicleParams


@dataclass(frozen=True, eq=False)
class StepResponse:
    """Samples after each step: time ``t`` [s] (N,), ``v_H`` [m/s] (N, 3), ``p_W`` [m] (N, 3)."""

    t: np.ndarray
    v_H: np.ndarray
    p_W: np.ndarray
    step_m_s: float
    t_step: float

    def overshoot(self) -> float:
        """Peak of ``v_H[:, 0]`` above the step, as a fraction of the step."""
        after = self.t >= self.t_step
        return float((self.v_H[after, 0].max() - self.step_m_s) / self.step_m_s)

    def settling_time(self, band: float = 0.05) -> float:
        """Time [s] from the step after which ``v_H[:, 0]`` stays within ``band`` × step."""
        outside = np.flatnonzero(np.abs(self.v_H[:, 0] - self.step_m_s) > band * self.step_m_s)
        return float(self.t[outside[-1]] - self.t_step) if outside.size else 0.0


def fly_velocity_step(
    params: VehicleParams,
    tracker_gains: TrackerGains,
    attitude_gains: AttitudeGains,
    step_m_s: float = 0.5,
    duration_s: float = 4.0,
    t_step: float = 0.5,
    dt: float = 0.002,
    yaw: float = 0.4,
) -> StepResponse:
    """Fly the step (module docstring) with the tracker and attitude controller at ``dt``."""
    x = np.zeros(STATE_SIZE)
    x[2] = 1.0
    x[6:10] = quat_from_matrix(R_QW_from_euler(0.0, 0.0, yaw))
    x[13:17] = params.hover_rotor_speed
    s = VehicleState.from_vector(x)
    tracker = VelocityTracker(params, tracker_gains)
    attitude = AttitudeController(params, attitude_gains)
    n = round(duration_s / dt)
    t, v_H, p_W = np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    v_des = np.zeros(3)
    for k in range(n):
        v_des[0] = step_m_s if k * dt >= t_step else 0.0
        roll, pitch, _ = s.euler
        sp = tracker.update(v_des, s.v_H, 0.0, dt)
        s = step(s, attitude.update(sp, roll, pitch, s.omega_Q), dt, params)
        t[k], v_H[k], p_W[k] = (k + 1) * dt, s.v_H, s.p_W
    return StepResponse(t, v_H, p_W, step_m_s, t_step)
