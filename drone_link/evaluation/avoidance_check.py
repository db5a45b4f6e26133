"""Kinematic closed-loop check of the obstacle avoidance (docs/obstacle_avoidance.md).

A point vehicle flies level along the camera heading α (eqs. 6–9) at the commanded speeds;
each camera frame (1/``rate_hz``) its depth is rendered with noise by :class:`RgbdCamera`, the
avoidance turns it into v_obs, and the vehicle follows v_des = v*_des + v_obs either exactly or
through a first-order lag of gain ``lag_gain`` [1/s] (the velocity tracker's K_v). The avoidance
gets the vehicle's velocity as its dead-reckoning input, as an onboard estimate would give it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drone_link.control.obstacle_avoidance import AvoidanceParams, ObstacleAvoidance
from drone_link.frames import R_HW_from_yaw, R_QW_from_euler, camera_heading
from drone_link.sim.arena import Arena
from drone_link.sim.camera import CameraConfig, RgbdCamera


@dataclass(frozen=True, eq=False)
class PointFlight:
    """Traces of one flight, one row per camera frame: time [s], position of O_Q in W [m],
    velocity in H [m/s], v_obs in H [m/s], clearance of the body surface to the nearest
    arena surface [m] (negative = contact)."""

    t: np.ndarray
    p_W: np.ndarray
    v_H: np.ndarray
    v_obs_H: np.ndarray
    clearance_m: np.ndarray

    @property
    def min_clearance_m(self) -> float:
        return float(self.clearance_m.min())


def fly_point_vehicle(
    arena: Arena,
    start_W: Sequence[float],
    heading_W_rad: float,
    speeds: Sequence[float],
    rng: np.random.Generator,
    camera_config: CameraConfig | None = None,
    params: AvoidanceParams | None = None,
    lag_gain: float | None = None,
    body_radius_m: float = 0.3,
) -> PointFlight:
    """Fly from ``start_W`` with the camera looking along ``heading_W_rad`` (counter-clockwise
    from x_W, i.e. from north) at ``speeds[k]`` [m/s] during frame ``k``."""
    config = camera_config or CameraConfig()
    camera = RgbdCamera(config, arena)
    avoidance = ObstacleAvoidance(camera.intrinsics, camera.R_CQ, camera.p_QC_Q, params)
    alpha = camera_heading(camera.R_CQ)
    yaw = -heading_W_rad - alpha  # NED yaw is clockwise from north, W is NWU
    R_QW, R_HW = R_QW_from_euler(0.0, 0.0, yaw), R_HW_from_yaw(yaw)
    along = np.array([math.cos(alpha), math.sin(alpha), 0.0])
    dt = 1.0 / config.rate_hz
    n = len(speeds)
    t = np.arange(n) * dt
    p_W, v_H, v_obs = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
    position, velocity = np.array(start_W, dtype=float), np.zeros(3)
    for k, speed in enumerate(speeds):
        frame = camera.capture(t[k], R_QW, position, rng)
        obstacle = avoidance.update(t[k], frame.depth.depth_mm, 0.0, 0.0, v_H=velocity)
        v_des = speed * along + obstacle.v_obs
        velocity = v_des if lag_gain is None else velocity + lag_gain * dt * (v_des - velocity)
        position = position + dt * (R_HW @ velocity)
        p_W[k], v_H[k], v_obs[k] = position, velocity, obstacle.v_obs
    return PointFlight(t, p_W, v_H, v_obs, arena.clearance(p_W) - body_radius_m)


def push_profile(cruise: float, peak: float, pushes: int = 3, rate_hz: float = 30.0) -> list[float]:
    """Commanded speeds [m/s]: 5 s of ``cruise``, then ``pushes`` × (1 s at ``peak``, 1 s at
    ``cruise``), like the operator's pushes against the box in paper §4 (28–32 s, 41 s, 46 s)."""
    second = round(rate_hz)
    speeds = [cruise] * (5 * second)
    for _ in range(pushes):
        speeds += [peak] * second + [cruise] * second
    return speeds
