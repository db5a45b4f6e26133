"""Endpoint convention of the link: the drone binds ``PORT`` for station → drone
traffic and ``PORT+1`` for drone → station traffic, on loopback unless told otherwise. IPv4."""

from __future__ import annotations

import ipaddress
import socket
from dataclasses import dataclass

from drone_link.link.errors import EndpointError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 5555


@dataclass(frozen=True)
class Endpoints:
    """Host and base port of one drone. ``host`` is the interface the drone binds (``0.0.0.0``
    for all) or the address the station connects to; ``localhost`` means ``127.0.0.1``."""

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT

    def __post_init__(self) -> None:
        if isinstance(self.port, bool) or not isinstance(self.port, int):
            raise EndpointError(f"port must be an integer, got {self.port!r}")
        if not 1 <= self.port <= 65534:
            raise EndpointError(f"port must be in 1..65534 (PORT+1 is used too), got {self.port}")
        if self.host == "localhost":
            object.__setattr__(self, "host", DEFAULT_HOST)
        if not self.host or any(c in self.host for c in " /:[]"):
            raise EndpointError(f"bad host {self.host!r} (an IPv4 address or a host name)")

    @property
    def command_url(self) -> str:
        """ZeroMQ URL of the station → drone socket (``PORT``)."""
        return f"tcp://{self.host}:{self.port}"

    @property
    def telemetry_url(self) -> str:
        """ZeroMQ URL of the drone → station socket (``PORT+1``)."""
        return f"tcp://{self.host}:{self.port + 1}"

    @property
    def is_loopback(self) -> bool:
        """True for a 127.0.0.0/8 address; host names and ``0.0.0.0`` are not loopback."""
        try:
            return ipaddress.IPv4Address(self.host).is_loopback
        except ipaddress.AddressValueError:
            return False

    @classmethod
    def parse(cls, text: str) -> Endpoints:
        """``"HOST:PORT"``, ``"HOST"`` or ``"PORT"`` (missing parts take the defaults)."""
        host, sep, port = text.strip().rpartition(":")
        if not sep:
            host, port = ("", text.strip()) if text.strip().isdigit() else (text.strip(), "")
        if sep and not port.isdigit():
            raise EndpointError(f"bad port in {text!r} (PORT is a number after the colon)")
        return cls(host=host or DEFAULT_HOST, port=int(port) if port else DEFAULT_PORT)


def free_port_pair(host: str = DEFAULT_HOST, attempts: int = 50) -> int:
    """A port ``p`` such that ``p`` and ``p+1`` are free on ``host`` right now (for tests)."""
    for _ in range(attempts):
        with socket.socket() as first:
            first.bind((host, 0))
            port = first.getsockname()[1]
            if port >= 65535:
                continue
            with socket.socket() as second:
                try:
                    second.bind((host, port + 1))
                except OSError:
                    continue
        return port
    raise EndpointError(f"no two consecutive free ports found on {host}")


def free_udp_port(host: str = DEFAULT_HOST) -> int:
    """A UDP port free on ``host`` right now (for a MAVLink peer on loopback)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])
