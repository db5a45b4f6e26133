"""The simulated drone: physics, sensors, onboard estimator and controllers at their own rates
in simulated time (paper §3, Fig. 2 and 4).

Per physics step (``physics_rate_hz``, default 1 kHz): the low-level attitude controller drives
the rotors, the dynamics advance, the IMU is sampled and fed to the onboard estimator; this
loop is compiled (:mod:`drone_link.sim.physics_loop`) and runs in blocks up to the next event
of the slower loops below.
Per control step (``control_rate_hz``): the flight-mode machine and the velocity tracker run on
``v_des = v*_des + v_obs`` and the velocity source (the onboard estimate, or the true velocity
under ``VelocitySource.ORACLE``). Per camera frame (``CameraConfig.rate_hz``): the RGB-D camera
renders, the estimator runs the visual odometry and obstacle avoidance runs on the depth image,
ignoring the floor at the depth the barometric height puts it (the vehicle's own sensors).
Ground truth leaves this module only as ``GroundTruth`` telemetry; the estimator and the
avoidance see sensor messages only.

Outputs go to a sink callback, one call per message, in time order: small messages
(:mod:`drone_link.messages`) and the camera frames (``DepthImage``, ``ColorImage``). The
vehicle's description (``CameraInfo``, ``VehicleInfo``, :mod:`drone_link.vehicle.info`) goes
out with the first telemetry and then once per second.
The delays of the real loop (:mod:`drone_link.sim.latency`, ``SimConfig.latency``; on by
default): a frame's visual velocity reaches the estimate, and its ``v_obs`` the tracker, when
they would have reached the computer and been computed; set-points reach the attitude
controller after the serial link, the IMU samples the estimator (its complementary filter, gyro
low-pass and fusion; the attitude controller has the board's own at once) after the other
serial link; operator commands arrive after the station link. Each is
applied at a physics step, in simulated time.
With the tracker's lead (``EstimatorConfig.tracker_lead``, the ``paper-lead`` pipeline) the
tracker brings the visual estimate to the present with its own recent commands
(:mod:`drone_link.control.velocity_tracker`, their lag from the vehicle's attitude gains and the
set-point link); that velocity is the one ``/drone/estimate`` carries in flight and the
avoidance dead-reckons its memory with.
Contacts with walls, ceiling or boxes (the body sphere of ``VehicleParams.body_radius_m``)
are checked every physics step and counted by the flight-mode machine as collisions.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

import cv2
import numpy as np

from drone_link.control.attitude_controller import AttitudeController, AttitudeSetpoint
from drone_link.control.flight_modes import (
    FlightEvent,
    FlightModeConfig,
    FlightModeMachine,
    MotorMode,
)
from drone_link.control.obstacle_avoidance import AvoidanceParams, ObstacleAvoidance
from drone_link.control.velocity_tracker import VelocityTracker, response_lag_s
from drone_link.estimation.estimator_config import EstimatorConfig
from drone_link.estimation.onboard import OnboardEstimator, VisualVelocity
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    Imu,
    Obstacle,
    Vec3,
    YawRate,
)
from drone_link.sim.arena import Arena, load_arena
from drone_link.sim.barometer import Barometer
from drone_link.sim.camera import CameraConfig, DepthNoise, RgbdCamera
from drone_link.sim.dynamics import STATE_SIZE, VehicleState
from drone_link.sim.imu import ImuModel
from drone_link.sim.latency import DelayLine, LatencyParams, OdometryTiming, steps_of
from drone_link.sim.physics_loop import (
    MOTORS_CONTROL,
    MOTORS_IDLE,
    MOTORS_OFF,
    arena_arrays,
    clearance,
    run_steps,
)
from drone_link.vehicle.camera_model import CameraModel
from drone_link.vehicle.description import VehicleDescription, default_vehicle
from drone_link.vehicle.info import DESCRIBE_PERIOD_S, camera_info, vehicle_info

Sink = Callable[[object], None]
"""Receives every output message of the simulated drone."""


class VelocitySource(StrEnum):
    """What the velocity tracker flies on: the onboard estimate (default) or the truth."""

    ESTIMATE = "estimate"
    ORACLE = "oracle"


@dataclass(frozen=True)
class SimConfig:
    """The vehicle (airframe, gains, camera and mount: its description file; the paper's
    MK-Quadro with the Xtion at 320×240 by default), rates [Hz], the arena file or name, and
    the parameters of the flight modes, the avoidance and the estimator.

    ``camera_size``: the simulated camera's image size [px] when it should differ from the
    vehicle's (the same optics, intrinsics scaled); ``depth_noise``: the simulated sensor's
    noise model (its range is the vehicle camera's); ``avoidance``: None takes the defaults
    with the vehicle's body radius; ``latency``: the delays of the real loop
    (:meth:`LatencyParams.none` for none)."""

    arena: str = "paper"
    vehicle: VehicleDescription = field(default_factory=default_vehicle)
    camera_size: tuple[int, int] | None = None
    depth_noise: DepthNoise = field(default_factory=DepthNoise)
    physics_rate_hz: float = 1000.0
    control_rate_hz: float = 100.0
    telemetry_rate_hz: float = 100.0
    velocity_source: VelocitySource = VelocitySource.ESTIMATE
    avoidance_enabled: bool = True
    avoidance: AvoidanceParams | None = None
    modes: FlightModeConfig = field(default_factory=FlightModeConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    latency: LatencyParams = field(default_factory=LatencyParams.default)

    @property
    def camera_model(self) -> CameraModel:
        """The camera as the drone describes it (``camera_size`` applied)."""
        model = self.vehicle.camera
        return model if self.camera_size is None else model.resized(*self.camera_size)

    @property
    def camera(self) -> CameraConfig:
        """The simulated camera: the vehicle's model and mount, ``depth_noise``."""
        return CameraConfig.of_model(self.camera_model, self.vehicle.mount, self.depth_noise)

    @property
    def avoidance_params(self) -> AvoidanceParams:
        """``avoidance``, or the defaults with the vehicle's body radius."""
        if self.avoidance is not None:
            return self.avoidance
        return AvoidanceParams(body_radius_m=self.vehicle.airframe.body_radius_m)


def lateral_clearance(arena: Arena, p_W: np.ndarray) -> float:
    """Distance [m] from ``p_W`` to the nearest wall, the ceiling or a box (the floor, where the
    vehicle stands and lands, is excluded); negative inside an obstacle."""
    p = np.asarray(p_W, dtype=float)
    return float(clearance(*arena_arrays(arena), p[0], p[1], p[2]))


class SimulatedDrone:
    """The drone side in simulation. Drive it with :meth:`set_command`, :meth:`request` and
    :meth:`advance_to`; it reports through the sink given to :meth:`advance_to`."""

    def __init__(
        self,
        config: SimConfig,
        rng: np.random.Generator,
        start_xy_W: tuple[float, float] = (0.0, 0.0),
        start_yaw: float = 0.0,
        arena: Arena | None = None,
        perf_clock: Callable[[], float] | None = None,
    ) -> None:
        """``perf_clock`` (e.g. :func:`time.perf_counter`) times the estimator's frame
        processing into :attr:`estimator_time_s`; ``None`` leaves it unmeasured (then the
        latency's odometry timing must be ``BUDGET``: ValueError otherwise).

        Sets OpenCV to one thread for the process: the simulator is one loop, and OpenCV's
        thread pool on small images cost ≈ 10 % more CPU (half of it system time) without
        making a flight faster (docs/simulator.md, Speed)."""
        latency = config.latency
        if latency.odometry_timing is OdometryTiming.MEASURED and perf_clock is None:
            raise ValueError("measured odometry timing needs a perf_clock")
        cv2.setNumThreads(1)
        self.config = config
        self.rng = rng
        self.arena = arena or load_arena(config.arena)
        p = config.vehicle.airframe
        self.params = p
        self.state = VehicleState.standing(p, start_xy_W[0], start_xy_W[1], start_yaw)
        self.t = 0.0
        self.dt = 1.0 / config.physics_rate_hz
        self._control_every = max(1, round(config.physics_rate_hz / config.control_rate_hz))
        self._telemetry_every = max(1, round(config.physics_rate_hz / config.telemetry_rate_hz))
        self._camera_every = max(1, round(config.physics_rate_hz / config.camera.rate_hz))
        self._baro_every = max(1, round(config.physics_rate_hz / 50.0))
        self._camera_steps = steps_of(latency.camera_s, self.dt)
        self._setpoint_steps = steps_of(latency.setpoint_s, self.dt)
        self._station_steps = steps_of(latency.station_s, self.dt)
        self._setpoint_every = max(
            1, round(latency.setpoint_period_s / (self._control_every * self.dt))
        )
        self._control_ticks = 0
        self._visual: DelayLine[VisualVelocity] = DelayLine()
        self._v_obs: DelayLine[Vec3] = DelayLine()
        self._setpoints: DelayLine[AttitudeSetpoint] = DelayLine()
        self._commands: DelayLine[Command] = DelayLine()
        self._lines: tuple[DelayLine, ...] = (
            self._commands,
            self._setpoints,
            self._visual,
            self._v_obs,
        )
        self._odometry_free_n = 0
        """Physics step at which the odometry has finished its last frame."""
        self.frames_dropped = 0
        """Frames the odometry skipped: still busy when the next frame arrived."""
        self._n = 0
        self.imu = ImuModel(rng)
        self.barometer = Barometer.at_start(self.state)
        self.camera = RgbdCamera(config.camera, self.arena)
        estimator = dataclasses.replace(
            config.estimator,
            depth_scale_m=config.camera_model.depth_scale_m,
            imu_link_delay_s=latency.imu_s,
            imu_link_period_s=latency.imu_period_s,
        )
        self.estimator = OnboardEstimator(
            estimator, self.camera.intrinsics, self.camera.R_CQ, self.camera.p_QC_Q
        )
        self.avoidance = ObstacleAvoidance(
            self.camera.intrinsics, self.camera.R_CQ, self.camera.p_QC_Q, config.avoidance_params
        )
        self.modes = FlightModeMachine(config.modes)
        latency = config.latency
        lag = response_lag_s(
            config.vehicle.attitude,
            p.motor_time_constant_s,
            0.5 * latency.setpoint_period_s + latency.setpoint_s,
        )
        self.tracker = VelocityTracker(p, config.vehicle.tracker, lag)
        self.attitude = AttitudeController(p, config.vehicle.attitude)
        self.command = Command(t=0.0)
        self.v_obs_H: Vec3 = (0.0, 0.0, 0.0)
        self.v_led_H: Vec3 | None = None
        """With the tracker's lead (``EstimatorConfig.tracker_lead``), in flight: the estimate
        brought to the present, which the tracker flies on, the avoidance dead-reckons with and
        ``/drone/estimate`` carries (module docstring); else None."""
        self.setpoint: AttitudeSetpoint | None = None
        self.motors = MotorMode.OFF
        self.rotor_cmd = self.attitude.off()
        """Latest rotor-speed command [rad/s] (4,), written by the physics loop."""
        self.height_m = 0.0
        self.min_clearance_m = math.inf
        self._in_contact = False
        self._contact_latched = False
        self._perf_clock = perf_clock
        self.estimator_time_s = 0.0
        """Time spent in the estimator's camera-frame processing [s] (with ``perf_clock``)."""
        self.frames = 0
        """Camera frames rendered."""
        self._yaw_rate_cmd = 0.0
        self._next_describe_t = 0.0
        self._vehicle_info = vehicle_info(
            0.0, config.vehicle, backend="sim", estimator=config.estimator.kind.value
        )
        self._camera_info = camera_info(0.0, config.camera_model, config.vehicle.mount)
        self._x = np.array(self.state.x)
        self._a_W = np.zeros(3)
        self._work = np.empty((7, STATE_SIZE))
        self._setpoint = np.zeros(4)
        self._imu = np.zeros(6)
        self._arena_arrays = arena_arrays(self.arena)
        self._event_every = (
            self._control_every,
            self._telemetry_every,
            self._camera_every,
            self._baro_every,
        )

    def set_command(self, command: Command) -> None:
        """The operator's latest command (v*_des in H [m/s], yaw rate [rad/s]); it takes
        effect after the station link's delay."""
        if self._station_steps == 0:
            self.command = command
        else:
            self._commands.push(self._n + self._station_steps, command)

    def request(self, event: FlightEvent, reason: str | None = None) -> bool:
        """A flight-mode request (autonomous with a ``reason``, see
        :meth:`FlightModeMachine.handle`); False (with why in the status detail) when refused."""
        return self.modes.handle(event, reason)

    def advance_to(self, t_end: float, sink: Sink) -> None:
        """Run every physics step up to simulated time ``t_end`` [s]."""
        dt = self.dt
        while self.t + 0.5 * dt < t_end:
            n = self._n
            if n % self._control_every == 0:
                self._control(sink)
            k = min(every - n % every for every in self._event_every)
            for line in self._lines:
                due = line.next_due()
                if due is not None and due > n:
                    k = min(k, due - n)
            while k > 1 and (n + k - 1) * dt + 0.5 * dt >= t_end:
                k -= 1
            self._physics(n, k)
            self._n = n = n + k
            self.t = n * dt
            self._release(n)
            if n % self._baro_every == 0:
                self.height_m = self.barometer.sample(self._baro_every * dt, self.state, self.rng)
            if n % self._camera_every == 0:
                self._camera(sink)
            if n % self._telemetry_every == 0:
                self._telemetry(sink)

    def _release(self, n: int) -> None:
        """Apply what has arrived by physics step ``n`` (the delay lines)."""
        for command in self._commands.pop_due(n):
            self.command = command
        for sp in self._setpoints.pop_due(n):
            self._apply_setpoint(sp)
        for update in self._visual.pop_due(n):
            self.estimator.apply_visual(update, self.t)
        for v_obs in self._v_obs.pop_due(n):
            self.v_obs_H = v_obs

    def _apply_setpoint(self, sp: AttitudeSetpoint) -> None:
        self.setpoint = sp
        self._setpoint[:] = (sp.thrust_N, sp.roll, sp.pitch, sp.yaw_rate)

    def _physics(self, n: int, k: int) -> None:
        """Physics steps ``n + 1 … n + k`` (:func:`~drone_link.sim.physics_loop.run_steps`)."""
        if self.motors is MotorMode.CONTROL and self.setpoint is not None:
            motors = MOTORS_CONTROL
        elif self.motors is not MotorMode.OFF:  # idle, or the first set-point on its way
            motors = MOTORS_IDLE
        else:
            motors = MOTORS_OFF
        min_clear, touched, touching = run_steps(
            n,
            k,
            self.dt,
            self._x,
            self._a_W,
            self._work,
            motors,
            self._setpoint,
            self.params.rotor_speed_idle,
            self.rotor_cmd,
            self.attitude.constants,
            self.params.kernel_constants,
            self.imu.bias,
            self.imu.constants,
            self.rng.standard_normal((k, 12)),
            self._imu,
            *self._arena_arrays,
            self.params.body_radius_m,
            *self.estimator.imu_arrays,
        )
        self.state = VehicleState(self._x.copy(), self._a_W.copy())
        self.min_clearance_m = min(self.min_clearance_m, min_clear)
        self._in_contact = touching
        self._contact_latched |= touched

    def _control(self, sink: Sink) -> None:
        dt = self._control_every * self.dt
        out = self.modes.update(
            dt, self.height_m, self.command.v_des, self.command.yaw_rate, self._contact_latched
        )
        self._contact_latched = self._in_contact
        self.motors = out.motors
        self._yaw_rate_cmd = out.yaw_rate
        if out.mode in (FlightMode.LANDED, FlightMode.ARMED) or self.modes.touching_down:
            self.estimator.at_rest(self.t)
        if out.reset_tracker:
            self.tracker.reset()
        self.v_led_H = None
        if out.motors is not MotorMode.CONTROL:
            self.setpoint = None
            self._setpoints.clear()
            return
        lead = self.config.estimator.tracker_lead
        lead_s = 0.0
        if self.config.velocity_source is VelocitySource.ORACLE:
            v_H = self.state.v_H
        else:
            v_H = np.asarray(self.estimator.velocity_for_control(self.t))
            if lead:
                lead_s = self.estimator.velocity_age_s(self.t)
        v_des = np.asarray(out.v_des_H)
        if self.config.avoidance_enabled and out.mode is FlightMode.FLYING:
            v_des = v_des + np.asarray(self.v_obs_H)
        sp = self.tracker.update(v_des, v_H, out.yaw_rate, dt, lead_s)
        if lead and self.config.velocity_source is VelocitySource.ESTIMATE:
            vx, vy, vz = self.tracker.v_flown_H.tolist()
            self.v_led_H = (vx, vy, vz)
        self._control_ticks += 1
        if self._control_ticks % self._setpoint_every != 0:
            return
        if self._setpoint_steps == 0:
            self._apply_setpoint(sp)
        else:
            self._setpoints.push(self._n + self._setpoint_steps, sp)

    def _camera(self, sink: Sink) -> None:
        frame = self.camera.capture(self.t, self.state.R_QW, self.state.p_W, self.rng)
        self.frames += 1
        n = self._n
        self._odometry(n, frame.depth, frame.color)
        est = self.estimator.estimate(self.t)
        gyro_z = float(self._imu[2])
        floor_depth = self.modes.height_m + self.params.rest_height_m
        v_H = est.v if self.v_led_H is None else self.v_led_H
        obstacle: Obstacle = self.avoidance.update(
            self.t, frame.depth.depth_mm, est.roll, est.pitch, v_H, gyro_z, floor_depth
        )
        if self._camera_steps == 0:
            self.v_obs_H = obstacle.v_obs
        else:
            self._v_obs.push(n + self._camera_steps, obstacle.v_obs)
        sink(frame.depth)
        sink(frame.color)
        sink(obstacle)

    def _odometry(self, n: int, depth: DepthImage, color: ColorImage) -> None:
        """The frame captured at step ``n`` through the odometry, its result due when the
        computer would have it (module docstring of :mod:`drone_link.sim.latency`)."""
        arrival = n + self._camera_steps
        if self._odometry_free_n > arrival + self._camera_every:
            self.frames_dropped += 1  # a newer frame arrives before this one's turn
            return
        if self._perf_clock is None:
            update = self.estimator.measure_rgbd(depth, color)
            took_s = 0.0
        else:
            t0 = self._perf_clock()
            update = self.estimator.measure_rgbd(depth, color)
            took_s = self._perf_clock() - t0
            self.estimator_time_s += took_s
        latency = self.config.latency
        measured = latency.odometry_timing is OdometryTiming.MEASURED
        compute_s = took_s if measured else latency.odometry_budget_s
        done = max(arrival, self._odometry_free_n) + steps_of(compute_s, self.dt)
        self._odometry_free_n = done
        if update is None:
            return
        if done <= n:
            self.estimator.apply_visual(update, self.t)
        else:
            self._visual.push(done, update)

    def _telemetry(self, sink: Sink) -> None:
        t = self.t
        if t >= self._next_describe_t:
            self._next_describe_t = t + DESCRIBE_PERIOD_S
            sink(dataclasses.replace(self._camera_info, t=t))
            sink(dataclasses.replace(self._vehicle_info, t=t))
        g = self._imu.tolist()
        imu = Imu(t=t, gyro=(g[0], g[1], g[2]), accel=(g[3], g[4], g[5]))
        est: Estimate = self.estimator.estimate(t)
        if self.v_led_H is not None:
            est = dataclasses.replace(est, v=self.v_led_H)
        sink(est)
        sink(self.state.ground_truth(t))
        sink(imu)
        sink(YawRate(t=t, commanded=self._yaw_rate_cmd, measured=imu.gyro[2]))
        status: DroneStatus = self.modes.status(t, est.health)
        sink(status)
