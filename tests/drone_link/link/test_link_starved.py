"""A CPU-starved drone: the simulated drone (``hapteleop drone --sim``, its own
process) gets no CPU at all for 2.5 s at a time (SIGSTOP … SIGCONT, longer than the 2 s link
timeout), three times, while the station keeps commanding at 100 Hz. The station was never
silent, so the drone must not land: its watchdog counts only the time its link thread could
read, not its own stalls. The drone's clock meanwhile runs at ≈ 0.1× wall time."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from link_test_helpers import sim_drone_command

from drone_link.link.control import DroneHeartbeat
from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.messages import Command, DroneStatus, FlightMode, ModeRequestKind
from station.link_client import LinkClient

pytestmark = pytest.mark.integration

STALL_S = 2.5
RUN_S = 0.3
STALLS = 3


def _command_for(pilot: LinkClient, seconds: float) -> None:
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        pilot.set_command(Command(t=time.time(), v_des=(0.2, 0.0, 0.0)))
        time.sleep(0.01)


def _mode(pilot: LinkClient) -> FlightMode | None:
    status = pilot.latest(DroneStatus.TOPIC)
    return status.message.mode if status is not None else None


def test_a_starved_drone_does_not_land_while_commands_arrive() -> None:
    port = free_port_pair()
    drone = subprocess.Popen(
        sim_drone_command(port),
        cwd=Path(__file__).resolve().parents[3],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        with LinkClient(Endpoints(port=port)) as pilot:
            deadline = time.monotonic() + 60.0
            while pilot.link_lost and time.monotonic() < deadline:
                time.sleep(0.01)
            pilot.request_mode(ModeRequestKind.ARM)
            pilot.request_mode(ModeRequestKind.TAKE_OFF)
            deadline = time.monotonic() + 30.0
            while _mode(pilot) is not FlightMode.FLYING and time.monotonic() < deadline:
                _command_for(pilot, 0.05)
            assert _mode(pilot) is FlightMode.FLYING, drone.stderr
            pilot.drain()
            for _ in range(STALLS):
                os.kill(drone.pid, signal.SIGSTOP)
                try:
                    _command_for(pilot, STALL_S)
                finally:
                    os.kill(drone.pid, signal.SIGCONT)
                _command_for(pilot, RUN_S)
            _command_for(pilot, 1.0)
            received = pilot.drain()
        assert drone.poll() is None, drone.stderr.read()
    finally:
        os.kill(drone.pid, signal.SIGCONT)
        drone.terminate()
        try:
            drone.wait(10.0)
        except subprocess.TimeoutExpired:
            drone.kill()
    statuses = [r.message for r in received if r.topic == DroneStatus.TOPIC]
    watchdog = {r.message.watchdog for r in received if r.topic == DroneHeartbeat.TOPIC}
    assert statuses and {s.mode for s in statuses} == {FlightMode.FLYING}, statuses[-1]
    assert "land" not in watchdog
