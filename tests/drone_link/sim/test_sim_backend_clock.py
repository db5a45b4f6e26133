"""The simulator behind the link reports how fast its clock runs against the wall clock."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from drone_link.messages import DroneStatus
from drone_link.sim.sim_backend import SimBackend
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone


class SlowWall:
    """A wall clock that advances ``per_call`` [s] each time it is read: a host on which each
    10 ms simulator step takes that long."""

    def __init__(self, per_call: float) -> None:
        self.per_call = per_call
        self.now = 0.0
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            self.now += self.per_call
            return self.now


@pytest.mark.parametrize("wall_per_step_s", [0.02, 0.04])
def test_status_carries_the_measured_realtime_factor(wall_per_step_s: float) -> None:
    drone = SimulatedDrone(SimConfig(), np.random.default_rng(0))
    backend = SimBackend(drone, realtime=True, step_s=0.01, clock=SlowWall(wall_per_step_s))
    backend.start()
    statuses: list[DroneStatus] = []
    try:
        while not statuses or statuses[-1].t < 3.0:  # bounded by simulated, not wall, time
            assert backend.error is None
            statuses += [m for m in backend.poll_telemetry() if isinstance(m, DroneStatus)]
            time.sleep(0.01)  # leave the core to the simulator thread between polls
    finally:
        backend.stop()
    assert backend.error is None
    assert statuses[0].realtime_factor == 1.0  # nothing measured yet
    assert statuses[-1].realtime_factor == pytest.approx(0.01 / wall_per_step_s, rel=0.05)
