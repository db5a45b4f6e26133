"""The training score against flights whose figures are known by construction (synthetic logs
written with station.testdata.synthetic_log's writer), live feeding and log reading alike."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import pytest

from drone_link.flightlog import FlightLogWriter
from drone_link.messages import (
    Command,
    DroneStatus,
    FlightMode,
    GroundTruth,
    HapticState,
    Message,
    VehicleInfo,
)
from station.testdata.synthetic_log import write_synthetic_log
from station.training.scenario import load_training_scenario
from station.training.score import (
    ScoreError,
    points,
    scenario_metadata,
    score_log,
    tracker_for,
)

RADIUS_M = 0.377
"""Body radius the synthetic VehicleInfo announces (the MK-Quadro's)."""
NEAR_Y_M = 2.0 - RADIUS_M - 0.10
"""A y where the body surface is 0.10 m from the west wall (y = 2 m) of the paper arena."""


def _approach_flight() -> Iterator[Message]:
    """10 s at 1 kHz: landed at the start until 1 s (the run starts then: nothing before
    counts, the near wall neither); flying, a pass toward the west wall (1–2 s, body
    clearance down to 0.10 m: a near miss) while the drone counts two collisions; from 2 s
    in the approach zone facing the box (hold 4 s: done at 6 s); the command ramps at
    0.2 m/s²; the force is 1.5 N but for one 4 N state."""
    yield VehicleInfo(t=0.0, name="synthetic", body_radius_m=RADIUS_M)
    for i in range(10001):
        t = i / 1000
        if i % 10 == 0:
            if t < 1.0:
                p = (-2.3, 1.99 - RADIUS_M, 0.0)
            elif t < 2.0:
                y = NEAR_Y_M * (1.0 - abs(t - 1.5) / 0.5)
                p = (-2.3, y, 1.0)
            else:
                p = (-1.7, 0.0, 1.0)
            yield GroundTruth(t=t, position=p, yaw=0.0)
            yield Command(t=t, v_des=(0.2 * t, 0.0, 0.0))
        if i % 100 == 0:
            mode = FlightMode.LANDED if t < 1.0 else FlightMode.FLYING
            yield DroneStatus(t=t, mode=mode, collisions=(t >= 1.6) + (t >= 1.7))
        force = (0.0, 4.0, 0.0) if i == 3000 else (1.5, 0.0, 0.0)
        yield HapticState(t=t, force=force)


def test_the_score_of_a_known_flight_from_its_messages() -> None:
    tracker = tracker_for(load_training_scenario("approach"))
    tracker.feed_all(_approach_flight())
    score = tracker.score()
    assert tracker.finished and score.completed and score.progress == 1.0
    assert score.time_s == pytest.approx(5.0, abs=0.011)
    assert score.collisions == 2
    assert score.near_misses == 1
    assert score.min_clearance_m == pytest.approx(0.10, abs=1e-9)
    assert score.command_rate_rms_mps2 == pytest.approx(0.2, rel=1e-6)
    assert score.force_peak_N == pytest.approx(4.0)
    # one 1 ms state of 4 N among 1.5 N ones over ≈ 5 s
    assert score.force_mean_N == pytest.approx(1.5 + 2.5 * 0.001 / 5.0, abs=5e-5)
    items = {item.key: item.value for item in score.items}
    assert items["first_in_zone_s"] == pytest.approx(1.0)
    assert items["best_hold_s"] == pytest.approx(4.0, abs=0.011)
    # 50 for the task, 20 (1 − 5/60) for the time, 30 (1 − 2·0.25 − 0.05) for safety
    assert score.points == pytest.approx(50 + 20 * (1 - 5 / 60) + 30 * 0.45, abs=0.1)


def test_the_score_of_a_log_is_the_score_of_its_messages(tmp_path: Path) -> None:
    path = tmp_path / "flight.mcap"
    write_synthetic_log(path, _approach_flight())
    live = tracker_for(load_training_scenario("approach")).feed_all(_approach_flight()).score()
    logged = score_log(path, "approach")
    assert logged == live


def test_the_log_names_its_scenario_or_the_caller_must(tmp_path: Path) -> None:
    named, unnamed = tmp_path / "named.mcap", tmp_path / "unnamed.mcap"
    with FlightLogWriter(named, metadata=scenario_metadata("landing", "ann")) as log:
        log.write(GroundTruth(t=0.0, position=(-2.3, -1.0, 0.0)))
    write_synthetic_log(unnamed, iter([GroundTruth(t=0.0, position=(-2.3, 0.0, 0.0))]))
    assert score_log(named).scenario == "landing"
    assert score_log(named, "corridor").scenario == "corridor"
    with pytest.raises(ScoreError, match=r"names no training scenario.*pass --scenario"):
        score_log(unnamed)


def test_a_flight_without_ground_truth_or_log_fails_with_one_line(tmp_path: Path) -> None:
    real = tmp_path / "real.mcap"
    write_synthetic_log(real, iter([DroneStatus(t=0.0)]))
    with pytest.raises(ScoreError, match="no /drone/ground_truth"):
        score_log(real, "approach")
    with pytest.raises(ScoreError, match="no such flight log"):
        score_log(tmp_path / "missing.mcap", "approach")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a log at all" * 10)
    with pytest.raises(ScoreError) as caught:
        score_log(junk, "approach")
    assert "\n" not in str(caught.value)


def _flying(positions: list[tuple[float, float, float]], t0: float = 0.0) -> Iterator[Message]:
    yield DroneStatus(t=t0, mode=FlightMode.FLYING)
    for k, p in enumerate(positions):
        yield GroundTruth(t=t0 + 0.01 * (k + 1), position=p)


def test_slalom_counts_the_gates_in_order_only() -> None:
    scenario = load_training_scenario("slalom")
    # through gate 2 first (out of order: not counted), round the poles back to the start,
    # then through 1, 2, 3
    route = [(-0.5, -0.9), (0.5, -0.9), (0.5, -2.5), (-2.5, -2.5), (-2.5, 0.9), (-1.0, 0.9)]
    route += [(-0.5, -0.9), (0.5, -0.9), (1.0, 0.9), (2.5, 0.9)]
    tracker = tracker_for(scenario)
    for k in range(len(route) - 1):
        (x0, y0), (x1, y1) = route[k], route[k + 1]
        steps = [(x0 + (x1 - x0) * s / 20, y0 + (y1 - y0) * s / 20, 1.0) for s in range(21)]
        tracker.feed_all(_flying(steps, t0=k))
        passed = {i.key: i.value for i in tracker.score().items}["gates_passed"]
        assert passed == [0, 0, 0, 0, 1, 1, 2, 2, 3][k]
    score = tracker.score()
    assert score.completed
    assert {i.key: i.value for i in score.items}["gates_skipped_ahead"] == 1


def test_landing_measures_the_touchdown_from_the_pad_centre() -> None:
    for x, on_pad in ((1.9, True), (2.2, False)):
        tracker = tracker_for(load_training_scenario("landing"))
        tracker.feed_all(_flying([(x, -1.0, 1.0), (x, -1.0, 0.5)]))
        assert not tracker.finished
        tracker.feed(DroneStatus(t=5.0, mode=FlightMode.LANDED))
        tracker.feed(GroundTruth(t=5.01, position=(x, -1.0, 0.0)))
        score = tracker.score()
        items = {i.key: i.value for i in score.items}
        assert tracker.finished and score.completed is on_pad
        assert items["landing_error_m"] == pytest.approx(x - 1.8)
        assert score.progress == pytest.approx(min(1.0, 0.3 / (x - 1.8)))


def test_corridor_progress_and_centring() -> None:
    tracker = tracker_for(load_training_scenario("corridor"))
    length = 6.5  # from x = −3.5 to 3.0 along y = 0
    xs = [-3.5 + 0.05 * k for k in range(round(length / 0.05) // 2 + 1)]
    tracker.feed_all(_flying([(x, 0.2 if k % 2 else -0.1, 1.0) for k, x in enumerate(xs)]))
    progress = tracker.progress()
    assert not progress.finished and progress.fraction == pytest.approx(0.5, abs=0.01)
    tracker.feed(GroundTruth(t=100.0, position=(3.1, 0.0, 1.0)))
    score = tracker.score()
    items = {i.key: i.value for i in score.items}
    assert score.completed
    n = len(xs)
    rms = math.sqrt((0.04 * (n // 2) + 0.01 * (n - n // 2)) / n)
    assert items["centre_offset_rms_m"] == pytest.approx(rms)
    assert items["centre_offset_max_m"] == pytest.approx(0.2)


def test_the_time_limit_ends_a_run_and_later_messages_are_ignored() -> None:
    scenario = load_training_scenario("approach")
    tracker = tracker_for(scenario)
    tracker.feed_all(_flying([(-2.3, 0.0, 1.0)] * 10))
    tracker.feed(DroneStatus(t=scenario.time_limit_s, mode=FlightMode.FLYING, collisions=3))
    assert tracker.finished
    tracker.feed(DroneStatus(t=scenario.time_limit_s + 1.0, mode=FlightMode.FLYING, collisions=9))
    score = tracker.score()
    assert not score.completed and score.time_s == scenario.time_limit_s
    assert score.collisions == 3
    assert score.points == points(0.0, False, score.time_s, score.time_limit_s, 3, 0) == 7.5


def test_samples_a_receiver_missed_do_not_shorten_the_hold() -> None:
    """A loaded station drops telemetry: the hold is the drone time since the streak began."""
    scenario = load_training_scenario("approach")
    in_zone = (-1.7, 0.0, 1.0)
    full = tracker_for(scenario).feed_all(_flying([in_zone] * 600))
    gappy = [m for m in _flying([in_zone] * 600) if not 1.0 <= m.t < 2.5]
    missed = tracker_for(scenario).feed_all(gappy)
    assert full.finished and missed.finished
    assert missed.score().time_s == full.score().time_s == pytest.approx(4.0, abs=0.011)
    out = [(-2.3, 0.0, 1.0) if 100 <= k < 110 else in_zone for k in range(800)]
    left = tracker_for(scenario).feed_all(_flying(out)).score()  # left the zone at 1.0–1.1 s
    assert left.time_s == pytest.approx(1.1 + 4.0, abs=0.011)
