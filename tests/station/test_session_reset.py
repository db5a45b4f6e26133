"""Training reset: the simulated flight restarts on the same endpoints with a new flight log,
while the station's link client stays connected."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from drone_link.messages import GroundTruth
from station.link_client import ClientConfig, LinkClient
from station.session import SessionConfig, SessionError, StationSession

pytestmark = pytest.mark.integration


def _position(client: LinkClient, timeout_s: float = 30.0) -> tuple[float, float, float]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = client.latest(GroundTruth.TOPIC)
        if got is not None and not client.link_lost:
            return got.message.position
        time.sleep(0.05)
    raise AssertionError("no ground truth from the drone")


def test_restart_training_moves_the_drone_and_starts_a_new_log(tmp_path: Path) -> None:
    first_log, second_log = tmp_path / "a.mcap", tmp_path / "b.mcap"
    config = SessionConfig(drone_args=("--start=-2.3,0,0",), record=first_log)
    with StationSession(config) as session:
        endpoints = session.drone
        with LinkClient(endpoints, config=ClientConfig(send_commands=False)) as client:
            assert _position(client)[0] == pytest.approx(-2.3, abs=0.01)
            session.restart_training(("--start=-1.5,1,0",), second_log)
            assert session.drone == endpoints
            deadline = time.monotonic() + 30.0
            while time.monotonic() < deadline and _position(client)[0] < -2.0:
                time.sleep(0.1)
            x, y, _ = _position(client)
            assert (x, y) == pytest.approx((-1.5, 1.0), abs=0.01)
    assert first_log.stat().st_size > 0 and second_log.stat().st_size > 0


def test_restart_is_refused_when_not_training(tmp_path: Path) -> None:
    session = StationSession(SessionConfig(training=False))
    with pytest.raises(SessionError, match="training"):
        session.restart_training((), None)
