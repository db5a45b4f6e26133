"""Missing, foreign, truncated, empty and corrupt logs: one clear error, or a log line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from drone_link.flightlog import FlightLogWriter, TruncatedLogError, WriterOptions
from station.cli import main
from station.replay_model import ReplayConfig, ReplayError, ReplayModel
from station.synthetic_log import LogRates, synthetic_flight, write_synthetic_log
from station.telemetry_model import Level

RATES = LogRates(imu_hz=100.0, haptic_hz=100.0, camera_hz=0.0)


@pytest.fixture(autouse=True)
def _own_settings(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))  # default settings


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("errors") / "flight.mcap"
    items = synthetic_flight(4.0, np.random.default_rng(2), [], RATES)
    write_synthetic_log(path, items, WriterOptions(max_chunk_duration_s=0.5))
    return path


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(ReplayError, match="no such file"):
        ReplayModel(tmp_path / "nope.mcap")
    with pytest.raises(ReplayError, match="not a file"):
        ReplayModel(tmp_path)


def test_not_mcap(tmp_path: Path) -> None:
    path = tmp_path / "notes.mcap"
    path.write_text("this is not a flight log\n" * 20)
    with pytest.raises(ReplayError, match="not an MCAP flight log"):
        ReplayModel(path)


def test_truncated_log_names_recover(log: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log.read_bytes()[: log.stat().st_size // 2])
    with pytest.raises(TruncatedLogError, match=f"hapteleop recover {cut}"):
        ReplayModel(cut)


def test_empty_log(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    FlightLogWriter(path).close()
    with pytest.raises(ReplayError, match="no messages"):
        ReplayModel(path)


def test_a_corrupt_chunk_becomes_a_log_line_and_the_rest_plays(log: Path, tmp_path: Path) -> None:
    data = bytearray(log.read_bytes())
    with open(log, "rb") as f:
        chunks = sorted(
            make_reader(f).get_summary().chunk_indexes, key=lambda c: c.message_start_time
        )
    bad = chunks[4]
    middle = bad.chunk_start_offset + bad.chunk_length // 2
    data[middle : middle + 64] = bytes(64)  # zeros over compressed bytes
    path = tmp_path / "corrupt.mcap"
    path.write_bytes(bytes(data))
    with ReplayModel(path, ReplayConfig(window_s=1.0)) as replay:
        replay.seek(bad.message_start_time * 1e-9 + 0.01)
        errors = [e.text for e in replay.telemetry.log if e.level is Level.ERROR]
        assert len(errors) == 1 and "corrupt" in errors[0]
        replay.seek(3.9)  # later chunks still play
        assert replay.telemetry.estimate is not None
        assert replay.telemetry.estimate.t == pytest.approx(3.9, abs=1 / 30)


@pytest.mark.parametrize(
    ("content", "message"),
    [(None, "no such file"), (b"garbage" * 50, "not an MCAP flight log")],
)
def test_cli_prints_one_line_and_exits_1(tmp_path: Path, capsys, content, message) -> None:
    path = tmp_path / "f.mcap"
    if content is not None:
        path.write_bytes(content)
    code = main(["replay", str(path), "--export-csv", str(tmp_path / "out.csv")])
    err = capsys.readouterr().err
    assert code == 1
    assert err.startswith("hapteleop replay: error: ") and message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_cli_truncated_suggests_recover(log: Path, tmp_path: Path, capsys) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log.read_bytes()[:5000])
    assert main(["replay", str(cut), "--export-csv", str(tmp_path / "x.csv")]) == 1
    err = capsys.readouterr().err
    assert "cut short" in err and f"hapteleop recover {cut}" in err and err.count("\n") == 1


def test_cli_bad_time_and_speed(log: Path, tmp_path: Path, capsys) -> None:
    out = str(tmp_path / "x.csv")
    assert main(["replay", str(log), "--at", "soon", "--export-csv", out]) == 1
    assert "not a time" in capsys.readouterr().err
    assert main(["replay", str(log), "--speed", "50", "--export-csv", out]) == 1
    assert "speed must be" in capsys.readouterr().err
