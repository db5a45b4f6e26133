"""The arena the map draws, looked up by name: the station's one use of the simulator's arena
files outside the training launcher (the arena is the simulated world; a real flight has none).

``train`` names its arena in the flight log's ``session`` metadata (``arena``); the live window
and the replay viewer look it up here and hand it to :class:`station.arena_map.ArenaMap`.
"""

from __future__ import annotations

from collections.abc import Mapping

from drone_link.assets import AssetError
from drone_link.sim.arena import Arena, ArenaError, load_arena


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
