"""The one module of the operator side that imports the simulator (a pyproject.toml contract):
what ``train`` and ``experiment`` need to launch the simulated drone (``hapteleop drone
--sim``) for training: the arena check, the scripted scenarios and their start poses.

Everything else the station knows about the drone comes over the link or from the flight log
(``/drone/camera_info``, ``/drone/vehicle_info``, the session metadata).
"""

from __future__ import annotations

import math

from drone_link.sim.arena import load_arena
from drone_link.sim.scenarios import SCENARIOS, Scenario, get_scenario

__all__ = ["SCENARIO_NAMES", "Scenario", "check_arena", "get_scenario", "start_option"]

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
