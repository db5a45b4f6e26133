"""The paper's §4 experiment through the real processes (simulated drone child,
haptic process with the scripted mock hand, recorder), ≈ 60 s of wall time, and its summary."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from drone_link.flightlog import FlightLogReader
from station.experiment import OUTPUT_NAMES, ExperimentConfig, run_experiment
from station.experiment_analysis import compare_summaries

pytestmark = pytest.mark.integration


def _run(out: Path, seed: int) -> dict:
    lines: list[str] = []
    summary = run_experiment(ExperimentConfig(out, seed=seed), lines.append)
    assert any("take_off" in line for line in lines), lines
    return summary


def test_the_paper_experiment_meets_the_issue_targets(tmp_path: Path) -> None:
    out = tmp_path / "run"
    summary = _run(out, seed=0)
    for name in OUTPUT_NAMES:
        assert (out / name).stat().st_size > 0, name
    assert json.loads((out / "summary.json").read_text()) == summary

    with FlightLogReader(out / "flight.mcap") as log:  # what the recorder says it left out
        record = log.metadata()["recorder"]
    assert summary["duration_s"] == pytest.approx(56.0, abs=0.2), record
    # the drone's clock waits for the station: the operator sees it long before the arm at 12 s
    assert summary["drone_time_first_seen_s"] < 5.0
    t_fly, t_land = summary["flying_s"]
    assert 15.0 < t_fly < 19.0 and 51.0 <= t_land < 52.0  # take-off 15 s, land 51 s
    for axis in "xyz":
        assert summary["velocity_rmse_mps"][axis] <= 0.05, summary["velocity_rmse_mps"]
    assert summary["samples"]["velocity"] > 2500  # ≈ 33 s of FLYING at 100 Hz
    assert summary["yaw_rate_rmse_dps"] < 5.0
    assert summary["collisions"] == 0
    assert 0.0 < summary["min_obstacle_distance_m"] <= 0.7 - 0.377  # the start, 0.7 m from a wall
    # The pushes show as v_obs peaks, well above the slow approach (0.08 m/s), and the avoidance
    # keeps the body clear of the box.
    pushes = summary["pushes"]
    assert [(p["t_start"], p["t_end"]) for p in pushes] == [  # the paper's §4 timeline
        (28.0, 29.5),
        (30.5, 32.0),
        (41.0, 42.5),
        (46.0, 47.5),
    ]
    for push in pushes:
        assert push["peak_v_obs_mps"] > 0.2, pushes
        assert push["peak_v_obs_mps"] > 2.0 * summary["forward_v_obs_peak_mps"], summary
        assert 0.1 < push["min_clearance_m"] < 1.2, pushes
    assert summary["estimator_fps"] > 0.0
    assert math.isfinite(summary["realtime_factor"]) and summary["realtime_factor"] > 0.0


@pytest.mark.slow
def test_two_runs_with_the_same_seed_agree(tmp_path: Path) -> None:
    a, b = _run(tmp_path / "a", seed=3), _run(tmp_path / "b", seed=3)
    lost = max(a["telemetry_gaps"]["lost_s"], b["telemetry_gaps"]["lost_s"])
    if lost > 0.5:
        pytest.skip(f"a run lost {lost:.1f} s of telemetry (machine overloaded): not comparable")
    diff = compare_summaries(a, b)
    print(json.dumps(diff, indent=1))  # the measured run-to-run differences (pytest -s)
    assert a["collisions"] == b["collisions"]
    for axis in "xyz":
        assert diff[f"velocity_rmse_mps.{axis}"] < 0.005, diff
    assert diff["min_obstacle_distance_m"] < 0.01, diff
    for i in range(len(a["pushes"])):
        assert diff[f"pushes.{i}.peak_v_obs_mps"] < 0.3, diff
        assert diff[f"pushes.{i}.min_clearance_m"] < 0.1, diff
