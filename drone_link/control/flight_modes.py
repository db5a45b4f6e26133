"""Flight-mode machine of the drone side: what each :class:`~drone_link.messages.FlightMode`
commands and when it changes.

=============  ========  =======================================================================
mode           motors    velocity command (v*_des in H, NED; v_obs is added after this)
=============  ========  =======================================================================
LANDED         off       none
ARMED          idle      none
TAKING_OFF     control   climb: ``v_z = -clip(k_h (h_hover - h), -v_down, v_up)``, no xy, no yaw
FLYING         control   the operator's ``v*_des`` and yaw rate (paper §3.1)
LANDING        control   descend at ``descent_speed``, no xy, no yaw, until touch-down
EMERGENCY      off       none (falls; the floor stops it)
=============  ========  =======================================================================

Transitions: events ARM (LANDED→ARMED), DISARM (ARMED→LANDED), TAKE_OFF (ARMED→TAKING_OFF),
LAND (TAKING_OFF/FLYING→LANDING), EMERGENCY_STOP (ARMED/TAKING_OFF/FLYING/LANDING→EMERGENCY),
RESET (EMERGENCY→LANDED, only on the floor), HOLD (FLYING→FLYING: the supervisor stopped the
operator's motion, the vehicle hovers; ignored in other modes); automatic: TAKING_OFF→FLYING
within ``takeoff_tolerance_m`` of the hover height, LANDING→LANDED after the height stayed below
``touchdown_height_m`` with a climb rate below ``touchdown_max_climb_rate`` for
``touchdown_hold_s``, and a collision (rising edge of the
``collision`` input) is counted and, with ``stop_on_collision``, switches a powered mode to
EMERGENCY.

Autonomous changes — an event handled with a ``reason`` (the link watchdog's hold and land,
a low battery of a backend that has one) and the collision stop — latch that reason in
:attr:`FlightModeMachine.reason` and count in :attr:`FlightModeMachine.autonomous_changes`;
both travel in every :class:`~drone_link.messages.DroneStatus`, so the station and the flight
log see each one even when they see only some of the status messages.

Height is the barometric height above the start (:mod:`drone_link.sim.barometer`), smoothed
here by an α-β tracker (second-order observer of height and climb rate of natural frequency
ω_h and damping 0.7), which follows a steady climb without lag.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from drone_link.messages import DroneStatus, FlightMode, Health

Vec3 = tuple[float, float, float]


class FlightEvent(Enum):
    """Requests from the operator or the supervisor."""

    ARM = "arm"
    DISARM = "disarm"
    TAKE_OFF = "take_off"
    LAND = "land"
    EMERGENCY_STOP = "emergency_stop"
    RESET = "reset"
    HOLD = "hold"


class MotorMode(Enum):
    """What drives the rotors: nothing, the idle speed, or the attitude controller."""

    OFF = "off"
    IDLE = "idle"
    CONTROL = "control"


@dataclass(frozen=True)
class FlightModeConfig:
    """Take-off, landing and collision behaviour (heights [m] above the start point)."""

    hover_height_m: float = 1.0
    climb_speed: float = 0.5
    """Largest upward speed while taking off [m/s]."""
    descent_speed: float = 0.4
    """Landing descent speed [m/s]."""
    height_gain: float = 1.5
    """``k_h`` [1/s] of the take-off height loop."""
    takeoff_tolerance_m: float = 0.05
    height_filter_bandwidth: float = 4.0
    """ω_h [rad/s] of the height observer."""
    touchdown_height_m: float = 0.12
    touchdown_hold_s: float = 0.5
    touchdown_max_climb_rate: float = 0.15
    """Touch-down needs the filtered climb rate [m/s] below this, too (standing still)."""
    stop_on_collision: bool = True


@dataclass(frozen=True)
class ModeOutput:
    """What the mode asks this control step.

    ``v_des_H`` [m/s] and ``yaw_rate`` [rad/s] are the velocity tracker's inputs when
    ``motors`` is CONTROL; ``reset_tracker`` is True on the step velocity control starts.
    """

    mode: FlightMode
    motors: MotorMode
    v_des_H: Vec3
    yaw_rate: float
    reset_tracker: bool


_TRANSITIONS: dict[tuple[FlightMode, FlightEvent], FlightMode] = {
    (FlightMode.LANDED, FlightEvent.ARM): FlightMode.ARMED,
    (FlightMode.ARMED, FlightEvent.DISARM): FlightMode.LANDED,
    (FlightMode.ARMED, FlightEvent.TAKE_OFF): FlightMode.TAKING_OFF,
    (FlightMode.TAKING_OFF, FlightEvent.LAND): FlightMode.LANDING,
    (FlightMode.FLYING, FlightEvent.LAND): FlightMode.LANDING,
    **{
        (m, FlightEvent.EMERGENCY_STOP): FlightMode.EMERGENCY
        for m in (FlightMode.ARMED, FlightMode.TAKING_OFF, FlightMode.FLYING, FlightMode.LANDING)
    },
    (FlightMode.EMERGENCY, FlightEvent.RESET): FlightMode.LANDED,
    (FlightMode.FLYING, FlightEvent.HOLD): FlightMode.FLYING,
}

_MOTORS = {
    FlightMode.LANDED: MotorMode.OFF,
    FlightMode.ARMED: MotorMode.IDLE,
    FlightMode.TAKING_OFF: MotorMode.CONTROL,
    FlightMode.FLYING: MotorMode.CONTROL,
    FlightMode.LANDING: MotorMode.CONTROL,
    FlightMode.EMERGENCY: MotorMode.OFF,
}


class FlightModeMachine:
    """The mode state machine; :meth:`handle` takes events, :meth:`update` runs each step."""

    def __init__(self, config: FlightModeConfig | None = None) -> None:
        self.config = config or FlightModeConfig()
        self.mode = FlightMode.LANDED
        self.collisions = 0
        self.detail = ""
        self.reason = ""
        """Why the vehicle last changed its behaviour by itself ("" before the first time)."""
        self.autonomous_changes = 0
        """How many times it did."""
        self.height_m = 0.0
        """Filtered height above the start [m]."""
        self.climb_rate = 0.0
        """Filtered climb rate [m/s] (up positive)."""
        self._below_for_s = 0.0
        self._in_collision = False
        self._reset_pending = False

    def handle(self, event: FlightEvent, reason: str | None = None) -> bool:
        """Apply ``event``; False (and ``detail`` says why) when the current mode refuses it.

        ``reason`` marks an autonomous event (not the operator's) and says why; it is latched
        (see the module docstring) when the event is applied.
        """
        target = _TRANSITIONS.get((self.mode, event))
        if target is None and event is FlightEvent.HOLD:
            return False  # nothing to hold outside FLYING: not worth a detail
        if target is None:
            self.detail = f"{event.value} refused in mode {self.mode.value}"
            return False
        if event is FlightEvent.RESET and self.height_m > self.config.touchdown_height_m:
            self.detail = f"reset refused: {self.height_m:.2f} m above the floor"
            return False
        self._enter(target, reason or event.value)
        if reason is not None:
            self._autonomous(reason)
        return True

    def update(
        self,
        dt: float,
        height_m: float,
        v_cmd_H: Vec3,
        yaw_rate_cmd: float,
        collision: bool = False,
    ) -> ModeOutput:
        """One control step of ``dt`` [s] with the latest height reading [m], the operator's
        ``v*_des`` in H [m/s] and yaw rate [rad/s], and whether the body touches an obstacle."""
        c = self.config
        w = c.height_filter_bandwidth
        predicted = self.height_m + self.climb_rate * dt
        residual = height_m - predicted
        self.height_m = predicted + (1.4 * w * dt) * residual
        self.climb_rate += (w * w * dt) * residual
        if collision and not self._in_collision:
            self.collisions += 1
            self.detail = f"collision {self.collisions} in mode {self.mode.value}"
            if c.stop_on_collision and _MOTORS[self.mode] is not MotorMode.OFF:
                self._enter(FlightMode.EMERGENCY, f"collision {self.collisions}")
                self._autonomous(f"collision {self.collisions}: emergency stop (motors off)")
        self._in_collision = collision

        if self.mode is FlightMode.TAKING_OFF:
            if abs(c.hover_height_m - self.height_m) <= c.takeoff_tolerance_m:
                self._enter(FlightMode.FLYING, f"hovering at {self.height_m:.2f} m")
        elif self.mode is FlightMode.LANDING:
            below = (
                self.height_m <= c.touchdown_height_m
                and abs(self.climb_rate) <= c.touchdown_max_climb_rate
            )
            self._below_for_s = self._below_for_s + dt if below else 0.0
            if self._below_for_s >= c.touchdown_hold_s:
                self._enter(FlightMode.LANDED, "touch-down")

        reset = self._reset_pending
        self._reset_pending = False
        v_des: Vec3 = (0.0, 0.0, 0.0)
        yaw_rate = 0.0
        if self.mode is FlightMode.TAKING_OFF:
            v_up = c.height_gain * (c.hover_height_m - self.height_m)
            v_des = (0.0, 0.0, -min(max(v_up, -c.descent_speed), c.climb_speed))
        elif self.mode is FlightMode.FLYING:
            v_des, yaw_rate = v_cmd_H, yaw_rate_cmd
        elif self.mode is FlightMode.LANDING:
            v_des = (0.0, 0.0, c.descent_speed)
        return ModeOutput(self.mode, _MOTORS[self.mode], v_des, yaw_rate, reset)

    @property
    def touching_down(self) -> bool:
        """True while landing with the height and climb rate of a vehicle on the floor."""
        return self.mode is FlightMode.LANDING and self._below_for_s > 0.0

    def status(self, t: float, health: Health = Health.OK) -> DroneStatus:
        """The :class:`~drone_link.messages.DroneStatus` message of the current state."""
        return DroneStatus(
            t=t,
            mode=self.mode,
            health=health,
            collisions=self.collisions,
            detail=self.detail,
            reason=self.reason,
            autonomous_changes=self.autonomous_changes,
        )

    def _autonomous(self, reason: str) -> None:
        self.reason = reason
        self.autonomous_changes += 1

    def _enter(self, mode: FlightMode, reason: str) -> None:
        if mode is FlightMode.TAKING_OFF:
            self._reset_pending = True
        self._below_for_s = 0.0
        self.detail = f"{self.mode.value} -> {mode.value}: {reason}"
        self.mode = mode
