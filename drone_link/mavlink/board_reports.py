"""The board's reports as the bridge's status (docs/real_vehicle.md, When something goes
wrong): a ``COMMAND_ACK`` that refuses becomes a one-line ``DroneStatus.reason`` with the
``STATUSTEXT`` that came within a second before or after it, critical status texts and a low
battery become reasons, and every reason the bridge gives by itself (board or camera silent,
a failsafe) is counted in ``DroneStatus.autonomous_changes`` on top of the mode machine's."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from drone_link.mavlink.connection import mavlink
from drone_link.messages import DroneStatus

TEXT_PAIRING_S = 1.0
"""A refusal and a ``STATUSTEXT`` this close [s, companion clock] belong together."""
BATTERY_LOW_PERCENT = 20
"""``SYS_STATUS.battery_remaining`` [%] below which the battery is reported low."""

_RESULTS = {
    mavlink.MAV_RESULT_TEMPORARILY_REJECTED: "temporarily rejected",
    mavlink.MAV_RESULT_DENIED: "denied",
    mavlink.MAV_RESULT_UNSUPPORTED: "unsupported",
    mavlink.MAV_RESULT_FAILED: "failed",
}
_COMMANDS = {
    mavlink.MAV_CMD_COMPONENT_ARM_DISARM: "arm/disarm",
    mavlink.MAV_CMD_DO_SET_MODE: "offboard",
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL: "message interval",
}


class BoardReports:
    """The reasons of the bridge's status. ``clock``: the companion's clock [s];
    ``system``, ``component``: the bridge's ids (an ack addressed elsewhere is not ours)."""

    def __init__(self, clock: Callable[[], float], system: int, component: int) -> None:
        self._clock = clock
        self._ours = ((0, system), (0, component))
        self._last_text = ("", -math.inf)
        """The newest ``STATUSTEXT`` and when it arrived [s, companion clock]."""
        self._refusal: tuple[str, float] | None = None
        """A refusal whose STATUSTEXT has not arrived yet, and when [s, companion clock]."""
        self._battery_low = False
        self._reason = ""
        self._own_changes = 0
        self._seen_mode_changes = 0

    def autonomous(self, reason: str) -> None:
        """The bridge changed what the vehicle does by itself (or the board did): ``reason``
        is the status's reason from now on and counts as one more autonomous change."""
        self._reason = reason
        self._own_changes += 1

    def recent_text(self) -> str:
        """`` (TEXT)`` of a ``STATUSTEXT`` of the last second, else ``""``."""
        text, t_s = self._last_text
        return f" ({text})" if text and self._clock() - t_s < TEXT_PAIRING_S else ""

    def addressed_to_us(self, ack: Any) -> bool:
        """Whether ``COMMAND_ACK`` ``ack`` answers the bridge (or everyone): a router such as
        MAVProxy forwards the acks of every client."""
        return ack.target_system in self._ours[0] and ack.target_component in self._ours[1]

    def on_ack(self, ack: Any) -> None:
        """A ``COMMAND_ACK`` of ours: a refusal becomes the reason, with its status text when
        that came first, or when it follows within a second (:meth:`on_statustext`)."""
        if ack.result not in _RESULTS:
            return
        what = _COMMANDS.get(ack.command, f"command {ack.command}")
        refusal, text = f"board refused {what}: {_RESULTS[ack.result]}", self.recent_text()
        self.autonomous(refusal + text)
        self._refusal = None if text else (refusal, self._clock())

    def on_statustext(self, msg: Any) -> tuple[str, bool]:
        """A ``STATUSTEXT``: its text and whether it is critical (then a reason)."""
        text = str(msg.text).strip()
        now = self._clock()
        self._last_text = (text, now)
        if self._refusal is not None and now - self._refusal[1] < TEXT_PAIRING_S:
            self._reason = f"{self._refusal[0]} ({text})"  # the refusal's why, sent after it
            self._refusal = None
        critical = bool(msg.severity <= mavlink.MAV_SEVERITY_CRITICAL)
        if critical:
            self.autonomous(f"board: {text}")
        return text, critical

    def on_sys_status(self, msg: Any) -> None:
        """A ``SYS_STATUS``: a battery falling low is a reason (once until it recovers)."""
        low = 0 <= msg.battery_remaining < BATTERY_LOW_PERCENT
        if low and not self._battery_low:
            self.autonomous(f"board battery low: {msg.battery_remaining} % left")
        self._battery_low = low

    def status(self, status: DroneStatus, collisions: int) -> DroneStatus:
        """The mode machine's ``status`` with the newest reason of either, both counts of
        autonomous changes, and ``collisions`` more collisions (fc-sim's)."""
        if status.autonomous_changes != self._seen_mode_changes:
            self._seen_mode_changes = status.autonomous_changes
            self._reason = status.reason
        return dataclasses.replace(
            status,
            reason=self._reason,
            autonomous_changes=status.autonomous_changes + self._own_changes,
            collisions=status.collisions + collisions,
        )
