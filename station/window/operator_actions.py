"""What the operator can do from the station window, as a Qt-free interface.

The window calls these methods on the GUI thread; an implementation must return quickly (queue
the request to the link thread or the haptic loop, never block on the network or the device)
and raise a :class:`station.errors.StationError` (or a ``DroneLinkError`` / ``HapticsError``)
with a message for the operator when it cannot; the window shows the message in its log.
"""

from __future__ import annotations

from typing import Protocol

from haptics.force_shaping import Vec3
from station.settings import Settings


class StationActions(Protocol):
    """Operator actions (flight requests go to the drone's flight-mode machine)."""

    def arm(self) -> None:
        """Request ARMED (motors idle) from LANDED."""

    def take_off(self) -> None:
        """Request the automatic take-off (TAKING_OFF, then FLYING under velocity control)."""

    def land(self) -> None:
        """Request the automatic landing."""

    def emergency_stop(self) -> None:
        """Cut the motors now (EMERGENCY)."""

    def set_hand_target(self, p_D: Vec3 | None) -> None:
        """Training: where the trainee's hand pulls the virtual handle [m, D]; None lets go."""

    def reset_training(self, arena: str, scenario: str) -> None:
        """Training: restart the simulated flight in ``arena`` (name under assets/arenas) with
        ``scenario`` (a name of ``drone_link.sim.scenarios.SCENARIOS``; "" for none)."""

    def apply_settings(self, settings: Settings) -> None:
        """Use new gains / device / display settings (already validated and saved)."""
