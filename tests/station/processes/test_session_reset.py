"""Training reset: the simulated flight restarts on the same endpoints with a new flight log,
while the station's link client stays connected."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from drone_link.flightlog import FlightLogReader
from drone_link.messages import GroundTruth
from station.link_client import ClientConfig, LinkClient
from station.processes.session import SessionConfig, SessionError, StationSession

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


def _drone_time_s(client: LinkClient, timeout_s: float = 30.0) -> float:
    """The drone's clock [s] from its newest ground truth once the link is up."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = client.latest(GroundTruth.TOPIC)
        if got is not None and not client.link_lost:
            return got.message.t
        time.sleep(0.05)
    raise AssertionError("no ground truth from the drone")


def _wait_drone_time(client: LinkClient, until_s: float, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while _drone_time_s(client) < until_s:
        assert time.monotonic() < deadline, f"the drone's clock did not reach {until_s} s"
        time.sleep(0.05)


def _estimate_times_s(log: Path) -> list[float]:
    with FlightLogReader(log) as reader:
        return [e.message.t for e in reader.iter_messages("/drone/estimate")]


@pytest.mark.parametrize("resets", [2, pytest.param(10, marks=pytest.mark.slow)])
def test_resets_from_short_lived_threads_keep_the_new_children(tmp_path: Path, resets: int) -> None:
    # The GUI resets from a thread that ends once the new drone is up. Linux ties
    # PR_SET_PDEATHSIG to the thread that forked the child, so children forked there got
    # SIGTERM as soon as that thread ended (seen as "the drone exits after ~7 s"). Ten in a
    # row take minutes: opt-in with -m slow.
    logs = [tmp_path / f"flight-{i}.mcap" for i in range(resets + 1)]
    handed_over_s: list[float] = []
    session = StationSession(SessionConfig(record=logs[0]))
    with session:
        for log in logs[1:]:
            before = session.pids
            reset = threading.Thread(target=session.restart_training, args=((), log))
            reset.start()
            reset.join(90.0)
            assert not reset.is_alive()
            after = session.pids
            assert set(after) == {"haptic", "recorder", "drone"}
            assert after["haptic"] == before["haptic"]
            assert after["drone"] != before["drone"]
            # The starting thread has ended: the new children must keep running. Two seconds
            # of the new drone's clock (not of wall time) must pass with them. A listener
            # connected after the reset hears only the new drone (one from before could still
            # hold the old drone's last ground truth, seconds ahead of the new clock).
            with LinkClient(session.drone, config=ClientConfig(send_commands=False)) as client:
                t0 = _drone_time_s(client)
                _wait_drone_time(client, t0 + 2.0)
            assert session.pids == after
            handed_over_s.append(t0)
    for log, t0 in zip(logs[1:], handed_over_s, strict=True):
        times = _estimate_times_s(log)
        assert times and max(times) >= t0 + 2.0 - 0.1, f"{log.name} stopped at {max(times)} s"
