"""``hapteleop train --via mavlink --demo`` end to end, offscreen: the training station through
fc-sim and the MAVLink bridge (the session starts ``fc-sim`` and ``drone --fc``), flying the
demo hand until the window closes; the flight log says so and no child is left."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from drone_link.flightlog.reader import FlightLogReader

REPO_ROOT = Path(__file__).resolve().parents[2]
# ≈ 50 s; opt-in (-m slow) to keep the default run near 10 minutes. The default run covers the
# same path below the CLI: tests/station/processes/test_session_mavlink.py (a session via
# MAVLink flies) and test_fc_sim_mavproxy.py (the station flying through MAVProxy's routing).
pytestmark = [pytest.mark.gui, pytest.mark.integration, pytest.mark.slow]


def _children_of(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (the session's children are its direct ones)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
            found.append(int(entry))
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_train_via_mavlink_flies_the_demo_through_fc_sim_and_the_bridge(tmp_path: Path) -> None:
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_CONFIG_HOME": str(tmp_path / "cfg")}
    proc = subprocess.Popen(
        [
            sys.executable, "-m", "station.cli", "train", "--via", "mavlink", "--demo",
            "--quit-after", "45", "--log-dir", str(tmp_path / "logs"),
        ],
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    children: set[int] = set()
    deadline = time.monotonic() + 20.0
    while proc.poll() is None and time.monotonic() < deadline:
        children |= set(_children_of(proc.pid))
        time.sleep(0.2)
    _, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    assert children and not any(_alive(pid) for pid in children), "a child outlived train"
    (log,) = (tmp_path / "logs").glob("*.mcap")
    with FlightLogReader(log) as reader:
        session = reader.metadata()["session"]
        modes = {e.message.mode.value for e in reader.iter_messages("/drone/status")}
        backends = {e.message.backend for e in reader.iter_messages("/drone/vehicle_info")}
        truth = [e.message for e in reader.iter_messages("/drone/ground_truth")]
    assert session["via"] == "mavlink"
    assert backends == {"mavlink-attitude"}
    assert {"armed", "taking_off", "flying"} <= modes, modes
    assert max(t.position[2] for t in truth) > 0.5  # fc-sim's truth: it flew
