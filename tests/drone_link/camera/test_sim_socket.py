"""The simulated camera's socket: what the publisher sends, the reader returns, newest first;
a camera that does not match the vehicle's description is a one-line error."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from drone_link.camera.sim_socket import SimCameraPublisher, SimCameraSource
from drone_link.camera.source import CameraSource, CameraSourceError
from drone_link.link.endpoints import free_port_pair
from drone_link.messages import ColorImage, DepthImage
from drone_link.vehicle.description import load_vehicle

pytestmark = pytest.mark.integration

CAMERA = load_vehicle("mk_quadro").camera


def _frame(t: float, seed: int) -> tuple[DepthImage, ColorImage]:
    rng = np.random.default_rng(seed)
    depth = rng.integers(0, 4000, (CAMERA.height, CAMERA.width), dtype=np.uint16)
    rgb = rng.integers(0, 256, (CAMERA.height, CAMERA.width, 3), dtype=np.uint8)
    return DepthImage(t, depth), ColorImage(t, rgb)


def _connected(publisher, source, frame) -> tuple[DepthImage, ColorImage]:
    """Publish ``frame`` until the reader (a late SUB joiner) returns one."""
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        publisher.publish(*frame)
        got = source.read(0.05)
        if got is not None:
            return got
    raise AssertionError("no frame through the socket")


def test_frames_cross_the_socket_unchanged_and_the_reader_skips_queued_ones():
    endpoint = f"tcp://127.0.0.1:{free_port_pair()}"
    publisher = SimCameraPublisher(endpoint, CAMERA)
    source: CameraSource = SimCameraSource(endpoint, CAMERA)
    try:
        first = _frame(1.0, 1)
        depth, color = _connected(publisher, source, first)
        assert depth.t == color.t == 1.0
        np.testing.assert_array_equal(depth.depth_mm, first[0].depth_mm)
        np.testing.assert_array_equal(color.rgb, first[1].rgb)
        assert source.camera == CAMERA
        for k in range(2, 6):
            publisher.publish(*_frame(float(k), k))
        time.sleep(0.2)
        newest = source.read(1.0)
        # the queued frames are skipped; ZeroMQ's high-water marks (2 each side) may have
        # dropped the very newest at the sender, never more than the queues hold
        assert newest is not None and newest[0].t >= 3.0
        later = source.read(0.05)
        assert later is None or later[0].t > newest[0].t
    finally:
        source.close()
        publisher.close()


def test_a_camera_unlike_the_vehicles_description_is_a_one_line_error():
    endpoint = f"tcp://127.0.0.1:{free_port_pair()}"
    publisher = SimCameraPublisher(endpoint, CAMERA)
    other = dataclasses.replace(CAMERA, fx=CAMERA.fx * 1.1)
    source = SimCameraSource(endpoint, other)
    try:
        with pytest.raises(CameraSourceError, match="same --vehicle on both sides") as info:
            _connected(publisher, source, _frame(1.0, 1))
        assert "\n" not in str(info.value)
    finally:
        source.close()
        publisher.close()


def test_a_camera_port_in_use_is_a_one_line_error():
    endpoint = f"tcp://127.0.0.1:{free_port_pair()}"
    publisher = SimCameraPublisher(endpoint, CAMERA)
    try:
        with pytest.raises(CameraSourceError, match="cannot bind the camera socket"):
            SimCameraPublisher(endpoint, CAMERA)
    finally:
        publisher.close()
