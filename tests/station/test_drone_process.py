"""``hapteleop drone --sim`` as its own process, flown through the link from this process."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.messages import Command, DroneStatus, FlightMode, GroundTruth, ModeRequestKind
from station.link_client import LinkClient

REPO_ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.integration


def _wait_for(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def _mode(client: LinkClient) -> FlightMode | None:
    got = client.latest(DroneStatus.TOPIC)
    return None if got is None else got.message.mode


def test_station_flies_the_simulated_drone_process_through_the_link() -> None:
    port = free_port_pair()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "station.cli",
            "drone",
            "--sim",
            "--bind",
            f"tcp://127.0.0.1:{port}",
            "--velocity-source",
            "oracle",
        ],
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        with LinkClient(Endpoints("127.0.0.1", port)) as client:
            assert _wait_for(lambda: _mode(client) is FlightMode.LANDED, 30.0), "no telemetry"
            client.request_mode(ModeRequestKind.ARM)
            assert _wait_for(lambda: _mode(client) is FlightMode.ARMED, 5.0), (
                client.stats().commands_sent,
                client.stats().commands_unsent,
                client.stats().drone,
                client.latest(DroneStatus.TOPIC),
            )
            client.request_mode(ModeRequestKind.TAKE_OFF)
            assert _wait_for(lambda: _mode(client) is FlightMode.FLYING, 15.0)
            t_end = time.monotonic() + 2.5
            while time.monotonic() < t_end:
                client.set_command(Command(t=time.time(), v_des=(0.0, 0.3, 0.0)))
                time.sleep(0.02)
            truth = client.latest(GroundTruth.TOPIC).message
            assert truth.v[1] == pytest.approx(0.3, abs=0.1), truth
            assert truth.position[2] == pytest.approx(1.0, abs=0.2)
            assert not client.link_lost
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            _, err = proc.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            _, err = proc.communicate()
    assert proc.returncode == 0, err
    assert "stopped" in err
