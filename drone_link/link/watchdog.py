"""Drone-side link watchdog, pure logic on explicit times [s, the link server's
monotonic clock: wall time, never the simulated time of the vehicle].

* no valid :class:`~drone_link.messages.Command` for ``command_timeout_s`` (200 ms) → HOLD:
  hover in place (zero velocity);
* no valid message at all (command, mode request or heartbeat) for ``link_timeout_s`` (2 s)
  → LAND.

Silence is the station's, measured while the drone could listen: a message counts at the
time the server reads it, and the server checks every tick (4 ms). A longer interval between
two checks (more than ``max_check_gap_s``) means the drone's own link thread stalled — a
starved host, SIGSTOP — and messages sent meanwhile are still queued unread, so the excess is
not counted as silence: no landing while valid commands arrive.

The server reports each *transition* to the vehicle once (``hold_hover()``, ``land()``);
commands received later are forwarded again, and the vehicle's own mode machine decides
whether they move it (a landing vehicle ignores velocity commands).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum


class WatchdogAction(StrEnum):
    """What the link state asks of the vehicle."""

    FLY = "fly"
    """Commands are fresh: follow them."""
    HOLD = "hold"
    """Commands are stale, the station is alive: hover (zero velocity)."""
    LAND = "land"
    """The station is silent: land."""


@dataclass(frozen=True)
class WatchdogConfig:
    """Timeouts of :class:`Watchdog` [s]."""

    command_timeout_s: float = 0.2
    link_timeout_s: float = 2.0
    max_check_gap_s: float = 0.05
    """Longest interval between two checks [s] counted in full (see the module docstring)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.command_timeout_s <= self.link_timeout_s:
            raise ValueError("need 0 < command_timeout_s <= link_timeout_s")
        if not 0.0 < self.max_check_gap_s < self.command_timeout_s:
            raise ValueError("need 0 < max_check_gap_s < command_timeout_s")


class Watchdog:
    """Timers of the last valid command and the last valid message; starts in HOLD at ``t0``.

    At start the link counts as alive since ``t0``, so a server started without a station
    asks the (landed) vehicle to land after ``link_timeout_s``, which it must ignore.
    """

    def __init__(self, config: WatchdogConfig, t0: float) -> None:
        self.config = config
        self._last_command = -float("inf")
        self._last_link = t0
        self._last_check = t0
        self.action = WatchdogAction.HOLD

    def on_command(self, now: float) -> None:
        """A valid command was accepted at ``now``."""
        self._last_command = now
        self._last_link = now

    def on_link(self, now: float) -> None:
        """A valid non-command message (mode request, heartbeat) was accepted at ``now``."""
        self._last_link = now

    def reason(self, now: float) -> str:
        """Why the current action holds at ``now`` [s], in words for the operator's log."""
        c = self.config
        if self.action is WatchdogAction.LAND:
            return (
                f"link lost: no valid message from the station for {now - self._last_link:.2f} s"
                f" (watchdog lands after {c.link_timeout_s:g} s)"
            )
        if self.action is WatchdogAction.HOLD:
            silent = now - self._last_command
            since = "since the start" if math.isinf(silent) else f"for {silent:.2f} s"
            return (
                f"watchdog hold: no valid command {since} (hovers after {c.command_timeout_s:g} s)"
            )
        return "commands are fresh"

    def update(self, now: float) -> WatchdogAction | None:
        """Advance to ``now``; the new action when it changed, else ``None``."""
        stall = now - self._last_check - self.config.max_check_gap_s
        if stall > 0.0:  # the drone was not listening: move the older receipts forward
            if self._last_command <= self._last_check:
                self._last_command += stall
            if self._last_link <= self._last_check:
                self._last_link += stall
        self._last_check = now
        if now - self._last_link > self.config.link_timeout_s:
            action = WatchdogAction.LAND
        elif now - self._last_command > self.config.command_timeout_s:
            action = WatchdogAction.HOLD
        else:
            action = WatchdogAction.FLY
        if action is self.action:
            return None
        self.action = action
        return action
