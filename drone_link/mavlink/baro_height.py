"""The bridge's height above the floor from the board's barometer (``HIGHRES_IMU``'s
``pressure_alt``): the altitude above a reference that follows the floor's pressure altitude
while the vehicle stands (the weather and the room's pressure drift; a take-off starts from
the floor it stood on)."""

from __future__ import annotations

FLOOR_GAIN = 0.02
"""Share of the difference the floor reference moves per control step on the ground."""


class BaroHeight:
    """Height [m] above the point where the vehicle last stood."""

    def __init__(self) -> None:
        self.pressure_alt_m = 0.0
        """The newest pressure altitude [m] (set per IMU sample)."""
        self._floor_m: float | None = None

    def on_ground(self) -> None:
        """A control step on the ground: the floor reference follows the pressure altitude."""
        floor = self._floor_m
        self._floor_m = (
            self.pressure_alt_m
            if floor is None
            else floor + FLOOR_GAIN * (self.pressure_alt_m - floor)
        )

    def height_m(self) -> float:
        """The pressure altitude above the floor reference [m] (0 at the first call)."""
        if self._floor_m is None:
            self._floor_m = self.pressure_alt_m
        return self.pressure_alt_m - self._floor_m
