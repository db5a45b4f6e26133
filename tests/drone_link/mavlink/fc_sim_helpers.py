"""Helpers of the MAVLink tests: free UDP ports, ``hapteleop fc-sim`` as a real process, a
pymavlink client (``mavutil``, written by the ArduPilot/MAVLink project, not here)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil

from drone_link.link.endpoints import free_port_pair, free_udp_port

REPO_ROOT = Path(__file__).resolve().parents[3]


def child_env() -> dict[str, str]:
    """The environment of a child process running this checkout's code."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO_ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


@dataclass
class FcSimProcess:
    """A running fc-sim: its UDP port, its camera endpoint and, once it stopped, what it
    printed on stderr (its summary)."""

    port: int
    camera: str
    log: str = ""


@contextmanager
def running_fc_sim(*extra: str) -> Iterator[FcSimProcess]:
    """``hapteleop fc-sim`` on a free UDP port (``udpin``) and a free camera port,
    terminated on exit (then ``log`` holds its stderr)."""
    sim = FcSimProcess(free_udp_port(), f"tcp://127.0.0.1:{free_port_pair()}")
    cmd = [
        sys.executable, "-m", "station.cli", "fc-sim",
        "--mavlink", f"udpin:127.0.0.1:{sim.port}", "--camera-socket", sim.camera, *extra,
    ]  # fmt: skip
    process = subprocess.Popen(
        cmd, cwd=REPO_ROOT, env=child_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    try:
        yield sim
    finally:
        process.terminate()
        try:
            _, err = process.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            _, err = process.communicate()
        sim.log = err.decode()
        assert process.returncode in (0, -15), sim.log


def connect(port: int, timeout_s: float = 120.0) -> Any:
    """A mavutil client of the fc-sim on ``port`` once its first heartbeat arrived (the
    readiness check: fc-sim answers only after a peer spoke)."""
    client = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=255, dialect="common"
    )
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        client.mav.heartbeat_send(
            mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
        )
        if client.recv_match(type="HEARTBEAT", blocking=True, timeout=0.5) is not None:
            return client
    raise AssertionError(f"no heartbeat from fc-sim on port {port} in {timeout_s} s")


def wait_for(
    client: Any,
    kind: str | list[str],
    predicate: Callable[[Any], bool] = lambda _: True,
    timeout_s: float = 10.0,
) -> Any:
    """The first message of ``kind`` satisfying ``predicate`` within ``timeout_s`` (wall)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = client.recv_match(type=kind, blocking=True, timeout=0.2)
        if msg is not None and predicate(msg):
            return msg
    raise AssertionError(f"no {kind} as expected within {timeout_s} s")
