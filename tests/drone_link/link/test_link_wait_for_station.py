"""``hapteleop drone --sim --wait-for-station``: the simulator holds its clock until a station
speaks, so a station that starts slowly (a loaded host) still sees the flight from drone
time ≈ 0 (issue 15: an experiment first saw the drone at t = 28 s)."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest
from link_test_helpers import sim_drone_command, wait_until

from drone_link.link.control import DroneHeartbeat
from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.messages import DroneStatus, Estimate, Imu
from station.link_client import ClientConfig, LinkClient

pytestmark = pytest.mark.integration

TELEMETRY = (DroneStatus.TOPIC, Estimate.TOPIC, Imu.TOPIC)
HELD_S = 2.0
"""How long the station stays away once the drone serves [s of wall time]."""


def test_the_held_simulator_starts_its_clock_when_the_station_speaks() -> None:
    port = free_port_pair()
    drone = subprocess.Popen(
        [*sim_drone_command(port), "--wait-for-station"],
        cwd=Path(__file__).resolve().parents[3],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    endpoints = Endpoints(port=port)
    try:
        # a listener (sends nothing, so it does not count as a station) sees everything
        with LinkClient(endpoints, config=ClientConfig(send_commands=False)) as listener:
            assert wait_until(lambda: not listener.link_lost, timeout_s=60.0), "no heartbeat"
            t_end = time.monotonic() + HELD_S
            held: list[float] = []  # drone times of telemetry before the station came
            while time.monotonic() < t_end and not any(t > 1.0 for t in held):
                held += [r.message.t for r in listener.drain() if r.topic != DroneHeartbeat.TOPIC]
                time.sleep(0.05)
            with LinkClient(endpoints):  # the station: its heartbeats start the clock
                assert wait_until(
                    lambda: any(listener.latest(topic) for topic in TELEMETRY), timeout_s=60.0
                ), "no telemetry after the station spoke"
            first = [r.message.t for r in listener.drain() if r.topic != DroneHeartbeat.TOPIC]
        assert drone.poll() is None
    finally:
        drone.terminate()
        try:
            drone.wait(10.0)
        except subprocess.TimeoutExpired:
            drone.kill()
    assert held == [], f"the simulator ran before a station spoke (drone time up to {max(held)})"
    print(f"first telemetry at drone time {min(first):.3f} s")
    assert min(first) < 0.5
