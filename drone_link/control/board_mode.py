"""The flight modes of a flight-controller board as a companion computer sees them (PX4's,
encoded on MAVLink by :mod:`drone_link.mavlink.px4`; simulated by
:mod:`drone_link.sim.board`)."""

from __future__ import annotations

from enum import StrEnum


class BoardMode(StrEnum):
    """A board's flight mode."""

    MANUAL = "manual"
    """Armed: motors at idle, nothing commanded (PX4's MANUAL without an RC)."""
    OFFBOARD = "offboard"
    """Follows the companion's streamed set-points."""
    TAKEOFF = "takeoff"
    HOLD = "hold"
    """PX4's AUTO_LOITER (MAVSDK's "hold")."""
    LAND = "land"
