"""``hapteleop fc-sim``: the simulated board (:mod:`drone_link.sim.board`) behind a MAVLink 2
flight-controller face with PX4's conventions (docs/real_vehicle.md).

One loop, paced to the wall clock: read what arrived, advance the board by ``step_s``, send the
streams that are due (board time), publish the rendered frames on the camera socket.

Streams and their default rates: ``HEARTBEAT`` 1 Hz (type quadrotor, autopilot PX4, the PX4
custom mode of :mod:`drone_link.mavlink.px4`), ``HIGHRES_IMU`` 50 Hz (up to the board's
sample rate, ``SimConfig.telemetry_rate_hz``), ``ATTITUDE`` and ``ATTITUDE_QUATERNION`` 50 Hz,
``SYS_STATUS`` 1 Hz (battery), ``EXTENDED_SYS_STATE`` 1 Hz (landed state),
``LOCAL_POSITION_NED`` 30 Hz from ground truth (evaluation only: nothing on a real board
gives it without GPS or motion capture). ``MAV_CMD_SET_MESSAGE_INTERVAL`` changes a rate
(−1 off, 0 default); ``MAV_CMD_REQUEST_MESSAGE`` sends one now.

Commands, each answered by ``COMMAND_ACK`` (refusals also by a ``STATUSTEXT`` saying why):
``MAV_CMD_COMPONENT_ARM_DISARM`` (param2 21196 forces a disarm in the air),
``MAV_CMD_DO_SET_MODE`` (and the ``SET_MODE`` message), ``MAV_CMD_NAV_TAKEOFF``,
``MAV_CMD_NAV_LAND``, the two above and ``MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES``; others are
``UNSUPPORTED``. Set-points: ``SET_ATTITUDE_TARGET`` (roll and pitch of ``q``, thrust, body
yaw rate or, when the yaw rate is ignored, the yaw of ``q``) and ``SET_POSITION_TARGET_LOCAL_NED``
with velocity and yaw rate (frames ``BODY_NED``, ``BODY_OFFSET_NED``, ``BODY_FRD``: rotated by
the yaw only, i.e. H; ``LOCAL_NED``); ``ODOMETRY`` with a body-frame velocity feeds the board's
velocity controller. ``TIMESYNC`` requests are answered with the board's time.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from drone_link.camera.sim_socket import SimCameraPublisher
from drone_link.control.board_mode import BoardMode
from drone_link.frames import rot_z
from drone_link.mavlink import px4
from drone_link.mavlink.attitude import euler_of_quaternion, quaternion_of_euler
from drone_link.mavlink.connection import FORCE_DISARM, mavlink
from drone_link.mavlink.setpoints import (
    ACCEL_IGNORE,
    POSITION_IGNORE,
    VELOCITY_BITS,
    YAW_RATE_IGNORE,
)
from drone_link.messages import ColorImage, DepthImage
from drone_link.sim.board import BoardEvent, BoardRefusalError, BoardSample, SimulatedBoard

_ATTITUDE_IGNORE = mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
_THRUST_IGNORE = mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
_YAW_RATE_IGNORE = mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
_H_FRAMES = (
    mavlink.MAV_FRAME_BODY_NED,
    mavlink.MAV_FRAME_BODY_OFFSET_NED,
    mavlink.MAV_FRAME_BODY_FRD,
)
_SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
)
_CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
)

DEFAULT_RATES_HZ: dict[int, float] = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: 50.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 50.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
}
"""The streams and their rates [Hz] at boot."""


@dataclass(frozen=True)
class FcSimConfig:
    """The MAVLink face: ids, loop step [s] (board time), pacing.

    ``speed``: board time per wall-clock second when paced (``realtime``); below 1 the board
    runs slower than the wall clock, as PX4 SITL's ``PX4_SIM_SPEED_FACTOR`` does, so that a
    companion sharing a loaded host gets the CPU time per board second a real one would."""

    system: int = 1
    component: int = mavlink.MAV_COMP_ID_AUTOPILOT1
    step_s: float = 0.004
    realtime: bool = True
    speed: float = 1.0
    max_reads: int = 200
    """Most messages handled per step."""

    def __post_init__(self) -> None:
        if not (0.0 < self.speed <= 1.0 and self.step_s > 0.0):
            raise ValueError(f"speed must be in (0, 1] and step_s > 0: {self}")


class FcSim:
    """The simulated flight controller on one MAVLink connection (module docstring)."""

    def __init__(
        self,
        board: SimulatedBoard,
        connection: Any,
        camera: SimCameraPublisher | None = None,
        config: FcSimConfig | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.board = board
        self.connection = connection
        self.mav = connection.mav
        self.camera = camera
        self.config = config or FcSimConfig()
        self._clock = clock
        self._interval_s = {msg: 1.0 / hz for msg, hz in DEFAULT_RATES_HZ.items()}
        self._due: dict[int, float] = dict.fromkeys(self._interval_s, 0.0)
        self._sample: BoardSample | None = None
        self._depth: DepthImage | None = None
        self.received: dict[str, int] = {}
        """Messages received by type."""
        self.sent: dict[str, int] = {}
        """Stream messages sent by type."""
        self.setpoint_delays_s: deque[float] = deque(maxlen=100_000)
        """Board time [s] from the IMU sample a set-point was computed on (its
        ``time_boot_ms``, as the bridge stamps it) to the set-point's arrival: the
        companion's whole loop (transport, estimator, controller) as the vehicle sees it."""

    def run(self, stop: threading.Event) -> None:
        """Serve until ``stop`` is set."""
        board, step = self.board, self.config.step_s
        wall0, t0 = self._clock(), board.t
        while not stop.is_set():
            self._read()
            board.advance_to(board.t + step, self._sink)
            self._send_streams()
            if self.config.realtime:
                lag = (board.t - t0) / self.config.speed - (self._clock() - wall0)
                if lag > 0.0:
                    stop.wait(lag)

    # --- outputs -------------------------------------------------------------------------
    def _sink(self, item: object) -> None:
        if isinstance(item, BoardSample):
            self._sample = item
            self._stream_imu(item)
        elif isinstance(item, BoardEvent):
            self._statustext(item.text, item.critical)
        elif isinstance(item, DepthImage):
            self._depth = item
        elif isinstance(item, ColorImage) and self.camera is not None and self._depth is not None:
            self.camera.publish(self._depth, item)

    def _is_due(self, msg_id: int, t: float) -> bool:
        interval = self._interval_s.get(msg_id)
        if interval is None or t < self._due[msg_id]:
            return False
        self._due[msg_id] = max(self._due[msg_id] + interval, t - interval)
        self.sent[msg_id_name(msg_id)] = self.sent.get(msg_id_name(msg_id), 0) + 1
        return True

    def _stream_imu(self, s: BoardSample) -> None:
        if self._is_due(mavlink.MAVLINK_MSG_ID_HIGHRES_IMU, s.t):
            self._send_highres_imu(s)

    def _send_highres_imu(self, s: BoardSample) -> None:
        a, g = s.accel, s.gyro
        self.mav.highres_imu_send(
            round(s.t * 1e6), a[0], a[1], a[2], g[0], g[1], g[2],
            0.0, 0.0, 0.0, 0.0, 0.0, s.height_m, 20.0,
            0b1000111111111,  # acc, gyro, pressure altitude and temperature updated
        )  # fmt: skip

    def _send_streams(self) -> None:
        s = self._sample
        if s is None:
            return
        t = s.t
        if self._is_due(mavlink.MAVLINK_MSG_ID_HEARTBEAT, t):
            self._heartbeat()
        if self._is_due(mavlink.MAVLINK_MSG_ID_ATTITUDE, t):
            self.mav.attitude_send(
                round(t * 1e3), s.roll, s.pitch, s.yaw, s.gyro[0], s.gyro[1], s.gyro[2]
            )
        if self._is_due(mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, t):
            q = quaternion_of_euler(s.roll, s.pitch, s.yaw)
            self.mav.attitude_quaternion_send(
                round(t * 1e3), q[0], q[1], q[2], q[3], s.gyro[0], s.gyro[1], s.gyro[2]
            )
        if self._is_due(mavlink.MAVLINK_MSG_ID_SYS_STATUS, t):
            self._sys_status()
        if self._is_due(mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, t):
            landed = (
                mavlink.MAV_LANDED_STATE_IN_AIR
                if self.board.in_air
                else mavlink.MAV_LANDED_STATE_ON_GROUND
            )
            self.mav.extended_sys_state_send(mavlink.MAV_VTOL_STATE_UNDEFINED, landed)
        if self._is_due(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED, t):
            p, v = s.p_NED, s.v_NED
            self.mav.local_position_ned_send(round(t * 1e3), *p, *v)

    def _heartbeat(self) -> None:
        board = self.board
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if board.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if board.mode is BoardMode.OFFBOARD:
            base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        state = mavlink.MAV_STATE_ACTIVE if board.armed else mavlink.MAV_STATE_STANDBY
        self.mav.heartbeat_send(
            mavlink.MAV_TYPE_QUADROTOR,
            mavlink.MAV_AUTOPILOT_PX4,
            base,
            px4.custom_mode(board.mode),
            state,
        )

    def _sys_status(self) -> None:
        fraction = self.board.battery_fraction
        voltage_mV = round(1000.0 * (10.5 + 2.1 * fraction))  # 3S LiPo, 12.6 V full
        self.mav.sys_status_send(
            _SENSORS, _SENSORS, _SENSORS, 0, voltage_mV, -1, round(100.0 * fraction),
            0, 0, 0, 0, 0, 0,
        )  # fmt: skip

    def _statustext(self, text: str, critical: bool = False) -> None:
        severity = mavlink.MAV_SEVERITY_CRITICAL if critical else mavlink.MAV_SEVERITY_INFO
        self.mav.statustext_send(severity, text.encode()[:50])

    def _autopilot_version(self) -> None:
        self.mav.autopilot_version_send(
            _CAPABILITIES, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, self.config.system
        )

    # --- inputs --------------------------------------------------------------------------
    def _read(self) -> None:
        for _ in range(self.config.max_reads):
            msg = self.connection.recv_match(blocking=False)
            if msg is None:
                return
            kind = msg.get_type()
            self.received[kind] = self.received.get(kind, 0) + 1
            handler = _HANDLERS.get(kind)
            if handler is not None and _for_us(msg, self.config.system):
                handler(self, msg)

    def _on_command(self, msg: Any) -> None:
        reason = ""
        try:
            result = self._command(msg)
        except BoardRefusalError as refusal:
            result, reason = mavlink.MAV_RESULT_DENIED, str(refusal)
        self.mav.command_ack_send(
            msg.command,
            result,
            target_system=msg.get_srcSystem(),
            target_component=msg.get_srcComponent(),
        )
        if reason:
            self._statustext(reason)

    def _command(self, msg: Any) -> int:
        board, cmd = self.board, msg.command
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 >= 0.5:
                board.arm()
            else:
                board.disarm(force=msg.param2 == FORCE_DISARM)
        elif cmd == mavlink.MAV_CMD_DO_SET_MODE:
            mode = px4.mode_of(int(msg.param2), int(msg.param3))
            if mode is None:
                raise BoardRefusalError(f"Mode {int(msg.param2)}.{int(msg.param3)} not available")
            board.set_mode(mode)
        elif cmd == mavlink.MAV_CMD_NAV_TAKEOFF:
            z = float(msg.param7 if msg.get_type() == "COMMAND_LONG" else msg.z)
            height = z if math.isfinite(z) and z > 0.0 else None
            board.set_mode(BoardMode.TAKEOFF, height)
        elif cmd == mavlink.MAV_CMD_NAV_LAND:
            board.set_mode(BoardMode.LAND)
        elif cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_interval(int(msg.param1), msg.param2)
        elif cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            return self._send_now(int(msg.param1))
        elif cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            self._autopilot_version()
        else:
            return mavlink.MAV_RESULT_UNSUPPORTED
        return mavlink.MAV_RESULT_ACCEPTED

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id not in DEFAULT_RATES_HZ:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if interval_us < 0.0:
            self._interval_s.pop(msg_id, None)
        else:
            rate = DEFAULT_RATES_HZ[msg_id] if interval_us == 0.0 else 1e6 / interval_us
            self._interval_s[msg_id] = 1.0 / rate
            self._due[msg_id] = self.board.t
        return mavlink.MAV_RESULT_ACCEPTED

    def _send_now(self, msg_id: int) -> int:
        if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            self._autopilot_version()
        elif msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            self._heartbeat()
        elif msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            self._sys_status()
        elif msg_id == mavlink.MAVLINK_MSG_ID_HIGHRES_IMU and self._sample is not None:
            self._send_highres_imu(self._sample)
        else:
            return mavlink.MAV_RESULT_UNSUPPORTED
        return mavlink.MAV_RESULT_ACCEPTED

    def _on_set_mode(self, msg: Any) -> None:
        mode = px4.mode_of_custom(msg.custom_mode)
        try:
            if mode is None:
                raise BoardRefusalError(f"Custom mode {msg.custom_mode:#x} not available")
            self.board.set_mode(mode)
        except BoardRefusalError as refusal:
            self._statustext(str(refusal))

    def _setpoint_delay(self, msg: Any) -> None:
        self.setpoint_delays_s.append(self.board.t - msg.time_boot_ms * 1e-3)

    def setpoint_delay_ms(self, q: float) -> float:
        """The ``q`` quantile (0–1) of :attr:`setpoint_delays_s` [ms] (NaN without any)."""
        if not self.setpoint_delays_s:
            return math.nan
        return 1e3 * float(np.quantile(self.setpoint_delays_s, q))

    def _on_attitude_target(self, msg: Any) -> None:
        self._setpoint_delay(msg)
        if msg.type_mask & (_ATTITUDE_IGNORE | _THRUST_IGNORE):
            return
        roll, pitch, yaw = euler_of_quaternion(msg.q)
        yaw_rate = None if msg.type_mask & _YAW_RATE_IGNORE else float(msg.body_yaw_rate)
        self.board.attitude_target(roll, pitch, float(msg.thrust), yaw_rate, yaw)

    def _on_position_target(self, msg: Any) -> None:
        self._setpoint_delay(msg)
        mask = msg.type_mask
        if (mask & POSITION_IGNORE) != POSITION_IGNORE or mask & VELOCITY_BITS:
            return
        if (mask & ACCEL_IGNORE) != ACCEL_IGNORE:
            return
        v = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        if msg.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED and self._sample is not None:
            v = rot_z(self._sample.yaw).T @ v
        elif msg.coordinate_frame not in _H_FRAMES:
            return
        yaw_rate = 0.0 if mask & YAW_RATE_IGNORE else float(msg.yaw_rate)
        if np.all(np.isfinite(v)) and math.isfinite(yaw_rate):
            self.board.velocity_target((float(v[0]), float(v[1]), float(v[2])), yaw_rate)

    def _on_timesync(self, msg: Any) -> None:
        """A request (``tc1`` 0) is answered with the board's time [ns] and its ``ts1``."""
        if msg.tc1 == 0:
            self.mav.timesync_send(round(self.board.t * 1e9), msg.ts1)

    def _on_odometry(self, msg: Any) -> None:
        v = (float(msg.vx), float(msg.vy), float(msg.vz))
        body = (mavlink.MAV_FRAME_BODY_FRD, mavlink.MAV_FRAME_BODY_NED)
        if msg.child_frame_id in body and all(math.isfinite(x) for x in v):
            self.board.vision_velocity(v)


def msg_id_name(msg_id: int) -> str:
    """The MAVLink name of a message id (``HIGHRES_IMU``)."""
    return mavlink.mavlink_map[msg_id].msgname


def _for_us(msg: Any, system: int) -> bool:
    target = getattr(msg, "target_system", 0)
    return target in (0, system)


_HANDLERS: dict[str, Callable[[FcSim, Any], None]] = {
    "COMMAND_LONG": FcSim._on_command,
    "COMMAND_INT": FcSim._on_command,
    "SET_MODE": FcSim._on_set_mode,
    "SET_ATTITUDE_TARGET": FcSim._on_attitude_target,
    "SET_POSITION_TARGET_LOCAL_NED": FcSim._on_position_target,
    "ODOMETRY": FcSim._on_odometry,
    "TIMESYNC": FcSim._on_timesync,
}
