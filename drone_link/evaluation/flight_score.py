"""The score of a flight, as ``summary.json`` holds it: velocity and yaw-rate errors in
``FLYING`` mode, collisions, the largest avoidance velocity.

:class:`FlightScore` is fed with every message of a flight (live or read from its log);
:func:`run_scenario` flies a scripted scenario on the simulated drone
(:func:`drone_link.sim.flight_runner.fly_scenario`) and scores it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drone_link.messages import DroneStatus, Estimate, FlightMode, GroundTruth, Obstacle, YawRate
from drone_link.sim.flight_runner import Progress, fly_scenario
from drone_link.sim.scenarios import Scenario
from drone_link.sim.simulated_drone import SimConfig, Sink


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
    """Fly ``scenario`` (:func:`~drone_link.sim.flight_runner.fly_scenario`, same arguments)
    and return the summary dictionary of ``summary.json``; every message also goes to
    ``sink``."""
    score = FlightScore()

    def both(msg: object) -> None:
        score.observe(msg)
        sink(msg)

    run = fly_scenario(
        scenario,
        config,
        seed,
        both,
        duration_s=duration_s,
        realtime=realtime,
        command_rate_hz=command_rate_hz,
        progress=progress,
    )
    return {
        "scenario": scenario.name,
        "seed": seed,
        "velocity_source": config.velocity_source.value,
        "estimator": config.estimator.kind.value,
        "latency": config.latency.preset,
        "odometry_time": config.latency.odometry_timing.value,
        "duration_s": run.duration_s,
        "velocity_rmse_mps": score.velocity_rmse(),
        "yaw_rate_rmse_dps": score.yaw_rate_rmse_dps(),
        "min_obstacle_distance_m": run.min_clearance_m,
        "collisions": score.collisions,
        "max_v_obs_mps": score.max_v_obs,
        "realtime_factor": run.duration_s / run.wall_time_s if run.wall_time_s > 0 else None,
        "wall_time_s": run.wall_time_s,
        "estimator_fps": run.frames / run.estimator_time_s if run.estimator_time_s > 0 else None,
        "odometry_failures": run.odometry_failures,
        "frames_dropped": run.frames_dropped,
        "camera": f"{config.camera.width}x{config.camera.height}",
    }
