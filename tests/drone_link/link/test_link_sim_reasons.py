"""The simulated drone behind the real server: when the station falls silent mid-flight the
watchdog's hold and landing reach the flight-mode machine with their reasons, and every
status the station receives says why."""

from __future__ import annotations

import time

import numpy as np
import pytest
from link_test_helpers import running_server, wait_until

from drone_link.link.server import ServerConfig
from drone_link.link.watchdog import WatchdogConfig
from drone_link.messages import Command, FlightMode, ModeRequest
from drone_link.sim.sim_backend import SimBackend
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone, VelocitySource

pytestmark = pytest.mark.integration


def test_simulated_drone_lands_on_silence_and_says_why(raw_sender_factory) -> None:
    config = SimConfig(camera_size=(80, 60), velocity_source=VelocitySource.ORACLE)
    drone = SimulatedDrone(config, np.random.default_rng(0), (-1.5, 1.0), 0.0)
    backend = SimBackend(drone, realtime=False)
    watchdog = WatchdogConfig(command_timeout_s=0.2, link_timeout_s=1.0)
    backend.start()
    try:
        with running_server(backend, ServerConfig(watchdog=watchdog)) as server:
            tx = raw_sender_factory(server.endpoints)
            tx.message(ModeRequest(t=0.0, request="arm"))
            tx.message(ModeRequest(t=0.0, request="take_off"))
            deadline = time.monotonic() + 60.0
            while drone.modes.mode is not FlightMode.FLYING and time.monotonic() < deadline:
                tx.message(Command(t=0.0))
                time.sleep(0.01)
            assert drone.modes.mode is FlightMode.FLYING
            assert wait_until(lambda: drone.modes.mode is FlightMode.LANDING, 10.0)
    finally:
        backend.stop()
    assert backend.error is None
    status = drone.modes.status(drone.t)
    assert status.autonomous_changes == 2  # hold, then land
    assert status.reason.startswith("link lost: no valid message from the station for 1.0")
    assert "link lost" in status.detail
