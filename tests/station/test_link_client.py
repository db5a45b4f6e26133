"""Station-side link client against a scripted drone (raw sockets) and the real server:
newest-only frames, a bounded drain buffer, loss and drop counts, link-lost timing, and a
command stream that stops when its producer does."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import numpy as np
import pytest
import zmq

from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.protocol import (
    STATION_TO_DRONE,
    Header,
    Sequencer,
    decode,
    encode_image,
    encode_message,
)
from drone_link.link.server import LinkServer, ServerConfig
from drone_link.messages import (
    Command,
    DepthImage,
    Estimate,
    FlightMode,
    GroundTruth,
    Imu,
    ModeRequestKind,
)
from station import link_client
from station.link_client import ClientConfig, LinkClient, LinkClientError

pytestmark = pytest.mark.integration


def wait_until(predicate, timeout_s: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not predicate():
        time.sleep(0.005)
    return predicate()


def _latest_t(client: LinkClient, topic: str) -> float | None:
    item = client.latest(topic)
    return None if item is None else item.message.t


def _latest_seq(client: LinkClient, topic: str) -> int | None:
    item = client.latest(topic)
    return None if item is None else item.seq


class FakeDrone:
    """The drone's two sockets, driven by the test: PUB on PORT+1, PULL on PORT."""

    def __init__(self) -> None:
        self.endpoints = Endpoints(port=free_port_pair())
        self.context = zmq.Context()
        self.pub = self.context.socket(zmq.PUB)
        self.pull = self.context.socket(zmq.PULL)
        for sock in (self.pub, self.pull):
            sock.linger = 0
        self.pub.bind(self.endpoints.telemetry_url)
        self.pull.bind(self.endpoints.command_url)
        self.sequencer = Sequencer(sender=1234)

    def publish(self, message, seq: int | None = None) -> None:
        header = self.sequencer.next(time.time())
        if seq is not None:
            header = Header(seq=seq, stamp=header.stamp, sender=header.sender)
        if isinstance(message, DepthImage):
            self.pub.send_multipart(encode_image(message, header))
        else:
            self.pub.send_multipart(encode_message(message, header))

    def until_connected(self, client: LinkClient) -> None:
        """Publish until the subscription has propagated, then drain what came through."""
        assert wait_until(lambda: self.publish(Imu(t=-1.0)) or client.latest(Imu.TOPIC))
        self.publish(Imu(t=-2.0))  # one socket keeps order: the probes came before this one
        assert wait_until(lambda: _latest_t(client, Imu.TOPIC) == -2.0)
        client.drain()

    def received(self, duration_s: float) -> list:
        """Everything the station sent in the next ``duration_s``, decoded."""
        out = []
        deadline = time.monotonic() + duration_s
        while (left := deadline - time.monotonic()) > 0:
            if self.pull.poll(max(1, int(left * 1e3))):
                out.append(decode(self.pull.recv_multipart(), STATION_TO_DRONE))
        return out

    def close(self) -> None:
        self.context.destroy(linger=0)


@pytest.fixture
def drone() -> Iterator[FakeDrone]:
    fake = FakeDrone()
    yield fake
    fake.close()


def test_drain_returns_every_small_message_in_order_and_frames_stay_newest_only(drone) -> None:
    with LinkClient(drone.endpoints, config=ClientConfig(send_commands=False)) as client:
        drone.until_connected(client)
        for i in range(200):
            drone.publish(Estimate(t=float(i), v=(i, 0.0, 0.0)))
            if i % 50 == 0:
                drone.publish(DepthImage(t=float(i), depth_mm=np.full((4, 6), i, np.uint16)))
        assert wait_until(lambda: _latest_t(client, Estimate.TOPIC) == 199.0)
        items = client.drain()
        assert [r.message.t for r in items] == [float(i) for i in range(200)]
        assert all(r.topic == Estimate.TOPIC for r in items)
        assert client.drain() == []
        assert client.drain_frames() == []  # default: frames newest-only
        frame = client.latest(DepthImage.TOPIC)
        assert frame.message.t == 150.0 and int(frame.message.depth_mm[0, 0]) == 150
        assert all(r.t_recv >= r.stamp - 1e-3 for r in items)
        stats = client.stats()
        assert stats.lost == 0 and stats.dropped == 0 and not stats.link_lost


def test_ring_buffer_is_bounded_and_counts_overflow(drone) -> None:
    config = ClientConfig(send_commands=False, history=50)
    with LinkClient(drone.endpoints, config=config) as client:
        drone.until_connected(client)
        for i in range(120):
            drone.publish(Estimate(t=float(i)))
        assert wait_until(lambda: _latest_t(client, Estimate.TOPIC) == 119.0)
        items = client.drain()
        assert [r.message.t for r in items] == [float(i) for i in range(70, 120)]
        assert client.stats().overflowed == 70


def test_frame_history_keeps_every_frame_up_to_its_bound(drone) -> None:
    config = ClientConfig(send_commands=False, frame_history=3)
    with LinkClient(drone.endpoints, config=config) as client:
        drone.until_connected(client)
        for i in range(5):
            drone.publish(DepthImage(t=float(i), depth_mm=np.full((2, 3), i, np.uint16)))
        assert wait_until(lambda: _latest_t(client, DepthImage.TOPIC) == 4.0)
        frames = client.drain_frames()
        assert [f.message.t for f in frames] == [2.0, 3.0, 4.0]
        assert [int(f.message.depth_mm[0, 0]) for f in frames] == [2, 3, 4]
        assert client.drain_frames() == [] and client.stats().overflowed == 2
        assert all(r.topic == Imu.TOPIC for r in client.drain())


def test_sequence_gaps_count_as_lost_and_garbage_as_dropped(drone) -> None:
    with LinkClient(drone.endpoints, config=ClientConfig(send_commands=False)) as client:
        drone.until_connected(client)
        base = client.latest(Imu.TOPIC).seq + 1000
        for seq in (base, base + 1, base + 4, base + 5):
            drone.publish(Estimate(t=float(seq)), seq=seq)
        drone.pub.send_multipart([b"/drone/estimate", b"\xc1\xc1"])
        drone.pub.send_multipart([b"/drone/unknown", b"{}"])
        assert wait_until(lambda: _latest_seq(client, Estimate.TOPIC) == base + 5)
        assert wait_until(lambda: client.stats().dropped == 2)
        assert client.stats().lost == 999 + 2


def test_link_lost_exactly_after_half_a_second_of_silence(drone) -> None:
    now = [100.0]
    config = ClientConfig(send_commands=False)
    with LinkClient(drone.endpoints, config=config, clock=lambda: now[0]) as client:
        assert client.link_lost  # nothing received yet
        drone.until_connected(client)
        assert not client.link_lost
        now[0] = 100.49
        assert not client.link_lost and not client.stats().link_lost
        now[0] = 100.51
        assert client.link_lost and client.stats().link_lost
        assert client.stats().age_s == pytest.approx(0.51)


def test_commands_stream_at_a_fixed_rate_and_stop_with_their_producer(drone) -> None:
    config = ClientConfig(command_rate_hz=100.0, command_timeout_s=0.2)
    with LinkClient(drone.endpoints, config=config) as client:
        client.request_mode(ModeRequestKind.TAKE_OFF)
        stop = threading.Event()

        def produce() -> None:
            while not stop.is_set():
                client.set_command(Command(t=time.time(), v_des=(0.3, 0.0, 0.0)))
                time.sleep(0.02)

        producer = threading.Thread(target=produce)
        producer.start()
        time.sleep(0.5)
        stop.set()
        producer.join()
        got = drone.received(0.4)
        later = drone.received(0.3)
    assert later and {e.topic for e in later} == {"/station/heartbeat"}  # commands stopped
    topics = [e.topic for e in got]
    assert topics.count("/station/mode") == 1
    assert got[[e.topic for e in got].index("/station/mode")].message.request == "take_off"
    assert "/station/heartbeat" in topics
    commands = [e for e in got if e.topic == Command.TOPIC]
    seqs = [e.header.seq for e in got]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert len({e.header.sender for e in got}) == 1
    stamps = np.array([e.header.stamp for e in commands])
    assert 0.008 < np.median(np.diff(stamps)) < 0.013  # 100 Hz (median: robust to hiccups)
    span = stamps[-1] - stamps[0]
    assert span >= 0.5  # streamed for the producer's life plus up to 0.2 s, not beyond
    assert span <= 0.5 + 0.2 + 0.15


def test_listen_only_client_cannot_request_modes(drone) -> None:
    client = LinkClient(drone.endpoints, config=ClientConfig(send_commands=False))
    with pytest.raises(LinkClientError):
        client.request_mode(ModeRequestKind.ARM)


def test_only_small_telemetry_topics_can_be_taken_as_received() -> None:
    assert ClientConfig(raw_topics=frozenset({Estimate.TOPIC})).raw_topics == {Estimate.TOPIC}
    for topic in ("/camera/depth", "/station/command", "/drone/nothing"):
        with pytest.raises(LinkClientError, match="raw_topics"):
            ClientConfig(raw_topics=frozenset({topic}))


def test_two_clients_fly_and_record_the_real_server_at_once(link_vehicle_stub) -> None:
    stub = link_vehicle_stub
    vehicle = stub.StubVehicle(frame_shape=(48, 64))
    # The default send queue (1000 messages per subscriber, ≈ 1.7 s of the simulator's
    # traffic) can overflow when a loaded host stalls a client for longer; what is tested
    # here is two clients at once, so the queue holds more.
    config = ServerConfig(telemetry_hwm=10_000)
    server = LinkServer(vehicle, Endpoints(port=free_port_pair()), config=config)
    stop = threading.Event()
    thread = threading.Thread(target=server.run, args=(stop,), daemon=True)
    thread.start()
    try:
        recorder = LinkClient(server.endpoints, config=ClientConfig(send_commands=False))
        with LinkClient(server.endpoints) as pilot, recorder:
            assert wait_until(lambda: not pilot.link_lost and not recorder.link_lost)
            pilot.request_mode(ModeRequestKind.ARM)
            pilot.request_mode(ModeRequestKind.TAKE_OFF)
            assert wait_until(lambda: vehicle.mode is FlightMode.FLYING)
            deadline = time.monotonic() + 1.5
            while time.monotonic() < deadline:
                pilot.set_command(Command(t=time.time(), v_des=(0.5, 0.0, 0.0)))
                time.sleep(0.02)
            truth = pilot.latest(GroundTruth.TOPIC).message
            stats, rec_stats = pilot.stats(), recorder.stats()
            recorded = recorder.drain()
    finally:
        stop.set()
        thread.join(5.0)
        server.close()
    assert truth.v[0] == pytest.approx(0.5, abs=0.01)  # 1.5 s ≫ τ = 0.25 s
    assert stats.drone is not None and stats.drone.watchdog == "fly"
    assert stats.lost == 0 and rec_stats.lost == 0
    assert stats.rates_hz[Estimate.TOPIC] > 50 and rec_stats.rates_hz[Estimate.TOPIC] > 50
    assert {r.topic for r in recorded} >= {Estimate.TOPIC, GroundTruth.TOPIC, "/drone/heartbeat"}
    times = [r.message.t for r in recorded if r.topic == Estimate.TOPIC]
    assert times == sorted(times) and np.allclose(np.diff(times), 0.01)
    assert recorder.latest(DepthImage.TOPIC).message.depth_mm.shape == (48, 64)


def test_a_telemetry_backlog_does_not_delay_the_command_stream(drone, monkeypatch) -> None:
    """Decoding a backlog (here 5 ms per message, as LZ4 depth frames on a starved station)
    must not hold up the commands and heartbeats: a station that stops sending for 200 ms
    makes the drone hover, for 2 s land. Before: up to 1000 messages were
    decoded per wake-up, ≥ 1 s without a command."""
    real_decode = link_client.decode

    def slow_decode(*args):
        time.sleep(0.005)
        return real_decode(*args)

    with LinkClient(drone.endpoints) as client:
        drone.until_connected(client)
        client.set_command(Command(t=0.0))
        assert drone.received(0.1)
        monkeypatch.setattr(link_client, "decode", slow_decode)
        for i in range(400):
            drone.publish(Estimate(t=float(i)))
        arrivals = [time.monotonic()]
        deadline = arrivals[0] + 1.0
        while time.monotonic() < deadline:
            client.set_command(Command(t=0.0))
            if drone.pull.poll(10):
                drone.pull.recv_multipart()
                arrivals.append(time.monotonic())
        decoded = client.stats().received
    gaps = np.diff([*arrivals, deadline])
    assert decoded > 100  # the backlog was being decoded meanwhile
    assert gaps.max() < 0.1, f"{gaps.max():.3f} s without a command"


def test_arrival_flags_are_set_after_the_message_is_the_latest(drone) -> None:
    """The haptic process's compiled cycles poll a flag the I/O thread sets on each estimate;
    it is set only once :meth:`latest` holds the message, and only for its topic."""
    flags = np.zeros(2)
    with LinkClient(drone.endpoints, config=ClientConfig(send_commands=False)) as client:
        client.flag_arrivals(Estimate.TOPIC, flags, 1)
        drone.until_connected(client)
        assert flags[1] == 0.0  # Imu probes only
        for i in range(3):
            flags[1] = 0.0
            drone.publish(Estimate(t=float(i)))
            assert wait_until(lambda: flags[1] == 1.0)
            assert _latest_t(client, Estimate.TOPIC) == float(i)
        assert flags[0] == 0.0
