"""The link panel shows the round trip, one-way delays, jitter and loss the station measured."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pytest

from drone_link.link.control import DroneHeartbeat
from drone_link.link.link_delay import LinkDelay

pytestmark = pytest.mark.gui


@dataclass(frozen=True)
class Stats:
    delay: LinkDelay
    latency_p50_s: float = 0.004
    latency_p99_s: float = 0.009
    uplink_loss: float = 0.021
    downlink_loss: float = 0.0
    link_lost: bool = False
    age_s: float = 0.01
    rates_hz: dict[str, float] = field(default_factory=dict)
    drone: DroneHeartbeat | None = None


def test_measured_timing_is_shown_with_both_ways() -> None:
    from ui.status_panel import link_timing_text

    delay = LinkDelay(40, 0.302, 0.351, 0.0, 0.149, 0.153, 0.0121)
    round_trip, one_way = link_timing_text(Stats(delay))
    assert round_trip == "RTT 302.0 ms / 351.0 ms, jitter 12.1 ms"
    assert one_way == "up 149.0 ms down 153.0 ms, loss 2.1 / 0.0 %"


def test_before_any_exchange_the_message_latency_is_shown() -> None:
    from ui.status_panel import link_timing_text

    nan = math.nan
    round_trip, _ = link_timing_text(Stats(LinkDelay(0, nan, nan, nan, nan, nan, 0.0)))
    assert round_trip == "p50 4.0 ms, p99 9.0 ms"


def test_commands_that_arrived_stale_are_shown_in_red() -> None:
    from ui.status_panel import link_timing_text

    delay = LinkDelay(40, 1.2, 1.4, 0.0, 0.6, 0.6, 0.01)
    _, one_way = link_timing_text(Stats(delay, drone=DroneHeartbeat(t=0.0, rejected_expired=7)))
    assert "7 commands arrived stale" in one_way and "#b22222" in one_way
