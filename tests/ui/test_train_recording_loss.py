"""``hapteleop train`` whose recorder is killed: it restarts on a second segment, and the
command exits non-zero with one line naming the segments."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from drone_link.flightlog import FlightLogReader, NotAFlightLogError, stream_messages

REPO_ROOT = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.gui, pytest.mark.integration]


def _writer_of(directory: Path, marker: str) -> tuple[int, Path] | None:
    """(pid, file) of a process started with ``marker`` in its environment that holds a flight
    log of ``directory`` open (the recorder), or None."""
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if marker.encode() not in Path(f"/proc/{pid}/environ").read_bytes():
                continue
            for fd in os.listdir(f"/proc/{pid}/fd"):
                target = Path(os.readlink(f"/proc/{pid}/fd/{fd}"))
                if target.parent == directory and target.suffix == ".mcap":
                    return int(pid), target
        except OSError:
            continue
    return None


def _has_messages(path: Path) -> bool:
    """Whether a chunk of the log being written has reached the file."""
    try:
        return any(True for _ in stream_messages(path))
    except NotAFlightLogError:  # not even the header yet
        return False


def _wait_for(find, timeout_s: float):
    deadline = time.monotonic() + timeout_s
    while (found := find()) is None:
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.1)
    return found


def test_train_exits_non_zero_when_its_recorder_was_killed(tmp_path: Path) -> None:
    logs = tmp_path / "logs"
    key, value = "HAPTELEOP_TEST_MARKER", uuid.uuid4().hex
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_CONFIG_HOME": str(tmp_path / "c")}
    env[key] = value
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "station.cli",
            "train",
            "--log-dir",
            str(logs),
            "--quit-after",
            "300",  # a bound only: the test stops it once the second segment is written
        ],
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    marker = f"{key}={value}"
    try:
        pid, first = _wait_for(lambda: _writer_of(logs, marker), timeout_s=240.0)  # load 30: > 90 s
        _wait_for(lambda: True if _has_messages(first) else None, timeout_s=60.0)  # recording
        os.kill(pid, signal.SIGKILL)
        second = first.with_name(f"{first.stem}-seg2.mcap")

        def second_open() -> bool | None:
            writer = _writer_of(logs, marker)
            return True if writer is not None and writer[1] == second else None

        _wait_for(second_open, timeout_s=60.0)
        _wait_for(lambda: True if _has_messages(second) else None, timeout_s=60.0)
        proc.send_signal(signal.SIGTERM)  # closes the window as the user would
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 1, err
    [line] = [x for x in err.splitlines() if "recording was lost" in x]
    assert str(first) in line and str(second) in line and "code -9" in line
    with FlightLogReader(second) as log:
        assert log.metadata()["session"]["segment"] == "2"
