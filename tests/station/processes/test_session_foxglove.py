"""``train --foxglove``: the training session's live view, checked by an independent
WebSocket client (the ``websockets`` package): the simulated drone's ground truth and the
haptic states arrive in Foxglove, on the drone's time axis, and the server goes with the
session."""

from __future__ import annotations

import json
import socket
import struct
import time

import pytest

from drone_link.flightlog.schemas import decode_haptic_batch
from drone_link.messages import GroundTruth, HapticState
from station.processes.foxglove_server import FoxgloveConfig, FoxgloveError
from station.processes.session import SessionConfig, StationSession

pytest.importorskip("foxglove", reason="needs the foxglove-sdk package (the 'foxglove' extra)")
ws_client = pytest.importorskip("websockets.sync.client", reason="needs the websockets package")
pytestmark = pytest.mark.integration
TOPICS = (GroundTruth.TOPIC, HapticState.TOPIC)


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _first_messages(url: str) -> dict[str, dict]:
    """Subscribe to :data:`TOPICS` and return the first message of each."""
    got: dict[str, dict] = {}
    with ws_client.connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:
        channels: dict[str, int] = {}
        deadline = time.monotonic() + 60.0
        while not set(TOPICS) <= channels.keys():
            message = json.loads(ws.recv(timeout=max(0.1, deadline - time.monotonic())))
            if message["op"] == "advertise":
                channels.update({c["topic"]: c["id"] for c in message["channels"]})
        subscriptions = [{"id": i, "channelId": channels[t]} for i, t in enumerate(TOPICS)]
        ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
        while not set(TOPICS) <= got.keys():
            frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            if isinstance(frame, bytes) and frame[0] == 1:
                sub = struct.unpack_from("<I", frame, 1)[0]
                got.setdefault(TOPICS[sub], json.loads(frame[13:]))
    return got


def test_train_serves_the_live_topics_to_foxglove() -> None:
    port = _free_tcp_port()
    config = SessionConfig(
        training=True,
        drone_args=("--velocity-source", "oracle", "--start=-2.0,1.0,0"),
        foxglove=FoxgloveConfig(port=port),
    )
    with StationSession(config) as session:
        assert "foxglove" in session.pids
        got = _first_messages(f"ws://127.0.0.1:{port}")
    truth = got[GroundTruth.TOPIC]
    assert truth["position"][:2] == pytest.approx([-2.0, 1.0], abs=0.05)
    states = decode_haptic_batch(got[HapticState.TOPIC])
    assert states and all(0.0 <= s.t < 600.0 for s in states)  # drone time, not Unix time
    with socket.socket() as s:  # the server went with the session (TIME_WAIT allowed)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))


def test_a_busy_port_stops_the_session_with_one_line() -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        config = SessionConfig(
            training=True,
            drone_args=("--velocity-source", "oracle"),
            foxglove=FoxgloveConfig(port=busy.getsockname()[1]),
        )
        session = StationSession(config)
        with pytest.raises(FoxgloveError, match="another port"):
            session.start()
        assert session.pids == {}
