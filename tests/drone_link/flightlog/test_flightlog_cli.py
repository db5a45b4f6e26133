"""``hapteleop log-info`` and ``hapteleop recover`` through the CLI entry point."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from drone_link.flightlog import FlightLogReader, has_index, log_info, stream_messages
from station.cli import main


@pytest.fixture
def logs(tmp_path, rng, make_flight, write_log):
    items = make_flight(rng, 2.0)
    path = write_log(tmp_path / "flight.mcap", items, metadata={"gains": '{"K_v": 7.5}'})
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    return path, cut, items


def test_log_info_lists_topics_counts_and_metadata(logs, capsys) -> None:
    path, _, items = logs
    assert main(["log-info", str(path)]) == 0
    out = capsys.readouterr().out
    assert ", indexed, zstd, 2 chunks," in out  # one chunk per second of log time
    imu = sum(m.TOPIC == "/drone/imu" for m in items)
    line = next(s for s in out.splitlines() if s.strip().startswith("/drone/imu"))
    assert f"{imu:,}" in line and "hapteleop.Imu" in line and "1000." in line
    assert "K_v" in out and f"{len(items):,} messages" in out
    assert main(["log-info", "--json", str(path)]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["message_count"] == len(items) and doc["indexed"] is True
    assert doc["metadata"]["session"]["gains"] == '{"K_v": 7.5}'
    assert abs(doc["duration_s"] - max(m.t for m in items)) < 1e-9


def test_log_info_on_truncated_file_points_to_recover(logs, capsys) -> None:
    _, cut, _ = logs
    assert main(["log-info", str(cut)]) == 0
    out = capsys.readouterr().out
    assert "TRUNCATED" in out and f"hapteleop recover {cut}" in out
    info = log_info(cut)
    assert not info.indexed and info.chunk_count == 1  # of the two 1 s chunks
    assert f"{info.chunk_count} complete chunks" in out
    assert info.message_count == sum(1 for _ in stream_messages(cut)) > 0


def test_recover_writes_an_indexed_file_and_reports(logs, capsys) -> None:
    path, cut, _ = logs
    assert main(["recover", str(cut)]) == 0
    captured = capsys.readouterr()
    out_path = cut.with_name("cut.recovered.mcap")
    assert "recovered" in captured.out and str(out_path) in captured.out
    assert "100 %" in captured.err
    with open(out_path, "rb") as f:
        assert has_index(f)
    with FlightLogReader(out_path) as r:
        assert sum(1 for _ in r.iter_messages()) > 0
    assert main(["recover", str(cut)]) == 1  # the output exists now
    assert "--force" in capsys.readouterr().err
    assert main(["recover", str(cut), "--force"]) == 0
    assert main(["recover", str(path)]) == 0
    assert "nothing to recover" in capsys.readouterr().out
    assert not path.with_name("flight.recovered.mcap").exists()


def test_user_errors_are_one_line(tmp_path, capsys) -> None:
    text = tmp_path / "notes.txt"
    text.write_text("not a flight log\n")
    for argv in (["log-info", str(tmp_path / "missing.mcap")], ["recover", str(text)]):
        assert main(argv) == 1
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"hapteleop {argv[0]}: error:") and "\n" not in err
    assert not (tmp_path / "notes.recovered.mcap").exists()


def test_help_runs_in_a_fresh_interpreter() -> None:
    for cmd in ("log-info", "recover"):
        res = subprocess.run(
            [sys.executable, "-m", "station.cli", cmd, "--help"],
            capture_output=True,
            text=True,
            check=False,
        )
        assert res.returncode == 0 and "usage: hapteleop " + cmd in res.stdout
