"""Run a scripted flight (:mod:`drone_link.sim.scenarios`) on the simulated drone and score it.

The scenario plays the operator: its mode requests and commands go to the drone at
``command_rate_hz`` in simulated time, and every command is also emitted to the sink as a
``/station/command`` message (the operator's v*_des). The run is paced to the wall clock
(``realtime=True``) or runs as fast as it can (batch). :class:`FlightScore` accumulates the
figures of ``summary.json`` from the telemetry.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drone_link.messages import (
    Command,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    Obstacle,
    YawRate,
)
from drone_link.sim.scenarios import Scenario
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone, Sink

Progress = Callable[[float, float], None]
"""Called with ``(simulated time, duration)`` [s] about once per simulated second."""


@dataclass
class FlightScore:
    """Running statistics of a flight, fed with every message (:meth:`observe`).

    Velocity and yaw-rate errors are taken in ``FLYING`` mode only: on the floor the camera
    is closer to the ground than its 0.8 m minimum range and the estimate is not used.
    """

    sq_err_v: np.ndarray = field(default_factory=lambda: np.zeros(3))
    n_v: int = 0
    sq_err_yaw_rate: float = 0.0
    n_yaw_rate: int = 0
    max_v_obs: float = 0.0
    mode: FlightMode = FlightMode.LANDED
    collisions: int = 0
    _estimate: Estimate | None = None

    def observe(self, msg: object) -> None:
        """Update the statistics with one message of the drone or the scenario."""
        if isinstance(msg, Estimate):
            self._estimate = msg
        elif isinstance(msg, GroundTruth):
            est = self._estimate
            if est is not None and est.t == msg.t and self.mode is FlightMode.FLYING:
                self.sq_err_v += (np.asarray(est.v) - np.asarray(msg.v)) ** 2
                self.n_v += 1
        elif isinstance(msg, DroneStatus):
            self.mode = msg.mode
            self.collisions = msg.collisions
        elif isinstance(msg, YawRate) and self.mode is FlightMode.FLYING:
            self.sq_err_yaw_rate += (msg.commanded - msg.measured) ** 2
            self.n_yaw_rate += 1
        elif isinstance(msg, Obstacle):
            self.max_v_obs = max(self.max_v_obs, float(np.linalg.norm(msg.v_obs)))

    def velocity_rmse(self) -> dict[str, float | None]:
        """RMSE [m/s] of the estimated vs true velocity in H per axis (None without data)."""
        if self.n_v == 0:
            return {"x": None, "y": None, "z": None}
        rmse = np.sqrt(self.sq_err_v / self.n_v)
        return {"x": float(rmse[0]), "y": float(rmse[1]), "z": float(rmse[2])}

    def yaw_rate_rmse_dps(self) -> float | None:
        """RMSE [deg/s] of the commanded vs measured yaw rate (None without data)."""
        if self.n_yaw_rate == 0:
            return None
        return math.degrees(math.sqrt(self.sq_err_yaw_rate / self.n_yaw_rate))


def run_scenario(
    scenario: Scenario,
    config: SimConfig,
    seed: int,
    sink: Sink,
    *,
    duration_s: float | None = None,
    realtime: bool = False,
    command_rate_hz: float = 100.0,
    progress: Progress | None = None,
) -> dict[str, object]:
    """Fly ``scenario`` for ``duration_s`` [s] (default: the scenario's) and return the
    summary dictionary of ``summary.json``; every message also goes to ``sink``."""
    duration = scenario.duration_s if duration_s is None else duration_s
    drone = SimulatedDrone(
        config,
        np.random.default_rng(seed),
        scenario.start_xy_W,
        scenario.start_yaw,
        perf_clock=time.perf_counter,
    )
    score = FlightScore()

    def both(msg: object) -> None:
        score.observe(msg)
        sink(msg)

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
        both(command)
        drone.advance_to(t + dt, both)
        if realtime:
            lag = (t + dt) - (time.perf_counter() - wall0)
            if lag > 0.0:
                time.sleep(lag)
        if progress is not None and t + dt >= next_progress:
            progress(t + dt, duration)
            next_progress += 1.0
    wall = time.perf_counter() - wall0
    return {
        "scenario": scenario.name,
        "seed": seed,
        "velocity_source": config.velocity_source.value,
        "estimator": config.estimator.kind.value,
        "latency": config.latency.preset,
        "odometry_time": config.latency.odometry_timing.value,
        "duration_s": round(steps * dt, 6),
        "velocity_rmse_mps": score.velocity_rmse(),
        "yaw_rate_rmse_dps": score.yaw_rate_rmse_dps(),
        "min_obstacle_distance_m": float(drone.min_clearance_m),
        "collisions": score.collisions,
        "max_v_obs_mps": score.max_v_obs,
        "realtime_factor": (steps * dt) / wall if wall > 0 else None,
        "wall_time_s": wall,
        "estimator_fps": drone.frames / drone.estimator_time_s
        if drone.estimator_time_s > 0
        else None,
        "odometry_failures": drone.estimator.failures,
        "frames_dropped": drone.frames_dropped,
        "camera": f"{config.camera.width}x{config.camera.height}",
    }
