"""No orphans: a station process that is terminated or killed takes its children with it."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drone_link.flightlog import FlightLogReader, NotAFlightLogError, stream_messages

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc"),
]
REPO_ROOT = Path(__file__).resolve().parents[3]
STATION = """
import json, sys, time
from pathlib import Path
from station.processes.session import SessionConfig, StationSession

if __name__ == "__main__":
    session = StationSession(SessionConfig(training=True, record=Path(sys.argv[1]))).start()
    pids = list(session.pids.values())
    print(json.dumps(pids), flush=True)
    while True:
        time.sleep(1.0)
"""


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


def _station(tmp_path: Path) -> tuple[subprocess.Popen[str], list[int], Path]:
    script = tmp_path / "station_main.py"
    script.write_text(STATION)
    log = tmp_path / "flight.mcap"
    proc = subprocess.Popen(
        [sys.executable, str(script), str(log)], cwd=REPO_ROOT, stdout=subprocess.PIPE, text=True
    )
    line = proc.stdout.readline()
    assert line, f"the station did not start (exit code {proc.wait(10)})"
    pids = json.loads(line)
    assert len(pids) == 3
    return proc, pids, log


def _recorded_estimate(log: Path) -> bool:
    """Whether a complete chunk of the log being written holds a drone estimate."""
    try:
        return any(True for _ in stream_messages(log, "/drone/estimate"))
    except (FileNotFoundError, NotAFlightLogError):  # not created yet, or no header yet
        return False


def _wait_gone(pids: list[int], timeout_s: float) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_children_die_with_the_station(tmp_path: Path, sig: signal.Signals) -> None:
    proc, pids, log = _station(tmp_path)
    try:
        assert all(_alive(p) for p in pids)
        deadline = time.monotonic() + 120.0
        while not _recorded_estimate(log):  # something to record (not a fixed 1.5 s)
            assert time.monotonic() < deadline, "no estimate recorded in 120 s"
            time.sleep(0.1)
        proc.send_signal(sig)
        proc.wait(60)  # the orderly stop took over 20 s at load 20 (recorder, haptic, drone)
        survivors = _wait_gone(pids, 30.0)
    finally:
        for pid in pids:
            if _alive(pid):
                subprocess.run(["kill", "-9", str(pid)], check=False)
        proc.kill()
    assert survivors == []
    if sig == signal.SIGTERM:  # the station stopped its children in order
        assert proc.returncode == 128 + signal.SIGTERM
    # killed: the kernel sent SIGTERM to the children (parent death), so the log is complete too
    with FlightLogReader(log) as reader:
        assert any(e.topic == "/drone/estimate" for e in reader.iter_messages())
