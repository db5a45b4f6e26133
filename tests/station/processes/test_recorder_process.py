"""The recorder process against a fake drone (link PUB) and a fake haptic stream: clean close on
SIGTERM, and at most about a second lost when it is killed."""

from __future__ import annotations

import itertools
import math
import os
import signal
import threading
import time
from pathlib import Path

import pytest
import zmq
from mcap.reader import make_reader

from drone_link.flightlog import (
    FlightLogReader,
    NotAFlightLogError,
    TruncatedLogError,
    schemas,
    stream_messages,
)
from drone_link.link.endpoints import Endpoints, free_port_pair
from drone_link.link.protocol import Sequencer, encode_message
from drone_link.messages import Command, Estimate, HapticState, Imu
from station.processes.haptic_ipc import TOPIC_BATCH, pack
from station.processes.recorder_process import RecorderConfig, RecorderError, RecorderProcess
from station.processes.recorder_supervisor import RecorderSupervisor, RecordingState

pytestmark = pytest.mark.integration
DRONE_CLOCK_OFFSET = -1.7e9  # the fake drone's clock: wall time − 1.7e9 s


class FakeSources:
    """A drone publishing an estimate and an IMU sample every 10 ms of wall time, its clock
    running at ``drone_rate`` × the wall clock's rate, and a haptic process publishing 10
    states and a command every 10 ms, both from one thread, until stopped. The states are
    numbered like the loop's cycles (``seq``; state ``i`` has ``position[0] == i``); the
    batches numbered in ``withheld`` are never sent, as if ZeroMQ had dropped them."""

    def __init__(
        self, tmp_path: Path, drone_rate: float = 1.0, withheld: frozenset[int] = frozenset()
    ) -> None:
        self.drone_rate = drone_rate
        self.withheld = withheld
        self.states_sent = 0
        self.wall0 = time.time()
        self.endpoints = Endpoints("127.0.0.1", free_port_pair())
        self.state_url = f"ipc://{tmp_path}/state"
        self._stop = threading.Event()
        self.last_sent_drone_t = 0.0
        self._context = zmq.Context()
        self._drone = self._context.socket(zmq.PUB)
        self._drone.bind(self.endpoints.telemetry_url)
        self._haptic = self._context.socket(zmq.PUB)
        self._haptic.bind(self.state_url)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        seq = Sequencer(7)
        while not self._stop.is_set():
            now = time.time()
            t_drone = self.drone_time(now)
            for message in (Estimate(t=t_drone, v=(0.1, 0.0, 0.0)), Imu(t=t_drone)):
                self._drone.send_multipart(encode_message(message, seq.next(now)))
            first = self.states_sent
            states = [
                HapticState(t=now - 1e-3 * (9 - k), position=(first + k, 0.0, 0.0), buttons=1)
                for k in range(10)
            ]
            command = Command(t=now, v_des=(0.2, 0.0, 0.0)).to_dict()
            body = {"states": [s.to_dict() for s in states], "seq": first}
            if first // 10 not in self.withheld:
                self._haptic.send_multipart(
                    pack(TOPIC_BATCH, {**body, "commands": [command], "cue": None})
                )
            self.states_sent += 10
            self.last_sent_drone_t = t_drone
            time.sleep(0.01)

    def drone_time(self, wall: float) -> float:
        """The fake drone's clock [s] at station wall time ``wall``."""
        return self.wall0 + DRONE_CLOCK_OFFSET + self.drone_rate * (wall - self.wall0)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self._context.destroy(linger=0)


@pytest.fixture
def sources(tmp_path: Path):
    fake = FakeSources(tmp_path)
    yield fake
    fake.close()


def _config(sources: FakeSources, path: Path) -> RecorderConfig:
    return RecorderConfig(
        path=path,
        link=sources.endpoints,
        haptic_state_url=sources.state_url,
        metadata={"operator": "test"},
    )


def _start(sources: FakeSources, path: Path) -> RecorderProcess:
    return RecorderProcess(_config(sources, path)).start()


def _wait_for(condition, timeout_s: float, poll_s: float = 0.005) -> float:
    """Seconds until ``condition()`` held; fails after ``timeout_s``."""
    t0 = time.monotonic()
    while not condition():
        assert time.monotonic() - t0 < timeout_s, f"{condition} not met in {timeout_s} s"
        time.sleep(poll_s)
    return time.monotonic() - t0


def test_sigterm_closes_a_complete_log_on_the_drone_clock(sources, tmp_path: Path) -> None:
    path = tmp_path / "flight.mcap"
    recorder = _start(sources, path)
    _wait_for(lambda: len(_logged_states(path)) > 1000, timeout_s=60.0, poll_s=0.1)
    assert recorder.stop() == 0
    with FlightLogReader(path) as log:
        entries = list(log.iter_messages())
        meta = log.metadata()
    topics = {e.topic for e in entries}
    assert topics == {"/drone/estimate", "/drone/imu", "/haptic/state", "/station/command"}
    assert meta["session"] == {"operator": "test"}
    assert meta["recorder"]["time_base"] == "drone"
    # station messages mapped onto the drone clock: within a few ms of the drone messages
    drone_t = [e.message.t for e in entries if e.topic == "/drone/estimate"]
    station_t = [e.message.t for e in entries if e.topic == "/station/command"]
    assert abs(min(station_t) - min(drone_t)) < 0.5
    assert max(station_t) == pytest.approx(max(drone_t), abs=0.05)
    batches = [schemas.decode_haptic_batch(e.raw) for e in entries if e.topic == "/haptic/state"]
    assert sum(map(len, batches)) > 1000
    assert len(batches) < 100  # one message per write (20 Hz), not per state


def test_a_killed_recorder_loses_at_most_about_a_second(sources, tmp_path: Path) -> None:
    path = tmp_path / "flight.mcap"
    recorder = _start(sources, path)
    _wait_for(lambda: _has_messages(path), timeout_s=60.0, poll_s=0.1)  # a chunk on disk
    os.kill(recorder.pid, signal.SIGKILL)
    killed_at = sources.last_sent_drone_t
    recorder.stop()
    with pytest.raises(TruncatedLogError):
        FlightLogReader(path)
    kept = [e.message.t for e in stream_messages(path, topics="/drone/estimate")]
    assert kept, "nothing survived"
    print(f"killed recorder: lost the last {killed_at - max(kept):.3f} s of drone messages")
    assert killed_at - max(kept) < 1.5


def test_an_existing_file_is_refused(sources, tmp_path: Path) -> None:
    path = tmp_path / "flight.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(RecorderError, match="failed to start"):
        _start(sources, path)
    assert path.read_bytes() == b"precious"


def test_a_drone_slower_than_the_wall_clock_gives_ordered_one_second_chunks(tmp_path: Path) -> None:
    """The case: the simulator at half the wall clock's rate. Per topic the log time
    never decreases, station messages sit at the drone time of their instant, and the chunks
    (read from the summary with the mcap reader) follow each other without overlapping."""
    fake = FakeSources(tmp_path, drone_rate=0.5)
    try:
        path = tmp_path / "flight.mcap"
        recorder = _start(fake, path)
        time.sleep(4.5)
        assert recorder.stop() == 0
    finally:
        fake.close()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        records = [(ch.topic, m) for _, ch, m in reader.iter_messages(log_time_order=False)]
    by_topic: dict[str, list[int]] = {}
    for topic, m in records:  # file order
        by_topic.setdefault(topic, []).append(m.log_time)
    commands = [(m.log_time, m.publish_time) for topic, m in records if topic == Command.TOPIC]
    assert set(by_topic) == {"/drone/estimate", "/drone/imu", "/haptic/state", "/station/command"}
    for topic, times in by_topic.items():
        assert all(b >= a for a, b in itertools.pairwise(times)), topic
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    spans = [(c.message_end_time - c.message_start_time) * 1e-9 for c in chunks]
    print(f"{len(chunks)} chunks, log-time spans {[round(s, 3) for s in spans]} s")
    for before, after in itertools.pairwise(chunks):
        assert after.message_start_time >= before.message_end_time
    # closed after 1 s of log time or of wall time: 0.5 s of this drone's time
    assert len(chunks) >= 3
    assert all(0.3 <= s <= 1.0 for s in spans[:-1])
    # a command stamped at station wall time w (its publish time) sits at the drone time of w
    drone_at = fake.drone_time  # the fake drone's clock as a function of the wall clock
    errors = [abs(log_t * 1e-9 - drone_at(w * 1e-9)) for log_t, w in commands]
    assert len(errors) > 100 and max(errors) < 0.03


def _has_messages(path: Path) -> bool:
    """Whether a chunk of the log being written has reached the file."""
    try:
        return any(True for _ in stream_messages(path))
    except NotAFlightLogError:  # not even the header yet
        return False


def test_a_killed_recorder_is_noticed_and_restarted_on_a_new_segment(
    sources, tmp_path: Path
) -> None:
    path = tmp_path / "flight.mcap"
    supervisor = RecorderSupervisor(_config(sources, path)).start()
    try:
        assert supervisor.status().state is RecordingState.RECORDING
        _wait_for(lambda: _has_messages(path), timeout_s=30.0, poll_s=0.1)
        os.kill(supervisor.pid, signal.SIGKILL)
        noticed_s = _wait_for(
            lambda: supervisor.status().state is RecordingState.NOT_RECORDING, timeout_s=5.0
        )
        print(f"recorder death noticed after {noticed_s * 1e3:.0f} ms")
        assert noticed_s < 1.0
        _wait_for(lambda: supervisor.status().state is RecordingState.RECORDING, 60.0, 0.05)
        time.sleep(1.0)  # some data in the second segment
    finally:
        supervisor.stop()
    second = tmp_path / "flight-seg2.mcap"
    status = supervisor.status()
    assert status.segments == (path, second) and status.losses == 1
    assert "code -9" in status.detail
    line = status.summary()
    assert "\n" not in line and str(path) in line and str(second) in line
    with pytest.raises(TruncatedLogError):  # the cut segment: complete chunks only
        FlightLogReader(path)
    assert any(e.topic == "/drone/estimate" for e in stream_messages(path))
    with FlightLogReader(second) as log:  # the new one is a complete log of its own
        topics = {e.topic for e in log.iter_messages()}
        meta = log.metadata()
    assert {"/drone/estimate", "/haptic/state", "/station/command"} <= topics
    assert meta["session"] == {"operator": "test", "segment": "2", "previous_segment": path.name}


def _logged_states(path: Path) -> list[int]:
    """The numbers of the haptic states in the log being written (complete chunks)."""
    try:
        entries = list(stream_messages(path, topics=HapticState.TOPIC))
    except NotAFlightLogError:  # not even the header yet
        return []
    return [round(s.position[0]) for e in entries for s in schemas.decode_haptic_batch(e.raw)]


def test_a_stalled_recorder_loses_no_haptic_state_and_counts_what_never_came(
    tmp_path: Path,
) -> None:
    """The recorder starved of CPU (SIGSTOP for 2 s, then SIGCONT) while the haptic process
    goes on at 1 kHz: after it catches up, every state sent since its first one is in the
    log, except the ten of one batch the source withheld during the stall (as if ZeroMQ had
    dropped it), which the recorder counts as ``haptic_lost``."""
    fake = FakeSources(tmp_path)
    path = tmp_path / "flight.mcap"
    try:
        recorder = _start(fake, path)
        _wait_for(lambda: _logged_states(path), timeout_s=30.0, poll_s=0.1)
        assert recorder.pid is not None
        withheld = fake.states_sent // 10 + 20  # 0.2 s from now
        fake.withheld = frozenset({withheld})
        os.kill(recorder.pid, signal.SIGSTOP)
        try:
            time.sleep(2.0)  # the stall itself (what the test is about), not a wait
            behind = fake.states_sent
        finally:
            os.kill(recorder.pid, signal.SIGCONT)
        _wait_for(lambda: max(_logged_states(path), default=-1) >= behind, 30.0, 0.1)
        assert recorder.stop() == 0
    finally:
        fake.close()
    with FlightLogReader(path) as log:
        numbers = [
            round(s.position[0])
            for e in log.iter_messages([HapticState.TOPIC])
            for s in schemas.decode_haptic_batch(e.raw)
        ]
        record = log.metadata()["recorder"]
    missing = sorted(set(range(numbers[0], numbers[-1] + 1)) - set(numbers))
    print(f"states {numbers[0]}..{numbers[-1]} logged, missing {missing}, recorder {record}")
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)
    assert numbers[0] < 10 * withheld < behind <= numbers[-1]
    assert missing == list(range(10 * withheld, 10 * withheld + 10))
    assert record["haptic_lost"] == "10"
    assert record["dropped_before_drone_time"] == "0"
    assert int(record["link_lost"]) >= 0 and int(record["link_overflowed"]) >= 0


@pytest.mark.parametrize(("poll_s", "close_budget_s"), [(0.0, 3.0), (0.02, -1.0), (0.02, math.inf)])
def test_a_bad_recorder_config_is_refused(tmp_path: Path, poll_s, close_budget_s) -> None:
    with pytest.raises(RecorderError, match="close_budget_s"):
        RecorderConfig(path=tmp_path / "f.mcap", poll_s=poll_s, close_budget_s=close_budget_s)
