"""``hapteleop drone --fc mavlink:URL``: a :class:`~drone_link.link.server.VehicleBackend` that
flies a PX4 board over MAVLink 2 with the paper's split (docs/real_vehicle.md).

The companion computer (this backend) runs what the simulator runs: the onboard estimator on
the board's ``HIGHRES_IMU`` stream (requested at ``imu_rate_hz``) and the RGB-D camera,
obstacle avoidance, the flight-mode machine and the velocity tracker. Per control step
(``control_rate_hz`` of board time, driven by the IMU samples) it streams set-points
(:mod:`.setpoint_stream`: attitude and thrust in ``FcMode.ATTITUDE``, the default, or
v_des = v*_des + v_obs in ``FcMode.VELOCITY``). The parts, one module each:

* :mod:`.bridge_config`: :class:`FcMode`, :class:`BridgeConfig`;
* :mod:`.board_link`: the connection, the board's ids, its silence, the streams asked;
* :mod:`.setpoint_stream`: the set-points and the ``OFFBOARD`` request;
* :mod:`.board_reports`: refusals, status texts and the battery as the status's reasons;
* :mod:`.board_clock`: ``TIMESYNC`` and camera stamps mapped onto the board's clock;
* :mod:`.camera_feed`: the camera thread's reading, the camera's silence, the restamping;
* :mod:`.silence`: when the board or the camera counts as silent, and as back;
* :mod:`.tilt_history`: the tilt a late frame was taken at;
* :mod:`.baro_height`: the height above the floor from the board's barometer;
* :mod:`.board_truth`: fc-sim's truth and collisions, for evaluation only;
* this module: the backend, its two threads and the flight logic that joins the parts.

Modes: arm and the emergency stop (a forced disarm) are board commands; take-off streams
set-points and then asks for ``OFFBOARD``; landing descends under our control and disarms at
touch-down. The board leaving ``OFFBOARD`` or disarming by itself, and the board's silence
(no MAVLink message for ``board_timeout_s``: the board's own failsafe acts; set-points stop
with the IMU stream) are reasons of the status. The link watchdog's hold and landing act
through the same set-points.

``LOCAL_POSITION_NED`` never reaches the estimator or the controllers: nothing here flies on
a position the vehicle cannot measure itself. With ``BridgeConfig.ground_truth_from_board``
(fc-sim, whose ``LOCAL_POSITION_NED`` is the simulator's truth) it is asked at the IMU's rate
and republished as ``/drone/ground_truth`` for evaluation, with the board's ``ATTITUDE``; one
of the IMU sample a control step ran on (the same board time to the millisecond) is stamped
with that step's time, so the evaluation pairs it with the step's estimate. fc-sim's
critical ``Collision N`` status texts are then counted in ``DroneStatus.collisions``.

Clocks: the board's samples and set-points are on the board's clock. ``TIMESYNC`` requests go
to the board at ``timesync_rate_hz``; the board's own requests are answered. A camera on the
companion's clock (every real source; ``camera_on_board_clock`` False) has its frame stamps
mapped onto the board's clock before the estimator sees them (:mod:`.board_clock`). fc-sim's
camera (``sim:``) stamps board time itself.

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
from typing import Any

import numpy as np

from drone_link.camera.source import CameraSource
from drone_link.control.board_mode import BoardMode
from drone_link.control.flight_modes import FlightEvent, FlightModeMachine, MotorMode
from drone_link.control.obstacle_avoidance import AvoidanceParams, ObstacleAvoidance
from drone_link.control.velocity_tracker import VelocityTracker
from drone_link.estimation.onboard import OnboardEstimator
from drone_link.link.outbox import drain
from drone_link.mavlink.baro_height import BaroHeight
from drone_link.mavlink.board_clock import BoardClock
from drone_link.mavlink.board_link import BoardLink
from drone_link.mavlink.board_reports import BoardReports
from drone_link.mavlink.board_truth import BoardTruth
from drone_link.mavlink.bridge_config import BridgeConfig, FcMode
from drone_link.mavlink.camera_feed import CameraFeed
from drone_link.mavlink.connection import FORCE_DISARM, mavlink
from drone_link.mavlink.imu_stats import ImuStats
from drone_link.mavlink.setpoint_stream import SetpointStream
from drone_link.mavlink.tilt_history import TiltHistory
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
        self._lock = threading.Lock()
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
        streams_hz = {
            mavlink.MAVLINK_MSG_ID_HIGHRES_IMU: c.imu_rate_hz,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: c.attitude_rate_hz,
        }
        if c.ground_truth_from_board:
            streams_hz[mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED] = c.imu_rate_hz
        self.link = BoardLink(connection, clock(), c.board_timeout_s, streams_hz)
        """The board's connection, ids and silence, and the streams asked of it."""
        self.setpoints = SetpointStream(
            self.link, vehicle.airframe.thrust_max_N, c.offboard_after_s, c.retry_s
        )
        self.reports = BoardReports(clock, c.system, c.component)
        """The reasons of the status (the board's refusals and texts, the bridge's own)."""
        self.board_clock = BoardClock()
        """The board's clock from ``TIMESYNC``; camera frames mapped onto it."""
        self.imu_stats = ImuStats()
        self.stale_frames = 0
        """Camera frames skipped as older than ``max_frame_age_s``."""
        self._camera_feed: CameraFeed | None = None
        if camera is not None:
            self._camera_feed = CameraFeed(
                camera,
                camera_name,
                timeout_s=c.camera_timeout_s,
                board_clock=None if camera_on_board_clock else self.board_clock,
                lock=self._lock,
                report=self.reports.autonomous,
                on_frame=self._on_frame,
                clock=clock,
            )
        self.error: BaseException | None = None
        """The exception that stopped a backend thread, if any."""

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
        self._height = BaroHeight()
        self._attitude = (0.0, 0.0, 0.0)
        """The board's roll, pitch, yaw [rad] (``ATTITUDE``)."""
        self._attitude_heard = False
        self._gyro_z = 0.0
        self._tilts = TiltHistory()
        # board state from its heartbeat
        self.board_armed = False
        self.board_mode: BoardMode | None = None
        self._t_truth = -math.inf
        """Board time [s] of the newest ``LOCAL_POSITION_NED``."""
        self.truth = BoardTruth()
        """fc-sim's truth and collisions (``ground_truth_from_board``; evaluation only)."""
        self._t_last_request = -math.inf
        self._pending_arm = False
        self._t_arm_sent = -math.inf

    @property
    def clock_sync(self) -> ClockSync:
        """The board's clock from ``TIMESYNC`` (companion ``clock`` → board time)."""
        return self.board_clock.sync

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
                    self.setpoints.take_off(self._t)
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
    def status(self) -> DroneStatus:
        """The status now (mode machine's, with the bridge's own reasons)."""
        t = self._now_t()
        status = self.modes.status(t, self.estimator.health(t))
        return self.reports.status(status, self.truth.collisions)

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
                    reason = self.link.silence_change(now)
                    if reason is not None:
                        self.reports.autonomous(reason)
                    if now >= next_heartbeat:
                        next_heartbeat = now + 1.0
                        self.link.send_heartbeat()
                    if self.link.heard and now - self._t_last_request >= self.config.retry_s:
                        self._t_last_request = now
                        self._repeat_requests(now)
                    if self.config.timesync_rate_hz > 0.0 and now >= next_timesync:
                        next_timesync = now + 1.0 / self.config.timesync_rate_hz
                        ts1_ns = round(self._clock() * 1e9)
                        self.board_clock.requested(ts1_ns)
                        self.link.send_timesync(0, ts1_ns)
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
        if not self.link.from_board(msg):
            return
        kind = msg.get_type()
        with self._lock:
            self.link.heard_at(now)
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
                self.reports.on_sys_status(msg)
            elif kind == "TIMESYNC":
                self._on_timesync(msg, now)

    def _on_heartbeat(self, msg: Any) -> None:
        board = self.link.on_heartbeat(msg)
        if board is None:
            return
        armed, mode = board
        powered = self.modes.mode in (FlightMode.TAKING_OFF, FlightMode.FLYING, FlightMode.LANDING)
        text = self.reports.recent_text()
        if self.board_armed and not armed and self.modes.mode is not FlightMode.LANDED:
            if self.modes.mode is FlightMode.ARMED:
                self.modes.handle(FlightEvent.DISARM, f"board disarmed{text}")
            elif self.modes.mode is not FlightMode.EMERGENCY:
                self.modes.handle(FlightEvent.EMERGENCY_STOP, f"board disarmed by itself{text}")
        if (
            self.board_mode is BoardMode.OFFBOARD
            and mode is not BoardMode.OFFBOARD
            and powered
            and armed
        ):
            self.reports.autonomous(f"board left offboard for {mode}{text}")
        if mode is BoardMode.OFFBOARD and self.board_mode is not BoardMode.OFFBOARD:
            self.setpoints.in_offboard()
            self.tracker.reset()
        self.board_armed, self.board_mode = armed, mode

    def _on_ack(self, msg: Any) -> None:
        if not self.reports.addressed_to_us(msg):
            return  # another client's (a router such as MAVProxy forwards every ack)
        if msg.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            return  # settled by the rate the stream arrives at (_repeat_requests)
        if msg.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM and self._pending_arm:
            self._pending_arm = False
            if msg.result == mavlink.MAV_RESULT_ACCEPTED:
                self.modes.handle(FlightEvent.ARM)
        self.reports.on_ack(msg)

    def _on_statustext(self, msg: Any) -> None:
        text, critical = self.reports.on_statustext(msg)
        self.modes.detail = f"board: {text}"
        if critical and self.config.ground_truth_from_board:
            self.truth.on_critical_text(text)

    def _on_timesync(self, msg: Any, now: float) -> None:
        if msg.tc1 == 0:  # the board asks for our time
            self.link.send_timesync(round(self._clock() * 1e9), msg.ts1)
        else:  # an answer, to one of ours or not
            self.board_clock.on_answer(msg.ts1, msg.tc1, now)

    def _on_imu(self, msg: Any, now: float) -> None:
        t = msg.time_usec * 1e-6
        if t <= self._t and self.imu_stats.samples:
            return
        self.imu_stats.add(t, now)
        self._t, self._t_wall_of_t = t, now
        gyro = (float(msg.xgyro), float(msg.ygyro), float(msg.zgyro))
        accel = (float(msg.xacc), float(msg.yacc), float(msg.zacc))
        self._gyro_z = gyro[2]
        self._height.pressure_alt_m = float(msg.pressure_alt)
        imu = Imu(t=t, gyro=gyro, accel=accel)
        self.estimator.on_imu(imu)
        if t >= self._next_control_t:
            dt = 1.0 / self.config.control_rate_hz
            self._next_control_t = max(self._next_control_t + dt, t)
            self._control(t, dt, imu)

    def _on_local_position(self, msg: Any) -> None:
        t = msg.time_boot_ms * 1e-3
        if 0.0 < t - self._t_truth <= 1.5 / self.config.imu_rate_hz:
            self.link.stream_arrived(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
        self._t_truth = t
        self._telemetry.append(self.truth.ground_truth(msg, self._attitude))

    def _control(self, t: float, dt: float, imu: Imu) -> None:
        if self.modes.mode in (FlightMode.LANDED, FlightMode.ARMED):
            self._height.on_ground()
        cmd = self._command
        landing = self.modes.mode is FlightMode.LANDING
        out = self.modes.update(dt, self._height.height_m(), cmd.v_des, cmd.yaw_rate)
        if out.mode in (FlightMode.LANDED, FlightMode.ARMED) or self.modes.touching_down:
            self.estimator.at_rest(t)
        if out.reset_tracker:
            self.tracker.reset()
        if landing and out.mode is FlightMode.LANDED:  # touch-down: motors off
            self._send_command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
        est = self.estimator.estimate(t)
        if out.motors is MotorMode.CONTROL:
            v_des = np.asarray(out.v_des_H)
            if out.mode is FlightMode.FLYING:
                v_des = v_des + self._v_obs_H
            if self.config.fc_mode is FcMode.ATTITUDE:
                v_H = np.asarray(self.estimator.velocity_for_control(t))
                sp = self.tracker.update(v_des, v_H, out.yaw_rate, dt)
                self.setpoints.attitude(
                    t,
                    dt,
                    sp.roll,
                    sp.pitch,
                    sp.yaw_rate,
                    sp.thrust_N,
                    yaw_board=self._attitude[2],
                    offboard=self.board_mode is BoardMode.OFFBOARD,
                )
            else:
                roll, pitch = self.estimator.roll, self.estimator.pitch
                self.setpoints.velocity(t, v_des, out.yaw_rate, est.v, roll, pitch)
            self.setpoints.ask_offboard(t, self.board_mode)
        self._tilts.add(t, est.roll, est.pitch)
        self.truth.on_control_step(t)
        self._telemetry.append(est)
        self._telemetry.append(imu)
        self._telemetry.append(YawRate(t=t, commanded=out.yaw_rate, measured=imu.gyro[2]))

    def _repeat_requests(self, now: float) -> None:
        """Ask for the streams until they arrive at (nearly) the rate asked; repeat an arm
        request the board has not answered for ``retry_s`` (UDP may lose it)."""
        if self._pending_arm and now - self._t_arm_sent >= self.config.retry_s:
            self._t_arm_sent = now
            self._send_command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
        if self.imu_stats.rate_hz >= 0.9 * self.config.imu_rate_hz:
            self.link.stream_arrived(mavlink.MAVLINK_MSG_ID_HIGHRES_IMU)
        if self._attitude_heard:
            self.link.stream_arrived(mavlink.MAVLINK_MSG_ID_ATTITUDE)
        self.link.request_streams()

    def _send_command(self, command: int, *params: float) -> None:
        self.link.send_command(command, *params)

    # --- camera thread -------------------------------------------------------------------
    def _camera_loop(self) -> None:
        assert self._camera_feed is not None
        try:
            self._camera_feed.run(self._stop)
        except BaseException as exc:  # reported by the owner (hapteleop drone), never lost
            self.error = exc
            self._stop.set()

    def _on_frame(self, depth: DepthImage, color: ColorImage) -> None:
        if self._t - color.t > self.config.max_frame_age_s:
            self.stale_frames += 1
            return
        update = self.estimator.measure_rgbd(depth, color)  # the costly part, outside the lock
        with self._lock:
            if update is not None:  # applied now: when its computation ended
                self.estimator.apply_visual(update, max(self._t, update.t_frame))
            est = self.estimator.estimate(self._t)
            roll, pitch = self._tilts.at(color.t, est.roll, est.pitch)
            floor_depth = self.modes.height_m + self.vehicle.airframe.rest_height_m
            obstacle = self.avoidance.update(
                color.t, depth.depth_mm, roll, pitch, est.v, self._gyro_z, floor_depth
            )
            self._v_obs_H = np.asarray(obstacle.v_obs)
            self._frames.append(depth)
            self._frames.append(color)
            self._telemetry.append(obstacle)
