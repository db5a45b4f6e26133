"""The impaired relay on a real link: the station measures the delay it puts on."""

from __future__ import annotations

import pytest
from link_test_helpers import running_server, wait_until
from link_vehicle_stub import StubVehicle

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.impairment import LinkImpairment, RelayConfig
from drone_link.link.relay import ImpairedRelay
from station.link_client import ClientConfig, LinkClient

pytestmark = pytest.mark.integration


def test_the_station_measures_the_round_trip_the_relay_adds() -> None:
    config = RelayConfig(
        uplink=LinkImpairment(0.12, 0.0, 0.0), downlink=LinkImpairment(0.12, 0.0, 0.1), seed=4
    )
    with running_server(StubVehicle()) as server:
        relay = ImpairedRelay(Endpoints(port=free_port_pair()), server.endpoints, config).start()
        try:
            with LinkClient(relay.front, config=ClientConfig(heartbeat_hz=20.0)) as client:
                assert wait_until(lambda: client.stats().delay.samples >= 20, timeout_s=30.0)
                stats = client.stats()
                assert wait_until(lambda: client.stats().received >= 1000, timeout_s=30.0)
                lossy = client.stats()
        finally:
            relay.stop()
    delay = stats.delay
    # The relay never releases early: the lower bounds are hard; the upper ones allow a
    # loaded machine. The one-way split assumes equal ways (NTP's assumption), as here.
    assert 0.24 <= delay.rtt_p50_s < 0.6
    assert 0.10 <= delay.uplink_p50_s < 0.35
    assert 0.10 <= delay.downlink_p50_s < 0.35
    assert abs(delay.offset_s) < 0.05  # one host, one clock
    assert 0.05 < lossy.downlink_loss < 0.15
    assert lossy.uplink_loss < 0.02
    assert relay.counters.downlink_lost > 0 and relay.counters.uplink_lost == 0
