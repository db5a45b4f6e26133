"""A hostile flood on the command port: 200 messages/s of 16 KB payloads that
are costly to decode (``v_des`` = 16,000 empty lists) from a second peer, while the station
flies, stops, and falls silent. The stub vehicle records when it acted, on the drone's clock.

Run with ``-s`` to see the figures (docs/protocol.md §Hostile input quotes them).
"""

from __future__ import annotations

import itertools
import math
import threading
import time

import msgpack
import pytest
import zmq
from link_test_helpers import RawSender, running_server, wait_until
from link_vehicle_stub import StubVehicle

from drone_link.link.control import StationHeartbeat
from drone_link.link.protocol import PROTOCOL_VERSION
from drone_link.messages import Command, Estimate, FlightMode, Message, ModeRequest

pytestmark = pytest.mark.integration

FLOOD_HZ = 200.0
FLOOD_MAX_S = 10.0
COMMAND_HZ = 100.0


def costly_command() -> list[bytes]:
    """A Command whose ``v_des`` is 16,000 empty lists: 16 KB, under the old 16 KiB limit."""
    payload = {
        "proto": PROTOCOL_VERSION,
        "seq": 1,
        "stamp": 0.0,
        "sender": 66,
        "t": 0.0,
        "v_des": [[]] * 16_000,
        "yaw_rate": 0.0,
    }
    return [Command.TOPIC.encode(), msgpack.packb(payload)]


class Flood(threading.Thread):
    """Sends :func:`costly_command` at ``FLOOD_HZ`` for at most ``FLOOD_MAX_S`` or until stopped."""

    def __init__(self, tx: RawSender) -> None:
        super().__init__(daemon=True)
        self.tx = tx
        self.stop = threading.Event()
        self.sent = 0

    def run(self) -> None:
        frames = costly_command()
        t_next = time.monotonic()
        for _ in range(int(FLOOD_HZ * FLOOD_MAX_S)):
            if self.stop.wait(max(0.0, t_next - time.monotonic())):
                return
            t_next += 1.0 / FLOOD_HZ
            try:
                self.tx.sock.send_multipart(frames, zmq.NOBLOCK)
                self.sent += 1
            except zmq.Again:
                pass


class TelemetryGaps(threading.Thread):
    """Receive times [s, monotonic] of ``/drone/estimate``; ``max_gap_s`` between two."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.url = url
        self.stop = threading.Event()
        self.times: list[float] = []
        self.ready = threading.Event()

    def run(self) -> None:
        context = zmq.Context()
        sub = context.socket(zmq.SUB)
        sub.linger = 0
        sub.setsockopt(zmq.SUBSCRIBE, Estimate.TOPIC.encode())
        sub.connect(self.url)
        try:
            while not self.stop.is_set():
                if sub.poll(50):
                    sub.recv_multipart()
                    self.times.append(time.monotonic())
                    self.ready.set()
        finally:
            context.destroy(linger=0)

    def max_gap_s(self, t0: float, t1: float) -> float:
        inside = [t for t in self.times if t0 <= t <= t1]
        edges = [t0, *inside, t1]
        return max(b - a for a, b in itertools.pairwise(edges))


def send_for(tx: RawSender, message: Message, duration_s: float, rate_hz: float) -> float:
    """Send ``message`` at ``rate_hz`` for ``duration_s``; the time of the last send [s]."""
    t_end = time.monotonic() + duration_s
    t_sent = time.monotonic()
    while t_sent < t_end:
        tx.message(message)
        t_sent = time.monotonic()
        time.sleep(1.0 / rate_hz)
    return t_sent


def first_call_after(vehicle: StubVehicle, name: str, t: float) -> float:
    """Time [s] of the vehicle's first call ``name`` after ``t``; NaN when there is none."""
    return next(
        (tc for c, tc in zip(vehicle.calls, vehicle.call_t, strict=True) if c == name and tc > t),
        math.nan,
    )


def test_flood_of_costly_payloads_delays_neither_watchdog_nor_emergency_stop(
    raw_sender_factory,
) -> None:
    vehicle = StubVehicle()
    vehicle.mode = FlightMode.FLYING
    with running_server(vehicle) as server:
        gaps = TelemetryGaps(server.endpoints.telemetry_url)
        gaps.start()
        assert gaps.ready.wait(5.0), "no telemetry before the flood"
        station = raw_sender_factory(server.endpoints, sender=77)
        flood = Flood(raw_sender_factory(server.endpoints, sender=66))
        t_flood = time.monotonic()
        flood.start()
        try:
            command = Command(t=0.0, v_des=(0.3, 0.0, 0.0))
            send_for(station, command, 0.5, COMMAND_HZ)
            t_estop_sent = time.monotonic()
            station.message(ModeRequest(t=0.0, request="emergency_stop"))
            t_last_command = send_for(station, command, 0.5, COMMAND_HZ)
            t_last_message = send_for(station, StationHeartbeat(t=0.0), 1.0, 10.0)
            wait_until(
                lambda: not math.isnan(first_call_after(vehicle, "land", t_last_message)), 20.0
            )
            t_end = time.monotonic()
        finally:
            flood.stop.set()
            flood.join(5.0)
            gaps.stop.set()
            gaps.join(5.0)
        wait_until(lambda: server.counters.dropped >= flood.sent, 20.0)
        dropped = server.counters.dropped
    t_estop = first_call_after(vehicle, "emergency_stop", t_estop_sent)
    t_hold = first_call_after(vehicle, "hold_hover", t_last_command)
    t_land = first_call_after(vehicle, "land", t_last_message)
    figures = {
        "flood_messages": flood.sent,
        "flood_hz": flood.sent / (t_end - t_flood),
        "estop_s": t_estop - t_estop_sent,
        "hold_s": t_hold - t_last_command,
        "land_s": t_land - t_last_message,
        "telemetry_gap_s": gaps.max_gap_s(t_flood, t_end),
    }
    print("flood figures:", {k: round(v, 4) for k, v in figures.items()})
    assert dropped == flood.sent > FLOOD_HZ * 2.0, figures
    assert figures["estop_s"] <= 0.05, figures
    assert 0.2 - 0.02 <= figures["hold_s"] <= 0.3, figures
    assert 2.0 - 0.02 <= figures["land_s"] <= 2.2, figures
    assert figures["telemetry_gap_s"] <= 0.3, figures
