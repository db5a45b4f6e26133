"""The bridge skips camera frames older than ``max_frame_age_s`` of board time: the avoidance
and the odometry would place them with the attitude and height of another moment; and it
counts fc-sim's collisions for evaluation only."""

from __future__ import annotations

import numpy as np
import pytest
from fc_sim_helpers import free_udp_port

from drone_link.mavlink.bridge import MavlinkBackend
from drone_link.mavlink.bridge_config import BridgeConfig
from drone_link.mavlink.connection import COMPONENT_ONBOARD_COMPUTER, mavlink, open_connection
from drone_link.messages import ColorImage, DepthImage, Obstacle
from drone_link.vehicle.description import load_vehicle


def _frame(t: float, camera) -> tuple[DepthImage, ColorImage]:
    rng = np.random.default_rng(0)
    depth = rng.integers(900, 3000, (camera.height, camera.width), dtype=np.uint16)
    rgb = rng.integers(0, 256, (camera.height, camera.width, 3), dtype=np.uint8)
    return DepthImage(t, depth), ColorImage(t, rgb)


def test_a_frame_older_than_the_limit_is_skipped_and_a_fresh_one_is_used():
    vehicle = load_vehicle("mk_quadro")
    # a real UDP socket toward a port nobody listens on: nothing is received, nothing needed
    connection = open_connection(
        f"udpout:127.0.0.1:{free_udp_port()}", system=1, component=COMPONENT_ONBOARD_COMPUTER
    )
    try:
        backend = MavlinkBackend(connection, vehicle, None)
        backend._t = 10.0  # board time of the newest IMU sample
        limit = backend.config.max_frame_age_s
        backend._on_frame(*_frame(10.0 - 1.5 * limit, vehicle.camera))
        assert backend.stale_frames == 1
        assert not any(isinstance(m, Obstacle) for m in backend.poll_telemetry())
        assert backend.poll_frames() == []
        backend._on_frame(*_frame(10.0 - 0.5 * limit, vehicle.camera))
        assert backend.stale_frames == 1
        assert any(isinstance(m, Obstacle) for m in backend.poll_telemetry())
        assert len(backend.poll_frames()) == 2
    finally:
        connection.close()


@pytest.mark.parametrize(("evaluation", "expected"), [(True, 2), (False, 0)])
def test_fc_sims_collisions_are_counted_only_for_evaluation(evaluation: bool, expected: int):
    """With ``ground_truth_from_board`` (fc-sim) its critical ``Collision N`` texts become the
    status's collision count, as the simulator's own; from a real board nothing is counted."""
    connection = open_connection(
        f"udpout:127.0.0.1:{free_udp_port()}", system=1, component=COMPONENT_ONBOARD_COMPUTER
    )
    try:
        backend = MavlinkBackend(
            connection,
            load_vehicle("mk_quadro"),
            None,
            BridgeConfig(ground_truth_from_board=evaluation),
        )
        critical = mavlink.MAV_SEVERITY_CRITICAL
        for severity, text in [
            (critical, b"Collision 1"),
            (mavlink.MAV_SEVERITY_INFO, b"x"),
            (critical, b"Collision 2"),
            (critical, b"Collision of ideas"),
        ]:
            backend._on_statustext(mavlink.MAVLink_statustext_message(severity, text))
        assert backend.status().collisions == expected
        assert backend.status().reason == "board: Collision of ideas"
    finally:
        connection.close()
