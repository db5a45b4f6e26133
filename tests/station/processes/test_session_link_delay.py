"""``--link-delay`` through the real processes: the relay in front of the simulated drone
(training) or in the station (flying) delays both ways, the station measures the round trip
from the heartbeats, and the flight log records it (``/station/link_timing``)."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drone_link.flightlog import FlightLogReader
from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.impairment import LinkImpairment, RelayConfig
from drone_link.messages import DroneStatus, LinkTiming
from station.link_client import ClientConfig, LinkClient
from station.processes.haptic_server import HapticOptions
from station.processes.session import SessionConfig, StationSession

pytestmark = pytest.mark.integration
ONE_WAY = LinkImpairment(0.12, 0.01, 0.0)


def _wait_for(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _drone_time(monitor: LinkClient) -> float:
    received = monitor.latest(DroneStatus.TOPIC)
    return -1.0 if received is None else received.message.t


@pytest.fixture
def remote_drone(tmp_path: Path):
    """A ``hapteleop drone --sim`` of its own, as a remote vehicle would be. Its stderr goes
    to a file: an unread pipe fills up on a loaded host (the drone then reports its slow
    clock) and blocks the drone."""
    endpoints = Endpoints(port=free_port_pair())
    with (tmp_path / "drone.stderr").open("w") as stderr:
        proc = subprocess.Popen(
            [sys.executable, "-m", "station.cli", "drone", "--sim", "--bind",
             f"tcp://127.0.0.1:{endpoints.port}"],
            stdout=subprocess.DEVNULL, stderr=stderr, text=True,
        )  # fmt: skip
    yield endpoints
    proc.terminate()
    try:
        proc.wait(60.0)  # over 10 s at load 20
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.mark.parametrize("training", [True, False], ids=["train", "fly"])
def test_the_station_measures_and_records_the_delay_it_was_given(
    training: bool, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    drone = None if training else request.getfixturevalue("remote_drone")
    log = tmp_path / "flight.mcap"
    config = SessionConfig(
        training=training,
        drone=drone,
        haptic=HapticOptions(),
        record=log,
        link_delay=RelayConfig(uplink=ONE_WAY, downlink=ONE_WAY),
    )
    with StationSession(config) as session:
        assert session.drone is not None
        if not training:
            assert session.drone != drone  # the station's processes talk to the relay
        with LinkClient(session.drone, config=ClientConfig(send_commands=False)) as monitor:
            _wait_for(lambda: monitor.stats().delay.samples >= 10, 60.0, "heartbeat exchanges")
            delay = monitor.stats().delay
            # The recorder writes the timing once a second of wall time; a simulator slower
            # than real time only makes this wait longer.
            t0 = _drone_time(monitor)
            _wait_for(lambda: _drone_time(monitor) > t0 + 3.0, 60.0, "3 s of drone time")
    # Hard lower bounds (the relay never releases early), loose upper ones (a loaded host:
    # at load 20 the round trip's median was 0.99 s, the downlink's 0.88 s; ≈ 0.24 s quiet).
    assert 0.22 <= delay.rtt_p50_s < 2.0
    assert 0.09 <= delay.uplink_p50_s < 1.5
    assert 0.09 <= delay.downlink_p50_s < 1.5
    with FlightLogReader(log) as reader:
        timings = [e.message for e in reader.iter_messages() if e.topic == LinkTiming.TOPIC]
        meta = reader.metadata()
    # every record at least the delay given; the first ones, from a few heartbeats of a
    # starting (or starved) station, may be far above it, so the loose bound takes the median
    # (0.80 s at load 15: failed at < 0.8)
    assert timings and all(m.rtt_p50_s >= 0.22 for m in timings)
    assert statistics.median(m.rtt_p50_s for m in timings) < 2.0
    assert json.loads(meta["session"]["link_delay"])["uplink"]["delay_s"] == 0.12
