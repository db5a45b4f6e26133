"""What the bridge streams to the board at each control step (docs/real_vehicle.md, What
goes over MAVLink), and the ``OFFBOARD`` request that needs the stream first.

``FcMode.ATTITUDE``: the tracker's roll, pitch, yaw rate and thrust as ``SET_ATTITUDE_TARGET``,
thrust as a fraction of the vehicle's maximum; the quaternion's yaw is the board's heading
when the board is not in ``OFFBOARD`` (or a take-off starts), plus the integrated yaw-rate
command after that, for a board that tracks the yaw of ``q``. ``FcMode.VELOCITY``: the
desired velocity in H and the yaw rate as ``SET_POSITION_TARGET_LOCAL_NED``, with the
estimated velocity in Q as ``ODOMETRY`` for the board's velocity controller. ``OFFBOARD`` is
asked once set-points have streamed for ``offboard_after_s`` [s of board time] (PX4 wants them
first), again every ``retry_s`` [s] until the board's heartbeat says it is in it.
"""

from __future__ import annotations

import math

import numpy as np

from drone_link.control.board_mode import BoardMode
from drone_link.frames import R_QH_from_roll_pitch
from drone_link.mavlink.attitude import quaternion_of_euler
from drone_link.mavlink.board_link import BoardLink
from drone_link.mavlink.setpoints import (
    send_attitude_target,
    send_velocity_estimate,
    send_velocity_target,
)


class SetpointStream:
    """Set-points to the board over ``link``; ``thrust_max_N`` [N]: the vehicle's maximum
    thrust; ``offboard_after_s``, ``retry_s`` [s]: module docstring. Times ``t`` are of the
    board's clock [s] (the IMU sample a set-point was computed on)."""

    def __init__(
        self, link: BoardLink, thrust_max_N: float, offboard_after_s: float, retry_s: float
    ) -> None:
        self.link = link
        self.thrust_max_N = thrust_max_N
        self.offboard_after_s = offboard_after_s
        self.retry_s = retry_s
        self._yaw_sp_rad: float | None = None
        self._want_offboard_since: float | None = None
        self._t_offboard_asked = -math.inf

    def take_off(self, t: float) -> None:
        """A take-off starts at ``t`` [s]: ask ``OFFBOARD`` once the stream has run, and take
        the yaw set-point from the board's heading again."""
        self._want_offboard_since = t
        self._yaw_sp_rad = None

    def in_offboard(self) -> None:
        """The board entered ``OFFBOARD``: stop asking."""
        self._want_offboard_since = None

    def ask_offboard(self, t: float, board_mode: BoardMode | None) -> None:
        """Ask ``OFFBOARD`` at ``t`` [s] if a take-off wants it, the stream has run long
        enough and the last request is ``retry_s`` old."""
        since = self._want_offboard_since
        if since is None or board_mode is BoardMode.OFFBOARD:
            return
        if t - since >= self.offboard_after_s and t - self._t_offboard_asked >= self.retry_s:
            self._t_offboard_asked = t
            self.link.send_set_mode(BoardMode.OFFBOARD)

    def attitude(
        self,
        t: float,
        dt: float,
        roll: float,
        pitch: float,
        yaw_rate: float,
        thrust_N: float,
        yaw_board: float,
        offboard: bool,
    ) -> None:
        """``SET_ATTITUDE_TARGET`` of roll, pitch [rad], yaw rate [rad/s] and thrust [N] for a
        step of ``dt`` [s]; ``yaw_board`` [rad]: the board's heading (``ATTITUDE``),
        ``offboard``: whether the board is in ``OFFBOARD`` (module docstring)."""
        if self._yaw_sp_rad is None or not offboard:
            self._yaw_sp_rad = yaw_board
        self._yaw_sp_rad = math.remainder(self._yaw_sp_rad + yaw_rate * dt, math.tau)
        q = quaternion_of_euler(roll, pitch, self._yaw_sp_rad)
        thrust = thrust_N / self.thrust_max_N
        with self.link.sending() as mav:
            send_attitude_target(mav, self.link.target, t, q, yaw_rate, thrust)

    def velocity(
        self,
        t: float,
        v_des_H: np.ndarray,
        yaw_rate: float,
        v_H: tuple[float, float, float],
        roll: float,
        pitch: float,
    ) -> None:
        """``SET_POSITION_TARGET_LOCAL_NED`` of ``v_des_H`` [m/s] and the yaw rate [rad/s],
        and ``ODOMETRY`` of the estimate ``v_H`` [m/s] rotated into Q by the estimated
        roll and pitch [rad]."""
        v_Q = R_QH_from_roll_pitch(roll, pitch).T @ np.asarray(v_H)
        with self.link.sending() as mav:
            send_velocity_target(mav, self.link.target, t, v_des_H, yaw_rate)
            send_velocity_estimate(mav, t, v_Q)
