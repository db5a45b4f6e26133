"""``hapteleop drone --fc mavlink:URL``: a :class:`~drone_link.link.server.VehicleBackend` that
flies a PX4 board over MAVLink 2 with the paper's split (docs/real_vehicle.md).

The companion computer (this backend) runs what the simulator runs: the onboard estimator on
the board's ``HIGHRES_IMU`` stream (requested at ``imu_rate_hz`` with
``MAV_CMD_SET_MESSAGE_INTERVAL``) and the RGB-D camera, obstacle avoidance, the flight-mode
machine and the velocity tracker. Per control step (``control_rate_hz`` of board time, driven
by the IMU samples) it sends, in ``FcMode.ATTITUDE`` (default), the tracker's roll, pitch,
yaw rate and thrust as ``SET_ATTITUDE_TARGET`` (thrust as a fraction of the vehicle file's
maximum; the quaternion's yaw is the board's heading plus the integrated yaw-rate command, for
a board that tracks the yaw of ``q``), or, in ``FcMode.VELOCITY``, v_des = v*_des + v_obs and
the yaw rate as ``SET_POSITION_TARGET_LOCAL_NED`` in ``BODY_NED`` (= H) with our velocity
estimate as ``ODOMETRY`` (body velocity, pose unknown) for the board's velocity controller.

Modes: arm and the emergency stop (a forced disarm) are board commands; take-off streams
set-points and then asks for ``OFFBOARD``; landing descends under our control and disarms at
touch-down. A ``COMMAND_ACK`` that refuses becomes a one-line ``DroneStatus.reason`` with the
board's ``STATUSTEXT`` that came with it, as do critical status texts, the board leaving
``OFFBOARD`` or disarming by itself, and the board's silence: no MAVLink message for
``board_timeout_s`` (the board's own failsafe acts; set-points stop with the IMU stream). The
link watchdog's hold and landing act through the same set-points.

``LOCAL_POSITION_NED`` never reaches the estimator or the controllers: nothing here flies on
a position the vehicle cannot measure itself. With ``BridgeConfig.ground_truth_from_board``
(fc-sim, whose ``LOCAL_POSITION_NED`` is the simulator's truth) it is asked at the IMU's rate
and republished as ``/drone/ground_truth`` for evaluation, with the board's ``ATTITUDE``; one
of the IMU sample a control step ran on (the same board time to the millisecond) is stamped
with that step's time, so the evaluation pairs it with the step's estimate. fc-sim's
critical ``Collision N`` status texts are then counted in ``DroneStatus.collisions``.

Clocks: the board's samples and set-points are on the board's clock. ``TIMESYNC`` requests go
to the board at ``timesync_rate_hz`` and its answers feed :class:`~.timesync.ClockSync`; the
board's own requests are answered. A camera on the companion's clock (every real source;
``camera_on_board_clock`` False) has its frame stamps mapped onto the board's clock with that
estimate before the estimator sees them; until the first exchange, and when the estimate
moved so that a frame would not follow the previous one, its frames are skipped (counted in
:attr:`MavlinkBackend.unmapped_frames`). fc-sim's camera (``sim:``) stamps board
time itself.

Threads: one for MAVLink (receive, IMU → estimator → control → set-point, heartbeats, rates,
status), one for the camera (the odometry outside the lock, then eq. 2–5 and the avoidance
under it), and the link server's, which calls the :class:`VehicleBackend` methods. They meet
under one lock.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from drone_link.camera.source import CameraSource, CameraSourceError
from drone_link.control.board_mode import BoardMode
from drone_link.control.flight_modes import FlightEvent, FlightModeMachine, MotorMode
from drone_link.control.obstacle_avoidance import AvoidanceParams, ObstacleAvoidance
from drone_link.control.velocity_tracker import VelocityTracker
from drone_link.estimation.onboard import EstimatorConfig, OnboardEstimator
from drone_link.frames import R_QH_from_roll_pitch
from drone_link.link.outbox import drain
from drone_link.mavlink import px4
from drone_link.mavlink.attitude import quaternion_of_euler
from drone_link.mavlink.board_truth import BoardTruth
from drone_link.mavlink.connection import mavlink
from drone_link.mavlink.imu_stats import ImuStats
from drone_link.mavlink.setpoints import (
    send_attitude_target,
    send_velocity_estimate,
    send_velocity_target,
)
from drone_link.mavlink.timesync import ClockSync
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    FlightMode,
    Imu,
    Message,
    ModeRequestKind,
    YawRate,
)
from drone_link.vehicle.description import VehicleDescription
from drone_link.vehicle.info import DESCRIBE_PERIOD_S, camera_info, vehicle_info

FORCE_DISARM = 21196.0
"""param2 of ``MAV_CMD_COMPONENT_ARM_DISARM`` that disarms in the air (MAVLink common)."""

_RESULTS = {
    mavlink.MAV_RESULT_TEMPORARILY_REJECTED: "temporarily rejected",
    mavlink.MAV_RESULT_DENIED: "denied",
    mavlink.MAV_RESULT_UNSUPPORTED: "unsupported",
    mavlink.MAV_RESULT_FAILED: "failed",
}
_COMMANDS = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: "arm/disarm",
    mavlink.MAV_CMD_DO_SET_MODE: "offboard",
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: "message interval",
}


class FcMode(StrEnum):
    """What the board receives: attitude set-points (the paper's split) or velocity."""

    ATTITUDE = "attitude"
    VELOCITY = "velocity"


@dataclass(frozen=True)
class BridgeConfig:
    """Rates, timeouts and ids of :class:`MavlinkBackend`."""

    fc_mode: FcMode = FcMode.ATTITUDE
    imu_rate_hz: float = 250.0
    """``HIGHRES_IMU`` rate asked of the board [Hz]."""
    attitude_rate_hz: float = 50.0
    """``ATTITUDE`` rate asked (the board's heading, for the set-point quaternion) [Hz]."""
    control_rate_hz: float = 100.0
    """Flight modes, tracker and set-points [Hz of board time]."""
    board_timeout_s: float = 0.5
    """MAVLink silence [s] that counts as the board link lost."""
    camera_timeout_s: float = 1.0
    """Camera silence [s] reported in the status."""
    max_frame_age_s: float = 0.25
    """A frame older than this [s of board time] when it is read is skipped: the avoidance
    would place its points with today's height, the odometry would difference it with
    today's attitude."""
    offboard_after_s: float = 0.2
    """Set-points streamed [s] before ``OFFBOARD`` is asked (PX4 wants them first)."""
    retry_s: float = 0.5
    """Period [s] of repeated requests (intervals, ``OFFBOARD``) until the board complies."""
    status_rate_hz: float = 10.0
    timesync_rate_hz: float = 10.0
    """``TIMESYNC`` requests to the board [Hz] (PX4 sends its own at 10 Hz)."""
    ground_truth_from_board: bool = False
    """Republish ``LOCAL_POSITION_NED`` as ``/drone/ground_truth`` and count fc-sim's
    ``Collision N`` status texts in ``DroneStatus.collisions`` (module docstring)."""
    system: int = 1
    component: int = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)


class MavlinkBackend:
    """The MAVLink bridge as a :class:`~drone_link.link.server.VehicleBackend` (module
    docstring). ``connection`` is a pymavlink connection (:func:`.open_connection`)."""

    def __init__(
        self,
        connection: Any,
        vehicle: VehicleDescription,
        camera: CameraSource | None,
        config: BridgeConfig | None = None,
        *,
        clock: Callable[[], float] = time.monotonic,
        camera_name: str = "camera",
        camera_on_board_clock: bool = True,
    ) -> None:
        self.connection = connection
        self.vehicle = vehicle
        self.camera = camera
        self.config = c = config or BridgeConfig()
        self._clock = clock
        self._camera_name = camera_name
        model = camera.camera if camera is not None else vehicle.camera
        mount = vehicle.mount
        estimator = dataclasses.replace(c.estimator, depth_scale_m=model.depth_scale_m)
        self.estimator = OnboardEstimator(
            estimator, model.intrinsics, mount.R_CQ, np.asarray(mount.p_QC_Q)
        )
        self.avoidance = ObstacleAvoidance(
            model.intrinsics,
            mount.R_CQ,
            np.asarray(mount.p_QC_Q),
            AvoidanceParams(body_radius_m=vehicle.airframe.body_radius_m),
        )
        self.modes = FlightModeMachine()
        self.tracker = VelocityTracker(vehicle.airframe, vehicle.tracker)
        self._camera_info = camera_info(0.0, model, mount)
        self._vehicle_info = vehicle_info(
            0.0,
            vehicle,
            backend=f"mavlink-{c.fc_mode.value}",
            estimator="fused" if c.estimator.fusion is not None else "paper",
        )
        self.imu_stats = ImuStats()
        self.stale_frames = 0
        """Camera frames skipped as older than ``max_frame_age_s``."""
        self.clock_sync = ClockSync()
        """The board's clock from ``TIMESYNC`` (companion ``clock`` → board time)."""
        self.unmapped_frames = 0
        """Camera frames skipped before the first ``TIMESYNC`` exchange, or mapped to a
        board time not after the previous frame's (the estimate moved between them)."""
        self._t_last_mapped = -math.inf
        self._camera_on_board_clock = camera_on_board_clock
        self._timesync_sent: deque[int] = deque(maxlen=64)
        """``ts1`` [ns, companion clock] of the recent requests (an answer must echo one)."""
        self.error: BaseException | None = None
        """The exception that stopped a backend thread, if any."""

        self._lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._mavlink_loop, name="mavlink", daemon=True)]
        if camera is not None:
            self._threads.append(
                threading.Thread(target=self._camera_loop, name="camera", daemon=True)
            )
        self._telemetry: deque[Message] = deque(maxlen=20_000)
        self._frames: deque[DepthImage | ColorImage] = deque(maxlen=4)
        self._command = Command(t=0.0)
        self._v_obs_H = np.zeros(3)
        self._t = 0.0
        """Board time [s] of the newest IMU sample."""
        self._t_wall_of_t = clock()
        self._next_control_t = 0.0
        self._yaw_rate_cmd = 0.0
        self._height_ref_m: float | None = None
        self._pressure_alt_m = 0.0
        self._attitude = (0.0, 0.0, 0.0)
        """The board's roll, pitch, yaw [rad] (``ATTITUDE``)."""
        self._yaw_sp: float | None = None
        self._gyro_z = 0.0
        self._tilt_history: deque[tuple[float, float, float]] = deque(maxlen=100)
        """(t, roll, pitch) of the last second of control steps: the tilt at a frame's time
        (frames arrive late; the avoidance must rotate them with the tilt they were taken
        at)."""
        # board state from its heartbeat
        self.board_armed = False
        self.board_mode: BoardMode | None = None
        self._board_heard = False
        self._t_board_msg = clock()
        self._board_lost = False
        self._target = (1, mavlink.MAV_COMP_ID_AUTOPILOT1)
        self._intervals_pending = {
            mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: c.imu_rate_hz,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: c.attitude_rate_hz,
        }
        if c.ground_truth_from_board:
            self._intervals_pending[mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED] = c.imu_rate_hz
        self._t_truth = -math.inf
        """Board time [s] of the newest ``LOCAL_POSITION_NED``."""
        self.truth = BoardTruth()
        """fc-sim's truth and collisions (``ground_truth_from_board``; evaluation only)."""
        self._want_offboard_since: float | None = None
        self._t_offboard_asked = -math.inf
        self._attitude_heard = False
        self._t_last_request = -math.inf
        self._last_text = ("", -math.inf)
        self._refusal: tuple[str, float] | None = None
        """A refusal whose STATUSTEXT has not arrived yet, and when (wall)."""
        self._t_frame_wall: float | None = None
        """Wall time of the newest frame (None before the first)."""
        self._camera_silent = False
        self._battery_low = False
        # autonomous changes beyond the mode machine's (board refusals, link, camera)
        self._reason = ""
        self._own_changes = 0
        self._seen_mode_changes = 0
        self._pending_arm = False
        self._t_arm_sent = -math.inf

    # --- lifetime ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the MAVLink and camera threads."""
        for thread in self._threads:
            thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the threads and close the camera."""
        self._stop.set()
        for thread in self._threads:
            if thread.is_alive():
                thread.join(timeout_s)
        if self.camera is not None:
            self.camera.close()

    def join(self) -> None:
        """Wait until a thread ends (by :meth:`stop` or an error)."""
        while not self._stop.wait(0.1):
            if not all(t.is_alive() for t in self._threads):
                return

    # --- VehicleBackend ------------------------------------------------------------------
    def apply_command(self, command: Command) -> None:
        """VehicleBackend: the operator's latest command."""
        with self._lock:
            self._command = command

    def request_mode(self, request: ModeRequestKind) -> None:
        """VehicleBackend: arm and the emergency stop go to the board at once; take-off and
        landing are flown by our mode machine."""
        with self._lock:
            if request is ModeRequestKind.EMERGENCY_STOP:
                self._send_command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0, FORCE_DISARM)
                self.modes.handle(FlightEvent.EMERGENCY_STOP)
            elif request is ModeRequestKind.ARM:
                if self.modes.mode is FlightMode.EMERGENCY:
                    self.modes.handle(FlightEvent.RESET)
                if self.modes.mode is FlightMode.LANDED:
                    self._pending_arm = True
                    self._t_arm_sent = self._clock()
                    self._send_command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
                else:
                    self.modes.handle(FlightEvent.ARM)  # refused with a detail
            elif request is ModeRequestKind.TAKE_OFF:
                if self.modes.handle(FlightEvent.TAKE_OFF):
                    self._want_offboard_since = self._t
                    self._yaw_sp = None
            else:
                self.modes.handle(FlightEvent.LAND)

    def hold_hover(self, reason: str) -> None:
        """VehicleBackend watchdog: zero velocity and yaw rate."""
        with self._lock:
            self._command = Command(t=self._command.t)
            self.modes.handle(FlightEvent.HOLD, reason)

    def land(self, reason: str) -> None:
        """VehicleBackend watchdog: land (refused harmlessly when not flying)."""
        with self._lock:
            self._command = Command(t=self._command.t)
            self.modes.handle(FlightEvent.LAND, reason)

    def poll_telemetry(self) -> list[Message]:
        """VehicleBackend: small messages since the last call, oldest first."""
        return drain(self._lock, self._telemetry)

    def poll_frames(self) -> list[DepthImage | ColorImage]:
        """VehicleBackend: the newest frames since the last call, oldest first."""
        return drain(self._lock, self._frames)

    # --- status --------------------------------------------------------------------------
    def _autonomous(self, reason: str) -> None:
        self._reason = reason
        self._own_changes += 1

    def status(self) -> DroneStatus:
        """The status now (mode machine's, with the bridge's own reasons)."""
        t = self._now_t()
        status = self.modes.status(t, self.estimator.health(t))
        if status.autonomous_changes != self._seen_mode_changes:
            self._seen_mode_changes = status.autonomous_changes
            self._reason = status.reason
        return dataclasses.replace(
            status,
            reason=self._reason,
            autonomous_changes=status.autonomous_changes + self._own_changes,
            collisions=status.collisions + self.truth.collisions,
        )

    def _now_t(self) -> float:
        """Board time now: of the last sample, plus the wall time since it arrived; 0 before
        the first sample (the board's clock is not known yet)."""
        if not self.imu_stats.samples:
            return 0.0
        return self._t + (self._clock() - self._t_wall_of_t)

    # --- MAVLink thread ------------------------------------------------------------------
    def _mavlink_loop(self) -> None:
        next_heartbeat = next_status = next_describe = next_timesync = self._clock()
        try:
            while not self._stop.is_set():
                msg = self.connection.recv_match(blocking=True, timeout=0.01)
                now = self._clock()
                if msg is not None and msg.get_type() != "BAD_DATA":
                    self._on_message(msg, now)
                with self._lock:
                    self._check_board(now)
                    if now >= next_heartbeat:
                        next_heartbeat = now + 1.0
                        self._send_heartbeat()
                    if self._board_heard and now - self._t_last_request >= self.config.retry_s:
                        self._t_last_request = now
                        self._repeat_requests(now)
                    if self.config.timesync_rate_hz > 0.0 and now >= next_timesync:
                        next_timesync = now + 1.0 / self.config.timesync_rate_hz
                        self._send_timesync(0, round(self._clock() * 1e9))
                    if now >= next_status:
                        next_status = max(next_status + 1.0 / self.config.status_rate_hz, now)
                        self._telemetry.append(self.status())
                    if now >= next_describe:
                        next_describe = now + DESCRIBE_PERIOD_S
                        t = self._now_t()
                        self._telemetry.append(dataclasses.replace(self._camera_info, t=t))
                        self._telemetry.append(dataclasses.replace(self._vehicle_info, t=t))
        except BaseException as exc:  # reported by the owner (hapteleop drone), never lost
            self.error = exc
            self._stop.set()

    def _on_message(self, msg: Any, now: float) -> None:
        if msg.get_srcComponent() != self._target[1] and msg.get_type() != "COMMAND_ACK":
            return
        kind = msg.get_type()
        with self._lock:
            self._t_board_msg = now
            if kind == "HIGHRES_IMU":
                self._on_imu(msg, now)
            elif kind == "HEARTBEAT":
                self._on_heartbeat(msg)
            elif kind == "ATTITUDE":
                self._attitude = (float(msg.roll), float(msg.pitch), float(msg.yaw))
                self._attitude_heard = True
            elif kind == "LOCAL_POSITION_NED" and self.config.ground_truth_from_board:
                self._on_local_position(msg)
            elif kind == "COMMAND_ACK":
                self._on_ack(msg)
            elif kind == "STATUSTEXT":
                self._on_statustext(msg)
            elif kind == "SYS_STATUS":
                self._on_sys_status(msg)
            elif kind == "TIMESYNC":
                self._on_timesync(msg, now)

    def _check_board(self, now: float) -> None:
        silent_s = now - self._t_board_msg
        if self._board_heard and not self._board_lost and silent_s > self.config.board_timeout_s:
            self._board_lost = True
            self._autonomous(
                f"board link lost: no MAVLink message for {silent_s:.2f} s "
                f"(the board's failsafe acts)"
            )
        elif self._board_lost and silent_s <= self.config.board_timeout_s:
            self._board_lost = False
            self._autonomous("board link back")

    def _on_heartbeat(self, msg: Any) -> None:
        if msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
            return
        if not self._board_heard:
            self._board_heard = True
            self._target = (msg.get_srcSystem(), msg.get_srcComponent())
        armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        mode = px4.mode_of_custom(msg.custom_mode)
        powered = self.modes.mode in (FlightMode.TAKING_OFF, FlightMode.FLYING, FlightMode.LANDING)
        if self.board_armed and not armed and self.modes.mode is not FlightMode.LANDED:
            if self.modes.mode is FlightMode.ARMED:
                self.modes.handle(FlightEvent.DISARM, f"board disarmed{self._recent_text()}")
            elif self.modes.mode is not FlightMode.EMERGENCY:
                self.modes.handle(
                    FlightEvent.EMERGENCY_STOP, f"board disarmed by itself{self._recent_text()}"
                )
        if (
            self.board_mode is BoardMode.OFFBOARD
            and mode is not BoardMode.OFFBOARD
            and powered
            and armed
        ):
            self._autonomous(f"board left offboard for {mode}{self._recent_text()}")
        if mode is BoardMode.OFFBOARD and self.board_mode is not BoardMode.OFFBOARD:
            self._want_offboard_since = None
            self.tracker.reset()
        self.board_armed, self.board_mode = armed, mode

    def _recent_text(self) -> str:
        text, t_wall = self._last_text
        return f" ({text})" if text and self._clock() - t_wall < 1.0 else ""

    def _on_ack(self, msg: Any) -> None:
        ours = (0, self.config.system), (0, self.config.component)
        if msg.target_system not in ours[0] or msg.target_component not in ours[1]:
            return  # another client's (a router such as MAVProxy forwards every ack)
        if msg.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            return  # settled by the rate the stream arrives at (_repeat_requests)
        if msg.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM and self._pending_arm:
            self._pending_arm = False
            if msg.result == mavlink.MAV_RESULT_ACCEPTED:
                self.modes.handle(FlightEvent.ARM)
        if msg.result in _RESULTS:
            what = _COMMANDS.get(msg.command, f"command {msg.command}")
            refusal, text = f"board refused {what}: {_RESULTS[msg.result]}", self._recent_text()
            self._autonomous(refusal + text)
            self._refusal = None if text else (refusal, self._clock())

    def _on_statustext(self, msg: Any) -> None:
        text = str(msg.text).strip()
        now = self._clock()
        self._last_text = (text, now)
        self.modes.detail = f"board: {text}"
        if self._refusal is not None and now - self._refusal[1] < 1.0:
            self._reason = f"{self._refusal[0]} ({text})"  # the refusal's why, sent after it
            self._refusal = None
        if msg.severity <= mavlink.MAV_SEVERITY_CRITICAL:
            self._autonomous(f"board: {text}")
            if self.config.ground_truth_from_board:
                self.truth.on_critical_text(text)

    def _on_timesync(self, msg: Any, now: float) -> None:
        if msg.tc1 == 0:  # the board asks for our time
            self._send_timesync(round(self._clock() * 1e9), msg.ts1)
        elif msg.ts1 in self._timesync_sent:  # an answer to one of ours
            self._timesync_sent.remove(msg.ts1)
            self.clock_sync.on_exchange(msg.ts1 * 1e-9, msg.tc1 * 1e-9, now)

    def _on_sys_status(self, msg: Any) -> None:
        low = 0 <= msg.battery_remaining < 20
        if low and not self._battery_low:
            self._autonomous(f"board battery low: {msg.battery_remaining} % left")
        self._battery_low = low

    def _on_imu(self, msg: Any, now: float) -> None:
        t = msg.time_usec * 1e-6
        if t <= self._t and self.imu_stats.samples:
            return
        self.imu_stats.add(t, now)
        self._t, self._t_wall_of_t = t, now
        gyro = (float(msg.xgyro), float(msg.ygyro), float(msg.zgyro))
        accel = (float(msg.xacc), float(msg.yacc), float(msg.zacc))
        self._gyro_z = gyro[2]
        self._pressure_alt_m = float(msg.pressure_alt)
        imu = Imu(t=t, gyro=gyro, accel=accel)
        self.estimator.on_imu(imu)
        if t >= self._next_control_t:
            dt = 1.0 / self.config.control_rate_hz
            self._next_control_t = max(self._next_control_t + dt, t)
            self._control(t, dt, imu)

    def _on_local_position(self, msg: Any) -> None:
        t = msg.time_boot_ms * 1e-3
        lpn_id = mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED
        if lpn_id in self._intervals_pending and 0.0 < t - self._t_truth <= (
            1.5 / self.config.imu_rate_hz
        ):
            del self._intervals_pending[lpn_id]
        self._t_truth = t
        self._telemetry.append(self.truth.ground_truth(msg, self._attitude))

    def _height_m(self) -> float:
        """Barometric height above the point where the vehicle last stood [m]."""
        if self._height_ref_m is None:
            self._height_ref_m = self._pressure_alt_m
        return self._pressure_alt_m - self._height_ref_m

    def _control(self, t: float, dt: float, imu: Imu) -> None:
        on_ground = self.modes.mode in (FlightMode.LANDED, FlightMode.ARMED)
        if on_ground:  # the height reference follows the floor's pressure altitude
            ref = self._height_ref_m
            self._height_ref_m = (
                self._pressure_alt_m if ref is None else ref + 0.02 * (self._pressure_alt_m - ref)
            )
        cmd = self._command
        landing = self.modes.mode is FlightMode.LANDING
        out = self.modes.update(dt, self._height_m(), cmd.v_des, cmd.yaw_rate)
        if out.mode in (FlightMode.LANDED, FlightMode.ARMED) or self.modes.touching_down:
            self.estimator.at_rest(t)
        if out.reset_tracker:
            self.tracker.reset()
        if landing and out.mode is FlightMode.LANDED:  # touch-down: motors off
            self._send_command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
        self._yaw_rate_cmd = out.yaw_rate
        est = self.estimator.estimate(t)
        if out.motors is MotorMode.CONTROL:
            v_des = np.asarray(out.v_des_H)
            if out.mode is FlightMode.FLYING:
                v_des = v_des + self._v_obs_H
            if self.config.fc_mode is FcMode.ATTITUDE:
                v_H = np.asarray(self.estimator.velocity_for_control(t))
                sp = self.tracker.update(v_des, v_H, out.yaw_rate, dt)
                self._send_attitude(t, dt, sp.roll, sp.pitch, sp.yaw_rate, sp.thrust_N)
            else:
                self._send_velocity(t, v_des, out.yaw_rate, est.v)
            self._ask_offboard(t)
        self._tilt_history.append((t, est.roll, est.pitch))
        self.truth.on_control_step(t)
        self._telemetry.append(est)
        self._telemetry.append(imu)
        self._telemetry.append(YawRate(t=t, commanded=out.yaw_rate, measured=imu.gyro[2]))

    def _ask_offboard(self, t: float) -> None:
        since = self._want_offboard_since
        if since is None or self.board_mode is BoardMode.OFFBOARD:
            return
        if t - since >= self.config.offboard_after_s and t - self._t_offboard_asked >= (
            self.config.retry_s
        ):
            self._t_offboard_asked = t
            main, sub = px4.main_sub(BoardMode.OFFBOARD)
            self._send_command(
                mavlink.MAV_CMD_DO_SET_MODE,
                float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                float(main),
                float(sub),
            )

    def _repeat_requests(self, now: float) -> None:
        """Ask for the streams until they arrive at (nearly) the rate asked; repeat an arm
        request the board has not answered for ``retry_s`` (UDP may lose it)."""
        if self._pending_arm and now - self._t_arm_sent >= self.config.retry_s:
            self._t_arm_sent = now
            self._send_command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
        rate = self.imu_stats.rate_hz
        imu_id = mavlink.MAVLINK_MSG_ID_HIGHRES_IMU
        if imu_id in self._intervals_pending and rate >= 0.9 * self.config.imu_rate_hz:
            del self._intervals_pending[imu_id]
        if self._attitude_heard:
            self._intervals_pending.pop(mavlink.MAVLINK_MSG_ID_ATTITUDE, None)
        for msg_id, hz in self._intervals_pending.items():
            self._send_command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, float(msg_id), 1e6 / hz)

    # --- sending -------------------------------------------------------------------------
    def _send_command(self, command: int, *params: float) -> None:
        p = [*params, *([0.0] * (7 - len(params)))]
        with self._send_lock:
            self.connection.mav.command_long_send(*self._target, command, 0, *p)

    def _send_timesync(self, tc1_ns: int, ts1_ns: int) -> None:
        if tc1_ns == 0:
            self._timesync_sent.append(ts1_ns)
        with self._send_lock:
            self.connection.mav.timesync_send(tc1_ns, ts1_ns)

    def _send_heartbeat(self) -> None:
        with self._send_lock:
            self.connection.mav.heartbeat_send(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
            )

    def _send_attitude(
        self, t: float, dt: float, roll: float, pitch: float, yaw_rate: float, thrust_N: float
    ) -> None:
        if self._yaw_sp is None or self.board_mode is not BoardMode.OFFBOARD:
            self._yaw_sp = self._attitude[2]
        self._yaw_sp = math.remainder(self._yaw_sp + yaw_rate * dt, math.tau)
        q = quaternion_of_euler(roll, pitch, self._yaw_sp)
        thrust = thrust_N / self.vehicle.airframe.thrust_max_N
        with self._send_lock:
            send_attitude_target(self.connection.mav, self._target, t, q, yaw_rate, thrust)

    def _send_velocity(
        self, t: float, v_des_H: np.ndarray, yaw_rate: float, v_H: tuple[float, float, float]
    ) -> None:
        R_QH = R_QH_from_roll_pitch(self.estimator.roll, self.estimator.pitch)
        v_Q = R_QH.T @ np.asarray(v_H)
        with self._send_lock:
            send_velocity_target(self.connection.mav, self._target, t, v_des_H, yaw_rate)
            send_velocity_estimate(self.connection.mav, t, v_Q)

    # --- camera thread -------------------------------------------------------------------
    def _camera_loop(self) -> None:
        camera = self.camera
        assert camera is not None
        try:
            while not self._stop.is_set():
                try:
                    frame = camera.read(0.1)
                except CameraSourceError as exc:
                    with self._lock:
                        self._autonomous(f"camera failed: {exc}")
                    return
                now = self._clock()
                if frame is None:
                    if self._t_frame_wall is None:
                        continue
                    silent_s = now - self._t_frame_wall
                    if not self._camera_silent and silent_s > self.config.camera_timeout_s:
                        self._camera_silent = True
                        with self._lock:
                            self._autonomous(
                                f"camera silent: no frame from {self._camera_name} for "
                                f"{silent_s:.1f} s (flying on the IMU alone)"
                            )
                    continue
                self._t_frame_wall = now
                if self._camera_silent:
                    self._camera_silent = False
                    with self._lock:
                        self._autonomous(f"camera back: {self._camera_name}")
                if not self._camera_on_board_clock:
                    with self._lock:
                        clock_map = self.clock_sync.map
                    t_board = -math.inf if clock_map is None else clock_map.to_board(frame[1].t)
                    if t_board <= self._t_last_mapped:
                        self.unmapped_frames += 1
                        continue
                    self._t_last_mapped = t_board
                    depth, color = frame
                    frame = (
                        dataclasses.replace(depth, t=t_board),
                        dataclasses.replace(color, t=t_board),
                    )
                self._on_frame(*frame)
        except BaseException as exc:  # reported by the owner (hapteleop drone), never lost
            self.error = exc
            self._stop.set()

    def _tilt_at(self, t: float, roll: float, pitch: float) -> tuple[float, float]:
        """The estimated roll and pitch [rad] of the last control step at or before ``t``
        [s]; ``roll``, ``pitch`` when the history has none."""
        for t_k, roll_k, pitch_k in reversed(self._tilt_history):
            if t_k <= t:
                return roll_k, pitch_k
        return roll, pitch

    def _on_frame(self, depth: DepthImage, color: ColorImage) -> None:
        if self._t - color.t > self.config.max_frame_age_s:
            self.stale_frames += 1
            return
        update = self.estimator.measure_rgbd(depth, color)  # the costly part, outside the lock
        with self._lock:
            if update is not None:  # applied now: when its computation ended
                self.estimator.apply_visual(update, max(self._t, update.t_frame))
            est = self.estimator.estimate(self._t)
            roll, pitch = self._tilt_at(color.t, est.roll, est.pitch)
            floor_depth = self.modes.height_m + self.vehicle.airframe.rest_height_m
            obstacle = self.avoidance.update(
                color.t, depth.depth_mm, roll, pitch, est.v, self._gyro_z, floor_depth
            )
            self._v_obs_H = np.asarray(obstacle.v_obs)
            self._frames.append(depth)
            self._frames.append(color)
            self._telemetry.append(obstacle)
