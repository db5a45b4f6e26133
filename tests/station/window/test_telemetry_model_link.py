"""The real LinkClient, on loopback, feeding the telemetry model through LinkPoller."""

from __future__ import annotations

import time

import numpy as np
import pytest
import zmq

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.protocol import Sequencer, encode_image, encode_message
from drone_link.messages import DepthImage, DroneStatus, Estimate, FlightMode, Imu
from station.link_client import ClientConfig, LinkClient
from station.window.telemetry_inbox import LinkPoller, TelemetryInbox
from station.window.telemetry_model import LinkState, TelemetryModel

pytestmark = pytest.mark.integration


def test_link_client_to_model_on_loopback() -> None:
    endpoints = Endpoints(port=free_port_pair())
    context = zmq.Context()
    pub = context.socket(zmq.PUB)
    pub.linger = 0
    pub.bind(endpoints.telemetry_url)
    sequencer = Sequencer(sender=77)

    def publish(message) -> None:
        header = sequencer.next(time.time())
        encode = encode_image if isinstance(message, DepthImage) else encode_message
        pub.send_multipart(encode(message, header))

    inbox, model = TelemetryInbox(), TelemetryModel()
    client = LinkClient(endpoints, config=ClientConfig(send_commands=False))
    try:
        client.start()
        deadline = time.monotonic() + 3.0
        while client.latest(Imu.TOPIC) is None and time.monotonic() < deadline:
            publish(Imu(t=0.0))  # until the subscription has propagated
            time.sleep(0.01)
        poller = LinkPoller(client)
        depth = np.arange(12, dtype=np.uint16).reshape(3, 4)
        for i in range(1, 21):
            publish(Estimate(t=i * 0.01, v=(0.1 * i, 0.0, 0.0)))
        publish(DroneStatus(t=0.2, mode=FlightMode.FLYING))
        publish(DepthImage(t=0.2, depth_mm=depth))
        while model.depth is None and time.monotonic() < deadline + 3.0:
            time.sleep(0.02)
            poller(inbox)
            inbox.take().apply(model)
    finally:
        client.stop()
        context.destroy(linger=0)
    t, v = model.v_est.view()
    np.testing.assert_allclose(t[-20:], np.arange(1, 21) * 0.01)
    np.testing.assert_allclose(v[-20:, 0], np.arange(1, 21) * 0.1)
    assert model.status is not None and model.status.mode is FlightMode.FLYING
    np.testing.assert_array_equal(model.depth.depth_mm, depth)
    assert model.link is not None
    assert model.link_state(time.monotonic()) is LinkState.CONNECTED
