"""A vehicle's description file: every number of one airframe in one place (JSON).

``assets/vehicles/<name>.json`` (or any file given by path) holds the airframe
(:class:`~drone_link.vehicle.airframe.VehicleParams`: mass, inertia, rotors, motors, drag,
landing gear, body radius), the controller gains (velocity tracker, attitude loop), the
camera (:class:`~drone_link.vehicle.camera_model.CameraModel`) and its mount on the body
(``yaw_deg`` right of the nose, ``pitch_deg`` down, ``roll_deg`` about the optical axis,
``x_m``, ``y_m``, ``z_m`` of the optical centre in Q), and a ``sources`` map from keys to
where each number comes from. docs/vehicles.md describes every key.

:func:`load_vehicle` validates the whole file into frozen dataclasses; any problem raises
:class:`VehicleFileError` with one line naming the file and the key (``camera.fx: must be a
number > 0, got 'abc'``). Unknown keys are errors too, so a typo cannot silently fall back
to a default. The description's :attr:`VehicleDescription.sha256` identifies the file's bytes.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drone_link.assets import AssetError, assets_dir
from drone_link.control.attitude_controller import AttitudeGains
from drone_link.control.velocity_tracker import TrackerGains
from drone_link.errors import DroneLinkError
from drone_link.vehicle import DEFAULT_VEHICLE
from drone_link.vehicle.airframe import VehicleParams
from drone_link.vehicle.camera_model import CameraModel, CameraModelError, CameraMount

FORMAT = "hapteleop.vehicle/1"
"""The ``format`` key of the files this module reads."""


class VehicleFileError(DroneLinkError, ValueError):
    """A vehicle file is missing, not JSON, or has a key out of range (one line)."""


@dataclass(frozen=True)
class SpeedLimits:
    """The largest command the drone accepts: horizontal speed [m/s], vertical speed [m/s],
    yaw rate [rad/s] (beyond them the link's guard rejects a command)."""

    max_speed_xy_mps: float
    max_speed_z_mps: float
    max_yaw_rate: float


@dataclass(frozen=True)
class VehicleDescription:
    """One vehicle: its name, airframe, gains, camera and mount, command limits, and the
    file's identity."""

    name: str
    description: str
    airframe: VehicleParams
    tracker: TrackerGains
    attitude: AttitudeGains
    camera: CameraModel
    mount: CameraMount
    limits: SpeedLimits
    source: str
    """The file it was read from."""
    sha256: str
    """SHA-256 of the file's bytes (hex)."""


class _Section:
    """Typed access to one JSON object with key-naming errors; tracks the keys read."""

    def __init__(self, data: Any, where: str, file: str) -> None:
        if not isinstance(data, dict):
            raise VehicleFileError(f"{file}: {where or 'the file'} must be a JSON object")
        self.data, self.where, self.file = data, where, file
        self.read: set[str] = set()

    def _key(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, what: str) -> VehicleFileError:
        got = self.data.get(key, "nothing")
        return VehicleFileError(f"{self.file}: {self._key(key)}: {what}, got {got!r}")

    def _get(self, key: str) -> Any:
        self.read.add(key)
        if key not in self.data:
            raise VehicleFileError(f"{self.file}: {self._key(key)}: missing")
        return self.data[key]

    def section(self, key: str) -> _Section:
        return _Section(self._get(key), self._key(key), self.file)

    def text(self, key: str) -> str:
        value = self._get(key)
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, "must be a non-empty string")
        return value

    def number(self, key: str, lo: float = -math.inf, hi: float = math.inf, *, open_lo=False):
        value = self._get(key)
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        ok = ok and math.isfinite(value) and (value > lo if open_lo else value >= lo)
        if not (ok and value <= hi):
            bound = f"> {lo:g}" if open_lo else f">= {lo:g}" if lo > -math.inf else "finite"
            extra = f" and <= {hi:g}" if hi < math.inf else ""
            raise self.fail(key, f"must be a number {bound}{extra}")
        return float(value)

    def integer(self, key: str, lo: int, hi: int) -> int:
        value = self._get(key)
        if not (isinstance(value, int) and not isinstance(value, bool) and lo <= value <= hi):
            raise self.fail(key, f"must be an integer in [{lo}, {hi}]")
        return value

    def vector(self, key: str, n: int | None = 3, lo: float = -math.inf) -> tuple[float, ...]:
        value = self._get(key)
        ok = isinstance(value, list) and (n is None or len(value) == n)
        ok = ok and all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v >= lo
            for v in value
        )
        if not ok:
            size = f"{n} numbers" if n is not None else "a list of numbers"
            floor = f" >= {lo:g}" if lo > -math.inf else ""
            raise self.fail(key, f"must be {size}{floor}")
        return tuple(float(v) for v in value)

    def check_no_extra(self) -> None:
        extra = sorted(set(self.data) - self.read)
        if extra:
            raise VehicleFileError(f"{self.file}: {self._key(extra[0])}: unknown key")


def _rotors(airframe: _Section) -> tuple[tuple[float, float, float], ...]:
    """Rotor hub positions in Q from the arm length and the layout (``plus`` or ``x``),
    numbered clockwise seen from above starting at the front (plus) or front-right (x)."""
    arm = airframe.number("arm_length_m", 0.0, open_lo=True)
    layout = airframe.text("rotor_layout")
    if layout not in ("plus", "x"):
        raise airframe.fail("rotor_layout", "must be 'plus' or 'x'")
    first = 0.0 if layout == "plus" else math.pi / 4.0
    angles = [first + k * math.pi / 2.0 for k in range(4)]  # clockwise from above, NED: +y right
    return tuple((arm * math.cos(a), arm * math.sin(a), 0.0) for a in angles)


def _airframe(root: _Section, name: str) -> VehicleParams:
    a = root.section("airframe")
    params = VehicleParams(
        name=name,
        mass_kg=a.number("mass_kg", 0.0, open_lo=True),
        inertia_diag_Q=a.vector("inertia_diag_Q", lo=1e-9),  # type: ignore[arg-type]
        inertia_products_Q=a.vector("inertia_products_Q"),  # type: ignore[arg-type]
        rotor_positions_Q=_rotors(a),  # type: ignore[arg-type]
        rotor_yaw_signs=a.vector("rotor_yaw_signs", 4),  # type: ignore[arg-type]
        k_thrust=a.number("k_thrust", 0.0, open_lo=True),
        k_torque=a.number("k_torque", 0.0, open_lo=True),
        motor_time_constant_s=a.number("motor_time_constant_s", 0.0, open_lo=True),
        rotor_speed_min=a.number("rotor_speed_min", 0.0),
        rotor_speed_max=a.number("rotor_speed_max", 0.0, open_lo=True),
        rotor_speed_idle=a.number("rotor_speed_idle", 0.0),
        drag_linear_Q=a.vector("drag_linear_Q", lo=0.0),  # type: ignore[arg-type]
        drag_quadratic_Q=a.vector("drag_quadratic_Q", lo=0.0),  # type: ignore[arg-type]
        rest_height_m=a.number("rest_height_m", 0.0),
        body_radius_m=a.number("body_radius_m", 0.0, open_lo=True),
    )
    a.check_no_extra()
    if sorted(params.rotor_yaw_signs) != [-1.0, -1.0, 1.0, 1.0]:
        raise a.fail("rotor_yaw_signs", "must be two 1 and two -1")
    if not params.rotor_speed_min <= params.rotor_speed_idle < params.rotor_speed_max:
        raise a.fail("rotor_speed_idle", "must be in [rotor_speed_min, rotor_speed_max)")
    if params.thrust_max_N <= params.weight_N:
        raise a.fail("rotor_speed_max", "gives no more thrust than the weight")
    return params


def _gains(root: _Section) -> tuple[TrackerGains, AttitudeGains]:
    g = root.section("gains")
    t = g.section("tracker")
    tracker = TrackerGains(
        k_p=t.vector("k_p", lo=0.0),  # type: ignore[arg-type]
        k_i=t.vector("k_i", lo=0.0),  # type: ignore[arg-type]
        k_d=t.vector("k_d", lo=0.0),  # type: ignore[arg-type]
        integral_limit=t.vector("integral_limit", lo=0.0),  # type: ignore[arg-type]
        max_tilt_rad=math.radians(t.number("max_tilt_deg", 0.0, 80.0, open_lo=True)),
        max_climb_accel=t.number("max_climb_accel", 0.0, open_lo=True),
        max_yaw_rate=math.radians(t.number("max_yaw_rate_deg", 0.0, open_lo=True)),
        thrust_min_fraction=t.number("thrust_min_fraction", 0.0, 1.0),
    )
    t.check_no_extra()
    att = g.section("attitude")
    attitude = AttitudeGains(
        k_angle=att.vector("k_angle", lo=0.0),  # type: ignore[arg-type]
        k_rate=att.vector("k_rate", lo=0.0),  # type: ignore[arg-type]
    )
    att.check_no_extra()
    g.check_no_extra()
    return tracker, attitude


def _camera(root: _Section) -> tuple[CameraModel, CameraMount]:
    c = root.section("camera")
    try:
        camera = CameraModel(
            model=c.text("model"),
            width=c.integer("width", 8, 8192),
            height=c.integer("height", 8, 8192),
            fx=c.number("fx", 0.0, open_lo=True),
            fy=c.number("fy", 0.0, open_lo=True),
            cx=c.number("cx"),
            cy=c.number("cy"),
            distortion_model=c.text("distortion_model"),
            distortion=c.vector("distortion", None),
            depth_scale_m=c.number("depth_scale_m", 0.0, open_lo=True),
            depth_min_m=c.number("depth_min_m", 0.0, open_lo=True),
            depth_max_m=c.number("depth_max_m", 0.0, open_lo=True),
            rate_hz=c.number("rate_hz", 0.0, 1000.0, open_lo=True),
        )
    except CameraModelError as exc:
        raise VehicleFileError(f"{c.file}: camera: {exc}") from exc
    c.check_no_extra()
    m = root.section("mount")
    mount = CameraMount(
        yaw_right_rad=math.radians(m.number("yaw_deg", -180.0, 180.0)),
        pitch_down_rad=math.radians(m.number("pitch_deg", -90.0, 90.0)),
        roll_optical_rad=math.radians(m.number("roll_deg", -180.0, 180.0)),
        p_QC_Q=(m.number("x_m", -2.0, 2.0), m.number("y_m", -2.0, 2.0), m.number("z_m", -2.0, 2.0)),
    )
    m.check_no_extra()
    return camera, mount


def _limits(root: _Section) -> SpeedLimits:
    lim = root.section("limits")
    limits = SpeedLimits(
        max_speed_xy_mps=lim.number("max_speed_xy_mps", 0.0, 20.0, open_lo=True),
        max_speed_z_mps=lim.number("max_speed_z_mps", 0.0, 10.0, open_lo=True),
        max_yaw_rate=math.radians(lim.number("max_yaw_rate_deg", 0.0, 720.0, open_lo=True)),
    )
    lim.check_no_extra()
    return limits


def parse_vehicle(data: Any, source: str, sha256: str = "") -> VehicleDescription:
    """Validate a decoded vehicle file into a :class:`VehicleDescription`."""
    root = _Section(data, "", source)
    if root.text("format") != FORMAT:
        raise root.fail("format", f"must be {FORMAT!r}")
    name = root.text("name")
    airframe = _airframe(root, name)
    tracker, attitude = _gains(root)
    camera, mount = _camera(root)
    limits = _limits(root)
    sources = root.section("sources")
    for key in sources.data:
        sources.text(key)
    description = root.text("description")
    root.check_no_extra()
    return VehicleDescription(
        name, description, airframe, tracker, attitude, camera, mount, limits, source, sha256
    )


def vehicle_path(name_or_path: str | Path) -> Path:
    """The file of a vehicle name (``assets/vehicles/<name>.json``) or a path to a file."""
    path = Path(name_or_path)
    if path.suffix == ".json" or path.parent != Path("."):
        return path
    try:
        return assets_dir() / "vehicles" / f"{name_or_path}.json"
    except AssetError as exc:
        raise VehicleFileError(str(exc)) from exc


def available_vehicles() -> list[str]:
    """Names of the vehicles shipped in ``assets/vehicles/``."""
    try:
        return sorted(p.stem for p in (assets_dir() / "vehicles").glob("*.json"))
    except AssetError:
        return []


def load_vehicle(name_or_path: str | Path = DEFAULT_VEHICLE) -> VehicleDescription:
    """Read and validate a vehicle by name or from a file path (module docstring)."""
    path = vehicle_path(name_or_path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError as exc:
        known = ", ".join(available_vehicles()) or "none"
        raise VehicleFileError(
            f"vehicle file {path} does not exist (shipped vehicles: {known})"
        ) from exc
    except OSError as exc:
        raise VehicleFileError(f"cannot read vehicle file {path}: {exc.strerror}") from exc
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise VehicleFileError(f"{path}: not valid JSON ({exc})") from exc
    return parse_vehicle(data, str(path), hashlib.sha256(raw).hexdigest())


@functools.cache
def default_vehicle() -> VehicleDescription:
    """The :data:`DEFAULT_VEHICLE` description (read once)."""
    return load_vehicle(DEFAULT_VEHICLE)
