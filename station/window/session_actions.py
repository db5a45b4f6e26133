"""The station window's operator actions on a running
:class:`~station.processes.session.StationSession`,
and the poller that brings the haptic process's state into the window (Qt-free).

Flight requests go through the haptic process, the one station session that commands the
drone; the window only listens to the drone. Settings become a new haptic-loop configuration.
"""

from __future__ import annotations

from collections.abc import Callable

from drone_link.messages import ModeRequestKind
from haptics.force_shaping import Vec3
from station.errors import StationError
from station.processes.haptic_client import HapticClient
from station.settings import Settings, loop_config_from_settings
from station.teleop.haptic_loop import HapticLoopConfig
from station.window.telemetry_inbox import TelemetryInbox


class SessionActions:
    """:class:`station.window.operator_actions.StationActions` over a haptic-process client.

    ``on_reset`` (training) restarts the simulated flight with an arena and a scenario name.
    """

    def __init__(
        self,
        haptic: HapticClient,
        base_loop: HapticLoopConfig,
        on_reset: Callable[[str, str], None] | None = None,
    ) -> None:
        self.haptic = haptic
        self.base_loop = base_loop
        self.on_reset = on_reset

    def arm(self) -> None:
        self.haptic.request_mode(ModeRequestKind.ARM)

    def take_off(self) -> None:
        self.haptic.request_mode(ModeRequestKind.TAKE_OFF)

    def land(self) -> None:
        self.haptic.request_mode(ModeRequestKind.LAND)

    def emergency_stop(self) -> None:
        self.haptic.request_mode(ModeRequestKind.EMERGENCY_STOP)

    def set_hand_target(self, p_D: Vec3 | None) -> None:
        self.haptic.set_hand_target(p_D)

    def reset_training(self, arena: str, scenario: str) -> None:
        if self.on_reset is None:
            raise StationError("no reset here: only in training, and not during a scenario run")
        self.on_reset(arena, scenario)

    def apply_settings(self, settings: Settings) -> None:
        self.base_loop = loop_config_from_settings(settings, self.base_loop)
        self.haptic.set_loop_config(self.base_loop)


class HapticPoller:
    """Bridge poller: the haptic process's newest handle state, the commands it sent, its force
    state, its loop status and its errors, posted into the window's inbox (once per GUI tick)."""

    def __init__(self, haptic: HapticClient) -> None:
        self.haptic = haptic

    def __call__(self, inbox: TelemetryInbox) -> None:
        update = self.haptic.poll(newest_state_only=True)  # the window shows the newest
        for state in update.states:
            inbox.post(state)
        for command in update.commands:
            inbox.post(command)
        if update.status is not None:
            inbox.post_force_enabled(update.status.forces_on)
            inbox.post_loop(update.status)
        for text in update.errors:
            inbox.post_error(f"haptic loop: {text}")
