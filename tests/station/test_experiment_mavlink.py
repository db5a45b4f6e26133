"""``hapteleop experiment --via mavlink``: the paper's §4 experiment through ``fc-sim`` (its own
process), the MAVLink bridge ``drone --fc``, the link, the haptic loop and the recorder; the
evaluation from fc-sim's truth (``LOCAL_POSITION_NED``). The full flight takes ≈ 4 min of wall
time at ``fc_speed`` 0.25 (56 s of board time), so it is marked slow; the refusals run always.
On a host so loaded that the bridge's camera thread falls below half the camera's rate, the
accuracy is the host's: the RMSE check is skipped then, saying so (docs/real_vehicle.md gives
the measured runs)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import FlightLogReader
from drone_link.messages import Obstacle
from station.cli import main
from station.experiment import OUTPUT_NAMES, ExperimentConfig, ExperimentError, run_experiment
from station.processes.drone_via import DroneVia


def test_the_truth_cannot_be_flown_on_and_the_board_pace_needs_mavlink(tmp_path: Path) -> None:
    with pytest.raises(ExperimentError, match="oracle needs --via sim"):
        ExperimentConfig(tmp_path, via=DroneVia.MAVLINK, velocity_source="oracle")
    with pytest.raises(ExperimentError, match="needs --via mavlink"):
        ExperimentConfig(tmp_path, fc_speed=0.5)
    with pytest.raises(ExperimentError, match=r"in \(0, 1\]"):
        ExperimentConfig(tmp_path, via=DroneVia.MAVLINK, fc_speed=2.0)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--via", "radio"], "argument --via: invalid DroneVia value: 'radio'"),
        (["--via", "mavlink", "--fc-speed", "0"], "--fc-speed: must be a finite number in (0, 1]"),
        (["--via", "mavlink", "--velocity-source", "oracle"], "oracle needs --via sim"),
    ],
)
def test_bad_via_options_are_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], expected: str
) -> None:
    try:
        code = main(["experiment", "--out", str(tmp_path / "x"), "--quiet", *argv])
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    err = capsys.readouterr().err
    assert code != 0 and expected in err and "Traceback" not in err, err


@pytest.mark.integration
@pytest.mark.slow
def test_the_paper_experiment_via_mavlink_meets_the_issue_targets(tmp_path: Path) -> None:
    out = tmp_path / "run"
    lines: list[str] = []
    config = ExperimentConfig(out, seed=0, via=DroneVia.MAVLINK, fc_speed=0.25)
    summary = run_experiment(config, lines.append)
    assert any("fc-sim and the MAVLink bridge" in line for line in lines), lines
    for name in OUTPUT_NAMES:
        assert (out / name).stat().st_size > 0, name
    assert json.loads((out / "summary.json").read_text()) == summary
    assert summary["via"] == "mavlink"
    t_fly, t_land = summary["flying_s"]
    assert 15.0 < t_fly < 20.0 and 51.0 <= t_land < 52.5  # take-off 15 s, land 51 s
    assert summary["samples"]["velocity"] > 2000  # ≈ 33 s of FLYING at 100 Hz, paired
    assert summary["collisions"] == 0
    assert summary["min_obstacle_distance_m"] > 0.05  # fc-sim's truth: the body kept clear
    assert len(summary["pushes"]) == 3
    starved = _starved_second(out / "flight.mcap", t_fly, t_land)
    if starved is not None:  # the estimate's accuracy is then the host's, not the path's
        pytest.skip(
            f"host overloaded: the bridge processed {starved[1]} frames in board second "
            f"{starved[0]:.0f} (camera 30 Hz); RMSE {summary['velocity_rmse_mps']}"
        )
    for axis in "xyz":
        assert summary["velocity_rmse_mps"][axis] <= 0.05, summary["velocity_rmse_mps"]
    assert max(p["peak_v_obs_mps"] for p in summary["pushes"]) > 0.2, summary["pushes"]


def _starved_second(log: Path, t0: float, t1: float) -> tuple[float, int] | None:
    """The first whole board second of ``[t0, t1]`` in which the bridge processed fewer than
    half the camera's 30 frames (its Obstacle messages: one per processed frame), with that
    count; None when it never fell that far behind."""
    with FlightLogReader(log) as reader:
        stamps = np.array([e.message.t for e in reader.iter_messages(Obstacle.TOPIC)])
    for start in np.arange(math.ceil(t0), math.floor(t1)):
        count = int(((stamps >= start) & (stamps < start + 1.0)).sum())
        if count < 15:
            return float(start), count
    return None
