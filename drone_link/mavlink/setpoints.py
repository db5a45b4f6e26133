"""The set-points and the velocity estimate the bridge sends a board, and the type-mask bits
both ends read (MAVLink common, docs/references.md [R-MAVLINK-COMMON]).

``mav`` is a pymavlink ``MAVLink`` encoder (``connection.mav``), ``target`` the board's
``(system, component)``, ``t`` the board time [s] of the IMU sample the set-point was
computed on (``time_boot_ms``: fc-sim measures the set-point delay from it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from drone_link.mavlink.connection import mavlink

ATTITUDE_RATES_IGNORED = (
    mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
)
"""``SET_ATTITUDE_TARGET``: attitude, thrust and body yaw rate used."""
POSITION_IGNORE = 0b111
VELOCITY_BITS = 0b111 << 3
ACCEL_IGNORE = 0b111 << 6
YAW_IGNORE = 1 << 10
YAW_RATE_IGNORE = 1 << 11
VELOCITY_ONLY = POSITION_IGNORE | ACCEL_IGNORE | YAW_IGNORE
"""``SET_POSITION_TARGET_LOCAL_NED``: velocity and yaw rate used."""
_NAN21 = [math.nan] * 21


def send_attitude_target(
    mav: Any,
    target: tuple[int, int],
    t: float,
    q: Sequence[float],
    yaw_rate: float,
    thrust_fraction: float,
) -> None:
    """``SET_ATTITUDE_TARGET``: attitude quaternion ``q`` (w, x, y, z), body yaw rate
    [rad/s], thrust as a fraction of the maximum (clipped to 0–1)."""
    thrust = min(max(thrust_fraction, 0.0), 1.0)
    mav.set_attitude_target_send(
        round(t * 1e3), *target, ATTITUDE_RATES_IGNORED, list(q), 0.0, 0.0, yaw_rate, thrust
    )


def send_velocity_target(
    mav: Any, target: tuple[int, int], t: float, v_H: Sequence[float] | np.ndarray, yaw_rate: float
) -> None:
    """``SET_POSITION_TARGET_LOCAL_NED``: velocity ``v_H`` [m/s] in ``MAV_FRAME_BODY_NED``
    (rotated by the yaw only: H) and yaw rate [rad/s]."""
    vx, vy, vz = (float(v) for v in v_H)
    mav.set_position_target_local_ned_send(
        round(t * 1e3), *target, mavlink.MAV_FRAME_BODY_NED, VELOCITY_ONLY,
        0.0, 0.0, 0.0, vx, vy, vz, 0.0, 0.0, 0.0, 0.0, yaw_rate,
    )  # fmt: skip


def send_velocity_estimate(mav: Any, t: float, v_Q: Sequence[float] | np.ndarray) -> None:
    """``ODOMETRY`` with only a velocity: ``v_Q`` [m/s] of Q in Q (``BODY_FRD``); position,
    attitude, rates and covariances NaN (unknown), from a visual-inertial estimator."""
    vx, vy, vz = (float(v) for v in v_Q)
    mav.odometry_send(
        round(t * 1e6), mavlink.MAV_FRAME_LOCAL_FRD, mavlink.MAV_FRAME_BODY_FRD,
        math.nan, math.nan, math.nan, [math.nan, 0.0, 0.0, 0.0],
        vx, vy, vz, math.nan, math.nan, math.nan, _NAN21, _NAN21,
        0, mavlink.MAV_ESTIMATOR_TYPE_VIO, 0,
    )  # fmt: skip
