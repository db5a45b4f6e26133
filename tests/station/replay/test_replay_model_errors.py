"""Missing, foreign, truncated, empty and corrupt logs: one clear error, or a log line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, ChunkIndex, Message
from mcap.stream_reader import breakup_chunk

from drone_link.flightlog import FlightLogWriter, TruncatedLogError, WriterOptions
from station.cli import main
from station.replay.replay_chunks import ORDERED_TOPICS
from station.replay.replay_model import ReplayConfig, ReplayError, ReplayModel
from station.testdata.synthetic_log import LogRates, synthetic_flight, write_synthetic_log
from station.window.telemetry_model import Level

RATES = LogRates(imu_hz=100.0, haptic_hz=100.0, camera_hz=0.0)
Key = tuple[str, int]
"""A message by (topic, sequence)."""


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


def _damage_chunk(log: Path, dst: Path, position: int) -> tuple[Path, ChunkIndex, set[Key]]:
    """``log`` with one byte flipped inside the compressed records of its chunk ``position``
    (in time order): the copy, that chunk's index and its messages (topic, sequence)."""
    data = bytearray(log.read_bytes())
    with open(log, "rb") as f:
        summary = make_reader(f).get_summary()
        bad = sorted(summary.chunk_indexes, key=lambda c: c.message_start_time)[position]
        f.seek(bad.chunk_start_offset + 1 + 8)
        chunk = Chunk.read(ReadDataStream(f))
    keys = {
        (summary.channels[r.channel_id].topic, r.sequence)
        for r in breakup_chunk(chunk, validate_crc=True)
        if isinstance(r, Message)
    }
    records_at = bad.chunk_start_offset + bad.chunk_length - bad.compressed_size
    data[records_at + bad.compressed_size // 2] ^= 0xFF
    dst.write_bytes(bytes(data))
    return dst, bad, keys


def test_a_damaged_chunk_is_skipped_with_a_warning_and_the_rest_plays(
    log: Path, tmp_path: Path
) -> None:
    path, bad, lost = _damage_chunk(log, tmp_path / "damaged.mcap", 4)
    warned: list[str] = []
    with ReplayModel(path, ReplayConfig(window_s=10.0), warn=warned.append) as replay:
        replay.seek(4.0)  # the window holds the whole log
        replay.complete_window()
        warnings = [e.text for e in replay.telemetry.log if e.level is Level.WARNING]
        assert warnings == warned and len(warned) == 1
        t0, t1 = bad.message_start_time * 1e-9, bad.message_end_time * 1e-9
        assert f"skipped damaged chunk 5 at byte {bad.chunk_start_offset:,} " in warned[0]
        assert f"(t = {t0:.3f} – {t1:.3f} s, {len(lost):,} messages)" in warned[0]
        assert set(replay.skipped) == {4}
        got = replay.messages_between(-1.0, 4.0)
        replay.seek(0.0)
        replay.seek(4.0)  # read again: warned once
        assert len(warned) == 1
    sequence: dict[str, int] = {}
    want = []
    for item in synthetic_flight(4.0, np.random.default_rng(2), [], RATES):  # as `log` was
        n = sequence[item.TOPIC] = sequence.get(item.TOPIC, -1) + 1
        if item.TOPIC in ORDERED_TOPICS and (item.TOPIC, n) not in lost:
            want.append(item)
    assert got == want
    assert any(t == "/drone/estimate" for t, _ in lost)  # the chunk held plotted data


def test_cli_replay_prints_the_skipped_chunk_on_stderr(log: Path, tmp_path: Path, capsys) -> None:
    path, _, lost = _damage_chunk(log, tmp_path / "damaged.mcap", 4)
    csv = tmp_path / "window.csv"
    args = ["replay", str(path), "--at", "4", "--window", "4", "--export-csv", str(csv)]
    assert main([*args, "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.count("skipped damaged chunk 5") == 1
    assert f"{len(lost):,} messages" in err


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
