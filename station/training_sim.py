"""The one module of the operator side that imports the simulator (a pyproject.toml contract):
what ``train`` and ``experiment`` need to launch the simulated drone (``hapteleop drone
--sim``) for training: the arena check, the scripted scenarios and their start poses, the
names of the simulator's latency presets, and the arena the map draws (looked up by name; a
real flight has none).

Everything else the station knows about the drone comes over the link or from the flight log
(``/drone/camera_info``, ``/drone/vehicle_info``, the session metadata).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from drone_link.assets import AssetError
from drone_link.sim.arena import Arena, ArenaError, load_arena
from drone_link.sim.latency import LatencyPreset, OdometryTiming
from drone_link.sim.physics_loop import arena_arrays, clearance
from drone_link.sim.scenarios import SCENARIOS, Scenario, get_scenario

__all__ = [
    "SCENARIO_NAMES",
    "Arena",
    "Clearance",
    "LatencyPreset",
    "OdometryTiming",
    "Scenario",
    "arena_from_metadata",
    "arena_named",
    "check_arena",
    "get_scenario",
    "lateral_clearance",
    "load_arena",
    "start_option",
]

SCENARIO_NAMES: tuple[str, ...] = tuple(sorted(SCENARIOS))
"""Names of the simulator's scripted scenarios."""


def check_arena(name: str) -> None:
    """Raise a one-line :class:`~drone_link.errors.DroneLinkError` unless ``name`` (a name in
    assets/arenas or a file) is an arena the simulated drone can load, before it is launched."""
    load_arena(name)


def start_option(scenario: Scenario) -> str:
    """``--start=X,Y,YAW_DEG`` of ``hapteleop drone``: the scenario's start pose (x, y in W
    [m], yaw [deg])."""
    x, y = scenario.start_xy_W
    return f"--start={x},{y},{math.degrees(scenario.start_yaw)}"


Clearance = Callable[[Sequence[float]], float]
"""``p_W -> distance [m]`` (see :func:`lateral_clearance`)."""


def lateral_clearance(arena: Arena) -> Clearance:
    """The distance [m] from a point ``p_W`` (W) to the nearest wall, the ceiling or a box of
    ``arena`` (the floor, where the vehicle stands and lands, is excluded), as the simulator
    checks contacts; negative inside an obstacle or outside the room. The arena's arrays are
    made once, for the 100 Hz ground truth of a training score."""
    lo, hi, boxes = arena_arrays(arena)

    def distance(p_W: Sequence[float]) -> float:
        return float(clearance(lo, hi, boxes, p_W[0], p_W[1], p_W[2]))

    return distance


def arena_named(name: str | None) -> Arena | None:
    """The arena ``name`` (under ``assets/arenas`` or a file); None for no name or an arena
    that cannot be loaded here (the map then shows no walls)."""
    if not name:
        return None
    try:
        return load_arena(name)
    except (ArenaError, AssetError):
        return None


def arena_from_metadata(metadata: Mapping[str, Mapping[str, str]]) -> Arena | None:
    """The arena a flight log's ``session`` metadata names (``arena``, written by ``train``);
    None for a log that names none (a real flight), see :func:`arena_named`."""
    return arena_named(metadata.get("session", {}).get("arena"))
