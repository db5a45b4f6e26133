"""The Foxglove live-view process against a fake drone (link PUB) and a fake haptic stream,
checked by an independent WebSocket client (the ``websockets`` package) speaking Foxglove's
protocol: the advertised channels carry the flight log's schemas (read back from a real MCAP
written by :class:`FlightLogWriter`), and the messages arrive with their content."""

from __future__ import annotations

import base64
import json
import socket
import struct
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import zmq
from mcap.reader import make_reader

from drone_link.flightlog import FlightLogWriter, schemas
from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.protocol import Sequencer, encode_image, encode_message
from drone_link.messages import (
    SMALL_MESSAGES,
    CameraInfo,
    ColorImage,
    Command,
    DepthImage,
    Estimate,
    HapticState,
)
from station.processes import foxglove_server
from station.processes.foxglove_server import FoxgloveConfig, FoxgloveError, FoxgloveProcess
from station.processes.haptic_ipc import TOPIC_BATCH, pack

pytest.importorskip("foxglove", reason="needs the foxglove-sdk package (the 'foxglove' extra)")
ws_client = pytest.importorskip("websockets.sync.client", reason="needs the websockets package")
pytestmark = pytest.mark.integration

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
DEPTH = (np.arange(12, dtype=np.uint16) * 100).reshape(3, 4)
ESTIMATE = Estimate(t=0.0, v=(0.25, -0.5, 0.125), roll=0.01)


class FakeSources:
    """A drone sending an estimate, the camera description and a depth frame, and a haptic
    process sending 5 states and a command, every 10 ms of wall time, until closed; the
    drone's clock is the wall clock minus ``wall0``."""

    def __init__(self, tmp_path: Path) -> None:
        self.endpoints = Endpoints("127.0.0.1", free_port_pair())
        self.state_url = f"ipc://{tmp_path}/state"
        self.wall0 = time.time()
        self._stop = threading.Event()
        self._context = zmq.Context()
        self._drone = self._context.socket(zmq.PUB)
        self._drone.bind(self.endpoints.telemetry_url)
        self._haptic = self._context.socket(zmq.PUB)
        self._haptic.bind(self.state_url)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        seq = Sequencer(3)
        while not self._stop.is_set():
            now = time.time()
            t = now - self.wall0
            for message in (Estimate(**{**ESTIMATE.to_dict(), "t": t}), CameraInfo(t=t)):
                self._drone.send_multipart(encode_message(message, seq.next(now)))
            self._drone.send_multipart(encode_image(DepthImage(t, DEPTH), seq.next(now)))
            states = [HapticState(t=now - 1e-3 * k, buttons=k).to_dict() for k in range(5)]
            command = Command(t=now, v_des=(0.2, 0.0, 0.0)).to_dict()
            body = {"states": states[::-1], "commands": [command], "cue": None}
            self._haptic.send_multipart(pack(TOPIC_BATCH, body))
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self._context.destroy(linger=0)


@pytest.fixture
def sources(tmp_path: Path) -> Iterator[FakeSources]:
    fake = FakeSources(tmp_path)
    yield fake
    fake.close()


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _log_schemas(tmp_path: Path) -> dict[str, tuple[str, str, str]]:
    """Topic → (schema name, encoding, schema text) of a real flight log with every topic."""
    path = tmp_path / "reference.mcap"
    with FlightLogWriter(path) as writer:
        for cls in SMALL_MESSAGES:
            if cls is not HapticState:
                writer.write(cls(t=1.0))
        writer.write_haptic_batch([HapticState(t=5.0).to_dict()], [1.0])
        writer.write_depth(DepthImage(1.0, DEPTH))
        writer.write_color(ColorImage(1.0, np.zeros((3, 4, 3), np.uint8)))
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {
        channel.topic: (
            summary.schemas[channel.schema_id].name,
            summary.schemas[channel.schema_id].encoding,
            summary.schemas[channel.schema_id].data.decode(),
        )
        for channel in summary.channels.values()
    }


def _advertised(ws, topics: set[str]) -> dict[str, dict]:
    """The channels the server advertises, once every one of ``topics`` is there."""
    channels: dict[str, dict] = {}
    deadline = time.monotonic() + 30.0
    while not topics <= channels.keys():
        message = json.loads(ws.recv(timeout=max(0.1, deadline - time.monotonic())))
        if message["op"] == "advertise":
            channels.update({c["topic"]: c for c in message["channels"]})
    return channels


def _collect(ws, by_sub: dict[int, str], wanted: set[str]) -> dict[str, tuple[int, dict]]:
    """The first message (log time [ns], decoded JSON) of each topic of ``wanted``."""
    got: dict[str, tuple[int, dict]] = {}
    deadline = time.monotonic() + 30.0
    while not wanted <= got.keys():
        frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(frame, bytes) and frame[0] == 1:  # opcode 1: message data
            sub, log_time = struct.unpack_from("<IQ", frame, 1)
            got.setdefault(by_sub[sub], (log_time, json.loads(frame[13:])))
    return got


def test_channels_carry_the_logs_schemas_and_messages_arrive(
    tmp_path: Path, sources: FakeSources
) -> None:
    reference = _log_schemas(tmp_path)
    config = FoxgloveConfig(
        port=_free_tcp_port(), link=sources.endpoints, haptic_state_url=sources.state_url
    )
    proc = FoxgloveProcess(config).start()
    try:
        url = f"ws://127.0.0.1:{proc.port}"
        with ws_client.connect(url, subprotocols=SUBPROTOCOLS) as ws:
            assert json.loads(ws.recv(timeout=10.0))["op"] == "serverInfo"
            channels = _advertised(ws, set(reference))
            for topic, (name, encoding, text) in reference.items():
                channel = channels[topic]
                assert (channel["schemaName"], channel["schemaEncoding"]) == (name, encoding)
                assert json.loads(channel["schema"]) == json.loads(text), topic
                assert channel["encoding"] == "json"
            by_sub = dict(enumerate(channels))
            subscriptions = [{"id": i, "channelId": channels[t]["id"]} for i, t in by_sub.items()]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            wanted = {
                Estimate.TOPIC, CameraInfo.TOPIC, "/camera/calibration", DepthImage.TOPIC,
                HapticState.TOPIC, Command.TOPIC,
            }  # fmt: skip
            got = _collect(ws, by_sub, wanted)
    finally:
        proc.stop()
    log_ns, estimate = got[Estimate.TOPIC]
    assert log_ns == round(estimate["t"] * 1e9)
    assert {k: v for k, v in estimate.items() if k != "t"} == {
        k: v for k, v in ESTIMATE.to_dict().items() if k != "t"
    }
    assert got["/camera/calibration"][1]["frame_id"] == "C"
    depth = got[DepthImage.TOPIC][1]
    assert (depth["width"], depth["height"], depth["encoding"]) == (4, 3, "16UC1")
    pixels = np.frombuffer(base64.b64decode(depth["data"]), "<u2")
    np.testing.assert_array_equal(pixels.reshape(3, 4), DEPTH)
    batch_ns, batch = got[HapticState.TOPIC]
    states = schemas.decode_haptic_batch(batch)
    # one batch per poll: the deliveries of that poll in order, oldest state first
    assert states and [s.buttons for s in states] == [4, 3, 2, 1, 0] * (len(states) // 5)
    # station messages on the drone's time axis (wall − wall0 here), not the wall clock
    station_t = batch["t_station"][0] - sources.wall0
    assert batch_ns == round(batch["t"][0] * 1e9)
    assert abs(batch["t"][0] - station_t) < 1.0
    assert got[Command.TOPIC][1]["v_des"] == [0.2, 0.0, 0.0]


def test_a_busy_port_is_one_clear_error() -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(FoxgloveError, match=rf"127\.0\.0\.1:{port}.*another port"):
            FoxgloveProcess(FoxgloveConfig(port=port)).start()


def test_a_missing_package_is_one_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(foxglove_server.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(FoxgloveError, match=r"foxglove-sdk.*hapteleop\[foxglove\]"):
        FoxgloveProcess(FoxgloveConfig(port=0)).start()


def test_a_bad_port_is_refused() -> None:
    with pytest.raises(FoxgloveError, match="0–65535"):
        FoxgloveConfig(port=70000)


class _Channel:
    """Records what :class:`LivePublisher` logs (the foxglove channel's ``log``)."""

    def __init__(self) -> None:
        self.logged: list[tuple[int, bytes]] = []

    def log(self, data: bytes, *, log_time: int) -> None:
        self.logged.append((log_time, data))


def test_station_times_follow_the_drone_clock_and_a_reset_starts_a_new_one() -> None:
    from drone_link.flightlog import ImagePolicy
    from station.link_client import Received
    from station.processes.foxglove_server import LivePublisher, log_channels

    channels = {topic: _Channel() for topic in log_channels(ImagePolicy())}
    publisher = LivePublisher(channels, ImagePolicy(), drone=True)
    publisher.subscribed = frozenset(channels)
    wall = 1.7e9
    publisher.add_station([Command(t=wall)])  # before the drone's first message: not sent
    assert channels[Command.TOPIC].logged == []

    def heard(t_drone: float, t_recv: float) -> None:
        message = Estimate(t=t_drone)
        publisher.add_received([Received(message.TOPIC, message, 0, t_recv, t_recv)])

    heard(50.0, wall + 1.0)
    heard(51.0, wall + 2.0)
    publisher.add_station([Command(t=wall + 1.5)])
    assert channels[Command.TOPIC].logged[-1][0] == round(50.5e9)
    heard(0.5, wall + 3.0)  # a training reset: the drone's time starts again
    publisher.add_station([Command(t=wall + 3.0)])
    assert channels[Command.TOPIC].logged[-1][0] == round(0.5e9)
    assert [t for t, _ in channels[Estimate.TOPIC].logged] == [50_000_000_000, 51_000_000_000,
                                                                500_000_000]  # fmt: skip
