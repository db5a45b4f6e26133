"""A simulated flight-controller board: the simulator's vehicle at the level a PX4 board
offers to a companion computer (docs/real_vehicle.md).

The physics, the IMU at 1 kHz, the board's own attitude estimate (the complementary filter of
the estimator's IMU path, run in the compiled loop) and the low-level attitude controller are
:class:`~drone_link.sim.simulated_drone.SimulatedDrone`'s. What differs is who decides the
set-point: not the project's flight modes and velocity tracker but the board's modes,
:class:`BoardMode`, fed by :meth:`SimulatedBoard.attitude_target` (roll, pitch, yaw rate and
thrust: the paper's split), :meth:`SimulatedBoard.velocity_target` (the board's own velocity
controller, flying on the velocity the companion feeds it with
:meth:`SimulatedBoard.vision_velocity`) or the board's automatic take-off, hold and landing.
The camera only renders (the companion runs the odometry); the board's sensors go out as
:class:`BoardSample` at ``SimConfig.telemetry_rate_hz``.

Offboard rules (PX4's): entering ``OFFBOARD`` needs set-points already streaming (the newest
less than ``offboard_loss_s`` old), and without a new one for ``offboard_loss_s`` the board
leaves ``OFFBOARD`` for ``LAND`` by itself (PX4's ``COM_OF_LOSS_T`` and ``COM_OBL_RC_ACT``).
The automatic modes hold the horizontal velocity at zero on the companion's velocity when it
is fresh, else on no horizontal velocity at all (they drift, as a board without position
would), and the height on the barometer.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from drone_link.control.attitude_controller import AttitudeSetpoint
from drone_link.control.board_mode import BoardMode
from drone_link.control.flight_modes import MotorMode
from drone_link.frames import R_QH_from_roll_pitch
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone

Sink = Callable[[object], None]
Vec3 = tuple[float, float, float]

R_NED_W = np.diag([1.0, -1.0, -1.0])
"""W (NWU) coordinates to the local NED frame of ``LOCAL_POSITION_NED`` (same origin)."""


class BoardRefusalError(Exception):
    """A request the board refuses; the message is the one-line reason (a STATUSTEXT)."""


@dataclass(frozen=True)
class BoardSample:
    """The board's sensors and estimates at ``t`` [s] (board time since boot).

    ``gyro`` [rad/s] and ``accel`` (specific force [m/s²]) in Q, as the IMU read them;
    ``height_m`` the barometric height above the start; ``roll``, ``pitch`` the board's
    estimate, ``yaw`` its heading (the true one: a board's magnetometer); ``p_NED``, ``v_NED``
    ground truth in the local NED frame, for evaluation only (``LOCAL_POSITION_NED``)."""

    t: float
    gyro: Vec3
    accel: Vec3
    height_m: float
    roll: float
    pitch: float
    yaw: float
    p_NED: Vec3
    v_NED: Vec3


@dataclass(frozen=True)
class BoardEvent:
    """Something the board says by itself at ``t`` [s] (a STATUSTEXT)."""

    t: float
    text: str
    critical: bool = False


@dataclass(frozen=True)
class BoardConfig:
    """The board's own behaviour (PX4 parameters in brackets)."""

    offboard_loss_s: float = 0.5
    """Set-point silence [s] that ends ``OFFBOARD`` [COM_OF_LOSS_T]."""
    vision_timeout_s: float = 0.2
    """Age [s] after which the companion's velocity is no longer used."""
    takeoff_height_m: float = 1.0
    """Default take-off height [m] above the start [MIS_TAKEOFF_ALT]."""
    height_gain: float = 1.5
    """[1/s] of the automatic modes' height loop."""
    climb_speed: float = 0.5
    descent_speed: float = 0.4
    touchdown_height_m: float = 0.12
    touchdown_hold_s: float = 0.5
    climb_rate_gain: float = 2.0
    """[1/s] pulling the vertical velocity toward the barometer's climb rate."""
    yaw_gain: float = 2.0
    """[1/s] turning a yaw-angle set-point into a yaw rate (the controller is rate-only)."""
    battery_capacity_s: float = 600.0
    """Flight time [s] of a full battery (the MK's ≈ 10 min, paper §2)."""


class SimulatedBoard(SimulatedDrone):
    """The simulated vehicle commanded like a flight-controller board (module docstring).

    Requests (:meth:`arm`, :meth:`set_mode`, …) raise :class:`BoardRefusalError` with the reason
    when refused. Outputs go to the sink of :meth:`advance_to`: :class:`BoardSample`,
    :class:`BoardEvent`, and the rendered ``DepthImage`` and ``ColorImage``.
    """

    def __init__(
        self,
        config: SimConfig,
        rng: np.random.Generator,
        board: BoardConfig | None = None,
        **kwargs: Any,
    ) -> None:
        """``config``, ``rng`` and ``kwargs`` as for :class:`SimulatedDrone`; ``board`` the
        board's own behaviour."""
        super().__init__(config, rng, **kwargs)
        self.board = board or BoardConfig()
        self.armed = False
        self.mode = BoardMode.MANUAL
        self._attitude: tuple[float, float, float | None, float, float | None] | None = None
        """Newest attitude set-point: roll, pitch [rad], yaw rate [rad/s] or None, thrust
        fraction, yaw [rad] or None."""
        self._velocity: tuple[Vec3, float] | None = None
        self._t_setpoint = -math.inf
        self._vision: tuple[float, Vec3] | None = None
        self._hold_height_m = 0.0
        self._below_s = 0.0
        self._flight_s = 0.0
        self._events: list[BoardEvent] = []
        self._yaw = 0.0
        self._v_down = 0.0
        """The board's vertical velocity [m/s, down]: accelerometer, corrected toward the
        barometer's climb rate (a complementary filter, EKF2's role on PX4)."""
        self._t_v_down: float | None = None

    @property
    def battery_fraction(self) -> float:
        """Charge left, 0–1, from the time flown."""
        return max(0.0, 1.0 - self._flight_s / self.board.battery_capacity_s)

    @property
    def in_air(self) -> bool:
        """Whether the board counts the vehicle as flying (height above touch-down)."""
        return self.armed and self.modes.height_m > self.board.touchdown_height_m

    def arm(self) -> None:
        """Arm (motors to idle); refused while the vehicle is not standing on the floor."""
        if self.armed:
            return
        if self.modes.height_m > self.board.touchdown_height_m:
            raise BoardRefusalError("Arming denied: not on the ground")
        self.armed = True
        self.mode = BoardMode.MANUAL
        self._say("Armed by external command")

    def disarm(self, force: bool = False) -> None:
        """Disarm (motors off); in the air only with ``force`` (the emergency stop)."""
        if not self.armed:
            return
        if self.in_air and not force:
            raise BoardRefusalError("Disarming denied: not landed")
        self.armed = False
        self.mode = BoardMode.MANUAL
        self._say("Disarmed by external command" + (" (forced)" if force else ""), force)

    def set_mode(self, mode: BoardMode, height_m: float | None = None) -> None:
        """Switch to ``mode``; ``TAKEOFF`` climbs to ``height_m`` (default: the config's)."""
        if mode is self.mode and mode is not BoardMode.TAKEOFF:
            return
        if mode is BoardMode.OFFBOARD and not self._setpoint_fresh():
            raise BoardRefusalError("Offboard denied: no set-points streaming")
        if mode in (BoardMode.TAKEOFF, BoardMode.HOLD, BoardMode.LAND) and not self.armed:
            raise BoardRefusalError(f"Mode {mode.value} denied: not armed")
        if mode is BoardMode.TAKEOFF:
            self._hold_height_m = height_m or self.board.takeoff_height_m
        elif mode is BoardMode.HOLD:
            self._hold_height_m = self.modes.height_m
        self._below_s = 0.0
        self.tracker.reset()
        self.mode = mode
        self._say(f"Mode {mode.value}")

    def attitude_target(
        self,
        roll: float,
        pitch: float,
        thrust_fraction: float,
        yaw_rate: float | None,
        yaw: float | None = None,
    ) -> None:
        """An attitude set-point: roll, pitch [rad] (``R_QH = Ry(θ) Rx(φ)``), thrust as a
        fraction of the vehicle's maximum, and a yaw rate [rad/s] or, without one, a yaw [rad]
        to turn to."""
        self._attitude = (roll, pitch, yaw_rate, min(max(thrust_fraction, 0.0), 1.0), yaw)
        self._velocity = None
        self._t_setpoint = self.t

    def velocity_target(self, v_H: Vec3, yaw_rate: float) -> None:
        """A velocity set-point in H [m/s] (MAVLink's ``BODY_NED``) and a yaw rate [rad/s]."""
        self._velocity = (v_H, yaw_rate)
        self._attitude = None
        self._t_setpoint = self.t

    def vision_velocity(self, v_Q: Vec3) -> None:
        """The companion's velocity estimate of Q in Q [m/s] (``ODOMETRY``), used now."""
        R = R_QH_from_roll_pitch(self.estimator.roll, self.estimator.pitch)
        v = (R @ np.asarray(v_Q, dtype=float)).tolist()
        self._vision = (self.t, (v[0], v[1], v[2]))

    def _setpoint_fresh(self) -> bool:
        return self.t - self._t_setpoint <= self.board.offboard_loss_s

    def _say(self, text: str, critical: bool = False) -> None:
        self._events.append(BoardEvent(self.t, text, critical))

    def _velocity_H(self) -> np.ndarray:
        """The velocity the board's own controller flies on: the companion's (fresh) or none
        horizontally, the barometer's climb rate vertically."""
        v = np.array([0.0, 0.0, self._v_down])
        if self._vision is not None and self.t - self._vision[0] <= self.board.vision_timeout_s:
            v[:2] = self._vision[1][:2]
        return v

    def _control(self, sink: Sink) -> None:
        dt = self._control_every * self.dt
        collisions = self.modes.collisions
        self.modes.update(dt, self.height_m, (0.0, 0.0, 0.0), 0.0, self._contact_latched)
        self._contact_latched = self._in_contact
        if self.modes.collisions > collisions:
            self._say(f"Collision {self.modes.collisions}", critical=True)
        for event in self._events:
            sink(event)
        self._events.clear()
        if self.mode is BoardMode.OFFBOARD and not self._setpoint_fresh():
            self.mode = BoardMode.LAND
            self._below_s = 0.0
            self.tracker.reset()
            self._say("Offboard signal lost: landing", critical=True)
        if not self.armed or self.mode is BoardMode.MANUAL:
            self.motors = MotorMode.IDLE if self.armed else MotorMode.OFF
            self.setpoint = None
            self.estimator.at_rest(self.t)
            return
        self._flight_s += dt
        self.motors = MotorMode.CONTROL
        self.setpoint = sp = self._board_setpoint(dt)
        self._yaw_rate_cmd = sp.yaw_rate
        self._setpoint[:] = (sp.thrust_N, sp.roll, sp.pitch, sp.yaw_rate)

    def _board_setpoint(self, dt: float) -> AttitudeSetpoint:
        c = self.board
        if self.mode is BoardMode.OFFBOARD and self._attitude is not None:
            roll, pitch, yaw_rate, thrust, yaw = self._attitude
            if yaw_rate is None:
                error = math.remainder((yaw or 0.0) - self._yaw, math.tau)
                yaw_rate = c.yaw_gain * error
            limit = self.tracker.gains.max_yaw_rate
            return AttitudeSetpoint(
                thrust * self.params.thrust_max_N, roll, pitch, min(max(yaw_rate, -limit), limit)
            )
        if self.mode is BoardMode.OFFBOARD and self._velocity is not None:
            v_des, yaw_rate = self._velocity
            return self.tracker.update(np.asarray(v_des), self._velocity_H(), yaw_rate, dt)
        h = self.modes.height_m
        if self.mode is BoardMode.LAND:
            v_z = c.descent_speed
            landed = h <= c.touchdown_height_m and abs(self.modes.climb_rate) <= 0.15
            self._below_s = self._below_s + dt if landed else 0.0
            if self._below_s >= c.touchdown_hold_s:
                self.armed = False
                self.mode = BoardMode.MANUAL
                self._say("Landing detected: disarmed")
        else:
            v_up = c.height_gain * (self._hold_height_m - h)
            v_z = -min(max(v_up, -c.descent_speed), c.climb_speed)
            if self.mode is BoardMode.TAKEOFF and abs(self._hold_height_m - h) <= 0.05:
                self.mode = BoardMode.HOLD
                self._say(f"Takeoff done at {h:.2f} m: holding")
        return self.tracker.update(np.array([0.0, 0.0, v_z]), self._velocity_H(), 0.0, dt)

    def _camera(self, sink: Sink) -> None:
        frame = self.camera.capture(self.t, self.state.R_QW, self.state.p_W, self.rng)
        self.frames += 1
        sink(frame.depth)
        sink(frame.color)

    def _vertical_velocity(self, t: float, accel_Q: Vec3) -> None:
        if not self.armed or self._t_v_down is None:
            self._v_down, self._t_v_down = 0.0, t
            return
        dt, self._t_v_down = t - self._t_v_down, t
        f_H = R_QH_from_roll_pitch(self.estimator.roll, self.estimator.pitch) @ accel_Q
        k = min(self.board.climb_rate_gain * dt, 1.0)
        self._v_down += (f_H[2] + self.params.gravity) * dt
        self._v_down += k * (-self.modes.climb_rate - self._v_down)

    def _telemetry(self, sink: Sink) -> None:
        g = self._imu.tolist()
        self._vertical_velocity(self.t, (g[3], g[4], g[5]))
        state = self.state
        self._yaw = state.euler[2]
        p = (R_NED_W @ state.p_W).tolist()
        v = (R_NED_W @ state.v_W).tolist()
        sink(
            BoardSample(
                t=self.t,
                gyro=(g[0], g[1], g[2]),
                accel=(g[3], g[4], g[5]),
                height_m=self.height_m,
                roll=self.estimator.roll,
                pitch=self.estimator.pitch,
                yaw=self._yaw,
                p_NED=(p[0], p[1], p[2]),
                v_NED=(v[0], v[1], v[2]),
            )
        )
