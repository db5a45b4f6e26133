"""Watchdog timeline: 200 ms without a command → hold, 2 s without any message → land; a
stall of the drone's own checks is not the station's silence."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.link.watchdog import Watchdog, WatchdogAction, WatchdogConfig

CONFIG = WatchdogConfig(command_timeout_s=0.2, link_timeout_s=2.0)


def test_starts_in_hold_and_lands_when_no_station_ever_speaks() -> None:
    dog = Watchdog(CONFIG, t0=10.0)
    assert dog.action is WatchdogAction.HOLD
    actions = {round(t, 3): dog.update(t) for t in np.arange(10.0, 13.0, 0.004)}
    assert [(t, a) for t, a in actions.items() if a is not None] == [(12.004, WatchdogAction.LAND)]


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


def test_a_stall_of_the_checks_is_not_silence_of_the_station() -> None:
    """Commands at 100 Hz; the drone stops checking (and reading) for 2.5 s, then reads the
    queued commands: neither hold nor land."""
    dog = Watchdog(CONFIG, t0=0.0)
    for t in np.arange(0.0, 1.0, 0.01):
        dog.on_command(float(t))
        dog.update(float(t))
    assert dog.action is WatchdogAction.FLY
    assert dog.update(3.5) is None  # the first check after the stall, before reading
    dog.on_command(3.501)
    assert dog.update(3.501) is None
    assert dog.action is WatchdogAction.FLY


def test_after_a_stall_real_silence_still_holds_then_lands_on_time() -> None:
    dog = Watchdog(CONFIG, t0=0.0)
    dog.on_command(0.99)
    dog.update(0.99)
    dog.update(3.5)  # stalled 2.51 s: 2.46 s of it excused, 0.05 s counted
    transitions = []
    for t in np.arange(3.504, 7.0, 0.004):
        action = dog.update(float(t))
        if action is not None:
            transitions.append((round(float(t), 3), action))
    # silence counted from 0.99 + 2.46 = 3.45 s
    assert transitions == [(3.652, WatchdogAction.HOLD), (5.452, WatchdogAction.LAND)]
    assert dog.reason(5.452).startswith("link lost: no valid message from the station for 2.0")


def test_a_slow_check_loop_still_lands_only_later() -> None:
    """Checks 100 ms apart (a pathologically slow drone): silence counts at half speed."""
    dog = Watchdog(CONFIG, t0=0.0)
    landed = next(t for t in np.arange(0.1, 10.0, 0.1) if dog.update(float(t)) is not None)
    assert landed == pytest.approx(4.05, abs=0.06)  # 2 s counted of 4 s


@pytest.mark.parametrize(
    "command, link, gap", [(0.0, 2.0, 0.05), (0.3, 0.2, 0.05), (-1.0, 2.0, 0.05), (0.2, 2.0, 0.2)]
)
def test_config_rejects_inconsistent_timeouts(command: float, link: float, gap: float) -> None:
    with pytest.raises(ValueError):
        WatchdogConfig(command_timeout_s=command, link_timeout_s=link, max_check_gap_s=gap)
