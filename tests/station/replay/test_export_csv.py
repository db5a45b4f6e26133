"""CSV export of the plotted series: exact round trip, columns, time range, the CLI path."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.messages import CameraInfo, Command, Estimate, GroundTruth, Obstacle, YawRate
from station.cli import main
from station.replay.export import COLUMNS, PLOTTED_SERIES, read_series_csv, write_series_csv
from station.replay.replay_model import ReplayConfig, ReplayModel
from station.testdata.synthetic_log import LogRates, synthetic_flight, write_synthetic_log
from station.window.telemetry_model import TelemetryModel


@pytest.fixture
def model() -> TelemetryModel:
    rng = np.random.default_rng(3)
    m = TelemetryModel()
    for i in range(300):
        t = i / 100.0
        v = tuple(rng.normal(size=3).tolist())
        m.ingest(Estimate(t=t, v=v), t)
        m.ingest(GroundTruth(t=t, v=(v[0] + 1e-17, 1 / 3, math.pi)), t)
        m.ingest(Command(t=t, v_des=(0.1, 0.0, -0.2)), t)
        m.ingest(YawRate(t=t, commanded=0.1, measured=float(rng.normal())), t)
        if i % 3 == 0:
            m.ingest(Obstacle(t=t, v_obs=(math.nan, 0.0, 1e-300)), t)
    return m


def test_round_trip_is_exact_over_the_range(model: TelemetryModel, tmp_path: Path) -> None:
    path = tmp_path / "series.csv"
    n = write_series_csv(path, model, 0.5, 2.0)
    back = read_series_csv(path)
    assert set(back) == set(PLOTTED_SERIES)
    total = 0
    for name, (t, y) in back.items():
        t_all, y_all = getattr(model, name).view()
        keep = (t_all >= 0.5) & (t_all <= 2.0)
        np.testing.assert_array_equal(t, t_all[keep])
        np.testing.assert_array_equal(y, y_all[keep])  # NaN == NaN here
        total += len(t)
    assert n == total == 4 * 151 + 50


def test_columns_and_empty_cells(model: TelemetryModel, tmp_path: Path) -> None:
    path = tmp_path / "series.csv"
    write_series_csv(path, model, 0.99, 0.99)  # i = 99: every series has a sample
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == COLUMNS
    by_series = {row[0]: row for row in rows[1:]}
    assert by_series["yaw_rate"][2:5] == ["", "", ""] and by_series["yaw_rate"][5] == "0.1"
    assert by_series["v_gt"][3:5] == [repr(1 / 3), repr(math.pi)]
    assert by_series["v_obs"][2] == "nan" and by_series["v_obs"][5:] == ["", ""]


def test_unwritable_path_raises_oserror(model: TelemetryModel, tmp_path: Path) -> None:
    with pytest.raises(OSError):
        write_series_csv(tmp_path / "missing" / "dir" / "x.csv", model, 0.0, 1.0)


def test_cli_export_equals_the_replayed_window(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    rates = LogRates(imu_hz=100.0, haptic_hz=100.0, camera_hz=0.0)
    log = tmp_path / "flight.mcap"
    write_synthetic_log(log, synthetic_flight(5.0, np.random.default_rng(4), [], rates))
    out = tmp_path / "window.csv"
    assert main(["replay", str(log), "--at", "0:04.5", "--window", "2", "--export-csv",
                 str(out), "--quiet"]) == 0  # fmt: skip
    assert "samples of [2.500, 4.500] s written" in capsys.readouterr().out
    with ReplayModel(log, ReplayConfig(window_s=2.0)) as replay:
        replay.seek(4.5)
        replay.complete_window()
        for name, (t, y) in read_series_csv(out).items():
            t_ref, y_ref = getattr(replay.telemetry, name).since(2.5)
            np.testing.assert_array_equal(t, t_ref[t_ref <= 4.5])
            np.testing.assert_array_equal(y, y_ref[t_ref <= 4.5])
            assert t[0] >= 2.5 and t[-1] <= 4.5 and len(t) > 50


def test_cli_export_of_an_overlapping_log_holds_every_sample_of_the_window(
    tmp_path: Path, monkeypatch, capsys, write_overlapping_log
) -> None:
    """Regression: a log whose chunks overlap in log time (the drone's messages reached a
    starved recorder 0.3 s late) exports every sample of the window, once, in order."""
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    rates = LogRates(imu_hz=100.0, haptic_hz=100.0, camera_hz=0.0)
    late = frozenset({"/drone/imu", "/drone/estimate", "/drone/ground_truth", "/drone/obstacle",
                      "/drone/yaw_rate", "/drone/status", "/drone/camera_info"})  # fmt: skip
    log = tmp_path / "flight.mcap"
    items = write_overlapping_log(
        log,
        list(synthetic_flight(5.0, np.random.default_rng(4), [], rates)),
        late_topics=late,
        lag_s=0.3,
        chunk_bytes=4 << 10,
    )
    out = tmp_path / "window.csv"
    assert main(["replay", str(log), "--at", "0:04.5", "--window", "2", "--export-csv",
                 str(out), "--quiet"]) == 0  # fmt: skip
    capsys.readouterr()
    live = TelemetryModel()  # what the live station held: every message up to 4.5 s, in order
    plotted = Estimate | GroundTruth | Command | Obstacle | YawRate | CameraInfo
    for item in items:
        if isinstance(item, plotted) and round(item.t * 1e9) <= round(4.5e9):
            live.ingest(item, item.t)
    exported = read_series_csv(out)
    for name in PLOTTED_SERIES:
        t_ref, y_ref = getattr(live, name).since(2.5)
        t, y = exported[name]
        np.testing.assert_array_equal(t, t_ref[t_ref <= 4.5], err_msg=name)
        np.testing.assert_array_equal(y, y_ref[t_ref <= 4.5], err_msg=name)
    estimates = [m.t for m in items if isinstance(m, Estimate) and 2.5 <= m.t <= 4.5]
    assert exported["v_est"][0].tolist() == estimates and len(estimates) > 50
