"""Watchdog timeline: 200 ms without a command → hold, 2 s without any message → land."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.link.watchdog import Watchdog, WatchdogAction, WatchdogConfig

CONFIG = WatchdogConfig(command_timeout_s=0.2, link_timeout_s=2.0)


def test_starts_in_hold_and_lands_when_no_station_ever_speaks() -> None:
    dog = Watchdog(CONFIG, t0=10.0)
    assert dog.action is WatchdogAction.HOLD
    assert dog.update(11.99) is None
    assert dog.update(12.01) is WatchdogAction.LAND
    assert dog.update(13.0) is None


def test_timeline_fly_hold_land_and_recovery() -> None:
    """Commands at 100 Hz until t = 1 s, then heartbeats at 10 Hz until 3 s, then silence."""
    dog = Watchdog(CONFIG, t0=0.0)
    transitions = []
    for t in np.arange(0.0, 6.0, 0.001):
        t = round(float(t), 3)
        if t <= 1.0 and round(t * 1000) % 10 == 0:
            dog.on_command(t)
        elif 1.0 < t <= 3.0 and round(t * 1000) % 100 == 0:
            dog.on_link(t)
        action = dog.update(t)
        if action is not None:
            transitions.append((t, action))
    assert transitions == [
        (0.0, WatchdogAction.FLY),
        (1.201, WatchdogAction.HOLD),
        (5.001, WatchdogAction.LAND),
    ]
    dog.on_command(7.0)
    assert dog.update(7.0) is WatchdogAction.FLY


def test_heartbeats_alone_never_make_it_fly() -> None:
    dog = Watchdog(CONFIG, t0=0.0)
    for t in np.arange(0.0, 5.0, 0.1):
        dog.on_link(float(t))
        assert dog.update(float(t)) in (None, WatchdogAction.HOLD)
    assert dog.action is WatchdogAction.HOLD


@pytest.mark.parametrize("command, link", [(0.0, 2.0), (0.3, 0.2), (-1.0, 2.0)])
def test_config_rejects_inconsistent_timeouts(command: float, link: float) -> None:
    with pytest.raises(ValueError):
        WatchdogConfig(command_timeout_s=command, link_timeout_s=link)
