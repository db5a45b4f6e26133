"""Record → replay round trip: what the replay model feeds the telemetry model at a time t is
exactly what a live station would hold after receiving the written messages up to t."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from drone_link.flightlog import ImagePolicy, WriterOptions
from drone_link.messages import ColorImage, DepthImage, HapticState
from station.replay import replay_model
from station.replay.replay_chunks import ORDERED_TOPICS, to_ns
from station.replay.replay_model import ReplayConfig, ReplayModel
from station.testdata.synthetic_log import LogRates, synthetic_flight, write_synthetic_log
from station.window.telemetry_model import ModelConfig, TelemetryModel

SECONDS = 6.0
WINDOW = ReplayConfig(window_s=1.5, keep_margin_s=0.5)
SERIES = ("v_est", "v_gt", "v_cmd", "v_obs", "yaw_rate")
OPTIONS = WriterOptions(
    chunk_size_bytes=48 << 10, max_chunk_duration_s=0.5, images=ImagePolicy.lossless()
)


def never() -> float:
    """A CPU clock that never reaches the load budget: every needed chunk is read at once."""
    return 0.0


LATE = frozenset(
    {"/drone/imu", "/drone/estimate", "/drone/ground_truth", "/drone/obstacle",
     "/drone/yaw_rate", "/drone/status", "/camera/depth", "/camera/rgb"}
)  # fmt: skip
"""What reached a recorder starved of CPU 0.3 s late: everything from the drone."""


@pytest.fixture(scope="module", params=["in order", "overlapping"])
def written(request, tmp_path_factory, write_overlapping_log) -> tuple[Path, list]:
    """A 6 s log and what it holds in log-time order (ties in file order): written in order
    by the flight-log writer, or as a starved recorder wrote it (the drone's messages 0.3 s
    late, chunks of 16 kB overlapping in log time)."""
    rng = np.random.default_rng(5)
    frames = [
        (rng.integers(0, 5000, (24, 32), dtype=np.uint16), rng.integers(0, 256, (24, 32, 3),
                                                                        dtype=np.uint8))
        for _ in range(4)
    ]  # fmt: skip
    items = list(synthetic_flight(SECONDS, np.random.default_rng(6), frames, LogRates()))
    path = tmp_path_factory.mktemp("replay") / "flight.mcap"
    if request.param == "overlapping":
        items = write_overlapping_log(
            path, items, late_topics=LATE, lag_s=0.3, chunk_bytes=16 << 10
        )
    else:
        write_synthetic_log(path, iter(items), OPTIONS)
    return path, items


def reference(items: list, t: float) -> TelemetryModel:
    """The live station's model after every message up to ``t`` (on the log's ns clock) of
    ``items`` (in log-time order)."""
    model = TelemetryModel(ModelConfig(capacity=8192))
    upto = to_ns(t)
    for item in items:
        if type(item).TOPIC in ORDERED_TOPICS and to_ns(item.t) <= upto:
            model.ingest(item, item.t)
    newest = {}
    for item in items:
        if to_ns(item.t) <= upto and isinstance(item, HapticState | DepthImage | ColorImage):
            newest[type(item)] = item
    if HapticState in newest:
        model.ingest(newest[HapticState], newest[HapticState].t)
    for cls in (ColorImage, DepthImage):
        if cls in newest:
            model.ingest_frame(newest[cls], newest[cls].t)
    return model


def assert_same_state(replay: ReplayModel, t: float) -> None:
    got = replay.telemetry
    want = reference(replay.items, t)
    t_from = t - replay.config.window_s
    for name in SERIES:
        t_got, y_got = getattr(got, name).since(t_from)
        t_want, y_want = getattr(want, name).since(t_from)
        np.testing.assert_array_equal(t_got, t_want, err_msg=name)
        np.testing.assert_array_equal(y_got, y_want, err_msg=name)
    assert got.estimate == want.estimate
    assert got.obstacle == want.obstacle
    assert got.status == want.status
    assert got.haptic == want.haptic
    assert got.drone_time == want.drone_time
    for attr in ("depth", "color"):
        a, b = getattr(got, attr), getattr(want, attr)
        assert a.t == b.t
        np.testing.assert_array_equal(getattr(a, "depth_mm", None), getattr(b, "depth_mm", None))
        np.testing.assert_array_equal(getattr(a, "rgb", None), getattr(b, "rgb", None))


@pytest.fixture
def replay(written):
    path, items = written
    model = ReplayModel(path, WINDOW, clock=never)
    model.items = items  # the reference data travels with the model under test
    yield model
    model.close()


def test_the_log_has_many_chunks_and_its_time_span(replay) -> None:
    assert replay.chunk_count >= 12
    assert replay.start_s == 0.0 and replay.end_s == SECONDS
    assert replay.position_s == 0.0


def test_seeks_give_exactly_the_recorded_state(replay) -> None:
    rng = np.random.default_rng(1)
    times = [*rng.uniform(0.0, SECONDS, 12), 0.0, SECONDS, 3.0, 3.0 - 1e-9, 1.0 / 30.0]
    for t in times:
        replay.seek(float(t))
        assert replay.window_complete
        assert_same_state(replay, float(t))


def test_forward_playback_feeds_the_same_state_as_a_seek(replay) -> None:
    replay.seek(0.5)
    replay.playback.play()
    for speed, ticks in ((1.0, 40), (10.0, 6), (0.1, 5)):
        replay.playback.set_speed(speed)
        for _ in range(ticks):
            assert replay.tick(1.0 / 30.0)
            assert_same_state(replay, replay.position_s)
    assert replay.position_s == pytest.approx(0.5 + 40 / 30 + 6 * 10 / 30 + 5 * 0.1 / 30)


def test_reverse_playback_feeds_the_recorded_state(replay) -> None:
    replay.seek(5.0)
    replay.playback.set_speed(-2.0)
    replay.playback.play()
    for _ in range(20):
        replay.tick(1.0 / 30.0)
        assert_same_state(replay, replay.position_s)
    assert replay.position_s == pytest.approx(5.0 - 40 / 30)


def test_playback_stops_at_the_end(replay) -> None:
    replay.seek(SECONDS - 0.1)
    replay.playback.play()
    replay.tick(1.0)
    assert replay.position_s == SECONDS and not replay.playback.playing
    assert_same_state(replay, SECONDS)


def test_seek_is_progressive_within_the_load_budget(written) -> None:
    path, items = written
    ticks = iter(range(10**6))
    replay = ReplayModel(path, WINDOW, clock=lambda: float(next(ticks)))  # 1 s per call
    replay.items = items
    replay.seek(4.0)
    # The present is there at once; the window fills backwards over the next ticks.
    assert not replay.window_complete and replay.window_from_s > 4.0 - WINDOW.window_s
    want = reference(items, 4.0)
    assert replay.telemetry.estimate == want.estimate
    assert replay.telemetry.haptic == want.haptic
    np.testing.assert_array_equal(replay.telemetry.depth.depth_mm, want.depth.depth_mm)
    steps = 0
    while not replay.window_complete:
        replay.tick(0.0)
        steps += 1
    assert steps >= 1
    assert_same_state(replay, 4.0)
    replay.close()


def test_complete_window_loads_everything_in_one_step(written, monkeypatch) -> None:
    """For exports and pictures the window is loaded without the budget and fed once: step by
    step each older chunk re-fed the whole window (61 feeds for one screenshot)."""
    path, items = written
    ticks = iter(range(10**6))
    replay = ReplayModel(path, WINDOW, clock=lambda: float(next(ticks)))  # 1 s per call
    replay.items = items
    replay.seek(4.0)
    assert not replay.window_complete
    resets = []
    real_reset = replay.telemetry.reset
    monkeypatch.setattr(replay.telemetry, "reset", lambda: (resets.append(1), real_reset()))
    fractions: list[float] = []
    replay.complete_window(fractions.append)
    assert fractions == [1.0] and len(resets) == 1
    assert_same_state(replay, 4.0)
    replay.close()


def test_only_the_chunks_around_the_current_time_are_read(written, monkeypatch) -> None:
    path, _ = written
    reads: list[int] = []
    real = replay_model.read_chunk

    def counting(file, summary, index, position):
        reads.append(position)
        return real(file, summary, index, position)

    monkeypatch.setattr(replay_model, "read_chunk", counting)
    replay = ReplayModel(path, WINDOW, clock=never)
    reads.clear()
    replay.seek(4.0)
    lo = 4.0 - WINDOW.window_s - WINDOW.keep_margin_s
    for i, data in replay.chunks.items():
        assert data.end_ns * 1e-9 >= lo and data.start_ns * 1e-9 <= 4.0 + WINDOW.keep_margin_s, i
    assert 0 < len(set(reads)) <= len(replay.chunks) < replay.chunk_count / 2
    replay.seek(3.9)
    reads.clear()
    replay.seek(4.0)  # scrubbing inside the cached span reads nothing again
    assert reads == []
    replay.close()


def test_messages_between_are_the_written_ones(replay) -> None:
    replay.seek(3.0)
    got = replay.messages_between(2.0, 3.0)
    want = [m for m in replay.items if type(m).TOPIC in ORDERED_TOPICS and 2.0 < m.t <= 3.0]
    assert got == want and len(want) > 300


def test_stale_frame_and_lost_link_follow_the_log_time(written, tmp_path) -> None:
    _, items = written
    gap = [m for m in items if not 2.0 < m.t < 3.0]  # the recording has a 1 s hole
    path = tmp_path / "gap.mcap"
    write_synthetic_log(path, iter(gap), OPTIONS)
    with ReplayModel(path, WINDOW, clock=never) as replay:
        replay.seek(2.8)
        model = replay.telemetry
        assert model.link_state(replay.position_s).value == "lost"
        assert model.frame_stale(replay.position_s)
        assert model.frame_age_s() == 0.0 and math.isclose(model.depth.t, 2.0, abs_tol=1e-9)
        replay.seek(3.2)
        assert model.link_state(replay.position_s).value == "connected"
