"""Commands older than their validity are never acted on: the drone knows the station's
clock from the heartbeat exchange (both ways) and reads each command's age from its stamp."""

from __future__ import annotations

import time

import pytest
from link_test_helpers import running_server, wait_until
from link_vehicle_stub import StubVehicle

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.impairment import LinkImpairment, RelayConfig
from drone_link.link.relay import ImpairedRelay
from drone_link.link.server import LinkServer, ServerConfig
from drone_link.messages import Command, FlightMode
from station.link_client import LinkClient

pytestmark = pytest.mark.integration


def _command_while(client: LinkClient, predicate, timeout_s: float) -> bool:
    """Stream a command (refreshed every 50 ms) until ``predicate`` or ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        client.set_command(Command(t=time.time(), v_des=(0.3, 0.0, 0.0)))
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def _synced(server: LinkServer) -> bool:
    return server.heartbeat().clock_samples > 0


def test_a_skewed_drone_clock_is_not_mistaken_for_delay() -> None:
    """The drone's wall clock runs 100 s ahead: once synced, fresh commands still act."""
    vehicle = StubVehicle()
    vehicle.mode = FlightMode.FLYING
    config = ServerConfig(command_validity_s=0.5)
    with running_server(vehicle, config, wall=lambda: time.time() + 100.0) as server:
        with LinkClient(server.endpoints) as client:
            assert _command_while(client, lambda: _synced(server), 10.0)
            n = len(vehicle.commands)
            assert _command_while(client, lambda: len(vehicle.commands) > n + 20, 10.0)
        beat = server.heartbeat()
    assert beat.rejected_expired == 0
    assert beat.clock_offset == pytest.approx(-100.0, abs=0.05)


@pytest.mark.parametrize(("validity_s", "acted"), [(0.3, False), (1.5, True)])
def test_commands_delayed_beyond_their_validity_are_not_acted_on(
    validity_s: float, acted: bool
) -> None:
    vehicle = StubVehicle()
    vehicle.mode = FlightMode.FLYING
    one_way = LinkImpairment(0.4, 0.0, 0.0)
    with running_server(vehicle, ServerConfig(command_validity_s=validity_s)) as server:
        relay = ImpairedRelay(
            Endpoints(port=free_port_pair()),
            server.endpoints,
            RelayConfig(uplink=one_way, downlink=one_way),
        ).start()
        try:
            with LinkClient(relay.front) as client:
                assert _command_while(client, lambda: _synced(server), 30.0)
                n = len(vehicle.commands)
                if acted:
                    assert _command_while(client, lambda: len(vehicle.commands) > n + 20, 15.0)
                else:
                    assert _command_while(
                        client, lambda: server.counters.rejected_expired > 50, 15.0
                    )
                    assert len(vehicle.commands) == n
                    assert wait_until(lambda: "hold_hover" in vehicle.calls, 5.0)
        finally:
            relay.stop()
    assert (server.counters.rejected_expired > 0) is not acted
