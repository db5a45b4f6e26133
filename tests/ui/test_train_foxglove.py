"""``hapteleop train --foxglove PORT`` end to end, offscreen: an independent WebSocket client
(the ``websockets`` package) gets the drone's status from the station's live view, and a busy
port is one line on stderr and exit 1, no traceback."""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("foxglove", reason="needs the foxglove-sdk package (the 'foxglove' extra)")
ws_client = pytest.importorskip("websockets.sync.client", reason="needs the websockets package")
REPO_ROOT = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.gui, pytest.mark.integration]


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _train(tmp_path: Path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_CONFIG_HOME": str(tmp_path / "cfg")}
    return subprocess.Popen(
        [sys.executable, "-m", "station.cli", "train", "--no-record", *args],
        cwd=REPO_ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _drone_status(url: str, proc: subprocess.Popen) -> dict:
    """Connect once the server listens (the station starts it after the drone), subscribe to
    ``/drone/status`` and return its first message."""
    deadline = time.monotonic() + 120.0
    while True:
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert time.monotonic() < deadline, "the live view never answered"
        try:
            ws = ws_client.connect(url, subprotocols=["foxglove.sdk.v1"], open_timeout=2.0)
            break
        except OSError:
            time.sleep(0.5)
    with ws:
        channel = None
        while channel is None:
            message = json.loads(ws.recv(timeout=30.0))
            if message["op"] == "advertise":
                channel = next(
                    (c for c in message["channels"] if c["topic"] == "/drone/status"), None
                )
        assert channel["schemaName"] == "hapteleop.DroneStatus"
        subscribe = {"op": "subscribe", "subscriptions": [{"id": 1, "channelId": channel["id"]}]}
        ws.send(json.dumps(subscribe))
        while True:
            frame = ws.recv(timeout=30.0)
            if isinstance(frame, bytes) and frame[0] == 1:
                assert struct.unpack_from("<I", frame, 1)[0] == 1
                return json.loads(frame[13:])


def test_train_serves_the_drone_status_to_foxglove(tmp_path: Path) -> None:
    port = _free_tcp_port()
    proc = _train(tmp_path, "--foxglove", str(port), "--quit-after", "300")
    try:
        status = _drone_status(f"ws://127.0.0.1:{port}", proc)
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=90)
    assert status["mode"] == "landed" and "realtime_factor" in status
    assert proc.returncode == 0, err


def test_a_busy_foxglove_port_is_one_line(tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        proc = _train(tmp_path, "--foxglove", str(busy.getsockname()[1]))
        _, err = proc.communicate(timeout=180)
    assert proc.returncode == 1
    lines = err.strip().splitlines()
    assert lines[-1].startswith("hapteleop train: error: ") and "another port" in lines[-1], err
    assert "Traceback" not in err
