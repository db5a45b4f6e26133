"""``hapteleop train`` end to end, offscreen: the simulated drone child, the haptic process with
the mock device and a scripted hand, the recorder and the window; no orphans afterwards."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import NotAFlightLogError, stream_messages
from drone_link.flightlog.reader import FlightLogReader
from drone_link.flightlog.schemas import decode_haptic_batch

REPO_ROOT = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.gui, pytest.mark.integration]


def _processes_with(marker: str) -> list[int]:
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            environ = Path(f"/proc/{pid}/environ").read_bytes()
        except OSError:
            continue
        if marker.encode() in environ:
            found.append(int(pid))
    return found


def _start(tmp_path: Path, *args: str) -> tuple[subprocess.Popen, str]:
    marker = f"HAPTELEOP_TEST_MARKER={uuid.uuid4().hex}"
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_CONFIG_HOME": str(tmp_path / "cfg")}
    env[marker.split("=")[0]] = marker.split("=")[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "station.cli", "train", "--log-dir", str(tmp_path / "logs"), *args],
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, marker


def _no_orphans(marker: str) -> bool:
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        if not _processes_with(marker):
            return True
        time.sleep(0.2)
    return False


def _demo_pushed(logs: Path) -> bool:
    """Whether the log being written in ``logs`` holds (in complete chunks) a forward command
    of the demo's hand and a rendered force of more than 0.1 N."""
    try:
        (log,) = logs.glob("*.mcap")
        forward = any(
            np.linalg.norm(e.message.v_des[:2]) > 0.08
            for e in stream_messages(log, "/station/command")
        )
        return forward and any(
            np.linalg.norm(s.force) > 0.1
            for e in stream_messages(log, "/haptic/state")
            for s in decode_haptic_batch(e.raw)
        )
    except (ValueError, NotAFlightLogError):  # no log yet, or not even its header
        return False


def test_train_demo_flies_records_and_leaves_no_orphans(tmp_path: Path) -> None:
    """Stopped with SIGTERM once the log shows the push, not at a fixed ``--quit-after 24``
    (its 300 s are only a bound)."""
    proc, marker = _start(tmp_path, "--demo", "--quit-after", "300")
    deadline = time.monotonic() + 300.0
    while not _demo_pushed(tmp_path / "logs"):
        assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
        time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert _no_orphans(marker)
    (log,) = (tmp_path / "logs").glob("*.mcap")
    with FlightLogReader(log) as reader:
        commands = [e.message for e in reader.iter_messages("/station/command")]
        states = [
            s for e in reader.iter_messages("/haptic/state") for s in decode_haptic_batch(e.raw)
        ]
        modes = {e.message.mode.value for e in reader.iter_messages("/drone/status")}
        truth = [e.message for e in reader.iter_messages("/drone/ground_truth")]
    assert {"landed", "armed", "taking_off", "flying"} <= modes
    forward = [np.linalg.norm(c.v_des[:2]) for c in commands]
    assert max(forward) > 0.08  # the scripted hand drove the drone through the mock device
    assert max(abs(s.position[0]) for s in states) > 0.01
    assert max(np.linalg.norm(s.force) for s in states) > 0.1  # force feedback rendered
    assert max(t.position[2] for t in truth) > 0.8  # it flew


def _recorded_status(logs: Path) -> bool:
    """Whether the flight log being written in ``logs`` holds a drone status yet (a complete
    chunk of it has reached the file)."""
    try:
        return any(
            True for log in logs.glob("*.mcap") for _ in stream_messages(log, "/drone/status")
        )
    except NotAFlightLogError:  # not even the header yet
        return False


def test_sigterm_stops_the_station_and_its_children(tmp_path: Path) -> None:
    proc, marker = _start(tmp_path)
    deadline = time.monotonic() + 240.0  # start-up took over 90 s at load 30
    while not _recorded_status(tmp_path / "logs"):  # the station is up and recording
        assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
        time.sleep(0.2)
    proc.send_signal(signal.SIGTERM)
    t_signal = time.monotonic()
    try:
        proc.communicate(timeout=90)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert proc.returncode == 0
    assert time.monotonic() - t_signal < 60.0
    assert _no_orphans(marker)
    (log,) = (tmp_path / "logs").glob("*.mcap")
    with FlightLogReader(log) as reader:  # closed properly: indexed and readable
        assert any(True for _ in reader.iter_messages("/drone/status"))
