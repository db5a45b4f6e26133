"""The simulated drone: physics, sensors, onboard estimator and controllers at their own rates
in simulated time (paper §3, Fig. 2 and 4).

Per physics step (``physics_rate_hz``, default 1 kHz): the low-level attitude controller drives
the rotors, the dynamics advance, the IMU is sampled and fed to the onboard estimator.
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
Contacts with walls, ceiling or boxes (the body sphere of ``VehicleParams.body_radius_m``)
are checked every physics step and counted by the flight-mode machine as collisions.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from drone_link.control.attitude_controller import AttitudeController, AttitudeSetpoint
from drone_link.control.flight_modes import (
    FlightEvent,
    FlightModeConfig,
    FlightModeMachine,
    MotorMode,
)
from drone_link.control.obstacle_avoidance import AvoidanceParams, ObstacleAvoidance
from drone_link.control.velocity_tracker import VelocityTracker
from drone_link.estimation.onboard import EstimatorConfig, OnboardEstimator
from drone_link.messages import (
    Command,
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
from drone_link.sim.dynamics import VehicleState, step
from drone_link.sim.imu import ImuModel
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
    with the vehicle's body radius."""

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
    lo, hi = np.asarray(arena.room.min_m), np.asarray(arena.room.max_m)
    d = float(min(p_W[0] - lo[0], hi[0] - p_W[0], p_W[1] - lo[1], hi[1] - p_W[1], hi[2] - p_W[2]))
    for box in arena.boxes:
        q = np.abs(p_W - np.asarray(box.center_m)) - 0.5 * np.asarray(box.size_m)
        d = min(d, float(np.linalg.norm(np.maximum(q, 0.0)) + min(q.max(), 0.0)))
    return d


def push_out(arena: Arena, state: VehicleState, radius_m: float) -> VehicleState:
    """The vehicle's body sphere (``radius_m``) moved out of a wall, the ceiling or a box along
    the surface normal, with the velocity into the surface removed: contact, no pass-through."""
    p = np.array(state.p_W, dtype=float)
    h = 1e-4
    normal = np.array(
        [
            lateral_clearance(arena, p + h * e) - lateral_clearance(arena, p - h * e)
            for e in np.eye(3)
        ]
    )
    norm = float(np.linalg.norm(normal))
    if norm == 0.0:
        return state
    normal /= norm
    x = np.array(state.x)
    x[0:3] = p + (radius_m - lateral_clearance(arena, p)) * normal
    v = x[3:6]
    inward = float(v @ normal)
    if inward < 0.0:
        x[3:6] = v - inward * normal
    return VehicleState.from_vector(x, state.a_W)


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
        processing into :attr:`estimator_time_s`; ``None`` leaves it unmeasured."""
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
        self._n = 0
        self.imu = ImuModel(rng)
        self.barometer = Barometer.at_start(self.state)
        self.camera = RgbdCamera(config.camera, self.arena)
        estimator = dataclasses.replace(
            config.estimator, depth_scale_m=config.camera_model.depth_scale_m
        )
        self.estimator = OnboardEstimator(
            estimator, self.camera.intrinsics, self.camera.R_CQ, self.camera.p_QC_Q
        )
        self.avoidance = ObstacleAvoidance(
            self.camera.intrinsics, self.camera.R_CQ, self.camera.p_QC_Q, config.avoidance_params
        )
        self.modes = FlightModeMachine(config.modes)
        self.tracker = VelocityTracker(p, config.vehicle.tracker)
        self.attitude = AttitudeController(p, config.vehicle.attitude)
        self.command = Command(t=0.0)
        self.v_obs_H: Vec3 = (0.0, 0.0, 0.0)
        self.setpoint: AttitudeSetpoint | None = None
        self.motors = MotorMode.OFF
        self.rotor_cmd = self.attitude.off()
        self.height_m = 0.0
        self.min_clearance_m = math.inf
        self._in_contact = False
        self._contact_latched = False
        self._last_imu: Imu | None = None
        self._perf_clock = perf_clock
        self.estimator_time_s = 0.0
        """Time spent in the estimator's camera-frame processing [s] (with ``perf_clock``)."""
        self.frames = 0
        """Camera frames rendered."""
        self._yaw_rate_cmd = 0.0
        self._next_describe_t = 0.0
        estimator_kind = "fused" if config.estimator.fusion is not None else "paper"
        self._vehicle_info = vehicle_info(
            0.0, config.vehicle, backend="sim", estimator=estimator_kind
        )
        self._camera_info = camera_info(0.0, config.camera_model, config.vehicle.mount)

    def set_command(self, command: Command) -> None:
        """The operator's latest command (v*_des in H [m/s], yaw rate [rad/s])."""
        self.command = command

    def request(self, event: FlightEvent, reason: str | None = None) -> bool:
        """A flight-mode request (autonomous with a ``reason``, see
        :meth:`FlightModeMachine.handle`); False (with why in the status detail) when refused."""
        return self.modes.handle(event, reason)

    def advance_to(self, t_end: float, sink: Sink) -> None:
        """Run every physics step up to simulated time ``t_end`` [s]."""
        while self.t + 0.5 * self.dt < t_end:
            self._step(sink)

    def _step(self, sink: Sink) -> None:
        n = self._n
        if n % self._control_every == 0:
            self._control(sink)
        if self.motors is MotorMode.CONTROL and self.setpoint is not None:
            est = self.estimator
            self.rotor_cmd = self.attitude.update(
                self.setpoint, est.roll, est.pitch, np.asarray(est.omega_raw_Q)
            )
        elif self.motors is MotorMode.IDLE:
            self.rotor_cmd = self.attitude.idle()
        else:
            self.rotor_cmd = self.attitude.off()
        self.state = step(self.state, self.rotor_cmd, self.dt, self.params)
        self._n = n = n + 1
        self.t = n * self.dt
        imu = self.imu.sample(self.t, self.dt, self.state, self.rng, self.params.gravity)
        self._last_imu = imu
        self.estimator.on_imu(imu)
        if n % self._baro_every == 0:
            self.height_m = self.barometer.sample(self._baro_every * self.dt, self.state, self.rng)
        self._check_contact()
        if n % self._camera_every == 0:
            self._camera(sink)
        if n % self._telemetry_every == 0:
            self._telemetry(sink, imu)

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
        if out.motors is not MotorMode.CONTROL:
            self.setpoint = None
            return
        if self.config.velocity_source is VelocitySource.ORACLE:
            v_H = self.state.v_H
        else:
            v_H = np.asarray(self.estimator.velocity_for_control(self.t))
        v_des = np.asarray(out.v_des_H)
        if self.config.avoidance_enabled and out.mode is FlightMode.FLYING:
            v_des = v_des + np.asarray(self.v_obs_H)
        self.setpoint = self.tracker.update(v_des, v_H, out.yaw_rate, dt)

    def _camera(self, sink: Sink) -> None:
        frame = self.camera.capture(self.t, self.state.R_QW, self.state.p_W, self.rng)
        self.frames += 1
        if self._perf_clock is None:
            self.estimator.on_rgbd(frame.depth, frame.color)
        else:
            t0 = self._perf_clock()
            self.estimator.on_rgbd(frame.depth, frame.color)
            self.estimator_time_s += self._perf_clock() - t0
        est = self.estimator.estimate(self.t)
        gyro_z = self._last_imu.gyro[2] if self._last_imu is not None else 0.0
        floor_depth = self.modes.height_m + self.params.rest_height_m
        obstacle: Obstacle = self.avoidance.update(
            self.t, frame.depth.depth_mm, est.roll, est.pitch, est.v, gyro_z, floor_depth
        )
        self.v_obs_H = obstacle.v_obs
        sink(frame.depth)
        sink(frame.color)
        sink(obstacle)

    def _check_contact(self) -> None:
        clearance = lateral_clearance(self.arena, self.state.p_W) - self.params.body_radius_m
        self.min_clearance_m = min(self.min_clearance_m, clearance)
        self._in_contact = clearance <= 0.0
        self._contact_latched |= self._in_contact
        if clearance < 0.0:
            self.state = push_out(self.arena, self.state, self.params.body_radius_m)

    def _telemetry(self, sink: Sink, imu: Imu) -> None:
        t = self.t
        if t >= self._next_describe_t:
            self._next_describe_t = t + DESCRIBE_PERIOD_S
            sink(dataclasses.replace(self._camera_info, t=t))
            sink(dataclasses.replace(self._vehicle_info, t=t))
        est: Estimate = self.estimator.estimate(t)
        sink(est)
        sink(self.state.ground_truth(t))
        sink(imu)
        sink(YawRate(t=t, commanded=self._yaw_rate_cmd, measured=imu.gyro[2]))
        status: DroneStatus = self.modes.status(t, est.health)
        sink(status)
