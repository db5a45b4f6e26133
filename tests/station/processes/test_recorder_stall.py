"""A recorder starved of CPU for seconds (a loaded host) against the real link server: the
drone's send queue and the recorder's receive buffer hold the backlog, so the log has no hole.

Seen in a 10-minute soak of ``train --demo`` at load 14: 18 holes of 0.5–2.2 s in the
recorded estimates and 19,020 messages lost in the server's send queue of 100 messages
(≈ 0.2 s of the simulated drone's ≈ 570 messages/s)."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import FlightLogReader, NotAFlightLogError, stream_messages
from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.server import LinkServer
from drone_link.messages import Estimate
from station.processes.recorder_process import RecorderConfig, RecorderProcess

pytestmark = pytest.mark.integration
STALL_S = 2.0


def _estimate_times(path: Path) -> list[float]:
    """The stamps of the estimates in the log being written (complete chunks)."""
    try:
        return [e.message.t for e in stream_messages(path, topics=Estimate.TOPIC)]
    except NotAFlightLogError:  # not even the header yet
        return []


def test_a_recorder_stalled_for_two_seconds_keeps_every_estimate(
    tmp_path: Path, link_vehicle_stub
) -> None:
    vehicle = link_vehicle_stub.StubVehicle(frame_shape=(240, 320), frame_hz=30.0)
    server = LinkServer(vehicle, Endpoints(port=free_port_pair()))
    stop = threading.Event()
    thread = threading.Thread(target=server.run, args=(stop,), daemon=True)
    thread.start()
    path = tmp_path / "flight.mcap"
    recorder = RecorderProcess(RecorderConfig(path=path, link=server.endpoints)).start()
    try:
        deadline = time.monotonic() + 60.0
        while len(_estimate_times(path)) < 100:
            assert time.monotonic() < deadline, "the recorder wrote no estimates in 60 s"
            time.sleep(0.1)
        assert recorder.pid is not None
        os.kill(recorder.pid, signal.SIGSTOP)
        try:
            time.sleep(STALL_S)  # the stall itself (what the test is about), not a wait
            resumed_t = time.monotonic() - vehicle.t0  # the stub's clock, as it stamps
        finally:
            os.kill(recorder.pid, signal.SIGCONT)
        while max(_estimate_times(path), default=-1.0) < resumed_t + 0.5:
            latest = max(_estimate_times(path), default=-1.0)
            assert time.monotonic() < deadline + 60.0, f"caught up to {latest} of {resumed_t}"
            time.sleep(0.1)
        assert recorder.stop() == 0
    finally:
        stop.set()
        thread.join(5.0)
        server.close()
    with FlightLogReader(path) as log:
        record = log.metadata()["recorder"]
    with FlightLogReader(path) as log:
        times = np.array([e.message.t for e in log.iter_messages([Estimate.TOPIC])])
    print(f"{len(times)} estimates, largest step {np.diff(times).max():.3f} s, recorder {record}")
    assert times[0] < resumed_t - STALL_S < resumed_t < times[-1]
    assert np.diff(times).max() < 0.05
    assert record["link_lost"] == "0" and record["link_overflowed"] == "0"
