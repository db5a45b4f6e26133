"""Endpoint convention: PORT for station → drone, PORT+1 for drone → station, loopback default."""

from __future__ import annotations

import socket

import pytest

from drone_link.link.endpoints import DEFAULT_PORT, Endpoints, free_port_pair
from drone_link.link.errors import EndpointError


def test_defaults_are_loopback_and_two_consecutive_ports() -> None:
    ep = Endpoints()
    assert ep.is_loopback
    assert ep.command_url == f"tcp://127.0.0.1:{DEFAULT_PORT}"
    assert ep.telemetry_url == f"tcp://127.0.0.1:{DEFAULT_PORT + 1}"


@pytest.mark.parametrize(
    "text, host, port",
    [
        ("6000", "127.0.0.1", 6000),
        ("localhost:6000", "127.0.0.1", 6000),
        ("192.168.1.20:7000", "192.168.1.20", 7000),
        ("drone.local", "drone.local", DEFAULT_PORT),
        ("0.0.0.0:5000", "0.0.0.0", 5000),
    ],
)
def test_parse(text: str, host: str, port: int) -> None:
    assert Endpoints.parse(text) == Endpoints(host=host, port=port)


def test_loopback_detection() -> None:
    assert Endpoints(host="127.0.0.5").is_loopback
    assert not Endpoints(host="0.0.0.0").is_loopback
    assert not Endpoints(host="192.168.1.2").is_loopback
    assert not Endpoints(host="drone.local").is_loopback


@pytest.mark.parametrize("text", ["host:abc", "host:0", "host:65535", "a b:5", "[::1]:5"])
def test_bad_endpoints_raise(text: str) -> None:
    with pytest.raises(EndpointError):
        Endpoints.parse(text)


def test_free_port_pair_is_bindable() -> None:
    port = free_port_pair()
    with socket.socket() as a, socket.socket() as b:
        a.bind(("127.0.0.1", port))
        b.bind(("127.0.0.1", port + 1))
