"""``hapteleop experiment`` without processes: the paper hand, the output folder, and the
analysis of a synthetic flight log with known errors, clearances and v_obs peaks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import FlightLogWriter
from drone_link.messages import (
    Command,
    DroneStatus,
    Estimate,
    FlightMode,
    GroundTruth,
    ModeRequestKind,
    Obstacle,
    VehicleInfo,
    YawRate,
)
from drone_link.sim.scenarios import get_scenario
from drone_link.vehicle.description import default_vehicle
from drone_link.vehicle.info import camera_info
from haptics.mock import MockDevice, MockParams
from station.cli import main
from station.experiment import (
    ExperimentConfig,
    ExperimentError,
    _mode_schedule,
    _prepare_out_dir,
    demo_hand,
    hand_reach,
    paper_hand,
)
from station.experiment_analysis import (
    AnalysisError,
    analyse_log,
    compare_summaries,
    write_figures,
)
from station.teleop.haptic_loop import HapticLoopConfig

LOOP = HapticLoopConfig()
MOCK = MockParams()
ALPHA = default_vehicle().mount.heading_rad


def _command_eq_6_to_10(p_D: np.ndarray) -> tuple[np.ndarray, float]:
    """Paper eq. 6–10 with the deadband, written out (independent of station.teleop.mapping)."""
    m, a = LOOP.mapping, ALPHA
    p = np.sign(p_D) * np.maximum(np.abs(p_D) - m.deadband_m, 0.0)
    v = np.array([m.k_v * p[0] * math.cos(a), m.k_v * p[0] * math.sin(a), -m.k_v * p[2]])
    return v, -m.k_psi * p[1]


def test_the_paper_hand_commands_each_segment_of_the_paper_timeline() -> None:
    scenario = get_scenario("paper")
    hand = paper_hand(LOOP, MOCK, scenario, ALPHA)
    reach = hand_reach(LOOP, MOCK)
    for seg in scenario.segments:
        t_mid = 0.5 * (seg.t_start + seg.t_end)
        v, yaw_rate = _command_eq_6_to_10(np.asarray(hand.target(t_mid)) / reach)
        np.testing.assert_allclose(v, seg.v_des_H, atol=1e-12)
        assert yaw_rate == pytest.approx(seg.yaw_rate, abs=1e-12)
        assert hand.buttons(t_mid) == 1 << LOOP.deadman_button
    for t in (0.0, 16.9, 35.0, 44.0, 50.0, 56.0):  # on the ground, between pushes, landing
        assert hand.target(t) == (0.0, 0.0, 0.0), t
    assert hand.target(28.0) == hand.target(27.9)  # 20–28 and 28–32 follow without centring
    turn = scenario.segments[0]
    assert math.degrees(turn.yaw_rate * (turn.t_end - turn.t_start)) == pytest.approx(-45.0)


def test_hand_reach_puts_the_mock_handle_where_the_command_is() -> None:
    # The cue's centring spring K_p p acts against the grip; the handle must settle at
    # target / reach (the mock's own dynamics, 1 kHz, 3 s).
    device = MockDevice(MOCK)
    device.open()
    device.enable_force(True, 0.0)
    wanted = np.array([0.04, -0.02, 0.01])
    device.set_hand_target(tuple(hand_reach(LOOP, MOCK) * wanted))
    for k in range(3000):
        t = k * 1e-3
        device.advance_to(t)
        p = np.asarray(device.read(t).position)
        device.set_force(tuple(LOOP.cue.k_p_N_per_m * p), t)
    np.testing.assert_allclose(device.position_D, wanted, atol=2e-5)


def test_the_demo_hand_starts_the_turn_half_a_second_into_the_script() -> None:
    hand = demo_hand(LOOP, ALPHA)
    assert hand.target(0.49) == (0.0, 0.0, 0.0)
    assert hand.target(2.0)[1] > 0.02  # left turn: handle to the left (eq. 10)
    pushes = [w.t for w in hand.waypoints if w.p_D[0] > 0.035]
    assert min(pushes) == pytest.approx(28.0 - 16.5 + 0.3)
    assert max(pushes) == pytest.approx(47.5 - 16.5)


def test_mode_requests_follow_the_paper_timeline() -> None:
    assert _mode_schedule(get_scenario("paper")) == [
        (12.0, ModeRequestKind.ARM),
        (15.0, ModeRequestKind.TAKE_OFF),
        (51.0, ModeRequestKind.LAND),
    ]


def test_an_earlier_run_is_kept_unless_forced(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    with pytest.raises(ExperimentError, match="--force"):
        _prepare_out_dir(ExperimentConfig(out))
    assert main(["experiment", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "summary.json exists" in err and "Traceback" not in err and err.count("\n") == 1
    assert _prepare_out_dir(ExperimentConfig(out, overwrite=True)) == out / "flight.mcap"
    assert not (out / "summary.json").exists()
    (tmp_path / "file").write_text("")
    assert main(["experiment", "--out", str(tmp_path / "file")]) == 1
    assert "not a folder" in capsys.readouterr().err
    with pytest.raises(ExperimentError, match="velocity_source"):
        ExperimentConfig(out, velocity_source="truth")
    with pytest.raises(ExperimentError, match="hand_rate_hz"):
        ExperimentConfig(out, hand_rate_hz=0.0)


BOX_FACE_X = -0.3  # the paper arena's box: centre (0, 0), 0.6 m wide
CLOSEST_M = 0.1
BODY_RADIUS_M = 0.377  # default_vehicle().airframe.body_radius_m, written out


def _synthetic_log(
    path: Path,
    *,
    scenario: str = "paper",
    body_radius_m: float = BODY_RADIUS_M,
    describe: tuple[str, ...] = ("vehicle_info", "camera_info"),
) -> int:
    """A 56 s flight at 50 Hz of the default vehicle (its camera_info, a vehicle_info with
    ``body_radius_m``) in the paper arena, flying ``scenario``: FLYING 17–51 s with estimate
    errors x = +0.03, y = ±0.02, z = 0 m/s and a yaw-rate error of 0.01 rad/s (large errors
    outside FLYING, which must be ignored); the body surface 0.1 m from the box at 29.5–30.5 s
    (for a body of BODY_RADIUS_M); v_obs of 0.3 and 0.2 m/s in the first two pushes; 0.5 s of
    telemetry lost at 35 s. Returns the number of FLYING samples."""
    flying = 0
    vehicle = default_vehicle()
    metadata = {"mode": "experiment", "scenario": scenario, "arena": "paper"}
    with FlightLogWriter(path, metadata=metadata) as writer:
        if "vehicle_info" in describe:
            writer.write(VehicleInfo(t=0.0, name=vehicle.name, body_radius_m=body_radius_m))
        if "camera_info" in describe:
            writer.write(camera_info(0.0, vehicle.camera, vehicle.mount))
        for k in range(2800):
            t = round(k * 0.02, 6)
            in_air = 17.0 <= t < 51.0
            if 35.0 <= t < 35.5:  # 25 samples lost: a telemetry gap of 0.52 s
                continue
            flying += in_air
            mode = FlightMode.FLYING if in_air else FlightMode.LANDED
            writer.write(DroneStatus(t=t, mode=mode, collisions=2 if t > 45.0 else 0))
            close = 29.5 <= t < 30.5
            x = BOX_FACE_X - BODY_RADIUS_M - CLOSEST_M if close else -2.3
            v = (0.1, -0.05, 0.02)
            err = (0.03, 0.02 * (-1) ** k, 0.0) if in_air else (0.5, 0.5, 0.5)
            writer.write(Estimate(t=t, v=tuple(a + b for a, b in zip(v, err, strict=True))))
            writer.write(GroundTruth(t=t, v=v, position=(x, 0.0, 1.0)))
            writer.write(YawRate(t=t, commanded=0.1, measured=0.11 if in_air else 1.0))
            writer.write(Command(t=t, v_des=(0.1, 0.1, 0.0)))
            if k % 3 == 0:
                v_obs = -0.3 if 29.0 <= t < 30.0 else -0.2 if 41.5 <= t < 42.0 else 0.0
                writer.write(Obstacle(t=t, v_obs=(v_obs, 0.0, 0.0)))
    return flying


def test_the_analysis_recovers_the_known_figures_of_a_synthetic_log(tmp_path: Path) -> None:
    log = tmp_path / "flight.mcap"
    n_flying = _synthetic_log(log)
    summary, series = analyse_log(log)
    rmse = summary["velocity_rmse_mps"]
    assert rmse["x"] == pytest.approx(0.03, abs=1e-9)
    assert rmse["y"] == pytest.approx(0.02, abs=1e-9)
    assert rmse["z"] == pytest.approx(0.0, abs=1e-9)
    assert summary["yaw_rate_rmse_dps"] == pytest.approx(math.degrees(0.01), rel=1e-6)
    assert summary["samples"]["velocity"] == n_flying
    assert summary["min_obstacle_distance_m"] == pytest.approx(CLOSEST_M, abs=1e-9)
    assert summary["collisions"] == 2
    assert summary["duration_s"] == pytest.approx(55.98)
    assert summary["flying_s"] == [17.0, 50.98]
    pushes = summary["pushes"]
    assert [(p["t_start"], p["t_end"]) for p in pushes] == [
        (28.0, 29.5),
        (30.5, 32.0),
        (41.0, 42.5),
        (46, 47.5),
    ]
    peaks = [p["peak_v_obs_mps"] for p in pushes]
    assert peaks == pytest.approx([0.3, 0.0, 0.2, 0.0])
    assert pushes[0]["min_clearance_m"] == pytest.approx(CLOSEST_M, abs=1e-9)
    assert pushes[1]["min_clearance_m"] == pytest.approx(
        0.7 - BODY_RADIUS_M, abs=1e-9
    )  # south wall
    assert summary["forward_v_obs_peak_mps"] == 0.0
    assert summary["telemetry_gaps"] == pytest.approx({"count": 1, "max_s": 0.52, "lost_s": 0.52})
    assert summary["estimator_fps"] is None  # no camera frames in this log
    paths = write_figures(series, tmp_path)
    names = ["fig6_velocity.png", "fig7_obstacle.png", "fig8_yaw_rate.png"]
    assert [p.name for p in paths] == names
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 20_000


def test_the_analysis_ends_at_the_timeline_end_not_at_the_last_message(tmp_path: Path) -> None:
    # The drone keeps publishing while the station's processes stop (longer on a loaded host):
    # those messages are after the experiment and must not move its figures.
    log = tmp_path / "flight.mcap"
    _synthetic_log(log)
    summary, series = analyse_log(log, t_end_s=40.0)
    assert summary["duration_s"] == pytest.approx(40.0)
    assert summary["collisions"] == 0  # the count rises to 2 only after 45 s
    assert series.t_est.max() <= 40.0 and series.t_cmd.max() <= 40.0


def test_the_body_radius_and_the_scenario_are_the_logs_own(tmp_path: Path) -> None:
    log = tmp_path / "flight.mcap"
    _synthetic_log(log, scenario="box_approach", body_radius_m=0.2)
    summary, series = analyse_log(log)
    # the same centre positions, a body 0.177 m smaller: 0.177 m more clearance
    assert summary["min_obstacle_distance_m"] == pytest.approx(CLOSEST_M + 0.177, abs=1e-9)
    assert summary["scenario"] == "box_approach"
    # box_approach: one 0.5 m/s drive 6-16 s, no slow forward drive before it
    assert [(p["t_start"], p["t_end"]) for p in summary["pushes"]] == [(6.0, 16.0)]
    assert series.pushes == ((6.0, 16.0),)
    assert summary["forward_v_obs_peak_mps"] is None


@pytest.mark.parametrize(
    ("describe", "missing"),
    [(("camera_info",), "/drone/vehicle_info"), (("vehicle_info",), "/drone/camera_info")],
)
def test_a_log_that_does_not_describe_its_flight_is_refused_in_one_line(
    tmp_path: Path, describe: tuple[str, ...], missing: str
) -> None:
    log = tmp_path / "flight.mcap"
    _synthetic_log(log, describe=describe)
    with pytest.raises(AnalysisError, match=f"cannot analyse a log without {missing}$"):
        analyse_log(log)


def test_compare_summaries_differences_every_shared_number() -> None:
    a = {"v": {"x": 0.01, "y": None}, "pushes": [{"peak": 0.4}], "n": 3, "ok": True, "s": "x"}
    b = {"v": {"x": 0.015, "y": 0.2}, "pushes": [{"peak": 0.3}], "n": 5, "ok": False}
    assert compare_summaries(a, b) == pytest.approx({"v.x": 0.005, "pushes.0.peak": 0.1, "n": 2})


@pytest.mark.parametrize(
    ("field", "value"), [("estimator", "magic"), ("latency", "some"), ("odometry_time", "x")]
)
def test_the_experiment_refuses_an_unknown_pipeline_choice(field: str, value: str) -> None:
    with pytest.raises(ExperimentError, match=field):
        ExperimentConfig(out_dir=Path("x"), **{field: value})
    assert ExperimentConfig(out_dir=Path("x"), estimator="paper", latency="none").estimator
