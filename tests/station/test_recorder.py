"""The recorder's clock mapping and topic handling, written to and read back from MCAP files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import FlightLogReader, FlightLogWriter
from drone_link.link.control import DroneHeartbeat
from drone_link.messages import Command, DepthImage, Estimate, HapticState
from station.link_client import Received
from station.recorder import DroneClock, Recorder

WALL0 = 1.8e9  # station wall clock [s]


def _rx(message, t_recv: float, topic: str | None = None) -> Received:
    topic = topic or type(message).TOPIC
    return Received(topic, message, seq=0, stamp=t_recv, t_recv=t_recv)


def test_drone_clock_keeps_the_least_delayed_offset_of_its_window() -> None:
    clock = DroneClock(window_s=2.0)
    assert clock.offset is None
    # drone time = wall − 1000 s; latencies 30, 5, 20 ms
    for t_recv, latency in ((WALL0, 0.03), (WALL0 + 0.5, 0.005), (WALL0 + 1.0, 0.02)):
        clock.observe(t_recv - 1000.0 - latency, t_recv)
    assert clock.offset == pytest.approx(-1000.005)
    # 2 s later the 5 ms sample has left the window
    clock.observe(WALL0 + 2.6 - 1000.0 - 0.02, WALL0 + 2.6)
    assert clock.offset == pytest.approx(-1000.02)


def test_station_messages_are_put_on_the_drone_clock(tmp_path: Path) -> None:
    path = tmp_path / "log.mcap"
    recorder = Recorder(FlightLogWriter(path, metadata={"run": "1"}))
    # a haptic state arrives before any drone message: it waits for the time base
    recorder.add_station([HapticState(t=WALL0 + 0.001, position=(0.01, 0.0, 0.0), buttons=1)])
    recorder.add_received(
        [
            _rx(Estimate(t=5.0, v=(0.1, 0.0, 0.0)), WALL0 + 0.010),  # latency 10 ms
            _rx(Estimate(t=5.01), WALL0 + 0.012),  # latency 2 ms: the offset is WALL0 − 4.998 s
            _rx(DroneHeartbeat(t=WALL0), WALL0 + 0.013),  # no flight-log schema: skipped
            _rx(DepthImage(t=5.02, depth_mm=np.full((4, 6), 1500, np.uint16)), WALL0 + 0.03),
        ]
    )
    recorder.add_station([Command(t=WALL0 + 0.02, v_des=(0.2, 0.2, 0.0))])
    record = recorder.close()
    assert record["time_base"] == "drone"
    assert "/drone/heartbeat=1" in record["skipped"]
    with FlightLogReader(path) as log:
        entries = {e.topic: e for e in log.iter_messages()}  # the last of each topic
        meta = log.metadata()
    offset = 5.01 - (WALL0 + 0.012)
    assert entries["/haptic/state"].message.t == pytest.approx(WALL0 + 0.001 + offset, abs=1e-6)
    assert entries["/haptic/state"].message.position == (0.01, 0.0, 0.0)
    assert entries["/station/command"].message.t == pytest.approx(5.018, abs=1e-6)
    assert entries["/drone/estimate"].message.t == 5.01  # drone messages keep their time
    assert entries["/camera/depth"].message.depth_mm[0, 0] == 1500
    assert meta["session"] == {"run": "1"}
    assert meta["recorder"]["written"].count("=") == 4


@pytest.mark.parametrize("drone", [True, False])
def test_without_drone_messages_the_log_uses_the_station_clock(tmp_path: Path, drone) -> None:
    path = tmp_path / "log.mcap"
    recorder = Recorder(FlightLogWriter(path), drone=drone)
    recorder.add_station([HapticState(t=WALL0 + k * 1e-3) for k in range(5)])
    assert recorder.close()["time_base"].startswith("station wall clock")
    with FlightLogReader(path) as log:
        times = [e.message.t for e in log.iter_messages()]
    assert times == [WALL0 + k * 1e-3 for k in range(5)]


def test_the_waiting_buffer_is_bounded(tmp_path: Path) -> None:
    recorder = Recorder(FlightLogWriter(tmp_path / "log.mcap"), pending_limit=10)
    recorder.add_station([HapticState(t=WALL0 + k * 1e-3) for k in range(25)])
    assert recorder.dropped == 15
    recorder.close()
