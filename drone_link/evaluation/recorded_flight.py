"""A recorded flight put back in its arena and scenario, for the analysis of its log
(``hapteleop experiment``'s summary): the body's clearance along the recorded ground truth,
and the scenario's command segments.

Positions are in W (NWU, the arena's frame) [m]; times in drone time [s].
"""

from __future__ import annotations

import numpy as np

from drone_link.sim.arena import load_arena
from drone_link.sim.scenarios import CommandSegment, get_scenario
from drone_link.sim.simulated_drone import lateral_clearance


def body_clearance_m(arena_name: str, p_W: np.ndarray, body_radius_m: float) -> np.ndarray:
    """(N,) distance [m] from the body surface (a sphere of ``body_radius_m`` about each
    position of ``p_W`` (N, 3)) to the nearest wall, the ceiling or a box of the arena
    ``arena_name``; the floor is excluded, negative inside an obstacle."""
    arena = load_arena(arena_name)
    centre = np.array([lateral_clearance(arena, p) for p in np.asarray(p_W, float).reshape(-1, 3)])
    return centre - body_radius_m


def scenario_segments(name: str, camera_heading_rad: float) -> tuple[CommandSegment, ...]:
    """The command segments of the scenario ``name`` for a camera looking
    ``camera_heading_rad`` (α of eq. 9) right of the nose."""
    return get_scenario(name, camera_heading_rad).segments
