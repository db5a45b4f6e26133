"""Training scenarios: the task a trainee flies in ``hapteleop train --scenario NAME``.

A training scenario is a JSON file ``assets/scenarios/<name>.json`` (format in
docs/training.md): the arena (a name in ``assets/arenas``), the start pose of the vehicle on
the floor (x, y in W [m], yaw [deg], NED: positive turns the nose clockwise seen from above),
a time limit [s] of drone time, the task (one of :class:`TaskKind`) and the plan of the
scripted hand that flies it with ``--demo`` (:class:`DemoPlan`). :func:`load_training_scenario`
validates a file into the frozen dataclasses below and raises :class:`ScenarioFileError`, one
line naming the file and the key, on anything wrong.

Not to be confused with the batch simulator's scripted flights
(:mod:`drone_link.sim.scenarios`, ``hapteleop simulate --scenario``), which script the
operator's commands in time; a training scenario only says where to start and what to do.

Positions are in W (NWU, the arena's frame, origin on the floor at the room centre) [m].
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Any, TypeVar

from drone_link.assets import AssetError, asset_path, assets_dir
from drone_link.errors import DroneLinkError
from station.errors import StationError
from station.training_sim import lateral_clearance, load_arena

XY = tuple[float, float]
XYZ = tuple[float, float, float]

SCENARIO_VERSION = 1
"""Format version of the scenario files this hapteleop reads."""


class ScenarioFileError(StationError, ValueError):
    """A training scenario is unknown, or its file is missing, malformed or inconsistent."""


class TaskKind(StrEnum):
    """What the trainee has to do."""

    APPROACH = "approach"
    """Approach an obstacle and hold in a zone in front of it, the camera on it (paper §4)."""
    SLALOM = "slalom"
    """Fly through gates, in order."""
    LANDING = "landing"
    """Land on a pad."""
    CORRIDOR = "corridor"
    """Fly a corridor end to end, keeping to its centre line."""


@dataclass(frozen=True)
class Zone:
    """An axis-aligned box ``[min_m, max_m]`` in W [m]."""

    min_m: XYZ
    max_m: XYZ

    def contains(self, p_W: Sequence[float]) -> bool:
        """True when ``p_W`` lies inside (borders included)."""
        return all(lo <= p <= hi for lo, p, hi in zip(self.min_m, p_W, self.max_m, strict=True))

    @property
    def centre_m(self) -> XYZ:
        lo, hi = self.min_m, self.max_m
        return (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2]))


@dataclass(frozen=True)
class ApproachTask:
    """Hold ``hold_s`` without a break inside ``zone`` with the camera's heading within
    ``max_heading_error_deg`` of the bearing to ``face_xy_m`` (the obstacle)."""

    zone: Zone
    face_xy_m: XY
    hold_s: float
    max_heading_error_deg: float
    kind: TaskKind = TaskKind.APPROACH


@dataclass(frozen=True)
class Gate:
    """A gate: the horizontal segment between its posts ``a_xy_m`` and ``b_xy_m`` in W [m]."""

    a_xy_m: XY
    b_xy_m: XY

    @property
    def centre_xy_m(self) -> XY:
        return (0.5 * (self.a_xy_m[0] + self.b_xy_m[0]), 0.5 * (self.a_xy_m[1] + self.b_xy_m[1]))


@dataclass(frozen=True)
class SlalomTask:
    """Pass the ``gates`` in their order (the path of O_Q crosses each segment)."""

    gates: tuple[Gate, ...]
    kind: TaskKind = TaskKind.SLALOM


@dataclass(frozen=True)
class LandingTask:
    """Land (the drone reports ``landed`` after flying) within ``pad_radius_m`` of
    ``pad_xy_m``."""

    pad_xy_m: XY
    pad_radius_m: float
    kind: TaskKind = TaskKind.LANDING


@dataclass(frozen=True)
class CorridorTask:
    """Fly from ``from_xy_m`` to ``to_xy_m`` (past the end line), within ``half_width_m`` of
    the centre line between them."""

    from_xy_m: XY
    to_xy_m: XY
    half_width_m: float
    kind: TaskKind = TaskKind.CORRIDOR

    @property
    def length_m(self) -> float:
        return math.dist(self.from_xy_m, self.to_xy_m)


Task = ApproachTask | SlalomTask | LandingTask | CorridorTask


@dataclass(frozen=True)
class DemoPlan:
    """How ``--demo``'s scripted hand flies the scenario: after take-off, through
    ``waypoints_m`` (W [m], the height included) at up to ``speed_mps``, the camera toward the
    next waypoint; at the last one it turns the camera to ``look_at_xy_m`` (None: keeps its
    heading) and holds there, or lands when ``land``."""

    waypoints_m: tuple[XYZ, ...]
    speed_mps: float
    look_at_xy_m: XY | None = None
    land: bool = False


@dataclass(frozen=True)
class TrainingScenario:
    """One training scenario (see the module docstring); ``name`` is its file's stem."""

    name: str
    title: str
    description: str
    arena: str
    start_xy_m: XY
    start_yaw_deg: float
    time_limit_s: float
    task: Task
    demo: DemoPlan

    def start_option(self) -> str:
        """``--start=X,Y,YAW_DEG`` of ``hapteleop drone --sim``."""
        x, y = self.start_xy_m
        return f"--start={x},{y},{self.start_yaw_deg}"


# --- parsing ---------------------------------------------------------------------------------
T = TypeVar("T")


class _Reader:
    """Typed access to one JSON object with errors that name the file and the key."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise ScenarioFileError(f"{where}: expected a JSON object")
        self.data = data
        self.where = where

    def fail(self, key: str, what: str) -> ScenarioFileError:
        return ScenarioFileError(f"{self.where}.{key}: {what}")

    def get(self, key: str, convert: Callable[[Any], T], default: T | None = None) -> T:
        if key not in self.data:
            if default is None:
                raise self.fail(key, "missing")
            return default
        try:
            return convert(self.data[key])
        except (TypeError, ValueError) as exc:
            raise self.fail(key, str(exc)) from None

    def child(self, key: str) -> _Reader:
        if key not in self.data:
            raise self.fail(key, "missing")
        return _Reader(self.data[key], f"{self.where}.{key}")

    def check_keys(self, allowed: set[str]) -> None:
        unknown = sorted(set(self.data) - allowed)
        if unknown:
            raise ScenarioFileError(f"{self.where}: unknown keys {unknown}")


def _number(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"expected a finite number, got {value!r}")
    return float(value)


def _positive(value: Any) -> float:
    x = _number(value)
    if x <= 0.0:
        raise ValueError(f"must be > 0, got {value!r}")
    return x


def _vector(n: int) -> Callable[[Any], tuple[float, ...]]:
    def convert(value: Any) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != n:
            raise ValueError(f"expected {n} numbers, got {value!r}")
        return tuple(_number(v) for v in value)

    return convert


def _xy(value: Any) -> XY:
    x, y = _vector(2)(value)
    return (x, y)


def _xyz(value: Any) -> XYZ:
    x, y, z = _vector(3)(value)
    return (x, y, z)


def _text(value: Any) -> str:
    if not isinstance(value, str):
        raise ValueError(f"expected a string, got {value!r}")
    return value


def _zone(r: _Reader) -> Zone:
    r.check_keys({"min_m", "max_m"})
    zone = Zone(r.get("min_m", _xyz), r.get("max_m", _xyz))
    if any(lo >= hi for lo, hi in zip(zone.min_m, zone.max_m, strict=True)):
        raise ScenarioFileError(f"{r.where}: max_m must exceed min_m on every axis")
    return zone


def _gates(value: Any) -> tuple[Gate, ...]:
    if not isinstance(value, list) or not value:
        raise ValueError("expected a non-empty list of gates")
    gates = []
    for i, item in enumerate(value):
        if not isinstance(item, list) or len(item) != 2:
            raise ValueError(f"gate {i}: expected two posts [[x, y], [x, y]], got {item!r}")
        gate = Gate(_xy(item[0]), _xy(item[1]))
        if math.dist(gate.a_xy_m, gate.b_xy_m) < 0.1:
            raise ValueError(f"gate {i}: its posts are less than 0.1 m apart")
        gates.append(gate)
    return tuple(gates)


def _task(r: _Reader) -> Task:
    kind = r.get("kind", TaskKind)
    if kind is TaskKind.APPROACH:
        r.check_keys({"kind", "zone", "face_xy_m", "hold_s", "max_heading_error_deg"})
        error_deg = r.get("max_heading_error_deg", _positive)
        if error_deg > 180.0:
            raise r.fail("max_heading_error_deg", f"must be at most 180, got {error_deg:g}")
        return ApproachTask(
            _zone(r.child("zone")), r.get("face_xy_m", _xy), r.get("hold_s", _positive), error_deg
        )
    if kind is TaskKind.SLALOM:
        r.check_keys({"kind", "gates"})
        return SlalomTask(r.get("gates", _gates))
    if kind is TaskKind.LANDING:
        r.check_keys({"kind", "pad_xy_m", "pad_radius_m"})
        return LandingTask(r.get("pad_xy_m", _xy), r.get("pad_radius_m", _positive))
    r.check_keys({"kind", "from_xy_m", "to_xy_m", "half_width_m"})
    task = CorridorTask(
        r.get("from_xy_m", _xy), r.get("to_xy_m", _xy), r.get("half_width_m", _positive)
    )
    if task.length_m < 0.5:
        raise ScenarioFileError(f"{r.where}: from_xy_m and to_xy_m are less than 0.5 m apart")
    return task


def _demo(r: _Reader) -> DemoPlan:
    r.check_keys({"waypoints_m", "speed_mps", "look_at_xy_m", "land"})

    def waypoints(value: Any) -> tuple[XYZ, ...]:
        if not isinstance(value, list) or not value:
            raise ValueError("expected a non-empty list of [x, y, z]")
        return tuple(_xyz(v) for v in value)

    def flag(value: Any) -> bool:
        if not isinstance(value, bool):
            raise ValueError(f"expected true or false, got {value!r}")
        return value

    look_at = r.get("look_at_xy_m", _xy) if "look_at_xy_m" in r.data else None
    return DemoPlan(
        r.get("waypoints_m", waypoints), r.get("speed_mps", _positive), look_at,
        r.get("land", flag, False),
    )  # fmt: skip


def parse_training_scenario(data: Any, name: str, source: str) -> TrainingScenario:
    """Validate a decoded scenario file (``source`` names it in errors) into a
    :class:`TrainingScenario` called ``name``; its arena is loaded to check that the start,
    the task's points and the demo's waypoints lie in free space."""
    r = _Reader(data, source)
    r.check_keys(
        {"version", "title", "description", "arena", "start", "time_limit_s", "task", "demo"}
    )
    version = r.get("version", _number, float(SCENARIO_VERSION))
    if version != SCENARIO_VERSION:
        raise r.fail(
            "version", f"{version:g} is not supported (this hapteleop reads {SCENARIO_VERSION})"
        )
    start = r.child("start")
    start.check_keys({"xy_m", "yaw_deg"})
    scenario = TrainingScenario(
        name=name,
        title=r.get("title", _text),
        description=r.get("description", _text, ""),
        arena=r.get("arena", _text),
        start_xy_m=start.get("xy_m", _xy),
        start_yaw_deg=start.get("yaw_deg", _number),
        time_limit_s=r.get("time_limit_s", _positive),
        task=_task(r.child("task")),
        demo=_demo(r.child("demo")),
    )
    _check_in_arena(scenario, source)
    return scenario


def _points(scenario: TrainingScenario) -> list[tuple[str, XYZ]]:
    """The points of a scenario that must lie in free space, with their keys."""
    x, y = scenario.start_xy_m
    points = [("start.xy_m", (x, y, 0.5))]
    task = scenario.task
    if isinstance(task, ApproachTask):
        points.append(("task.zone", task.zone.centre_m))
    elif isinstance(task, SlalomTask):
        points += [(f"task.gates[{i}]", (*g.centre_xy_m, 1.0)) for i, g in enumerate(task.gates)]
    elif isinstance(task, LandingTask):
        points.append(("task.pad_xy_m", (*task.pad_xy_m, 0.5)))
    else:
        points += [
            ("task.from_xy_m", (*task.from_xy_m, 1.0)),
            ("task.to_xy_m", (*task.to_xy_m, 1.0)),
        ]
    points += [(f"demo.waypoints_m[{i}]", w) for i, w in enumerate(scenario.demo.waypoints_m)]
    return points


def _check_in_arena(scenario: TrainingScenario, source: str) -> None:
    try:
        arena = load_arena(scenario.arena)
    except DroneLinkError as exc:
        raise ScenarioFileError(f"{source}.arena: {exc}") from None
    clearance = lateral_clearance(arena)
    for key, p in _points(scenario):
        if clearance(p) <= 0.0 or p[2] <= 0.0:
            raise ScenarioFileError(
                f"{source}.{key}: {p} is not in free space of the arena {scenario.arena!r}"
            )


def training_scenario_names() -> list[str]:
    """Names of the scenarios under ``assets/scenarios`` (empty when there are none)."""
    try:
        root = assets_dir() / "scenarios"
    except AssetError:
        return []
    return sorted(p.stem for p in root.glob("*.json"))


def load_training_scenario(name_or_path: str | Path) -> TrainingScenario:
    """The scenario ``name_or_path``: a name in ``assets/scenarios`` or a ``.json`` file.
    Raises :class:`ScenarioFileError` (one line) when it is unknown or invalid."""
    path = Path(name_or_path)
    if path.suffix != ".json":
        try:
            path = asset_path("scenarios", f"{name_or_path}.json")
        except AssetError:
            known = ", ".join(training_scenario_names()) or "none"
            raise ScenarioFileError(
                f"unknown scenario {str(name_or_path)!r} (known: {known})"
            ) from None
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioFileError(f"scenario file {path}: {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScenarioFileError(f"{path}: not valid JSON ({exc})") from None
    return parse_training_scenario(data, path.stem, str(path))
