"""Run a scripted flight (:mod:`drone_link.sim.scenarios`) on the simulated drone.

The scenario plays the operator: its mode requests and commands go to the drone at
``command_rate_hz`` in simulated time, and every command is also emitted to the sink as a
``/station/command`` message (the operator's v*_des). The run is paced to the wall clock
(``realtime=True``) or runs as fast as it can (batch). The score of the flight is
:mod:`drone_link.evaluation.flight_score`'s.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drone_link.messages import Command
from drone_link.sim.scenarios import Scenario
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone, Sink

Progress = Callable[[float, float], None]
"""Called with ``(simulated time, duration)`` [s] about once per simulated second."""


@dataclass(frozen=True)
class FlightRun:
    """What the drone itself reports of a flight (the score is
    :mod:`drone_link.evaluation.flight_score`'s).

    duration_s        : simulated time flown [s].
    wall_time_s       : wall-clock time it took [s].
    min_clearance_m   : the vehicle's smallest clearance to any surface over the flight [m].
    frames            : camera frames the onboard estimator processed.
    estimator_time_s  : wall-clock time the estimator spent on them [s].
    odometry_failures : frames the visual odometry failed to track.
    frames_dropped    : frames the odometry could not take (still busy with the one before,
                        in simulated time: the latency model's compute budget).
    """

    duration_s: float
    wall_time_s: float
    min_clearance_m: float
    frames: int
    estimator_time_s: float
    odometry_failures: int
    frames_dropped: int


def fly_scenario(
    scenario: Scenario,
    config: SimConfig,
    seed: int,
    sink: Sink,
    *,
    duration_s: float | None = None,
    realtime: bool = False,
    command_rate_hz: float = 100.0,
    progress: Progress | None = None,
) -> FlightRun:
    """Fly ``scenario`` for ``duration_s`` [s] (default: the scenario's), commands at
    ``command_rate_hz`` [Hz] of simulated time, paced to the wall clock when ``realtime``;
    every message of the drone and every command goes to ``sink``."""
    duration = scenario.duration_s if duration_s is None else duration_s
    drone = SimulatedDrone(
        config,
        np.random.default_rng(seed),
        scenario.start_xy_W,
        scenario.start_yaw,
        perf_clock=time.perf_counter,
    )
    dt = 1.0 / command_rate_hz
    steps = round(duration / dt)
    wall0 = time.perf_counter()
    next_progress = 1.0
    for k in range(steps):
        t = k * dt
        for event in scenario.events_between(t, t + dt):
            drone.request(event)
        v_des, yaw_rate = scenario.command(t)
        command = Command(t=t, v_des=v_des, yaw_rate=yaw_rate)
        drone.set_command(command)
        sink(command)
        drone.advance_to(t + dt, sink)
        if realtime:
            lag = (t + dt) - (time.perf_counter() - wall0)
            if lag > 0.0:
                time.sleep(lag)
        if progress is not None and t + dt >= next_progress:
            progress(t + dt, duration)
            next_progress += 1.0
    return FlightRun(
        duration_s=round(steps * dt, 6),
        wall_time_s=time.perf_counter() - wall0,
        min_clearance_m=float(drone.min_clearance_m),
        frames=drone.frames,
        estimator_time_s=drone.estimator_time_s,
        odometry_failures=drone.estimator.failures,
        frames_dropped=drone.frames_dropped,
    )
