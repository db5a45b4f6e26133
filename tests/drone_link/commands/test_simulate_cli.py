"""``hapteleop simulate`` as a user runs it: files written, summary fields, clear errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from drone_link.flightlog.reader import FlightLogReader
from drone_link.messages import CameraInfo, VehicleInfo
from station.replay.replay_model import ReplayModel

REPO_ROOT = Path(__file__).resolve().parents[3]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "station.cli", "simulate", *args],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.mark.integration
def test_simulate_writes_a_flight_log_and_summary(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = _run("--scenario", "hover", "--duration", "6", "--out", str(out), "--seed", "2")
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert json.loads(result.stdout) == summary
    for key in (
        "duration_s",
        "velocity_rmse_mps",
        "min_obstacle_distance_m",
        "collisions",
        "realtime_factor",
    ):
        assert key in summary
    assert summary["duration_s"] == pytest.approx(6.0)
    assert set(summary["velocity_rmse_mps"]) == {"x", "y", "z"}
    first_ns: dict[str, int] = {}
    with FlightLogReader(out / "flight.mcap") as log:
        for entry in log.iter_messages():
            first_ns.setdefault(entry.topic, entry.log_time_ns)
        assert log.metadata()["session"]["scenario"] == "hover"
    topics = set(first_ns)
    # The drone's descriptions (and Foxglove's calibration) with its first telemetry.
    drone_start_ns = min(ns for topic, ns in first_ns.items() if topic.startswith("/drone/"))
    for topic in (CameraInfo.TOPIC, VehicleInfo.TOPIC, "/camera/calibration"):
        assert first_ns[topic] == drone_start_ns, topic
    with ReplayModel(out / "flight.mcap") as replay:  # replay draws with the log's camera
        replay.seek(replay.start_s + 1.0)
        geometry = replay.telemetry.geometry
        assert replay.fallback_camera is None and geometry is not None
        assert math.degrees(geometry.heading_rad) == pytest.approx(45.0)
    assert {
        "/drone/ground_truth",
        "/drone/estimate",
        "/station/command",
        "/drone/obstacle",
        "/drone/imu",
        "/drone/yaw_rate",
        "/camera/depth",
        "/camera/rgb",
    } <= topics
    again = _run("--scenario", "hover", "--duration", "1", "--out", str(out))
    assert again.returncode == 1 and "exists" in again.stderr and "Traceback" not in again.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--scenario", "loop_the_loop", "--out", "x"], "unknown scenario"),
        (["--arena", "no_such_arena", "--out", "x"], "no_such_arena"),
    ],
)
def test_simulate_rejects_bad_input_in_one_line(args: list[str], message: str, tmp_path) -> None:
    result = _run(*[a if a != "x" else str(tmp_path / "x") for a in args])
    assert result.returncode == 1
    assert message in result.stderr and "Traceback" not in result.stderr


@pytest.mark.integration
def test_the_estimator_and_latency_are_chosen_and_recorded(tmp_path: Path) -> None:
    """``--estimator paper --latency none``: in the log's metadata, in ``/drone/vehicle_info``
    and in the summary."""
    out = tmp_path / "run"
    result = _run(
        "--scenario", "hover", "--duration", "1.5", "--out", str(out),
        "--estimator", "paper", "--latency", "none",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert (summary["estimator"], summary["latency"]) == ("paper", "none")
    with FlightLogReader(out / "flight.mcap") as log:
        session = log.metadata()["session"]
        infos = [e.message for e in log.iter_messages(topics="/drone/vehicle_info")]
    assert (session["estimator"], session["latency"], session["odometry_time"]) == (
        "paper",
        "none",
        "budget",
    )
    assert infos and all(info.estimator == "paper" for info in infos)
    default = _run("--scenario", "hover", "--duration", "0.5", "--out", str(tmp_path / "d"))
    assert default.returncode == 0, default.stderr
    assert json.loads(default.stdout)["estimator"] == "fused"
    assert json.loads(default.stdout)["latency"] == "default"
    bad = _run("--estimator", "magic", "--out", str(tmp_path / "x"))
    assert bad.returncode == 2 and "invalid choice" in bad.stderr


@pytest.mark.integration
def test_both_estimators_fly_into_their_own_folders(tmp_path: Path) -> None:
    out = tmp_path / "both"
    result = _run(
        "--scenario", "hover", "--duration", "0.5", "--out", str(out), "--estimator", "both",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    summaries = json.loads(result.stdout)
    assert set(summaries) == {"paper", "fused"}
    for name in ("paper", "fused"):
        on_disk = json.loads((out / name / "summary.json").read_text())
        assert on_disk == summaries[name] and on_disk["estimator"] == name
        assert (out / name / "flight.mcap").exists()
