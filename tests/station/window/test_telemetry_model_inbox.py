"""The thread-safe inbox between producer threads and the GUI thread."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import pytest

from drone_link.link.control import DroneHeartbeat
from drone_link.messages import (
    ColorImage,
    DepthImage,
    DroneStatus,
    Estimate,
    FlightMode,
    HapticState,
)
from station.window.telemetry_inbox import LinkPoller, TelemetryInbox
from station.window.telemetry_model import Level, TelemetryModel


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_many_threads_lose_nothing_and_keep_per_thread_order() -> None:
    inbox = TelemetryInbox(capacity=100_000)
    n, producers = 3000, 4
    taken: list = []
    done = threading.Event()

    def produce(k: int) -> None:
        for i in range(n):
            inbox.post(Estimate(t=float(i), v=(float(k), 0.0, 0.0)))

    def consume() -> None:
        while not done.is_set():
            taken.extend(inbox.take().messages)
        taken.extend(inbox.take().messages)

    threads = [threading.Thread(target=produce, args=(k,)) for k in range(producers)]
    consumer = threading.Thread(target=consume)
    consumer.start()
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    done.set()
    consumer.join()
    assert len(taken) == n * producers
    for k in range(producers):
        times = [m.t for _, m in taken if m.v[0] == k]
        assert times == [float(i) for i in range(n)]


def test_every_status_reaches_the_model_in_order_however_slow_the_refresh() -> None:
    # the training score starts at the first status out of landed (as the log's score does)
    inbox = TelemetryInbox(clock=Clock())
    modes = [FlightMode.LANDED, FlightMode.ARMED, FlightMode.TAKING_OFF, FlightMode.FLYING]
    for i, mode in enumerate(modes):
        inbox.post(DroneStatus(t=0.1 * i, mode=mode))
    statuses = [m for _, m in inbox.take().messages if isinstance(m, DroneStatus)]
    assert [m.mode for m in statuses] == modes


def test_latest_only_topics_and_frames_keep_the_newest() -> None:
    clock = Clock()
    inbox = TelemetryInbox(clock=clock)
    for i in range(50):
        clock.now = i * 0.001
        inbox.post(HapticState(t=i * 0.001, position=(i * 1e-3, 0.0, 0.0)))
        inbox.post(DroneStatus(t=float(i), mode=FlightMode.FLYING, collisions=i))
        inbox.post_frame(DepthImage(t=float(i), depth_mm=np.full((2, 2), i, np.uint16)))
    inbox.post_frame(ColorImage(t=7.0, rgb=np.zeros((2, 2, 3), np.uint8)))
    batch = inbox.take()
    kinds = sorted({type(m).__name__ for _, m in batch.messages})
    assert kinds == ["DroneStatus", "HapticState"]
    assert sum(isinstance(m, HapticState) for _, m in batch.messages) == 1
    haptic = next(m for _, m in batch.messages if isinstance(m, HapticState))
    assert haptic.position[0] == 0.049
    assert batch.depth is not None and batch.depth[1].t == 49.0
    assert batch.depth[0] == 0.049  # stamped on arrival
    assert batch.color is not None and batch.color[1].t == 7.0
    empty = inbox.take()
    assert empty.messages == [] and empty.depth is None and empty.color is None


def test_overflow_is_counted_and_reported() -> None:
    inbox = TelemetryInbox(capacity=10)
    for i in range(25):
        inbox.post(Estimate(t=float(i)))
    batch = inbox.take()
    assert batch.overflowed == 15
    assert [m.t for _, m in batch.messages] == [float(i) for i in range(15, 25)]
    model = TelemetryModel()
    batch.apply(model)
    assert model.log[-1].level is Level.WARNING
    assert "15 messages skipped" in model.log[-1].text
    np.testing.assert_array_equal(model.v_est.view()[0], np.arange(15.0, 25.0))


def test_batch_applies_frames_link_flag_and_errors() -> None:
    clock = Clock()
    inbox = TelemetryInbox(clock=clock)
    model = TelemetryModel()
    clock.now = 3.0
    inbox.post(Estimate(t=1.0))
    inbox.post_frame(DepthImage(t=0.99, depth_mm=np.ones((2, 2), np.uint16)))
    inbox.post_force_enabled(True)
    inbox.post_error("device unplugged")

    class Stats:
        link_lost = True
        age_s = 0.7
        latency_p50_s = latency_p99_s = 0.001
        rates_hz: dict[str, float] = {}  # noqa: RUF012

    inbox.post_link(Stats())
    inbox.take().apply(model)
    assert model.depth is not None and model.depth_rx_s == 3.0
    assert model.force_enabled
    assert model.link is not None and model.link.link_lost
    assert (model.log[-1].level, model.log[-1].text, model.log[-1].t_s) == (
        Level.ERROR,
        "device unplugged",
        3.0,
    )


def test_the_depth_rate_counts_frames_replaced_before_display() -> None:
    clock = Clock()
    inbox = TelemetryInbox(clock=clock)
    model = TelemetryModel()
    for tick in range(30):  # 30 display ticks of 1/15 s, 30 Hz frames: two frames per tick
        for k in range(2):
            t = (2 * tick + k) / 30.0
            inbox.post_frame(DepthImage(t=t, depth_mm=np.zeros((2, 2), np.uint16)))
        inbox.take().apply(model)
    assert model.rates_hz()[DepthImage.TOPIC] == pytest.approx(30.0, abs=0.6)
    assert model.depth is not None and model.depth.t == pytest.approx(59 / 30.0)


@dataclass(frozen=True)
class FakeReceived:
    message: object


class FakeLinkClient:
    """The reading side of ``LinkClient``: drain(), latest(topic), stats()."""

    def __init__(self) -> None:
        self.queue: list[FakeReceived] = []
        self.frames: dict[str, FakeReceived] = {}
        self.link_stats = object()

    def drain(self) -> list[FakeReceived]:
        out, self.queue = self.queue, []
        return out

    def latest(self, topic: str) -> FakeReceived | None:
        return self.frames.get(topic)

    def stats(self) -> object:
        return self.link_stats


def test_link_poller_moves_telemetry_frames_and_stats() -> None:
    client = FakeLinkClient()
    poller = LinkPoller(client)
    inbox = TelemetryInbox()
    client.queue = [FakeReceived(Estimate(t=1.0)), FakeReceived(DroneHeartbeat(t=1.0))]
    depth = FakeReceived(DepthImage(t=1.0, depth_mm=np.zeros((2, 2), np.uint16)))
    client.frames[DepthImage.TOPIC] = depth
    poller(inbox)
    batch = inbox.take()
    assert [type(m).__name__ for _, m in batch.messages] == ["Estimate"]  # no heartbeat
    assert batch.depth is not None and batch.depth[1] is depth.message
    assert batch.link is client.link_stats
    poller(inbox)  # the same frame is not posted twice
    assert inbox.take().depth is None


def test_link_poller_posts_stats_every_nth_call() -> None:
    client = FakeLinkClient()
    poller = LinkPoller(client, stats_every=3)
    inbox = TelemetryInbox()
    posted = []
    for _ in range(7):
        poller(inbox)
        posted.append(inbox.take().link is not None)
    assert posted == [True, False, False, True, False, False, True]
