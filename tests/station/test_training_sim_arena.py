"""The map's arena looked up by name or from a log's metadata."""

from __future__ import annotations

from drone_link.sim.arena import load_arena
from station.training_sim import arena_from_metadata, arena_named


def test_the_arena_comes_from_a_name_or_a_logs_metadata_and_is_none_when_unknown() -> None:
    assert arena_named("paper") == load_arena("paper")
    assert arena_named("no_such_arena") is None
    assert arena_named("") is None
    assert arena_from_metadata({"session": {"arena": "paper"}}) == load_arena("paper")
    assert arena_from_metadata({"session": {"mode": "fly"}}) is None
