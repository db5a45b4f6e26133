"""Closed-loop flights of the simulated drone on its own onboard estimate."""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

from drone_link.control.flight_modes import FlightEvent
from drone_link.estimation.onboard import imu_update
from drone_link.evaluation.flight_score import run_scenario
from drone_link.messages import (
    ColorImage,
    Command,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    Obstacle,
)
from drone_link.sim.scenarios import get_scenario
from drone_link.sim.simulated_drone import SimConfig, SimulatedDrone, VelocitySource

pytestmark = pytest.mark.integration


def _fly(
    name: str, source: VelocitySource, seed: int = 0, duration_s: float | None = None
) -> tuple[dict, list]:
    """Fly scenario ``name`` (for ``duration_s`` [s] of simulated time, when given, instead
    of the scenario's own); its summary and every message."""
    scenario = get_scenario(name)
    if duration_s is not None:
        scenario = dataclasses.replace(scenario, duration_s=duration_s)
    messages: list = []
    summary = run_scenario(scenario, SimConfig(velocity_source=source), seed, messages.append)
    return summary, messages


def test_paper_scenario_on_the_estimate_meets_the_targets() -> None:
    summary, messages = _fly("paper", VelocitySource.ESTIMATE)
    assert summary["collisions"] == 0
    assert summary["min_obstacle_distance_m"] > 0.1
    for axis, rmse in summary["velocity_rmse_mps"].items():
        assert rmse <= 0.05, (axis, summary)
    # The pushes of the timeline are visible as v_obs peaks (paper Fig. 7).
    obstacle = [(m.t, np.linalg.norm(m.v_obs)) for m in messages if isinstance(m, Obstacle)]
    for t0, t1 in ((28.0, 33.0), (41.0, 44.0), (46.0, 49.0)):
        assert max(v for t, v in obstacle if t0 <= t < t1) > 0.15, (t0, t1)
    assert max(v for t, v in obstacle if 20.0 <= t < 25.0) < 0.05
    # ... from the pushes, not from rebounds in the 2 s after their release: before the
    # avoidance counted each surface once, v_obs doubled after every release (0.69 against
    # 0.34 m/s). The margin is the face's nearest point coming into view as the vehicle
    # pitches back (≤ 0.028 m/s; docs/estimation.md, "The rebound after a push").
    pushes = [(c.t_start, c.t_end) for c in get_scenario("paper").segments if c.t_start >= 28.0]
    for k, (t0, t1) in enumerate(pushes):
        after = min(t1 + 2.0, pushes[k + 1][0]) if k + 1 < len(pushes) else t1 + 2.0
        during = max(v for t, v in obstacle if t0 <= t < t1)
        assert max(v for t, v in obstacle if t1 <= t < after) <= during + 0.05, (t0, during)
    # Touch-down (the floor stops the vehicle within a physics step, a clipped accelerometer
    # sample): the estimate drops to zero with the truth instead of coasting for ≈ 0.5 s.
    truth = [m for m in messages if isinstance(m, GroundTruth) and m.t > 50.0]
    stopped = next(m.t for m in truth if m.position[2] < 0.2 and abs(m.v[2]) < 1e-3)
    late = [m.v[2] for m in messages if isinstance(m, Estimate) and stopped + 0.02 <= m.t]
    assert late and max(abs(v) for v in late[:50]) < 0.05, late[:10]


def test_an_accelerometer_offset_does_not_drift_the_vehicle_into_the_wall_behind() -> None:
    """Seed 2 draws accelerometer offsets of ≈ 0.035 g and 0.05 g: before the level
    calibration the estimated attitude was 2–3° off, the vehicle drifted backward at
    ≈ 0.06 m/s after take-off and hit the south wall (0.32 m behind its body) at 19.1 s.
    Flown to 26 s (the take-off at 15 s, the first push at 28 s): the rest of the flight is
    :func:`test_paper_scenario_on_the_estimate_meets_the_targets`'s."""
    summary, _ = _fly("paper", VelocitySource.ESTIMATE, seed=2, duration_s=26.0)
    assert summary["collisions"] == 0
    assert summary["min_obstacle_distance_m"] > 0.15


def test_straight_at_the_box_at_half_a_metre_per_second_stops_short() -> None:
    summary, _ = _fly("box_approach", VelocitySource.ESTIMATE)
    assert summary["collisions"] == 0
    assert summary["min_obstacle_distance_m"] > 0.1


def test_hover_holds_on_the_estimate_and_is_deterministic() -> None:
    """The hover (20 s); the same seed again, for the first 6 s (take-off at 1 s, the
    odometry tracking from then on), gives the same truth and estimates, bit for bit."""
    _, messages = _fly("hover", VelocitySource.ESTIMATE, seed=3)
    _, again = _fly("hover", VelocitySource.ESTIMATE, seed=3, duration_s=6.0)

    def flown(of: list) -> list:
        return [m for m in of if isinstance(m, GroundTruth | Estimate) and m.t <= 6.0]

    assert len(flown(again)) > 1000 and flown(again) == flown(messages)
    truth = [m for m in messages if isinstance(m, GroundTruth) and 5.0 <= m.t < 15.0]
    drift = np.ptp([m.position for m in truth], axis=0)
    assert np.all(drift < 0.3), drift
    assert abs(np.mean([m.position[2] for m in truth]) - 1.1) < 0.2


def test_the_estimator_only_ever_receives_sensor_messages() -> None:
    """Everything handed to the onboard estimator is an RGB-D frame or, in the compiled 1 kHz
    loop, an IMU sample: its kernel takes the estimator's own arrays, the time and the six IMU
    readings, and none of those arrays is shared with the simulator's state."""
    drone = SimulatedDrone(SimConfig(), np.random.default_rng(0), (-1.5, 1.0))
    seen: list[type] = []
    estimator = drone.estimator
    original = estimator.measure_rgbd

    def spy(*args):
        seen.extend(type(a) for a in args)
        return original(*args)

    estimator.measure_rgbd = spy
    drone.request(FlightEvent.ARM)
    drone.advance_to(0.2, lambda _: None)
    assert set(seen) == {DepthImage, ColorImage}
    inputs = list(inspect.signature(imu_update).parameters)
    assert inputs[len(estimator.imu_arrays) :] == ["t", "gx", "gy", "gz", "fx", "fy", "fz"]
    sim_arrays = (drone.state.x, drone.state.a_W, drone._x, drone._a_W, drone.imu.bias)
    for own in estimator.imu_arrays:
        assert not any(np.shares_memory(own, sim) for sim in sim_arrays)
    link = drone.config.latency  # it has every sample the IMU link delivered by 0.2 s
    assert estimator.imu_time_s is not None
    assert 0.2 - link.imu_s - link.imu_period_s < estimator.imu_time_s <= 0.2 - link.imu_s + 1e-9
    assert isinstance(estimator.estimate(0.2), Estimate)


def test_a_collision_is_counted_and_never_passed_through() -> None:
    """Without avoidance, 0.8 m/s straight at the box: contact is detected, the vehicle stops
    at the box surface (never inside it) and the flight-mode machine reports it."""
    scenario = get_scenario("box_approach")
    config = SimConfig(velocity_source=VelocitySource.ORACLE, avoidance_enabled=False)
    drone = SimulatedDrone(
        config, np.random.default_rng(0), scenario.start_xy_W, scenario.start_yaw
    )
    deepest = np.inf
    status = None
    for k in range(int(14.0 / 0.01)):
        t = k * 0.01
        for event in scenario.events_between(t, t + 0.01):
            drone.request(event)
        v = (0.0, 0.0, 0.0) if t < 6.0 else (0.8 * np.cos(np.pi / 4), 0.8 * np.sin(np.pi / 4), 0.0)
        drone.set_command(Command(t=t, v_des=v))

        def sink(msg):
            nonlocal status
            if isinstance(msg, DroneStatus):
                status = msg

        drone.advance_to(t + 0.01, sink)
        deepest = min(deepest, drone.arena.clearance(drone.state.p_W))
    box = drone.arena.boxes[0]
    gap = np.abs(drone.state.p_W[:2] - np.asarray(box.center_m[:2])) - 0.5 * np.asarray(
        box.size_m[:2]
    )
    assert status.collisions >= 1
    assert status.mode is FlightMode.EMERGENCY
    assert np.max(gap) > drone.params.body_radius_m - 0.02  # outside the box by a body radius
    assert deepest > -0.02
