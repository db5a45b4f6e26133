"""Latched topics: a subscriber that connects after the drone described itself gets the camera
and vehicle descriptions at once, not at the next 1 Hz repetition."""

from __future__ import annotations

import time

import pytest
import zmq
from link_test_helpers import running_server, wait_until
from link_vehicle_stub import StubVehicle

from drone_link.link.protocol import DRONE_TO_STATION, decode
from drone_link.messages import CameraInfo, Message, VehicleInfo
from drone_link.vehicle.description import default_vehicle
from drone_link.vehicle.info import camera_info, vehicle_info

pytestmark = pytest.mark.integration


class DescribedOnce(StubVehicle):
    """The stub vehicle, describing itself once, with its first telemetry (never again)."""

    def __init__(self) -> None:
        super().__init__()
        vehicle = default_vehicle()
        self.descriptions: list[Message] = [
            camera_info(0.5, vehicle.camera, vehicle.mount),
            vehicle_info(0.5, vehicle, backend="stub", estimator="none"),
        ]
        self._pending = list(self.descriptions)

    def poll_telemetry(self) -> list[Message]:
        out, self._pending = self._pending + super().poll_telemetry(), []
        return out


def _receive(context: zmq.Context, url: str, prefix: bytes, topics: set[str]) -> list[Message]:
    """Messages of ``topics`` a SUB subscribed to ``prefix`` receives within 5 s."""
    sub = context.socket(zmq.SUB)
    sub.linger = 0
    sub.setsockopt(zmq.SUBSCRIBE, prefix)
    sub.connect(url)
    got: dict[str, Message] = {}
    deadline = time.monotonic() + 5.0
    while set(got) != topics and sub.poll(max(0.0, deadline - time.monotonic()) * 1e3):
        envelope = decode(sub.recv_multipart(), DRONE_TO_STATION)
        if envelope.topic in topics:
            got.setdefault(envelope.topic, envelope.message)
    sub.close()
    return [got[t] for t in sorted(got)]


@pytest.mark.parametrize(
    ("prefix", "topics"),
    [
        (b"", {CameraInfo.TOPIC, VehicleInfo.TOPIC}),
        (b"/drone/", {CameraInfo.TOPIC, VehicleInfo.TOPIC}),
        (CameraInfo.TOPIC.encode(), {CameraInfo.TOPIC}),
        (VehicleInfo.TOPIC.encode(), {VehicleInfo.TOPIC}),
    ],
    ids=["all", "drone", "camera_info", "vehicle_info"],
)
def test_a_late_subscriber_gets_the_descriptions(prefix: bytes, topics: set[str]) -> None:
    vehicle = DescribedOnce()
    with running_server(vehicle) as server:
        # Published to nobody: no subscriber was connected when they went out.
        assert wait_until(lambda: server.counters.published >= 10)
        context = zmq.Context()
        try:
            got = _receive(context, server.endpoints.telemetry_url, prefix, topics)
        finally:
            context.destroy(linger=0)
    expected = sorted((m for m in vehicle.descriptions if m.TOPIC in topics), key=lambda m: m.TOPIC)
    assert got == expected
