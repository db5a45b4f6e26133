"""Helpers of the link tests: a server with the stub vehicle in a thread, a raw sender."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import zmq
from link_vehicle_stub import StubVehicle

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.protocol import Sequencer, encode_message
from drone_link.link.server import LinkServer, ServerConfig
from drone_link.messages import Message


def sim_drone_command(port: int) -> list[str]:
    """``hapteleop drone --sim`` on loopback ``port`` flying on the true velocity (oracle)."""
    return [
        sys.executable, "-m", "station.cli", "drone", "--sim",
        "--bind", f"tcp://127.0.0.1:{port}", "--velocity-source", "oracle",
    ]  # fmt: skip


def wait_until(predicate: Callable[[], bool], timeout_s: float = 3.0) -> bool:
    """Poll ``predicate`` every 5 ms until true or ``timeout_s``; returns its last value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


@contextmanager
def running_server(
    vehicle: StubVehicle, config: ServerConfig | None = None, **kwargs
) -> Iterator[LinkServer]:
    """A :class:`LinkServer` on free loopback ports, run in a thread, closed on exit."""
    server = LinkServer(vehicle, Endpoints(port=free_port_pair()), config=config, **kwargs)
    stop = threading.Event()
    thread = threading.Thread(target=server.run, args=(stop,), daemon=True)
    thread.start()
    try:
        yield server
    finally:
        stop.set()
        thread.join(5.0)
        server.close()
        assert not thread.is_alive()


class RawSender:
    """A PUSH socket to the drone that sends whatever frames a test builds."""

    def __init__(self, endpoints: Endpoints, sender: int = 77) -> None:
        self.context = zmq.Context()
        self.sock = self.context.socket(zmq.PUSH)
        self.sock.linger = 0
        self.sock.connect(endpoints.command_url)
        self.sequencer = Sequencer(sender)

    def frames(self, frames: list[bytes]) -> None:
        self.sock.send_multipart(frames)

    def message(self, message: Message, seq: int | None = None) -> None:
        header = self.sequencer.next(time.time())
        if seq is not None:
            header = type(header)(seq=seq, stamp=header.stamp, sender=header.sender)
        self.sock.send_multipart(encode_message(message, header))

    def close(self) -> None:
        self.context.destroy(linger=0)
