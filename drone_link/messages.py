"""Typed messages exchanged by the drone, the station and the flight log.

Every message is a frozen dataclass with a fixed topic name and a source timestamp ``t``
[s, float, the sender's clock: simulated time on the simulator]. ``to_dict`` gives the JSON
field layout that the flight log (docs/recording.md) and the link (docs/protocol.md) carry;
3-vectors are lists ``[x, y, z]``. ``from_dict`` validates and raises :class:`MessageError`.

Frames (see :mod:`drone_link.frames`): H horizontal NED, Q body NED, W world NWU, D device.
Images are not here: they travel as raw buffers (:class:`DepthImage`, :class:`ColorImage`).
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
from dataclasses import dataclass, field
from enum import Enum, StrEnum
from typing import Any, ClassVar, Self

import numpy as np

from drone_link.errors import DroneLinkError

Vec3 = tuple[float, float, float]


class MessageError(DroneLinkError, ValueError):
    """A message dictionary is missing fields or holds values of the wrong type."""


class FlightMode(StrEnum):
    """Flight modes of the drone side (paper §3.1 velocity control is ``FLYING``)."""

    LANDED = "landed"
    ARMED = "armed"
    TAKING_OFF = "taking_off"
    FLYING = "flying"
    LANDING = "landing"
    EMERGENCY = "emergency"


class Health(StrEnum):
    """Health of an estimate: ``OK``, ``DEGRADED`` (coasting on the last good value), ``FAILED``."""

    OK = "ok"
    DEGRADED = "degraded"
    FAILED = "failed"


def number(value: Any) -> float:
    """A number (int or float, finite or not) as a float; raises :class:`MessageError` for
    anything else, booleans and numeric strings included (``True`` is not 1 m/s)."""
    if type(value) is float:  # the common case, first (what the link decodes)
        return value
    if isinstance(value, bool | np.bool_) or not isinstance(
        value, int | float | np.integer | np.floating
    ):
        raise MessageError(f"expected a number, got {reprlib.repr(value)}")
    return float(value)


def vec3(value: Any) -> Vec3:
    """A finite-or-not 3-vector (a list, tuple or array of exactly 3 numbers, see
    :func:`number`) as a tuple of floats; raises :class:`MessageError` otherwise."""
    if not isinstance(value, list | tuple | np.ndarray) or len(value) != 3:
        raise MessageError(f"expected a 3-vector, got {reprlib.repr(value)}")
    x, y, z = value
    if type(x) is float and type(y) is float and type(z) is float:  # the common case
        return (x, y, z)
    return (number(x), number(y), number(z))


_FLIGHT_MODES = {m.value: m for m in FlightMode}
_HEALTHS = {h.value: h for h in Health}


def _convert(value: Any, annotation: str) -> Any:
    if annotation == "Vec3":
        return vec3(value)
    if annotation == "float":
        return number(value)
    if annotation == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise MessageError(f"expected an integer, got {value!r}")
        return value
    if annotation == "str":
        if not isinstance(value, str):
            raise MessageError(f"expected a string, got {value!r}")
        return value
    if annotation == "tuple[float, ...]":
        if not isinstance(value, list | tuple):
            raise MessageError(f"expected a list of numbers, got {value!r}")
        return tuple(_convert(v, "float") for v in value)
    if annotation == "tuple[Vec3, ...]":
        if not isinstance(value, list | tuple):
            raise MessageError(f"expected a list of 3-vectors, got {reprlib.repr(value)}")
        return tuple(vec3(v) for v in value)
    if annotation == "FlightMode":
        if type(value) is str and value in _FLIGHT_MODES:  # faster than the enum's lookup
            return _FLIGHT_MODES[value]
        try:
            return FlightMode(value)
        except ValueError as exc:
            raise MessageError(f"unknown flight mode {value!r}") from exc
    if annotation == "Health":
        if type(value) is str and value in _HEALTHS:
            return _HEALTHS[value]
        try:
            return Health(value)
        except ValueError as exc:
            raise MessageError(f"unknown health {value!r}") from exc
    raise MessageError(f"unsupported field type {annotation}")  # pragma: no cover


_FIELD_SPECS: dict[type, tuple[tuple[str, str, bool], ...]] = {}


def _field_specs(cls: type) -> tuple[tuple[str, str, bool], ...]:
    """(name, annotation, required) of each field of a message class, looked up once (the
    link decodes hundreds of messages a second)."""
    specs = _FIELD_SPECS.get(cls)
    if specs is None:
        specs = _FIELD_SPECS[cls] = tuple(
            (
                f.name,
                str(f.type),
                f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING,
            )
            for f in dataclasses.fields(cls)
        )
    return specs


@dataclass(frozen=True)
class Message:
    """Base of all small messages: ``TOPIC`` class constant plus a timestamp ``t`` [s]."""

    TOPIC: ClassVar[str] = ""
    t: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping: tuples become lists, enums their values."""
        out: dict[str, Any] = {}
        for name, _, _ in _field_specs(type(self)):
            value = getattr(self, name)
            if isinstance(value, Enum):
                value = value.value
            elif isinstance(value, tuple):
                value = [list(v) if isinstance(v, tuple) else v for v in value]
            out[name] = value
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Build from a mapping (extra keys ignored, missing keys without default rejected)."""
        if not isinstance(data, dict):
            raise MessageError(f"{cls.__name__}: expected a mapping, got {type(data).__name__}")
        kwargs = {}
        for name, annotation, required in _field_specs(cls):
            if name in data:
                try:
                    kwargs[name] = _convert(data[name], annotation)
                except MessageError as exc:
                    raise MessageError(f"{cls.__name__}.{name}: {exc}") from exc
            elif required:
                raise MessageError(f"{cls.__name__}: missing field {name!r}")
        return cls(**kwargs)

    def is_finite(self) -> bool:
        """True when every numeric field is finite (no NaN or inf)."""
        for name, _, _ in _field_specs(type(self)):
            value = getattr(self, name)
            items = value if isinstance(value, tuple) else (value,)
            for item in items:
                nums = item if isinstance(item, tuple) else (item,)
                for n in nums:
                    if isinstance(n, float) and not math.isfinite(n):
                        return False
        return True


@dataclass(frozen=True)
class Command(Message):
    """Operator command (station → drone): v*_des in H [m/s] and yaw rate [rad/s], eq. 6–10."""

    TOPIC: ClassVar[str] = "/station/command"
    v_des: Vec3 = (0.0, 0.0, 0.0)
    yaw_rate: float = 0.0


@dataclass(frozen=True)
class Estimate(Message):
    """Onboard estimate: v̂ of Q in H [m/s] (eq. 5), roll/pitch [rad], ω̂ of Q in Q [rad/s].

    ``health`` and ``confidence`` (0–1) describe the velocity estimate (visual odometry).
    """

    TOPIC: ClassVar[str] = "/drone/estimate"
    v: Vec3 = (0.0, 0.0, 0.0)
    roll: float = 0.0
    pitch: float = 0.0
    omega: Vec3 = (0.0, 0.0, 0.0)
    health: Health = Health.OK
    confidence: float = 1.0


@dataclass(frozen=True)
class GroundTruth(Message):
    """Simulation only: true velocity in H [m/s], position of O_Q in W [m], Euler angles [rad]."""

    TOPIC: ClassVar[str] = "/drone/ground_truth"
    v: Vec3 = (0.0, 0.0, 0.0)
    position: Vec3 = (0.0, 0.0, 0.0)
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0


@dataclass(frozen=True)
class Obstacle(Message):
    """Obstacle avoidance (§3.1): repulsive velocity v_obs in H [m/s] and the depth minima used,
    as points relative to O_Q in H [m]."""

    TOPIC: ClassVar[str] = "/drone/obstacle"
    v_obs: Vec3 = (0.0, 0.0, 0.0)
    points: tuple[Vec3, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class Imu(Message):
    """One IMU sample in Q: gyro [rad/s], specific force [m/s²] (≈ (0, 0, −g) when level)."""

    TOPIC: ClassVar[str] = "/drone/imu"
    gyro: Vec3 = (0.0, 0.0, 0.0)
    accel: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class YawRate(Message):
    """Commanded yaw rate (eq. 10) vs the gyro's measured yaw rate [rad/s] (Fig. 8)."""

    TOPIC: ClassVar[str] = "/drone/yaw_rate"
    commanded: float = 0.0
    measured: float = 0.0


@dataclass(frozen=True)
class DroneStatus(Message):
    """Flight mode, estimator health and the collision count of the drone side.

    ``detail`` describes the latest mode change or refused request. ``reason`` says why the
    vehicle last changed its behaviour by itself (a watchdog hold or landing, a collision
    stop, a low battery; "" before the first time) and ``autonomous_changes`` counts those
    changes: both are repeated in every status, so a receiver that sees only some of the
    status messages still sees that a change happened, and the latest reason.
    ``realtime_factor`` is the drone's clock over the wall clock in the last second (1.0 on a
    real vehicle and on a simulator that keeps up; below 1 a simulator falling behind).
    """

    TOPIC: ClassVar[str] = "/drone/status"
    mode: FlightMode = FlightMode.LANDED
    health: Health = Health.OK
    collisions: int = 0
    detail: str = ""
    reason: str = ""
    autonomous_changes: int = 0
    realtime_factor: float = 1.0


class ModeRequestKind(StrEnum):
    """What the operator asks of the flight-mode machine of the vehicle."""

    ARM = "arm"
    TAKE_OFF = "take_off"
    LAND = "land"
    EMERGENCY_STOP = "emergency_stop"


@dataclass(frozen=True)
class ModeRequest(Message):
    """Operator mode request (station → drone, and in the flight log); ``request`` is a
    :class:`ModeRequestKind` value; ``t`` the station's wall clock [s]."""

    TOPIC: ClassVar[str] = "/station/mode"
    request: str = ModeRequestKind.LAND.value

    def __post_init__(self) -> None:
        try:
            ModeRequestKind(self.request)
        except ValueError as exc:
            raise MessageError(f"ModeRequest.request: unknown request {self.request!r}") from exc

    @property
    def kind(self) -> ModeRequestKind:
        """The request as an enum."""
        return ModeRequestKind(self.request)


@dataclass(frozen=True)
class HapticState(Message):
    """Handle state in D: position [m], velocity [m/s], force sent [N], button bit mask."""

    TOPIC: ClassVar[str] = "/haptic/state"
    position: Vec3 = (0.0, 0.0, 0.0)
    velocity: Vec3 = (0.0, 0.0, 0.0)
    force: Vec3 = (0.0, 0.0, 0.0)
    buttons: int = 0


CAMERA_FRAME_ID = "C"
"""``frame_id`` of the camera's optical frame C in every message that carries one (the camera
description and both image streams: depth is registered to colour), so that Foxglove pairs the
images with their calibration."""


@dataclass(frozen=True)
class CameraInfo(Message):
    """The onboard camera as the drone describes it (latched: sent on connect and at 1 Hz).

    The first fields are Foxglove's ``foxglove.CameraCalibration`` (``frame_id``, ``width``,
    ``height`` [px], ``distortion_model``, ``D``, row-major ``K`` 3×3, ``R`` 3×3 and ``P``
    3×4), so Foxglove shows the camera; then the depth image's unit ``depth_scale_m`` [m per
    unit] and range [m], the frame rate [Hz], the sensor's model name, and the mount: ``R_CQ``
    (row-major 3×3, C coordinates to Q) and the optical centre ``p_QC_Q`` [m] in Q (NED).
    Its consumer checks the shapes and the rotation
    (:meth:`drone_link.vehicle.info.CameraGeometry.from_camera_info`)."""

    TOPIC: ClassVar[str] = "/drone/camera_info"
    frame_id: str = CAMERA_FRAME_ID
    width: int = 0
    height: int = 0
    distortion_model: str = "plumb_bob"
    D: tuple[float, ...] = field(default_factory=tuple)
    K: tuple[float, ...] = field(default_factory=tuple)
    R: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    P: tuple[float, ...] = field(default_factory=tuple)
    depth_scale_m: float = 0.001
    depth_min_m: float = 0.0
    depth_max_m: float = 0.0
    rate_hz: float = 0.0
    model: str = ""
    R_CQ: tuple[float, ...] = field(default_factory=tuple)
    p_QC_Q: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class VehicleInfo(Message):
    """Who the drone is (latched: sent on connect and at 1 Hz): the vehicle's name and the
    SHA-256 of its description file, the body radius [m] (collisions, clearances), the speed
    limits the drone enforces (horizontal [m/s], vertical [m/s], yaw rate [rad/s]), the
    backend (``sim`` or a bridge), the estimator's configuration (a short text) and the
    software version."""

    TOPIC: ClassVar[str] = "/drone/vehicle_info"
    name: str = ""
    sha256: str = ""
    body_radius_m: float = 0.0
    max_speed_mps: float = 0.0
    max_climb_mps: float = 0.0
    max_yaw_rate: float = 0.0
    backend: str = ""
    estimator: str = ""
    software_version: str = ""


@dataclass(frozen=True)
class LinkTiming(Message):
    """The link's timing as a station measured it (1 Hz, recorded; ``t`` the station's wall
    clock [s]; :mod:`drone_link.link.link_delay`): round trip p50 / p99, drone clock − station
    clock, one-way delays up and down (assuming equal ways, as NTP), the downlink's RFC 3550
    jitter [s], and the loss each way (0–1) over the heartbeat exchanges of the last window."""

    TOPIC: ClassVar[str] = "/station/link_timing"
    samples: int = 0
    rtt_p50_s: float = 0.0
    rtt_p99_s: float = 0.0
    offset_s: float = 0.0
    uplink_p50_s: float = 0.0
    downlink_p50_s: float = 0.0
    jitter_s: float = 0.0
    uplink_loss: float = 0.0
    downlink_loss: float = 0.0


@dataclass(frozen=True)
class DepthImage:
    """Depth frame of camera C: ``depth_mm`` uint16 (H×W) in millimetres, 0 = no reading."""

    TOPIC: ClassVar[str] = "/camera/depth"
    t: float
    depth_mm: np.ndarray


@dataclass(frozen=True)
class ColorImage:
    """Colour frame of camera C: ``rgb`` uint8 (H×W×3), registered to the depth frame."""

    TOPIC: ClassVar[str] = "/camera/rgb"
    t: float
    rgb: np.ndarray


SMALL_MESSAGES: tuple[type[Message], ...] = (
    Command,
    Estimate,
    GroundTruth,
    Obstacle,
    Imu,
    YawRate,
    DroneStatus,
    HapticState,
    ModeRequest,
    CameraInfo,
    VehicleInfo,
    LinkTiming,
)
MESSAGE_BY_TOPIC: dict[str, type[Message]] = {m.TOPIC: m for m in SMALL_MESSAGES}
